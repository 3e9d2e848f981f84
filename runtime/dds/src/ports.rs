//! Type-erased topic ends for the two drivers (`controller`, `plant`): an engine declares its inputs
//! and outputs by message type, the driver keeps them as boxed ports and moves boxed messages.

use std::any::Any;

use tendon_contract::Msg;

use crate::{Pub, Sub};

/// A subscription whose messages go to an engine input, boxed.
pub(crate) trait Input {
    /// Hands every queued message to `sink(idx, message)`.
    fn drain(&self, idx: usize, sink: &mut dyn FnMut(usize, Box<dyn Any + Send>));
    /// Matched writers (the start barrier waits for them).
    fn publishers(&self, node: &ros2_client::Node) -> usize;
    fn topic(&self) -> &str;
    /// Samples refused so far because they did not decode.
    fn undecodable(&self) -> u64;
}

impl<T: Msg> Input for Sub<T> {
    fn drain(&self, idx: usize, sink: &mut dyn FnMut(usize, Box<dyn Any + Send>)) {
        while let Some(m) = self.take() {
            sink(idx, Box::new(m));
        }
    }
    fn publishers(&self, node: &ros2_client::Node) -> usize {
        self.inner.get_publisher_count(node)
    }
    fn topic(&self) -> &str {
        Sub::topic(self)
    }
    fn undecodable(&self) -> u64 {
        Sub::undecodable(self)
    }
}

/// A publisher of an engine output, boxed.
pub(crate) trait Output {
    /// Publishes `m`, which must be this port's message type.
    fn publish_any(&self, m: Box<dyn Any + Send>) -> Result<(), String>;
    /// Matched readers (the start barrier waits for them).
    fn readers(&self, node: &ros2_client::Node) -> usize;
    fn topic(&self) -> &str;
}

impl<T: Msg> Output for Pub<T> {
    fn publish_any(&self, m: Box<dyn Any + Send>) -> Result<(), String> {
        let m = m.downcast::<T>().map_err(|_| format!("{}: message of the wrong type", self.topic()))?;
        self.publish(*m).map_err(|e| e.to_string())
    }
    fn readers(&self, node: &ros2_client::Node) -> usize {
        self.inner.get_subscription_count(node)
    }
    fn topic(&self) -> &str {
        Pub::topic(self)
    }
}
