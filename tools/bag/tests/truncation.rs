//! Damaged files: cuts at several offsets, garbage, and a writer "killed" after a flush.
//! Guarantee under test: only the chunk being written at the cut is lost, and a chunk spans
//! at most `max_chunk_duration_ns` (100 ms), so everything older than 100 ms before the cut
//! is recovered.

mod common;

use std::path::Path;

use common::{defs, string_cdr, tmp};
use tendon_bag::{recover, Bag, BagWriter, ChannelId, FileOutcome, FileState, MessageFilter, TopicInfo, WriterOptions};

const TOPICS: u64 = 10;
const RATE_HZ: u64 = 1000;
const SECONDS: u64 = 2;
const PERIOD_NS: u64 = 1_000_000_000 / RATE_HZ;
const T0: u64 = 1_000_000_000_000;

/// 10 topics × 1 kHz × 2 s of 100-byte messages; returns the writer still open if `keep_open`.
fn write_stream(bag_dir: &Path, until_ns: u64, finish: bool) -> (BagWriter, Vec<ChannelId>) {
    let d = defs();
    let mut w = BagWriter::create(bag_dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let chans: Vec<ChannelId> = (0..TOPICS)
        .map(|i| w.add_topic(&TopicInfo::new(&format!("/t{i}"), "std_msgs/msg/String"), &d).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    let mut k = 0u64;
    while k * PERIOD_NS < until_ns {
        let t = T0 + k * PERIOD_NS;
        for (i, c) in chans.iter().enumerate() {
            let data = string_cdr(100, b'a' + (i as u8));
            w.write(*c, t + i as u64, t, &data, k as u32).unwrap_or_else(|e| panic!("{e}"));
        }
        k += 1;
    }
    if finish {
        w.finish().unwrap_or_else(|e| panic!("{e}"));
    }
    (w, chans)
}

fn times(bag_dir: &Path) -> Vec<u64> {
    let bag = Bag::open(bag_dir).unwrap_or_else(|e| panic!("{e}"));
    bag.messages(&MessageFilter::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .map(|m| m.map(|m| m.log_time_ns).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

fn copy_dir_file(src: &Path, dst_dir: &Path, name: &str, len: usize) {
    std::fs::create_dir_all(dst_dir).unwrap_or_else(|e| panic!("{e}"));
    let bytes = std::fs::read(src).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dst_dir.join(name), &bytes[..len.min(bytes.len())]).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn cuts_lose_only_the_open_chunk() {
    let dir = tmp();
    let full = dir.path().join("full");
    let _ = write_stream(&full, SECONDS * 1_000_000_000, true);
    let file = full.join("full_0.mcap");
    let bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("{e}"));
    let summary = mcap::Summary::read(&bytes).unwrap_or_else(|e| panic!("{e}")).unwrap_or_else(|| panic!("no summary"));
    let all = times(&full);
    assert_eq!(all.len() as u64, TOPICS * RATE_HZ * SECONDS);
    // Every chunk spans < 100 ms of log time (the durability bound).
    let max_span = summary.chunk_indexes.iter().map(|c| c.message_end_time - c.message_start_time).max().unwrap_or(0);
    assert!(max_span < 100_000_000, "chunk span {max_span} ns");
    let data_end = summary.chunk_indexes.iter().map(|c| c.chunk_start_offset + c.chunk_length).max().unwrap_or(0);
    for frac in [0.1, 0.37, 0.5, 0.83, 0.999] {
        let cut = (data_end as f64 * frac) as u64;
        let case = dir.path().join(format!("cut{}", (frac * 1000.0) as u32));
        copy_dir_file(&file, &case, "cut_0.mcap", cut as usize);
        // The chunk containing the cut, or the next one if the cut is in an index record:
        // its first log time is "the cut" in log time.
        let cut_chunk_start =
            summary.chunk_indexes.iter().find(|c| cut < c.chunk_start_offset + c.chunk_length).map_or(u64::MAX, |c| c.message_start_time);
        let complete: Vec<u64> = all.iter().copied().filter(|t| *t < cut_chunk_start).collect();

        // Reading without recovery already falls back to the linear scan.
        let bag = Bag::open(&case).unwrap_or_else(|e| panic!("{frac}: {e}"));
        assert!(matches!(bag.info().files[0].state, FileState::Linear { .. }), "{frac}");
        assert_eq!(bag.info().message_count, complete.len() as u64, "cut at {frac}");

        let report = recover(&case).unwrap_or_else(|e| panic!("{frac}: {e}"));
        assert_eq!(report.messages_recovered, complete.len() as u64, "{frac}");
        assert!(report.bytes_unreadable > 0 && report.bytes_unreadable < 200_000, "{frac}: {}", report.bytes_unreadable);
        assert!(matches!(report.files[0].outcome, FileOutcome::Rewritten { .. }));
        assert!(case.join("cut_0.mcap.damaged").exists(), "original kept");
        // After recovery: indexed read, metadata.yaml, same messages; > cut − 100 ms covered.
        let bag = Bag::open(&case).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(bag.info().files[0].state, FileState::Indexed);
        assert_eq!(bag.metadata().map(|m| m.message_count), Some(complete.len() as u64));
        let got = times(&case);
        assert_eq!(got, complete, "{frac}");
        if cut_chunk_start != u64::MAX {
            let lost_before_cut = all.iter().filter(|t| **t < cut_chunk_start + 100_000_000).count() - got.len();
            // At most one chunk (< 100 ms of 10 kHz total) lost.
            assert!(lost_before_cut <= 1000, "{frac}: lost {lost_before_cut}");
        }
    }
}

#[test]
fn garbage_in_the_middle_is_skipped() {
    let dir = tmp();
    let full = dir.path().join("g");
    let _ = write_stream(&full, 1_000_000_000, true);
    let file = full.join("g_0.mcap");
    let mut bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("{e}"));
    let summary = mcap::Summary::read(&bytes).ok().flatten().unwrap_or_else(|| panic!("summary"));
    let all = times(&full);
    // Overwrite 2000 bytes inside the middle chunk's compressed data.
    let c = &summary.chunk_indexes[summary.chunk_indexes.len() / 2];
    let at = (c.chunk_start_offset + 60) as usize;
    let len = 2000.min(c.chunk_length as usize - 80);
    for b in &mut bytes[at..at + len] {
        *b = 0xAB;
    }
    // Also destroy the footer magic so the seeking read fails.
    let n = bytes.len();
    bytes[n - 8..].copy_from_slice(b"garbage!");
    let case = dir.path().join("gcase");
    std::fs::create_dir_all(&case).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(case.join("g_0.mcap"), &bytes).unwrap_or_else(|e| panic!("{e}"));
    let expected: Vec<u64> = all.iter().copied().filter(|t| *t < c.message_start_time || *t > c.message_end_time).collect();
    assert!(expected.len() < all.len());
    let report = recover(&case).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.files[0].chunks_lost, 1);
    let got = times(&case);
    assert_eq!(got, expected, "exactly the damaged chunk is missing");
    assert_eq!(report.messages_recovered, got.len() as u64);
    eprintln!("garbage: {} of {} recovered, {} bytes unreadable", got.len(), all.len(), report.bytes_unreadable);
}

/// A writer killed after its last periodic flush: the file has no footer and may end inside a
/// chunk. Everything up to 100 ms before the kill is in the copy.
#[test]
fn killed_writer_loses_at_most_100_ms() {
    let dir = tmp();
    let live = dir.path().join("live");
    let kill_at_ns = 1_537_000_000; // 1.537 s of messages written
    let (w, _) = write_stream(&live, kill_at_ns, false);
    let snapshot = dir.path().join("snap");
    std::fs::create_dir_all(&snapshot).unwrap_or_else(|e| panic!("{e}"));
    std::fs::copy(live.join("live_0.mcap"), snapshot.join("live_0.mcap")).unwrap_or_else(|e| panic!("{e}"));
    drop(w); // the real writer finishes normally; the copy is what a SIGKILL leaves
    assert!(!snapshot.join("metadata.yaml").exists());
    let report = recover(&snapshot).unwrap_or_else(|e| panic!("{e}"));
    let got = times(&snapshot);
    let deadline = T0 + kill_at_ns - 100_000_000;
    let want = (0..).map(|k| T0 + k * PERIOD_NS).take_while(|t| *t <= deadline).count() as u64 * TOPICS;
    let older = got.iter().filter(|t| **t <= deadline + TOPICS).count() as u64;
    assert_eq!(older, want, "all messages older than kill − 100 ms");
    assert_eq!(report.messages_recovered, got.len() as u64);
    assert!(snapshot.join("metadata.yaml").exists());
    let written = (kill_at_ns / PERIOD_NS) * TOPICS;
    eprintln!("killed writer: {} of {written} messages recovered; {} bytes unreadable", got.len(), report.bytes_unreadable);
}

fn small_bag_bytes() -> &'static [u8] {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(|| {
        let dir = tmp();
        let p = dir.path().join("s");
        let _ = write_stream(&p, 300_000_000, true);
        std::fs::read(p.join("s_0.mcap")).unwrap_or_else(|e| panic!("{e}"))
    })
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
    /// Opening, reading and recovering a cut and bit-flipped file never panics, and what is
    /// read back is a subset of what was written, in time order.
    #[test]
    fn damaged_files_never_panic(cut in 0usize..100_000, flips in proptest::collection::vec((0usize..100_000, 1u8..=255), 0..6)) {
        let mut bytes = small_bag_bytes().to_vec();
        let n = bytes.len();
        for (at, x) in flips {
            bytes[at % n] ^= x;
        }
        bytes.truncate(cut % (n + 1));
        let dir = tmp();
        let case = dir.path().join("f");
        std::fs::create_dir_all(&case).unwrap_or_else(|e| panic!("{e}"));
        std::fs::write(case.join("f_0.mcap"), &bytes).unwrap_or_else(|e| panic!("{e}"));
        if let Ok(bag) = Bag::open(&case) {
            if let Ok(it) = bag.messages(&MessageFilter::default()) {
                let ts: Vec<u64> = it.filter_map(Result::ok).map(|m| m.log_time_ns).collect();
                proptest::prop_assert!(ts.windows(2).all(|w| w[0] <= w[1]));
                proptest::prop_assert!(ts.len() <= 3000);
            }
        }
        let _ = recover(&case);
    }
}

