//! The parts of ICT's model that a fitted head shows through its openings:
//! the eyeballs (sclera and iris) and eye sockets in the eye openings, and
//! the mouth socket, gums and tongue and teeth in the mouth.
//!
//! Units and frames throughout: positions in cm, +y up, +z out of the face,
//! in the fitted camera's world frame (the frame of
//! [`FitResult::positions`](crate::fitting::FitResult)); image points in
//! pixels, x right, y down.
//!
//! - [`PartsModel::new`] (model.rs): built once from the reference head and
//!   the reference parts (how each part hangs on the head).
//! - [`place_parts`] (place.rs): the parts for any head shape, from the head
//!   positions alone (shape 11248, ICT numbering).
//! - [`CameraRays`] (ray.rs): the fitted camera's rays against a triangle
//!   soup (first hit per image point).
//! - [`bake_eye_texture`] (eye_texture.rs): an eyeball's texture from the
//!   image where the camera sees it through the eye opening.
//! - [`bake_mouth_texture`] (mouth_texture.rs): the mouth parts' texture
//!   from the image where the camera sees them through the mouth opening.
//! - [`TeethFit`] (teeth_fit.rs): the teeth moved and scaled to a drawn
//!   grin's teeth, up to the inner lips.
//! - [`tuck_lips`] (lip_tuck.rs): the lips' inner skin tucked behind those
//!   teeth where the fitted camera would see it in front of them.
//! - [`close_lids`] (lid_closure.rs): the eye opening closed to the drawn
//!   eye (a squint, a wink), the lids resting on the eyeball.
//! - [`HeadMoves`] (head_moves.rs): those moves of single head vertices.
//! - transform.rs: the least-squares similarity and constrained affine fits.

pub mod eye_texture;
pub mod eyeball_extent;
pub mod head_moves;
pub mod lid_closure;
pub mod lip_tuck;
pub mod model;
pub mod mouth_texture;
pub mod place;
pub mod ray;
pub mod skin_clearance;
pub mod teeth_fit;
pub mod transform;

use std::ops::Range;

pub use eye_texture::{EyeBake, bake_eye_texture, sclera_colour};
pub use head_moves::HeadMoves;
pub use lid_closure::{close_lids, drawn_eye_outline};
pub use lip_tuck::{TuckView, tuck_lips};
pub use model::{PartsModel, ReferencePart};
pub use mouth_texture::{MouthWindow, bake_mouth_texture, hidden_teeth_colour, mouth_is_open};
pub use place::{PlacedPart, place_parts};
pub use ray::{CameraRays, RayHit};
pub use teeth_fit::{DrawnTeeth, TeethFit};

use crate::face_model::FaceModelError;

/// Errors of the parts.
#[derive(Debug, thiserror::Error)]
pub enum PartsError {
    #[error(transparent)]
    FaceModel(#[from] FaceModelError),
    #[error("head positions: expected {expected} vertices (ICT 0..11247), found {found}")]
    HeadSize { expected: usize, found: usize },
    #[error("head positions are not all finite")]
    NonFinite,
    #[error(
        "the reference model has only {found} head vertices to place {part} by (need {needed})"
    )]
    TooFewDrivers {
        part: &'static str,
        found: usize,
        needed: usize,
    },
    #[error("eye landmarks: expected 68 landmarks, found {0}")]
    Landmarks(usize),
}

/// The parts exported with the head, in export order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PartKind {
    /// Subject's left eyeball (image right; landmarks 42-47): sclera + iris.
    EyeLeft,
    /// Subject's right eyeball (image left; landmarks 36-41).
    EyeRight,
    EyeSocketLeft,
    EyeSocketRight,
    MouthSocket,
    GumsTongue,
    /// Upper (ICT 17039..19246) and lower (19247..21450) teeth.
    Teeth,
}

impl PartKind {
    pub const ALL: [PartKind; 7] = [
        PartKind::EyeLeft,
        PartKind::EyeRight,
        PartKind::EyeSocketLeft,
        PartKind::EyeSocketRight,
        PartKind::MouthSocket,
        PartKind::GumsTongue,
        PartKind::Teeth,
    ];

