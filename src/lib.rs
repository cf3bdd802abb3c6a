//! Impact-aware bimanual catching of large-momentum objects.
//!
//! The root package glues the workspace crates into the catching pipeline of
//! the reference paper (estimation, prediction, contact selection, multi-mode
//! trajectory optimisation, indirect force control, inverse kinematics and the
//! FRI driver). The pipeline itself lands with the catching-system work; until
//! then this package re-exports the crates it is built from.

pub use contact;
pub use estimation;
pub use hybrid_to;
pub use iiwa_driver;
pub use impact;

pub mod commands;
pub mod mmto_reference;
pub mod pipeline;
pub mod plan;
pub mod planner;
pub mod scenario;
pub mod world;
