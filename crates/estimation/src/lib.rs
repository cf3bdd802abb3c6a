//! Rigid-body state estimation and motion prediction.
//!
//! This crate will hold the error-state EKF fed with timestamped poses and the
//! predictors for free flight, tethered swing and conveyor motion.
