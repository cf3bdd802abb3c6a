//! Impact-aware multi-contact selection on triangle meshes.
#![doc = include_str!("../README.md")]

mod convert;
pub mod cost;
pub mod error;
pub mod mesh;
pub mod qp;
pub mod selector;

pub use cost::{adjacent, CostModel, CostWeights, Residual};
pub use error::{ContactError, InputKind};
pub use mesh::{
    MeshResolution, MeshSettings, Shape, SmoothingRadius, SurfacePoint, TriangleMesh,
    DEGENERATE_AREA_FRACTION, OPPOSING_FACE_COS,
};
pub use qp::{BoxQp, QpBackend};
pub use selector::{
    ContactQuery, ContactSelection, ContactSelector, SearchStatus, SelectorSettings,
};

/// The types most users need.
pub mod prelude {
    pub use crate::{
        ContactError, ContactQuery, ContactSelection, ContactSelector, CostWeights, MeshResolution,
        QpBackend, SearchStatus, SelectorSettings, Shape, TriangleMesh,
    };
}
