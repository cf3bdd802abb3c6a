//! Ready-made problems: standard test sets and scalable benchmark problems.

pub mod hock_schittkowski;
