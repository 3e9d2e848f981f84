//! Bad network input (issue 16): the CDR decode of EVERY generated message type, through the exact
//! adapter a subscription uses (`rustdds::CDRDeserializerAdapter`, i.e. `cdr_encoding`), over random
//! bytes and over mutated valid encodings (truncated, bytes flipped, every 4-aligned u32, where the
//! length fields of strings and sequences sit, set to huge values). It must never panic, and the
//! decode of a buffer of n bytes must never hold more than `ALLOC_FACTOR * n + ALLOC_SLACK` bytes of
//! heap at once (peak, from a counting global allocator): a length field cannot make it reserve
//! what the buffer does not carry. `tendon_msgs::visit_all_types` drives it, so a new `.msg` is
//! covered without editing this file.
//!
//! Why the bound holds today: `cdr_encoding`'s sequence access gives serde no size hint, so a `Vec`
//! grows element by element and each element consumes wire bytes (a string at least its 4-byte
//! length) before it exists; a length past the buffer ends in `unexpected end of input` at the
//! first missing element. What remains is the in-memory/wire ratio of the largest element (a
//! `String` is 24 bytes for 4 on the wire, a `DiagnosticStatus` ~100 for ~20) times the `Vec`'s
//! doubling; the measured peak is printed.

// A global allocator needs `unsafe impl GlobalAlloc`; it only forwards to the system allocator and
// counts bytes.
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used, clippy::expect_used)] // a test fails by panicking

use std::{
    alloc::{GlobalAlloc, Layout, System},
    cell::Cell,
    panic::AssertUnwindSafe,
};

use proptest::{prelude::*, test_runner::TestRunner};
use rustdds::{no_key::DeserializerAdapter as _, CDRDeserializerAdapter, CDRSerializerAdapter, RepresentationIdentifier};
use tendon_msgs::{RosMessage, TypeVisitor};

/// Peak heap held during one decode ≤ this × the buffer length + [`ALLOC_SLACK`].
const ALLOC_FACTOR: usize = 32;
/// Small fixed allocations (error messages, a first `Vec` block).
const ALLOC_SLACK: usize = 4096;

struct Counting;

thread_local! {
    // const-initialised: no lazy allocation inside the allocator.
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn note(delta: isize) {
    // `try_with`: the thread-locals may be gone while a thread exits.
    let _ = LIVE.try_with(|l| {
        let now = l.get() + delta;
        l.set(now);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now)));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size() as isize);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // Counted as the new block held beside the old one: the worst case of a move.
        note(new_size as isize);
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        note(-(layout.size() as isize));
        p
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Decodes `payload` (CDR after the 4-byte encapsulation header, as rustdds hands it to the adapter)
/// as `T`; returns whether it decoded and the peak heap the decode held above its start, bytes. A
/// panic fails the test with the type and the bytes.
fn decode<T: RosMessage>(payload: &[u8], big_endian: bool) -> (bool, usize) {
    let rep = if big_endian { RepresentationIdentifier::CDR_BE } else { RepresentationIdentifier::CDR_LE };
    let base = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let r = std::panic::catch_unwind(AssertUnwindSafe(|| CDRDeserializerAdapter::<T>::from_bytes(payload, rep).map(drop).is_ok()));
    let peak = usize::try_from(PEAK.with(Cell::get) - base).unwrap_or(0);
    match r {
        Ok(ok) => (ok, peak),
        Err(_) => panic!("{}: decode panicked on {} bytes {payload:02x?}", T::TYPE_NAME, payload.len()),
    }
}

fn check_peak<T: RosMessage>(payload: &[u8], peak: usize, what: &str) -> Result<(), TestCaseError> {
    let bound = ALLOC_FACTOR * payload.len() + ALLOC_SLACK;
    prop_assert!(peak <= bound, "{}: {what}: {peak} B held decoding {} B (bound {bound})", T::TYPE_NAME, payload.len());
    Ok(())
}

/// The default value's encoding (the payload after the header), little-endian.
fn valid<T: RosMessage>() -> Vec<u8> {
    use rustdds::no_key::SerializerAdapter as _;
    CDRSerializerAdapter::<T>::to_bytes(&T::default()).expect("default serialises").to_vec()
}

