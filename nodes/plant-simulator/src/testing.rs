//! Test rig: a plant adapter on the pure engine, ticked as the DDS driver ticks it in lockstep.
#![allow(clippy::expect_used)] // tests only: a failed expect is the test failing

use std::any::Any;

use tendon_contract::{
    ns_to_time,
    plant::{Plant, PlantEngine, Recorded},
    LogLine, Msg,
};

/// A command for an input, built for the tick stamp t_k it is sent at.
pub(crate) type MakeCommand = Box<dyn FnOnce(i64) -> Box<dyn Any + Send>>;

pub(crate) struct Rig<P: Plant> {
    pub engine: PlantEngine<P>,
    /// The outputs of the last tick, (output index, message).
    pub last: tendon_contract::plant::Messages,
}

/// `c` stamped `t_ns` (a command answering the state of t_k).
pub(crate) fn stamped<C: Msg>(mut c: C, t_ns: i64) -> C {
    c.header_mut().stamp = ns_to_time(t_ns);
    c
}

impl<P: Plant> Rig<P> {
    pub fn try_new(p: &P::Params) -> Result<Self, String> {
        Ok(Rig { engine: PlantEngine::new(p, &mut Recorded::default())?, last: Vec::new() })
    }

    pub fn new(p: &P::Params) -> Self {
        Self::try_new(p).expect("plant engine")
    }

    /// One lockstep tick: publish t_k (kept in `last`), push `cmds` (input index, message, stamped
    /// t_k here) if t_k is a command tick, apply (an input without a message timed out), step.
    pub fn tick_inputs(&mut self, cmds: Vec<(usize, MakeCommand)>) -> Vec<LogLine> {
        let t = self.engine.t_ns();
        self.last = self.engine.outputs(t).expect("outputs");
        let mut logs = Vec::new();
        if self.engine.waits() {
            for (idx, make) in cmds {
                self.engine.push(idx, make(t)).expect("push");
            }
            if !self.engine.ready(t) {
                self.engine.timed_out();
            }
            logs = self.engine.apply_tick(t);
        }
        self.engine.advance().expect("step");
        logs
    }

    /// One tick with at most one command, on input 0.
    pub fn tick<C: Msg>(&mut self, c: Option<C>) -> Vec<LogLine> {
        let cmds = c.map(|c| (0, Box::new(move |t| Box::new(stamped(c, t)) as Box<dyn Any + Send>) as Box<dyn FnOnce(i64) -> _>));
        self.tick_inputs(cmds.into_iter().collect())
    }

    /// The messages of output `idx` in the last tick.
    pub fn outputs<T: Msg>(&self, idx: usize) -> Vec<T> {
        self.last.iter().filter(|(i, _)| *i == idx).filter_map(|(_, m)| m.downcast_ref::<T>().cloned()).collect()
    }

    /// The outputs of the current tick (without stepping).
    pub fn peek<T: Msg>(&mut self, idx: usize) -> Vec<T> {
        let t = self.engine.t_ns();
        self.last = self.engine.outputs(t).expect("outputs");
        self.outputs(idx)
    }
}

/// `n` ticks with `f(k)` on input 0; returns output 0 of each tick (published before its command).
pub(crate) fn run_ticks<P: Plant, C: Msg, T: Msg>(r: &mut Rig<P>, n: usize, mut f: impl FnMut(usize) -> Option<C>) -> Vec<T> {
    let mut out = Vec::new();
    for k in 0..n {
        r.tick(f(k));
        out.extend(r.outputs::<T>(0));
    }
    out
}
