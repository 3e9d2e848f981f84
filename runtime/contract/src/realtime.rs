//! Real-time figures every plant and controller reports, pure: the driver passes its own monotonic
//! time in (ns since the loop started), never another host's wall clock. Memory is bounded: each
//! distribution is a fixed-size log-linear [`Histogram`] (≈ 30 KB, relative resolution 1/64), so a run
//! of any length costs the same.
//!
//! Definitions (also in docs/architecture.md, "Real time and faults"):
//! * plant ([`PlantRt`]), on the plant's monotonic clock with t = 0 at the loop's start:
//!   - tick jitter: the tick's actual start − its scheduled time t_k;
//!   - round trip: arrival of the command stamped t_k − the publication of state t_k;
//!   - command age: at each command tick, the time since t_k (scheduled) of the command in effect,
//!     per input (a held command ages on);
//!   - late: a command stamped t_k that arrives after t_k + one command period (when the next command
//!     tick is due); missing: a command tick with no fresh command since the last one (per input,
//!     counted from the input's first command); unmatched: a command whose stamp is no tick of this
//!     run (a controller watchdog's own stamp), left out of round trip and age; backlog: a command
//!     answering a state more than one command period older than its input's first arrival (queued
//!     while discovery matched the link), left out of late and round trip;
//!   - compute: outputs + publish + apply + integration of one tick.
//! * controller ([`ControllerRt`]), on the controller's monotonic clock: its states carry the plant's
//!   grid in their stamps, so `arrival − stamp` is constant up to the clocks' offset plus the delay.
//!   Its floor (the earliest arrival phase seen, allowed to creep later by [`DRIFT_ALLOWANCE`] of the
//!   elapsed stamp time, so two hosts' crystal drift is not counted as jitter; reset when the stamps
//!   go back, a restarted plant) is the nominal grid:
//!   - tick jitter: `arrival − stamp − floor` ≥ 0 (how much later than the best case the state came);
//!   - command age: jitter + (answer published − state arrival): the answer's lateness against the
//!     best-case grid;
//!   - late: a state with jitter above one period; missing: control ticks the stamps skipped (lost
//!     best-effort samples);
//!   - compute: state taken → answers published (law + publish).

use serde_json::{json, Map, Value as Json};

/// Sub-buckets per power of two (relative bucket width ≤ 1/64).
const SUB_BITS: u32 = 6;
const SUB: usize = 1 << SUB_BITS;
/// Exact below 64 ns, then 64 buckets per octave up to 2^63 ns.
const BUCKETS: usize = SUB + (63 - SUB_BITS as usize) * SUB;

/// A fixed-size histogram of durations in ns (negative values count as 0): exact count, minimum and
/// maximum; quantiles within 1/128 relative (the bucket's midpoint).
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u64]>,
    n: u64,
    min: u64,
    max: u64,
}

impl std::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Histogram").field("n", &self.n).field("min", &self.min).field("max", &self.max).finish()
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram { counts: vec![0; BUCKETS].into_boxed_slice(), n: 0, min: u64::MAX, max: 0 }
    }
}

fn bucket(v: u64) -> usize {
    if v < SUB as u64 {
        return v as usize;
    }
    let e = 63 - v.leading_zeros(); // >= SUB_BITS
    let shift = e - SUB_BITS;
    let sub = (v >> shift) as usize - SUB; // in [0, SUB)
    SUB + shift as usize * SUB + sub
}

/// The midpoint of bucket `i`, ns.
fn midpoint(i: usize) -> u64 {
    if i < SUB {
        return i as u64;
    }
    let shift = ((i - SUB) / SUB) as u32;
    let lo = (((i - SUB) % SUB + SUB) as u64) << shift;
    lo + ((1u64 << shift) - 1) / 2
}

impl Histogram {
    pub fn record(&mut self, v_ns: i64) {
        let v = u64::try_from(v_ns).unwrap_or(0);
        if let Some(c) = self.counts.get_mut(bucket(v)) {
            *c += 1;
        }
        self.n += 1;
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }

    pub fn count(&self) -> u64 {
        self.n
    }