#[derive(Default)]
struct Stats {
    types: usize,
    cases: usize,
    decoded: usize,
    /// Largest peak/length ratio seen over buffers of at least 16 bytes, and its type.
    worst: (f64, &'static str),
}

impl Stats {
    fn add<T: RosMessage>(&mut self, payload: &[u8], ok: bool, peak: usize) {
        self.cases += 1;
        self.decoded += usize::from(ok);
        if payload.len() >= 16 {
            let r = peak as f64 / payload.len() as f64;
            if r > self.worst.0 {
                self.worst = (r, T::TYPE_NAME);
            }
        }
    }
}

/// Every 4-aligned u32 of the valid encoding set to each huge value (both byte orders): this hits
/// every string and sequence length field, deterministically.
struct HugeLengths(Stats);

impl TypeVisitor for HugeLengths {
    fn visit<T: RosMessage>(&mut self) {
        self.0.types += 1;
        let v = valid::<T>();
        // The valid encoding decodes (the test would be vacuous otherwise).
        let (ok, _) = decode::<T>(&v, false);
        assert!(ok, "{}: its own default encoding does not decode", T::TYPE_NAME);
        for at in (0..v.len().saturating_sub(3)).step_by(4) {
            for huge in [u32::MAX, u32::MAX - 1, 0x8000_0000, 0x4000_0000, 0x00ff_ffff, 65_536] {
                for be in [false, true] {
                    let mut m = v.clone();
                    let b = if be { huge.to_be_bytes() } else { huge.to_le_bytes() };
                    m[at..at + 4].copy_from_slice(&b);
                    let (ok, peak) = decode::<T>(&m, be);
                    check_peak::<T>(&m, peak, &format!("u32 at {at} = {huge:#x}")).unwrap();
                    self.0.add::<T>(&m, ok, peak);
                }
            }
        }
        // Every truncation.
        for n in 0..v.len() {
            let (ok, peak) = decode::<T>(&v[..n], false);
            check_peak::<T>(&v[..n], peak, &format!("truncated to {n}")).unwrap();
            self.0.add::<T>(&v[..n], ok, peak);
        }
    }
}

/// Random buffers and random mutations (flips, truncation, a huge u32 at a random offset, appended
/// junk) of the valid encoding, `cases` per type.
struct Random {
    stats: Stats,
    cases: u32,
}

fn mutated(valid: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let n = valid.len();
    (
        proptest::collection::vec((0..n.max(1), any::<u8>()), 0..8),
        0..=n,
        proptest::option::of((0..n.max(1), prop_oneof![Just(u32::MAX), Just(0x7fff_ffffu32), any::<u32>()])),
        proptest::collection::vec(any::<u8>(), 0..64),
    )
        .prop_map(move |(flips, keep, huge, tail)| {
            let mut m = valid.clone();
            for (i, x) in flips {
                if let Some(b) = m.get_mut(i) {
                    *b ^= x;
                }
            }
            if let Some((at, h)) = huge {
                for (k, b) in h.to_le_bytes().into_iter().enumerate() {
                    if let Some(slot) = m.get_mut(at + k) {
                        *slot = b;
                    }
                }
            }
            m.truncate(keep);
            m.extend(tail);
            m
        })
}

impl TypeVisitor for Random {
    fn visit<T: RosMessage>(&mut self) {
        self.stats.types += 1;
        let cfg = ProptestConfig { cases: self.cases, failure_persistence: None, ..ProptestConfig::default() };
        let v = valid::<T>();
        let stats = std::cell::RefCell::new(std::mem::take(&mut self.stats));
        let strategy = prop_oneof![proptest::collection::vec(any::<u8>(), 0..512), mutated(v)];
        let r = TestRunner::new(cfg).run(&(strategy, any::<bool>()), |(bytes, be)| {
            let (ok, peak) = decode::<T>(&bytes, be);
            check_peak::<T>(&bytes, peak, "random")?;
            stats.borrow_mut().add::<T>(&bytes, ok, peak);
            Ok(())
        });
        self.stats = stats.into_inner();
        if let Err(e) = r {
            panic!("{}: {e}", T::TYPE_NAME);
        }
    }
}

#[test]
fn every_length_field_set_huge_and_every_truncation_decodes_or_fails_within_the_buffer() {
    let mut h = HugeLengths(Stats::default());
    tendon_msgs::visit_all_types(&mut h);
    let s = h.0;
    assert_eq!(s.types, tendon_msgs::all_types().len(), "every generated type visited");
    assert!(s.types >= 29, "{} types", s.types);
    eprintln!(
        "huge lengths + truncations: {} types, {} cases, {} decoded; worst peak heap {:.1} x the buffer ({})",
        s.types, s.cases, s.decoded, s.worst.0, s.worst.1
    );
}

#[test]
fn random_and_mutated_buffers_never_panic_nor_allocate_past_the_buffer() {
    let mut r = Random { stats: Stats::default(), cases: 256 };
    tendon_msgs::visit_all_types(&mut r);
    let s = r.stats;
    assert_eq!(s.types, tendon_msgs::all_types().len());
    // Random junk rarely decodes; the mutations of valid encodings often do: both paths are taken.
    assert!(s.decoded > 0 && s.decoded < s.cases, "{} of {} decoded", s.decoded, s.cases);
    eprintln!(
        "random + mutated: {} types, {} cases, {} decoded; worst peak heap {:.1} x the buffer ({})",
        s.types, s.cases, s.decoded, s.worst.0, s.worst.1
    );
}
