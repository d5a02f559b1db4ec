//! The lids closed to a drawn eye: the head's eye opening (its boundary
//! loop) can reach past the drawn eye, at its corners and, on a squint or
//! a wink, all along the lids, where the fitted camera then sees the
//! eyeball outside the drawn eye. Each rim vertex the fitted camera sees
//! outside the drawn eye's outline moves across the image onto it, and
//! forward along the viewing axis where the eyeball would otherwise stand
//! in front of it, so the lid rests on the eyeball.
//!
//! Frames: positions in cm in the fitted camera's world frame; image points
//! in pixels, x right, y down; depths `p . towards_viewer` (cm, larger is
//! nearer the viewer).

use glam::{DVec2, DVec3};

use super::CameraRays;
use super::head_moves::HeadMoves;
use crate::fitting::Camera;
use crate::geometry::polygon::{inside_polygon, nearest_on_boundary, smooth_outline};

/// A drawn eye's outline: the closed Catmull-Rom curve through its six
/// landmarks, this many points from each to the next.
pub const OUTLINE_POINTS_PER_EDGE: usize = 8;
/// How far inside the outline (pixels) a moved rim vertex goes.
pub const INSIDE_MARGIN_PX: f64 = 0.5;
/// How far in front of the eyeball (cm) a moved rim vertex stays.
pub const LID_CLEARANCE_CM: f64 = 0.05;

/// The drawn eye's outline through its six landmarks (image pixels, in
/// the order 36-41 or 42-47).
pub fn drawn_eye_outline(eye_px: &[DVec2]) -> Vec<DVec2> {
    smooth_outline(eye_px, OUTLINE_POINTS_PER_EDGE)
}

/// The moves of `rim` (head vertex indices: an eye opening's boundary
/// loop) of `head` (shape 11248, cm) that `camera` (the fitted one) sees
/// outside `outline_px` ([`drawn_eye_outline`]): each across the image to
/// [`INSIDE_MARGIN_PX`] inside the outline's nearest point, then forward
/// along the viewing axis to [`LID_CLEARANCE_CM`] in front of the eyeball
/// there (`eyeball_rays`: the camera's rays against the eyeball alone)
/// where it would lie behind it.
pub fn close_lids(
    head: &[DVec3],
    rim: &[u32],
    camera: &Camera,
    outline_px: &[DVec2],
    eyeball_rays: &CameraRays,
) -> HeadMoves {
    if outline_px.len() < 3 || camera.scale <= 0.0 {
        return HeadMoves::default();
    }
    let centre = outline_px.iter().copied().sum::<DVec2>() / outline_px.len() as f64;
    let (right, up) = (camera.rotation.row(0), camera.rotation.row(1));
    let towards = camera.towards_viewer();
    let moves = rim
        .iter()
        .filter_map(|&v| {
            let p = *head.get(v as usize)?;
            let q_px = DVec2::from(camera.project(p));
            if inside_polygon(outline_px, q_px) {
                return None;
            }
            let on = nearest_on_boundary(outline_px, q_px);
            let target = on + (centre - on).normalize_or_zero() * INSIDE_MARGIN_PX;
            let d_px = target - q_px;
            // Image y is down: `d` pixels down is `-d / s` along up.
            let mut moved = p + (right * d_px.x - up * d_px.y) / camera.scale;
            if let Some(eyeball) = eyeball_rays.first_hit(target.to_array()) {
                let over = eyeball.depth_cm + LID_CLEARANCE_CM - moved.dot(towards);
                if over > 0.0 {
                    moved += towards * over;
                }
            }
            Some((v, moved - p))
        })
        .collect();
    HeadMoves { moves }
}