    /// The q-quantile (nearest rank), ns; `None` when empty.
    pub fn quantile_ns(&self, q: f64) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Some(midpoint(i).clamp(self.min, self.max) as f64);
            }
        }
        Some(self.max as f64)
    }

    pub fn max_ns(&self) -> Option<f64> {
        (self.n > 0).then_some(self.max as f64)
    }

    /// `{count, p50_us, p99_us, max_us}` (the figures are null when nothing was recorded).
    pub fn summary_us(&self) -> Json {
        let us = |v: Option<f64>| v.map(|x| x / 1e3);
        json!({
            "count": self.n,
            "p50_us": us(self.quantile_ns(0.5)),
            "p99_us": us(self.quantile_ns(0.99)),
            "max_us": us(self.max_ns()),
        })
    }

    /// `name.p50_us`, `name.p99_us`, `name.max_us` as `/diagnostics` key-values ("nan" when empty).
    pub fn key_values(&self, name: &str) -> Vec<(String, String)> {
        let f = |v: Option<f64>| v.map_or("nan".to_string(), |x| format!("{:.1}", x / 1e3));
        vec![
            (format!("{name}.p50_us"), f(self.quantile_ns(0.5))),
            (format!("{name}.p99_us"), f(self.quantile_ns(0.99))),
            (format!("{name}.max_us"), f(self.max_ns())),
        ]
    }
}

fn fraction(n: u64, of: u64) -> Json {
    if of == 0 {
        Json::Null
    } else {
        json!(n as f64 / of as f64)
    }
}

/// Publication times of the most recent ticks, for the round trip (older commands are unmatched).
const RING: usize = 4096;

/// The plant's real-time figures (see the module doc). Fed by [`crate::plant::PlantEngine`].
#[derive(Debug, Clone)]
pub struct PlantRt {
    pub tick_jitter: Histogram,
    pub round_trip: Histogram,
    pub command_age: Histogram,
    pub compute: Histogram,
    /// Commands that arrived stamped with a tick of this run (backlog excluded).
    pub commands: u64,
    /// Start-up backlog: commands answering states more than a command period older than their
    /// input's first arrival (queued while discovery matched the link), left out of late and round trip.
    pub backlog: u64,
    pub late: u64,
    pub unmatched: u64,
    /// Command ticks × armed inputs.
    pub command_ticks: u64,
    pub missing: u64,
    /// (tick index, publication time) by index mod RING.
    published: Vec<(i64, i64)>,
    tick_start_ns: Option<i64>,
}

impl Default for PlantRt {
    fn default() -> Self {
        PlantRt {
            tick_jitter: Histogram::default(),
            round_trip: Histogram::default(),
            command_age: Histogram::default(),
            compute: Histogram::default(),
            commands: 0,
            backlog: 0,
            late: 0,
            unmatched: 0,
            command_ticks: 0,
            missing: 0,
            published: vec![(-1, 0); RING],
            tick_start_ns: None,
        }
    }
}

impl PlantRt {
    /// Tick `k` (scheduled at `t_ns`) starts at `now_ns`.
    pub fn tick_started(&mut self, t_ns: i64, now_ns: i64) {
        self.tick_jitter.record(now_ns - t_ns);
        self.tick_start_ns = Some(now_ns);
    }

    /// Tick `k`'s outputs went out at `now_ns`.
    pub fn published(&mut self, k: i64, now_ns: i64) {
        if let Some(slot) = self.published.get_mut(k.rem_euclid(RING as i64) as usize) {
            *slot = (k, now_ns);
        }
    }

    /// The tick's work is done.
    pub fn tick_done(&mut self, now_ns: i64) {
        if let Some(s) = self.tick_start_ns.take() {
            self.compute.record(now_ns - s);
        }
    }

    /// A command for tick `k` (scheduled at `t_ns`; `None`: its stamp is no tick of this run) arrived
    /// at `now_ns`; `command_ns` is the command period.
    pub fn arrived(&mut self, tick: Option<(i64, i64)>, now_ns: i64, command_ns: i64) {
        let Some((k, t_ns)) = tick else {
            self.unmatched += 1;
            return;
        };
        self.commands += 1;
        if now_ns > t_ns + command_ns {
            self.late += 1;
        }
        if let Some(&(kk, at)) = self.published.get(k.rem_euclid(RING as i64) as usize) {
            if kk == k {
                self.round_trip.record(now_ns - at);
            }
        }
    }

    /// A command tick of one armed input at `now_ns`: `fresh` if a command arrived since its last
    /// command tick; `in_effect_t_ns` the scheduled time of the command it holds (if matched).
    pub fn command_tick(&mut self, fresh: bool, in_effect_t_ns: Option<i64>, now_ns: i64) {
        self.command_ticks += 1;
        if !fresh {
            self.missing += 1;
        }
        if let Some(t) = in_effect_t_ns {
            self.command_age.record(now_ns - t);
        }
    }

