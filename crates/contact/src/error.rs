//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong when building a mesh or setting up a contact search.
///
/// Outcomes of a search that ran (converged, iteration limit, QP failure) are not errors:
/// they are a [`SearchStatus`](crate::SearchStatus) in the result.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ContactError {
    /// The mesh has no vertices or no triangles.
    #[error("the mesh is empty ({vertices} vertices, {triangles} triangles)")]
    EmptyMesh {
        /// Number of vertices given.
        vertices: usize,
        /// Number of triangles given.
        triangles: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFiniteVertex {
        /// Index of the bad vertex.
        vertex: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        /// Index of the bad triangle.
        triangle: usize,
        /// The vertex index it uses.
        index: usize,
        /// Number of vertices in the mesh.
        vertices: usize,
    },
    /// A triangle has (numerically) zero area: repeated or collinear vertices.
    #[error("triangle {triangle} is degenerate (area {area:e} m^2)")]
    DegenerateTriangle {
        /// Index of the bad triangle.
        triangle: usize,
        /// Its area in m^2.
        area: f64,
    },
    /// The geometry backend refused the mesh.
    #[error("the geometry backend rejected the mesh: {reason}")]
    Backend {
        /// The backend's own message.
        reason: String,
    },
    /// Reading or writing a mesh file failed.
    #[error("mesh file I/O failed: {0}")]
    Io(#[from] std::io::Error),
    /// The OBJ parser rejected the file.
    #[error("OBJ file could not be parsed: {0}")]
    Obj(#[from] tobj::LoadError),
    /// A mesh file has an extension this crate does not read.
    #[error("unknown mesh file extension {extension:?} (expected .obj or .stl)")]
    UnknownFormat {
        /// The extension found (empty when there is none).
        extension: String,
    },
    /// A setting is out of its valid range.
    #[error("invalid setting `{name}` = {value}: {requirement}")]
    InvalidSetting {
        /// Field name of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// A query value (pose, velocity, point) is NaN or infinite.
    #[error("the query's {what} is not finite")]
    NonFiniteInput {
        /// Which input was bad.
        what: InputKind,
    },
    /// The single-contact QP could not be solved.
    #[error("the single-contact QP failed: {reason}")]
    QpFailed {
        /// What the QP solver reported.
        reason: String,
    },
    /// The query asks for zero contacts.
    #[error("at least one initial contact point is required (K = 0)")]
    NoContacts,
}

/// `Ok` when `value` is finite and strictly positive, else an
/// [`ContactError::InvalidSetting`] naming `name`.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ContactError::InvalidSetting {
            name,
            value,
            requirement: "must be finite and > 0",
        })
    }
}

/// Names the query input that failed validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum InputKind {
    /// The object pose.
    Pose,
    /// The linear velocity of the centre of mass.
    LinearVelocity,
    /// The angular velocity.
    AngularVelocity,
    /// The centre of mass in the mesh frame.
    CenterOfMass,
    /// The initial point with this index.
    InitialPoint(usize),
    /// A point handed to a mesh query.
    Point,
}

impl std::fmt::Display for InputKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputKind::Pose => write!(f, "pose"),
            InputKind::LinearVelocity => write!(f, "linear velocity"),
            InputKind::AngularVelocity => write!(f, "angular velocity"),
            InputKind::CenterOfMass => write!(f, "centre of mass"),
            InputKind::InitialPoint(k) => write!(f, "initial point {k}"),
            InputKind::Point => write!(f, "point"),
        }
    }
}
