//! The KUKA Fast Robot Interface: wire messages, codec, client and simulated controller.

pub mod client;
pub mod codec;
pub mod limiter;
pub mod proto;
pub mod sim;
pub mod stats;