    /// The summary's `realtime` figures.
    pub fn summary(&self) -> Json {
        let mut m = Map::new();
        m.insert("tick_jitter".into(), self.tick_jitter.summary_us());
        m.insert("command_round_trip".into(), self.round_trip.summary_us());
        m.insert("command_age".into(), self.command_age.summary_us());
        m.insert("compute".into(), self.compute.summary_us());
        m.insert("commands".into(), json!(self.commands));
        m.insert("late_commands".into(), json!(self.late));
        m.insert("late_fraction".into(), fraction(self.late, self.commands));
        m.insert("unmatched_commands".into(), json!(self.unmatched));
        m.insert("backlog_commands".into(), json!(self.backlog));
        m.insert("command_ticks".into(), json!(self.command_ticks));
        m.insert("missing_commands".into(), json!(self.missing));
        m.insert("missing_fraction".into(), fraction(self.missing, self.command_ticks));
        Json::Object(m)
    }

    /// `/diagnostics` key-values (real time only).
    pub fn key_values(&self) -> Vec<(String, String)> {
        let mut v = Vec::new();
        v.extend(self.tick_jitter.key_values("tick_jitter"));
        v.extend(self.round_trip.key_values("command_round_trip"));
        v.extend(self.command_age.key_values("command_age"));
        v.extend(self.compute.key_values("compute"));
        v.push(("late_commands".into(), self.late.to_string()));
        v.push(("missing_commands".into(), self.missing.to_string()));
        v.push(("command_ticks".into(), self.command_ticks.to_string()));
        v.push(("unmatched_commands".into(), self.unmatched.to_string()));
        v.push(("backlog_commands".into(), self.backlog.to_string()));
        v
    }
}

/// How fast the controller's arrival floor may creep later, s per s of stamp time: 100 ppm, above
/// any crystal's drift (±50 ppm), far below a jitter worth counting.
pub const DRIFT_ALLOWANCE: f64 = 1e-4;

/// The controller's real-time figures (see the module doc). Fed by the controller driver.
#[derive(Debug, Clone, Default)]
pub struct ControllerRt {
    pub tick_jitter: Histogram,
    pub command_age: Histogram,
    pub compute: Histogram,
    /// States answered.
    pub states: u64,
    pub late: u64,
    pub missing: u64,
    /// Answers later than `realtime.deadline_s` (by command age).
    pub deadline_misses: u64,
    /// (floor of arrival − stamp, ns; stamp it was last moved at, ns).
    floor: Option<(i64, i64)>,
    last_stamp_ns: Option<i64>,
    /// The open tick: (jitter, arrival), ns.
    open: Option<(i64, i64)>,
}

impl ControllerRt {
    /// A state stamped `stamp_ns` (the plant's grid) taken at `now_ns` starts a tick of `period_ns`.
    /// Returns its jitter, ns.
    pub fn state(&mut self, stamp_ns: i64, now_ns: i64, period_ns: i64) -> i64 {
        let off = now_ns - stamp_ns;
        let floor = match (self.floor, self.last_stamp_ns) {
            (Some((f, at)), Some(last)) if stamp_ns > last => {
                let crept = f + ((stamp_ns - at) as f64 * DRIFT_ALLOWANCE) as i64;
                if period_ns > 0 {
                    let skipped = ((stamp_ns - last) as f64 / period_ns as f64).round() as i64 - 1;
                    self.missing += u64::try_from(skipped).unwrap_or(0);
                }
                if off <= crept {
                    (off, stamp_ns)
                } else {
                    (f, at)
                }
            }
            // The first state, or the stamps went back (a restarted plant): anchor here.
            _ => (off, stamp_ns),
        };
        self.floor = Some(floor);
        self.last_stamp_ns = Some(stamp_ns);
        let crept = floor.0 + ((stamp_ns - floor.1) as f64 * DRIFT_ALLOWANCE) as i64;
        let jitter = (off - crept).max(0);
        self.tick_jitter.record(jitter);
        if jitter > period_ns {
            self.late += 1;
        }
        self.open = Some((jitter, now_ns));
        jitter
    }