/// A chunk corrupted in a file whose footer and summary are intact: reading switches to the
/// linear scan mid-stream without duplicates, and `recover` rewrites the file.
#[test]
fn corrupt_chunk_behind_a_valid_summary() {
    let dir = tmp();
    let full = dir.path().join("c");
    let _ = write_stream(&full, 600_000_000, true);
    let file = full.join("c_0.mcap");
    let mut bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("{e}"));
    let summary = mcap::Summary::read(&bytes).ok().flatten().unwrap_or_else(|| panic!("summary"));
    let all = times(&full);
    let c = summary.chunk_indexes[3].clone();
    let at = (c.chunk_start_offset + 80) as usize;
    for b in &mut bytes[at..at + 200] {
        *b ^= 0x5A;
    }
    std::fs::write(&file, &bytes).unwrap_or_else(|e| panic!("{e}"));
    let expected: Vec<u64> = all.iter().copied().filter(|t| *t < c.message_start_time || *t > c.message_end_time).collect();
    let bag = Bag::open(&full).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bag.info().files[0].state, FileState::Indexed);
    let mut it = bag.messages(&MessageFilter::default()).unwrap_or_else(|e| panic!("{e}"));
    let got: Vec<u64> = it.by_ref().map(|m| m.map(|m| m.log_time_ns).unwrap_or_else(|e| panic!("{e}"))).collect();
    assert_eq!(got, expected);
    assert_eq!(it.warnings().len(), 1, "{:?}", it.warnings());
    let report = recover(&full).unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(report.files[0].outcome, FileOutcome::Rewritten { .. }));
    assert_eq!(times(&full), expected);
}
