//! The lockstep contract, shared by plant and controllers.
//!
//! The plant publishes the state for t_k (header.stamp = t_k) and `/clock`, then waits until every
//! lockstep input that ticks at t_k has delivered a message stamped t_k, then integrates to t_{k+1}.
//! A controller answers a state stamped t_k with outputs stamped t_k. A chained controller waits for its
//! own upstream inputs stamped t_k the same way before answering. Nothing depends on arrival timing, so two
//! runs give the same messages. Stamps are integer nanoseconds, so "the same tick" is exact.

use std::collections::VecDeque;

use tendon_msgs::RosMessage;


/// Messages that carry the t_k they belong to; generated in `tendon_msgs` for every header-first message.
pub use tendon_msgs::Stamped;

/// Is t a tick of a node running every `period_ns`, counted from t = 0?
pub fn is_tick(t_ns: i64, period_ns: i64) -> bool {
    period_ns > 0 && t_ns.rem_euclid(period_ns) == 0
}

/// Rate in Hz → period in integer ns; refuses rates that do not give a whole number of ns... within 1 ns.
pub fn period_ns(rate_hz: f64) -> Option<i64> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return None;
    }
    let p = (1e9 / rate_hz).round();
    (p >= 1.0 && p < i64::MAX as f64).then_some(p as i64)
}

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
        self.queue.push_back(m);
    }

    /// Removes and returns the message stamped exactly `t_ns`, dropping older ones (late answers to a tick
    /// already given up on). Newer ones stay queued.
    pub fn take_for(&mut self, t_ns: i64) -> Option<T> {
        while let Some(front) = self.queue.front() {
            let s = front.stamp_ns();
            if s < t_ns {
                self.queue.pop_front();
            } else if s == t_ns {
                let m = self.queue.pop_front();
                self.last.clone_from(&m);
                return m;
            } else {
                return None;
            }
        }
        None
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
    use crate::clock::ns_to_time;
    use tendon_msgs::msg::SeaCommand;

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

    #[test]
    fn ticks_and_periods() {
        assert_eq!(period_ns(1000.0), Some(1_000_000));
        assert_eq!(period_ns(0.0), None);
        assert_eq!(period_ns(f64::NAN), None);
        assert!(is_tick(20_000_000, 10_000_000) && !is_tick(21_000_000, 10_000_000));
    }
}
