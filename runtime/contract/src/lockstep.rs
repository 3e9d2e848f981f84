//! The lockstep contract, shared by plant and controllers.
//!
//! The plant publishes the state for t_k (header.stamp = t_k) and `/clock`, then waits until every
//! lockstep input that ticks at t_k has delivered a message stamped t_k, then integrates to t_{k+1}.
//! A controller answers a state stamped t_k with outputs stamped t_k. A chained controller waits for its
//! own upstream inputs stamped t_k the same way before answering. Nothing depends on arrival timing, so two
//! runs give the same messages. Stamps are integer nanoseconds, so "the same tick" is exact.

use std::collections::VecDeque;

use tendon_msgs::RosMessage;

/// Why a wait for input ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    Ready,
    Timeout,
    Shutdown,
}

/// Messages that carry the t_k they belong to; generated in `tendon_msgs` for every header-first message.
pub use tendon_msgs::Stamped;

/// Is t a tick of a node running every `period_ns`, counted from t = 0?
pub fn is_tick(t_ns: i64, period_ns: i64) -> bool {
    period_ns > 0 && t_ns.rem_euclid(period_ns) == 0
}

/// The highest rate [`period_ns`] accepts, Hz: 1e9/rate rounds to a period of at least 1 ns.
pub const MAX_RATE_HZ: f64 = 2e9;

/// Rate in Hz → period in integer ns; refuses rates that do not give a whole number of ns... within 1 ns.
pub fn period_ns(rate_hz: f64) -> Option<i64> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return None;
    }
    let p = (1e9 / rate_hz).round();
    (p >= 1.0 && p < i64::MAX as f64).then_some(p as i64)
}

/// A node's tick grid: it answers a state only once `period_ns` has passed since the last state it
/// answered (the first state is always answered), so the grid is counted from the first state, not from
/// t = 0. In lockstep dt is the period; in real time it is the measured gap (≥ 1 µs).
#[derive(Debug, Clone)]
pub struct TickGrid {
    /// ns; may be changed between ticks (a node whose `rate_hz` is settable at run time).
    pub period_ns: i64,
    /// dt = the period (lockstep) or the measured gap since the last answered tick (real time).
    pub lockstep: bool,
    first_ns: Option<i64>,
    next_ns: Option<i64>,
    last_ns: Option<i64>,
}

impl TickGrid {
    pub fn new(period_ns: i64, lockstep: bool) -> Self {
        TickGrid { period_ns, lockstep, first_ns: None, next_ns: None, last_ns: None }
    }

    /// `Some(dt_s)` if the state stamped `t_ns` is to be answered (and remembers it as the last tick),
    /// `None` if it falls before the next tick of the grid.
    pub fn accept(&mut self, t_ns: i64) -> Option<f64> {
        self.first_ns.get_or_insert(t_ns);
        if self.next_ns.is_some_and(|n| t_ns < n) {
            return None;
        }
        self.next_ns = Some(t_ns + self.period_ns);
        let dt_s = match self.last_ns {
            Some(l) if !self.lockstep => ((t_ns - l) as f64 / 1e9).max(1e-6),
            _ => self.period_ns as f64 / 1e9,
        };
        self.last_ns = Some(t_ns);
        Some(dt_s)
    }

    /// Seconds from the first state seen to `t_ns` (0 before any state).
    pub fn elapsed_s(&self, t_ns: i64) -> f64 {
        (t_ns - self.first_ns.unwrap_or(t_ns)) as f64 / 1e9
    }
}

/// What a chained consumer got from one upstream input for its tick t_k.
#[derive(Debug, Clone, PartialEq)]
pub enum Upstream<T> {
    /// The message stamped t_k.
    Got(T),
    /// None stamped t_k in time: the consumer holds the last ([`Inbox::last`]) and says so.
    Missing,
    /// Shutdown was requested while waiting.
    Shutdown,
}

/// Most messages an [`Inbox`] holds; the oldest queued goes first.
pub const INBOX_CAP: usize = 1024;

/// Keeps the messages of one input that are not yet consumed, so the waiting side can ask
/// "has the message for t_k arrived?" regardless of the order it was drained in.
#[derive(Debug)]
pub struct Inbox<T> {
    queue: VecDeque<T>,
    /// The newest message consumed, for "hold last".
    pub last: Option<T>,
}

impl<T> Default for Inbox<T> {
    fn default() -> Self {
        Inbox { queue: VecDeque::new(), last: None }
    }
}

