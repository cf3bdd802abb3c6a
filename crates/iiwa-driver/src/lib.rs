//! KUKA LBR iiwa 14 support.
//!
//! This crate will hold the FRI protocol, client and simulated controller, the
//! iiwa 14 kinematics, differential inverse kinematics and indirect force
//! control set points.