    /// The object's name in the exports.
    pub fn name(self) -> &'static str {
        match self {
            PartKind::EyeLeft => "eye_left",
            PartKind::EyeRight => "eye_right",
            PartKind::EyeSocketLeft => "eye_socket_left",
            PartKind::EyeSocketRight => "eye_socket_right",
            PartKind::MouthSocket => "mouth_socket",
            PartKind::GumsTongue => "gums_tongue",
            PartKind::Teeth => "teeth",
        }
    }

    /// ICT vertex range (ICT-FaceKit README, geometry table).
    pub fn ict_vertices(self) -> Range<u32> {
        match self {
            PartKind::EyeLeft => 21451..23021,
            PartKind::EyeRight => 23021..24591,
            PartKind::EyeSocketLeft => 13294..13678,
            PartKind::EyeSocketRight => 13678..14062,
            PartKind::MouthSocket => 11248..13294,
            PartKind::GumsTongue => 14062..17039,
            PartKind::Teeth => 17039..21451,
        }
    }

    /// Whether it sits in an eye opening (0: left, 1: right).
    pub fn eye_side(self) -> Option<usize> {
        match self {
            PartKind::EyeLeft | PartKind::EyeSocketLeft => Some(0),
            PartKind::EyeRight | PartKind::EyeSocketRight => Some(1),
            _ => None,
        }
    }

    pub fn is_eyeball(self) -> bool {
        matches!(self, PartKind::EyeLeft | PartKind::EyeRight)
    }

    pub fn is_mouth(self) -> bool {
        matches!(
            self,
            PartKind::MouthSocket | PartKind::GumsTongue | PartKind::Teeth
        )
    }
}

/// ICT's upper teeth (the rest of [`PartKind::Teeth`] is the lower teeth).
pub const UPPER_TEETH: Range<u32> = 17039..19247;
/// The sclera of each eyeball (the rest of the eyeball is the iris).
pub const SCLERA_LEFT: Range<u32> = 21451..22221;
pub const SCLERA_RIGHT: Range<u32> = 23021..23791;

/// The centre an eyeball turns about (its positions, shape `n_eyeball`,
/// sclera first; its triangles, local indices): the centroid of the volume
/// its sclera encloses, summed over the tetrahedra from the sclera
/// vertices' mean. ICT's sclera is a closed sphere whose vertices are
/// denser in front: their mean lies 0.46 cm in front of the centre of the
/// sphere they lie on, the volume's centroid 0.06 cm from it. Volumes and
/// means are carried along by an affine map, so the placed eyeball's centre
/// is the image of the reference's. Falls back to the vertices' mean where
/// the sclera encloses no volume.
pub fn eyeball_centre(positions: &[glam::DVec3], triangles: &[[u32; 3]]) -> glam::DVec3 {
    let n = SCLERA_LEFT.len().min(positions.len()).max(1);
    let apex = positions.iter().take(n).copied().sum::<glam::DVec3>() / n as f64;
    let (mut volume, mut moment) = (0.0f64, glam::DVec3::ZERO);
    for t in triangles {
        if t.iter().any(|&v| v as usize >= n) {
            continue;
        }
        let [a, b, c] = t.map(|v| positions[v as usize] - apex);
        let v = a.dot(b.cross(c)) / 6.0;
        volume += v;
        moment += v * (a + b + c) / 4.0;
    }
    if volume.abs() < 1e-12 {
        apex
    } else {
        apex + moment / volume
    }
}

/// iBUG landmarks of each eye opening: [left (42-47), right (36-41)],
/// matching [`PartKind::eye_side`].
pub const EYE_LANDMARKS: [Range<usize>; 2] = [42..48, 36..42];
/// iBUG landmarks of the inner lips.
pub const INNER_LIP_LANDMARKS: Range<usize> = 60..68;
/// iBUG landmarks of the outer lips.
pub const OUTER_LIP_LANDMARKS: Range<usize> = 48..60;