    /// The open tick's answers are published at `now_ns`; `deadline_ns` > 0 counts a later age as a miss.
    pub fn answered(&mut self, now_ns: i64, deadline_ns: i64) {
        let Some((jitter, arrival)) = self.open.take() else { return };
        self.states += 1;
        self.compute.record(now_ns - arrival);
        let age = jitter + (now_ns - arrival).max(0);
        self.command_age.record(age);
        if deadline_ns > 0 && age > deadline_ns {
            self.deadline_misses += 1;
        }
    }

    /// The summary's `realtime` figures.
    pub fn summary(&self) -> Json {
        let expected = self.states + self.missing;
        json!({
            "tick_jitter": self.tick_jitter.summary_us(),
            "command_age": self.command_age.summary_us(),
            "compute": self.compute.summary_us(),
            "states": self.states,
            "late_states": self.late,
            "late_fraction": fraction(self.late, self.states),
            "missing_states": self.missing,
            "missing_fraction": fraction(self.missing, expected),
            "deadline_misses": self.deadline_misses,
        })
    }

    /// `/diagnostics` key-values (real time only).
    pub fn key_values(&self) -> Vec<(String, String)> {
        let mut v = Vec::new();
        v.extend(self.tick_jitter.key_values("tick_jitter"));
        v.extend(self.command_age.key_values("command_age"));
        v.extend(self.compute.key_values("compute"));
        v.push(("late_states".into(), self.late.to_string()));
        v.push(("missing_states".into(), self.missing.to_string()));
        v.push(("deadline_misses".into(), self.deadline_misses.to_string()));
        v
    }
}

/// What a node asks of the OS for its loop thread (`realtime.thread_priority`, `lock_memory`,
/// `cpu_affinity`, ros2_control's names); the runtime applies it once, before the loop starts.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SchedRequest {
    /// SCHED_FIFO priority, 1–99; 0 = normal scheduling.
    pub thread_priority: i32,
    pub lock_memory: bool,
    /// Allowed CPUs; empty = any.
    pub cpu_affinity: Vec<u32>,
}

/// The highest CPU index `cpu_affinity` accepts (glibc's `CPU_SETSIZE` − 1).
pub const MAX_CPU: u32 = 1023;

impl SchedRequest {
    pub fn validate(&self) -> Result<(), String> {
        if !(0..=99).contains(&self.thread_priority) {
            return Err(format!("realtime.thread_priority must be in [0, 99] (0 = off), got {}", self.thread_priority));
        }
        if let Some(c) = self.cpu_affinity.iter().find(|&&c| c > MAX_CPU) {
            return Err(format!("realtime.cpu_affinity: CPU {c} is beyond {MAX_CPU}"));
        }
        Ok(())
    }

    /// Nothing asked (the runtime then leaves the thread alone and reports nothing).
    pub fn is_off(&self) -> bool {
        self.thread_priority == 0 && !self.lock_memory && self.cpu_affinity.is_empty()
    }
}

/// What the OS gave: each field `Ok` with what was obtained or `Err` with the reason (errno text).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchedOutcome {
    pub requested: SchedRequest,
    /// The loop thread's policy and priority after the request (e.g. `("SCHED_FIFO", 50)`).
    pub policy: Result<(String, i32), String>,
    /// `Ok(true)`: locked; `Ok(false)`: not asked.
    pub lock_memory: Result<bool, String>,
    /// The CPUs the loop thread may run on after the request.
    pub cpu_affinity: Result<Vec<u32>, String>,
    /// With `thread_priority`: how many of the process's other threads (the DDS threads that receive
    /// and deliver the loop's samples) were also put at SCHED_FIFO, or why not.
    pub helper_threads: Result<usize, String>,
}

impl SchedOutcome {
    /// The summary's `scheduling` object: requested and obtained, with the reasons of refusals.
    pub fn summary(&self) -> Json {
        let r = &self.requested;
        fn err<T>(e: &Result<T, String>) -> Option<String> {
            e.as_ref().err().cloned()
        }
        json!({
            "requested": {
                "thread_priority": r.thread_priority,
                "lock_memory": r.lock_memory,
                "cpu_affinity": r.cpu_affinity,
            },
            "obtained": {
                "policy": self.policy.as_ref().ok().map(|p| p.0.clone()),
                "thread_priority": self.policy.as_ref().ok().map(|p| p.1),
                "lock_memory": self.lock_memory.as_ref().ok().copied().unwrap_or(false),
                "cpu_affinity": self.cpu_affinity.as_ref().ok(),
                "helper_threads_fifo": self.helper_threads.as_ref().ok(),
            },
            "errors": {
                "thread_priority": err(&self.policy),
                "lock_memory": err(&self.lock_memory),
                "cpu_affinity": err(&self.cpu_affinity),
                "helper_threads": err(&self.helper_threads),
            },
        })
    }