impl<T: RosMessage + Stamped> Inbox<T> {
    pub fn push(&mut self, m: T) {
        // Bounded: samples stamped ahead of every tick (a rogue writer's wall-clock stamps) never
        // match and would pile up; an honest sender is never more than a few ticks ahead.
        if self.queue.len() >= INBOX_CAP {
            self.queue.pop_front();
        }
        self.queue.push_back(m);
    }

    /// Removes and returns the message stamped exactly `t_ns`, dropping older ones (late answers to a tick
    /// already given up on). Newer ones stay queued. Searched, not only at the front: a sample stamped
    /// in the future (a second writer, a rogue one) queued before the answer for t_k must not hide it
    /// for this and every later tick (what [`Self::queue_has`] says is there, this takes).
    pub fn take_for(&mut self, t_ns: i64) -> Option<T> {
        self.queue.retain(|m| m.stamp_ns() >= t_ns);
        let i = self.queue.iter().position(|m| m.stamp_ns() == t_ns)?;
        let m = self.queue.remove(i);
        self.last.clone_from(&m);
        m
    }

    /// The outcome of waiting (the DDS runtime's `wait_for_stamped`) for the message stamped `t_ns`:
    /// takes it (dropping stale ones) whatever the wait ended with, and gives it only if the wait found it.
    pub fn after_wait(&mut self, w: Wait, t_ns: i64) -> Upstream<T> {
        match (w, self.take_for(t_ns)) {
            (Wait::Shutdown, _) => Upstream::Shutdown,
            (Wait::Ready, Some(m)) => Upstream::Got(m),
            _ => Upstream::Missing,
        }
    }

    /// Is a message stamped exactly `t_ns` queued (without consuming it)?
    pub fn queue_has(&self, t_ns: i64) -> bool {
        self.queue.iter().any(|m| m.stamp_ns() == t_ns)
    }

    pub fn len(&self) -> usize {
        self.queue.len()
    }
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }
}

/// Commands that take effect at a stamped time: each applies at the first tick t_k ≥ its stamp
/// (a zero or past stamp = the next tick). A sender that publishes ahead of the stamp gets the same
/// tick in every run, however late the message arrives before it.
#[derive(Debug)]
pub struct Due<T> {
    pending: Vec<(i64, T)>,
}

impl<T> Default for Due<T> {
    fn default() -> Self {
        Due { pending: Vec::new() }
    }
}

impl<T> Due<T> {
    pub fn push(&mut self, stamp_ns: i64, item: T) {
        self.pending.push((stamp_ns, item));
    }

    /// Removes and returns, in arrival order, every item stamped ≤ `t_ns`.
    pub fn take_due(&mut self, t_ns: i64) -> Vec<(i64, T)> {
        let (due, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut self.pending).into_iter().partition(|(s, _)| *s <= t_ns);
        self.pending = rest;
        due
    }

