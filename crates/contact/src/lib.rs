//! Impact-aware multi-contact selection on triangle meshes.
//!
//! This crate will hold triangle meshes with smoothed normals, projection
//! onto the surface and the CD-SQP multi-contact selector.