    /// One warning per request that could not be had.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let r = &self.requested;
        match &self.policy {
            Err(e) if r.thread_priority > 0 => {
                w.push(format!("thread_priority {}: SCHED_FIFO refused ({e}); running with normal scheduling", r.thread_priority))
            }
            Ok((p, prio)) if r.thread_priority > 0 && (p != "SCHED_FIFO" || *prio != r.thread_priority) => {
                w.push(format!("thread_priority {}: asked SCHED_FIFO, have {p} {prio}", r.thread_priority))
            }
            _ => {}
        }
        if let Err(e) = &self.lock_memory {
            w.push(format!("lock_memory: mlockall refused ({e}); memory may be paged"));
        }
        match &self.cpu_affinity {
            Err(e) if !r.cpu_affinity.is_empty() => w.push(format!("cpu_affinity {:?}: refused ({e}); running on any CPU", r.cpu_affinity)),
            _ => {}
        }
        if let Err(e) = &self.helper_threads {
            w.push(format!(
                "thread_priority {}: DDS threads not at SCHED_FIFO ({e}); samples may wait behind other work",
                r.thread_priority
            ));
        }
        w
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const US: i64 = 1_000;
    const MS: i64 = 1_000_000;

    #[test]
    fn histogram_buckets_cover_every_value_and_quantiles_are_within_one_128th() {
        for v in [0u64, 1, 63, 64, 65, 127, 128, 1000, 999_999, 1 << 40, u64::MAX >> 1] {
            let i = bucket(v);
            assert!(i < BUCKETS, "{v}");
            let m = midpoint(i) as f64;
            assert!((m - v as f64).abs() <= (v as f64 / 128.0).max(0.5), "{v}: midpoint {m}");
        }
        // 1..=1000 µs, once each: p50 = 500 µs, p99 = 990 µs, max 1000 µs exactly.
        let mut h = Histogram::default();
        assert_eq!(h.quantile_ns(0.5), None);
        for k in 1..=1000 {
            h.record(k * US);
        }
        let p50 = h.quantile_ns(0.5).unwrap();
        let p99 = h.quantile_ns(0.99).unwrap();
        assert!((p50 - 500e3).abs() <= 500e3 / 128.0, "{p50}");
        assert!((p99 - 990e3).abs() <= 990e3 / 128.0, "{p99}");
        assert_eq!(h.max_ns(), Some(1e6));
        assert_eq!(h.count(), 1000);
        // A negative duration (clock noise) counts as 0; a single value is exact (clamped to min/max).
        let mut h = Histogram::default();
        h.record(-5);
        h.record(-5);
        assert_eq!((h.quantile_ns(0.5), h.max_ns()), (Some(0.0), Some(0.0)));
        let mut h = Histogram::default();
        h.record(123_456);
        assert_eq!(h.quantile_ns(0.99), Some(123_456.0));
        assert_eq!(h.summary_us()["max_us"], json!(123.456));
        assert_eq!(h.key_values("x")[0], ("x.p50_us".to_string(), "123.5".to_string()));
    }

