//! The lips' inner skin tucked behind a drawn grin's teeth. Between its
//! landmarks the fitted inner lip can reach into the drawn opening: seen
//! from the fitted camera its skin then covers the teeth where the drawing
//! shows them, and the drawn teeth end up baked on the lips, while the
//! real teeth hide behind. Each such vertex moves straight back along the
//! fitted camera's viewing axis to just behind the teeth there, so the
//! fitted view keeps every image point and the teeth come in front, as a
//! grinning lip rests on its teeth.
//!
//! Frames: positions in cm in the fitted camera's world frame; image points
//! in pixels, x right, y down; depths `p . towards_viewer` (cm, larger is
//! nearer the viewer).

use glam::{DVec2, DVec3};

use super::CameraRays;
use super::head_moves::HeadMoves;
use super::teeth_fit::LIP_CLEARANCE_CM;
use crate::fitting::Camera;
use crate::geometry::polygon::inside_polygon;

/// Head vertices this near (cm, reference) the mouth's boundary loop are
/// the lips' inner skin that may be tucked: the inner lips' landmark
/// vertices lie about 0.65 cm from it.
pub const LIP_TUCK_RADIUS_CM: f64 = 1.0;

/// Views around the fitted one the lips are tucked for: turned by this
/// much (degrees) left, right, up and down about the camera's own axes.
pub const TUCK_VIEW_TURN_DEG: f64 = 25.0;

/// One camera the teeth should be seen through the opening from.
pub struct TuckView {
    pub camera: Camera,
    /// Its rays against the teeth alone.
    pub teeth_rays: CameraRays,
    /// The inner lips' rim as it projects it (image pixels).
    pub opening_px: Vec<DVec2>,
}

/// The moves of `lips` (head vertex indices: the lips' inner skin) of
/// `head` (shape 11248, cm) along `towards` (the fitted camera's
/// viewing axis, unit, towards the viewer), so that none of them lies
/// in front of the teeth where a view of `views` sees it inside the
/// opening: each goes back until it is [`LIP_CLEARANCE_CM`] behind the
/// teeth there in every such view. A move along `towards` keeps the
/// vertex's point in the fitted image.
pub fn tuck_lips(head: &[DVec3], lips: &[u32], towards: DVec3, views: &[TuckView]) -> HeadMoves {
    let moves = lips
        .iter()
        .filter_map(|&v| {
            let p = *head.get(v as usize)?;
            let back = views
                .iter()
                .filter_map(|view| {
                    let q_px = DVec2::from(view.camera.project(p));
                    if !inside_polygon(&view.opening_px, q_px) {
                        return None;
                    }
                    let axis = view.camera.towards_viewer();
                    let along = towards.dot(axis);
                    let teeth = view.teeth_rays.first_hit(q_px.to_array())?;
                    let over = p.dot(axis) - (teeth.depth_cm - LIP_CLEARANCE_CM);
                    (over > 0.0 && along > 0.1).then(|| over / along)
                })
                .fold(0.0, f64::max);
            (back > 0.0).then(|| (v, -towards * back))
        })
        .collect();
    HeadMoves { moves }
}