    pub fn len(&self) -> usize {
        self.pending.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tendon_msgs::msg::SeaCommand;
    use tendon_msgs::ns_to_time;

    #[test]
    fn due_items_apply_at_the_first_tick_at_or_after_their_stamp_in_arrival_order() {
        let mut d = Due::default();
        d.push(2_000, "b");
        d.push(0, "now");
        d.push(1_000, "a");
        d.push(1_000, "a2");
        assert_eq!(d.take_due(500), vec![(0, "now")]);
        assert_eq!(d.take_due(1_000), vec![(1_000, "a"), (1_000, "a2")]);
        assert_eq!(d.len(), 1);
        assert!(d.take_due(1_999).is_empty());
        assert_eq!(d.take_due(3_000), vec![(2_000, "b")]);
        assert!(d.is_empty());
    }

    fn cmd(t: i64) -> SeaCommand {
        let mut c = SeaCommand::default();
        c.header.stamp = ns_to_time(t);
        c
    }

    #[test]
    fn inbox_returns_exact_tick_and_drops_stale() {
        let mut ib = Inbox::default();
        for t in [1, 2, 4] {
            ib.push(cmd(t));
        }
        assert!(ib.take_for(3).is_none());
        assert_eq!(ib.len(), 1);
        assert_eq!(ib.take_for(4).map(|c| c.stamp_ns()), Some(4));
        assert_eq!(ib.last.as_ref().map(Stamped::stamp_ns), Some(4));
    }

    /// A rogue writer's sample stamped far in the future (its wall clock, ~1.7e18 ns) reaches the
    /// inbox first: every tick's answer is still found, and the rogue one only waits (it is dropped
    /// once t_k passes it, or never matches).
    #[test]
    fn a_future_stamped_sample_in_front_does_not_hide_later_answers() {
        let mut ib = Inbox::default();
        ib.push(cmd(1_700_000_000_000_000_000));
        for t in 0..5 {
            ib.push(cmd(t));
            assert!(ib.queue_has(t));
            assert_eq!(ib.take_for(t).map(|c| c.stamp_ns()), Some(t), "tick {t}");
        }
        assert_eq!(ib.len(), 1, "only the rogue sample waits");
    }

    #[test]
    fn wait_outcome_gives_the_tick_only_when_the_wait_found_it() {
        let mut ib = Inbox::default();
        ib.push(cmd(1));
        ib.push(cmd(2));
        assert_eq!(ib.after_wait(Wait::Ready, 2).map_stamp(), Upstream::Got(2));
        assert_eq!(ib.last.as_ref().map(Stamped::stamp_ns), Some(2));
        assert!(ib.is_empty(), "the stale t = 1 is dropped");
        assert_eq!(ib.after_wait(Wait::Timeout, 3).map_stamp(), Upstream::Missing);
        // Out of order: t = 6 stands in front of t = 5; t = 5 is still found, t = 6 stays for later.
        ib.push(cmd(6));
        ib.push(cmd(5));
        assert_eq!(ib.after_wait(Wait::Ready, 5).map_stamp(), Upstream::Got(5));
        assert_eq!(ib.len(), 1);
        ib.take_for(6);
        ib.push(cmd(7));
        assert_eq!(ib.after_wait(Wait::Shutdown, 7).map_stamp(), Upstream::Shutdown);
        assert_eq!(ib.last.as_ref().map(Stamped::stamp_ns), Some(7), "taken even on shutdown, as before");
    }

    impl Upstream<SeaCommand> {
        fn map_stamp(self) -> Upstream<i64> {
            match self {
                Upstream::Got(m) => Upstream::Got(m.stamp_ns()),
                Upstream::Missing => Upstream::Missing,
                Upstream::Shutdown => Upstream::Shutdown,
            }
        }
    }

    #[test]
    fn tick_grid_skips_states_before_the_next_tick_counted_from_the_first() {
        let ms = 1_000_000;
        let mut g = TickGrid::new(10 * ms, true);
        assert_eq!(g.accept(3 * ms), Some(0.01), "the first state is a tick");
        assert_eq!(g.accept(8 * ms), None);
        assert_eq!(g.accept(12 * ms), None);
        assert_eq!(g.accept(13 * ms), Some(0.01));
        assert_eq!(g.elapsed_s(13 * ms), 0.01);
        // A late state is answered and the grid restarts from it.
        assert_eq!(g.accept(30 * ms), Some(0.01));
        assert_eq!(g.accept(39 * ms), None);
        assert_eq!(g.accept(40 * ms), Some(0.01));
    }

    #[test]
    fn tick_grid_real_time_dt_is_the_measured_gap_at_least_1_us() {
        let ms = 1_000_000;
        let mut g = TickGrid::new(ms, false);
        assert_eq!(g.accept(0), Some(0.001), "no previous tick: the period");
        assert_eq!(g.accept(ms), Some(0.001));
        assert_eq!(g.accept(4 * ms), Some(0.003));
        assert_eq!(g.accept(4 * ms + 1), None);
        g.period_ns = 1;
        assert_eq!(g.accept(5 * ms), Some(0.001));
        assert_eq!(g.accept(5 * ms), None, "the next tick is 1 ns later");
        g.period_ns = 0;
        assert_eq!(g.accept(5 * ms + 1), Some(1e-6), "the gap is 1 ns: clamped to 1 µs");
        assert_eq!(g.accept(5 * ms + 1), Some(1e-6));
        assert_eq!(g.elapsed_s(4 * ms), 0.004);
        assert_eq!(TickGrid::new(ms, false).elapsed_s(7), 0.0);
    }

    #[test]
    fn ticks_and_periods() {
        assert_eq!(period_ns(1000.0), Some(1_000_000));
        assert_eq!(period_ns(0.0), None);
        assert_eq!(period_ns(f64::NAN), None);
        assert!(is_tick(20_000_000, 10_000_000) && !is_tick(21_000_000, 10_000_000));
    }
}