    /// A scripted 1 kHz plant (commands at 1 kHz): 100 ticks each starting 20 µs late except tick 50
    /// (300 µs); the controller answers tick k 400 µs after its publication, except: tick 10's answer
    /// comes 1.5 ms after t_10 (late), ticks 20 and 21 are never answered (ticks 21 and 22 have no fresh
    /// command: missing), and one answer carries a stamp of no tick (unmatched).
    #[test]
    fn plant_figures_from_a_scripted_arrival_sequence() {
        let mut rt = PlantRt::default();
        let per = MS;
        // Arrivals by the tick they are drained at (before that tick's apply).
        let mut pending: Vec<(i64, i64)> = Vec::new(); // (k, arrival)
        let mut in_effect: Option<i64> = None;
        let mut armed = false;
        for k in 0..100 {
            let t = k * per;
            let start = t + if k == 50 { 300 * US } else { 20 * US };
            rt.tick_started(t, start);
            rt.published(k, start + 10 * US);
            // Arrivals before this tick's apply (at start + 30 µs).
            let apply_at = start + 30 * US;
            let mut fresh = false;
            pending.retain(|&(kk, at)| {
                if at <= apply_at {
                    rt.arrived(Some((kk, kk * per)), at, per);
                    in_effect = Some(kk * per);
                    fresh = true;
                    false
                } else {
                    true
                }
            });
            if k == 60 {
                rt.arrived(None, apply_at, per);
            }
            armed |= fresh;
            if armed {
                rt.command_tick(fresh, in_effect, apply_at);
            }
            rt.tick_done(start + 80 * US);
            match k {
                10 => pending.push((k, t + 1500 * US)),
                20 | 21 => {}
                _ => pending.push((k, start + 10 * US + 400 * US)),
            }
        }
        assert_eq!(rt.commands, 97, "100 ticks, 2 never answered, tick 99's after the end");
        assert_eq!((rt.late, rt.unmatched), (1, 1));
        // Armed from tick 1 (tick 0's answer); ticks 1..=99 are command ticks: 99. Tick 11's command
        // (t_10's) arrives at 1.5 ms after t_10 = after tick 11's apply (at 11.05 ms): tick 11 has
        // none; tick 12 gets both. Ticks 21, 22: none.
        assert_eq!(rt.command_ticks, 99);
        assert_eq!(rt.missing, 3);
        assert!((rt.summary()["missing_fraction"].as_f64().unwrap() - 3.0 / 99.0).abs() < 1e-12);
        // Jitter: 99 × 20 µs, 1 × 300 µs.
        let j = rt.summary()["tick_jitter"].clone();
        assert!((j["p50_us"].as_f64().unwrap() - 20.0).abs() < 0.2, "{j}");
        assert!((j["p99_us"].as_f64().unwrap() - 20.0).abs() < 0.2, "{j}: rank 99 of 100 is still 20 µs");
        assert_eq!(j["max_us"], json!(300.0));
        // Round trip: 400 µs for every on-time answer; tick 10's: 1500 − 30 = 1470 µs.
        let r = rt.summary()["command_round_trip"].clone();
        assert_eq!(r["count"], json!(97));
        assert!((r["p50_us"].as_f64().unwrap() - 400.0).abs() < 4.0, "{r}");
        assert_eq!(r["max_us"], json!(1470.0));
        // Age at application: fresh commands are one period + 50 µs old at the next tick's apply
        // (t_{k+1} + 20 + 30 µs − t_k); tick 12 applies t_11's (1.05 ms); ticks 21/22 hold t_19's
        // (2.05, 3.05 ms), tick 51 applies at 51.05 ms but tick 50 started 300 µs late (its own
        // apply at 50.33 ms holds t_49's: 1.33 ms).
        let a = rt.summary()["command_age"].clone();
        assert!((a["p50_us"].as_f64().unwrap() - 1050.0).abs() < 10.0, "{a}");
        assert_eq!(a["max_us"], json!(3050.0));
        let c = rt.summary()["compute"].clone();
        // Tick start → done: 80 µs every tick.
        assert_eq!((c["p50_us"].clone(), c["max_us"].clone()), (json!(80.0), json!(80.0)));
        let kv = rt.key_values();
        assert!(kv.contains(&("late_commands".to_string(), "1".to_string())));
        assert!(kv.contains(&("tick_jitter.max_us".to_string(), "300.0".to_string())));
    }

