//! Transport delays as ring buffers of whole samples: [`DelayLine`] lives in
//! [`flexarm_control::delay`] (the lowest crate, so identification and the linear loop use
//! the same one) and is re-exported here under its old path.

pub use flexarm_control::delay::DelayLine;
