//! Hybrid (multi-mode) trajectory optimisation.
//!
//! This crate will hold the NLP model with exact automatic derivatives, the
//! in-house interior-point and SQP solvers and the multi-mode collocation
//! transcription. It is generic: it never names a robot or an object.
