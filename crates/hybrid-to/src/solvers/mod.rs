//! The in-house NLP solvers. Both consume an [`crate::Nlp`] and return a
//! [`crate::Solution`].

pub mod ipm;
pub mod qp;
pub mod sqp;