    /// A 1 kHz controller whose clock is 5 s ahead of the plant's stamps: the offset cancels. States
    /// arrive 100 µs after their stamp, except tick 30 (+1.3 ms: late) and tick 31 (+600 µs); ticks
    /// 40..=42 never arrive (missing); the plant restarts at tick 80 (stamps go back: re-anchored).
    /// The law + publish takes 25 µs.
    #[test]
    fn controller_figures_from_a_scripted_arrival_sequence() {
        let mut rt = ControllerRt::default();
        let per = MS;
        let offset = 5_000 * MS;
        for k in 0..100i64 {
            if (40..=42).contains(&k) {
                continue;
            }
            let stamp = if k >= 80 { (k - 80) * per } else { k * per };
            let delay = match k {
                30 => 1300 * US,
                31 => 600 * US,
                _ => 100 * US,
            };
            let now = offset + k * per + delay;
            let j = rt.state(stamp, now, per);
            // Less the floor's 100 ppm creep since its last anchor (one period: 100 ns).
            match k {
                30 => assert_eq!(j, 1200 * US - 100),
                31 => assert_eq!(j, 500 * US - 200),
                _ => assert!(j < US, "tick {k}: jitter {j} (only the 100 ppm creep)"),
            }
            rt.answered(now + 25 * US, 500 * US);
        }
        assert_eq!(rt.states, 97);
        assert_eq!((rt.late, rt.missing), (1, 3));
        // Age = jitter + 25 µs: tick 30's 1225 µs and tick 31's 525 µs are beyond the 500 µs deadline.
        assert_eq!(rt.deadline_misses, 2);
        let s = rt.summary();
        assert_eq!(s["command_age"]["max_us"], json!(1224.9));
        assert!((s["command_age"]["p50_us"].as_f64().unwrap() - 25.0).abs() < 1.0, "{s}");
        assert_eq!(s["compute"]["max_us"], json!(25.0));
        assert_eq!(s["tick_jitter"]["max_us"], json!(1199.9));
        assert!((s["missing_fraction"].as_f64().unwrap() - 0.03).abs() < 1e-12);
    }

    /// Two hosts whose clocks drift 50 ppm apart: the floor creeps with them, so a steady stream has
    /// no jitter beyond the rounding; 200 ppm is beyond the allowance and shows up.
    #[test]
    fn controller_jitter_tolerates_crystal_drift() {
        for (ppm, max_us) in [(-50.0, 1.0), (50.0, 1.0), (200.0, 600.0)] {
            let mut rt = ControllerRt::default();
            for k in 0..5000i64 {
                let stamp = k * MS;
                let now = 100 * US + (stamp as f64 * (1.0 + ppm * 1e-6)) as i64;
                rt.state(stamp, now, MS);
                rt.answered(now, 0);
            }
            let m = rt.tick_jitter.max_ns().unwrap() / 1e3;
            assert!(m <= max_us, "{ppm} ppm: max jitter {m} µs");
            if ppm > 100.0 {
                // 5 s × (200 − 100) ppm = 500 µs.
                assert!(m > 400.0, "{ppm} ppm: {m}");
            }
        }
    }

    #[test]
    fn sched_requests_are_checked_and_refusals_become_warnings() {
        assert!(SchedRequest::default().is_off());
        assert_eq!(SchedRequest::default().validate(), Ok(()));
        let bad = SchedRequest { thread_priority: 100, ..SchedRequest::default() };
        assert_eq!(bad.validate(), Err("realtime.thread_priority must be in [0, 99] (0 = off), got 100".into()));
        let bad = SchedRequest { cpu_affinity: vec![0, 1024], ..SchedRequest::default() };
        assert_eq!(bad.validate(), Err("realtime.cpu_affinity: CPU 1024 is beyond 1023".into()));
        let req = SchedRequest { thread_priority: 50, lock_memory: true, cpu_affinity: vec![0] };
        let o = SchedOutcome {
            requested: req.clone(),
            policy: Err("Operation not permitted (EPERM)".into()),
            lock_memory: Ok(true),
            cpu_affinity: Ok(vec![0]),
            helper_threads: Ok(0),
        };
        assert_eq!(
            o.warnings(),
            ["thread_priority 50: SCHED_FIFO refused (Operation not permitted (EPERM)); running with normal scheduling"]
        );
        let s = o.summary();
        assert_eq!(s["requested"]["thread_priority"], json!(50));
        assert_eq!(s["obtained"]["policy"], Json::Null);
        assert_eq!(s["obtained"]["lock_memory"], json!(true));
        assert_eq!(s["errors"]["thread_priority"], json!("Operation not permitted (EPERM)"));
        let ok = SchedOutcome {
            requested: req,
            policy: Ok(("SCHED_FIFO".into(), 50)),
            lock_memory: Ok(true),
            cpu_affinity: Ok(vec![0]),
            helper_threads: Ok(3),
        };
        assert!(ok.warnings().is_empty());
        assert_eq!(ok.summary()["obtained"]["thread_priority"], json!(50));
        assert_eq!(ok.summary()["obtained"]["helper_threads_fifo"], json!(3));
        let helpers = SchedOutcome { helper_threads: Err("No such process (ESRCH)".into()), ..ok };
        assert_eq!(helpers.warnings().len(), 1);
        assert!(helpers.warnings()[0].contains("DDS threads not at SCHED_FIFO (No such process (ESRCH))"));
    }
}
