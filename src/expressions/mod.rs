//! The fitted caricature's own expressions: ICT's 53 expressions
//! carried into the deformation space of Sec. 3.2 and out onto the fit as
//! morph targets, named as ARKit names its blendshapes.
//!
//! - [`basis`]: each ICT expression's own deformation fields (Eq. 1-3) and
//!   optionally its weights `e_k` in the space (Eq. 9-10), once per space
//!   and process.
//! - [`transfer`]: the caricature with expression `k`: the fit's blend plus
//!   the expression's fields (Eq. 5, 7-8), `reconstruct(w + e_k)`, or ICT's
//!   per-vertex offsets added (the naive transfer, kept for comparison).
//! - [`arkit`]: ARKit's names and how ICT's expressions combine into them.
//! - [`targets`]: position deltas per target for the head and each part.
//! - [`lid_eyeball`]: the lids kept off an eyeball an `eyeLook*` target turns.
//! - [`recording`]: Live Link Face / plain CSV recordings of weights and
//!   head / eye angles over time (for glTF animation and the editor's Play).
//! - [`animation`]: a recording as glTF keyframes; the axis conventions.

pub mod animation;
pub mod arkit;
pub mod basis;
mod lid_contact;
pub mod lid_eyeball;
pub mod recording;
pub mod targets;
pub mod transfer;

pub use arkit::{ARKIT_NAMES, ExpressionNames, TargetRecipe, target_recipes};
pub use basis::{ExpressionBasis, ExpressionField, expression_basis};
pub use recording::{
    MAX_RECORDING_BYTES, Recording, RecordingError, RecordingProblem, parse_recording,
    read_recording,
};
pub use targets::{
    EYE_LOOK_HORIZONTAL_DEG, EYE_LOOK_VERTICAL_DEG, ExpressionTargets, PartTargets,
    expression_targets, expression_targets_until, eye_look_rotation,
};
pub use transfer::{FittedFrame, Transfer};

/// Errors of building expressions.
#[derive(Debug, thiserror::Error)]
pub enum ExpressionError {
    #[error(transparent)]
    Space(#[from] crate::deformation::SpaceError),
    #[error(transparent)]
    FaceModel(#[from] crate::face_model::FaceModelError),
    #[error(transparent)]
    Parts(#[from] crate::parts::PartsError),
    #[error("the expressions' weights were not extracted (extract with `project`)")]
    NotProjected,
    #[error("the face model has no expression meshes")]
    NoExpressions,
    #[error("the head has {found} vertices, the space has {expected}")]
    HeadSize { expected: usize, found: usize },
}
