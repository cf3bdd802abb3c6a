//! Impact physics for rigid bodies.
//!
//! This crate will hold the collision matrix, the energy-based 3D compliant
//! impact model, the mass-spring-damper contact model and the contact-force
//! transmission model.
