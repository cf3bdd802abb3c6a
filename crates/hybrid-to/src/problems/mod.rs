//! Ready-made problems: standard test sets and scalable benchmark problems.

pub mod hanging_chain;

pub use hanging_chain::hanging_chain;
