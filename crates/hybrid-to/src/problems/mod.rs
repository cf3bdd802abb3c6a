//! Ready-made problems: standard test sets and scalable benchmark problems.

pub mod hanging_chain;
pub mod hock_schittkowski;

pub use hanging_chain::hanging_chain;
