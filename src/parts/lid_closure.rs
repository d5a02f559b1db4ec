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
/// there (`eyeball`: its positions, cm, and triangles) where it would lie
/// behind it.
pub fn close_lids(
    head: &[DVec3],
    rim: &[u32],
    camera: &Camera,
    outline_px: &[DVec2],
    eyeball: (&[DVec3], &[[u32; 3]]),
) -> HeadMoves {
    if outline_px.len() < 3 || camera.scale <= 0.0 {
        return HeadMoves::default();
    }
    let towards = camera.towards_viewer();
    let eyeball_px: Vec<DVec2> = eyeball
        .0
        .iter()
        .map(|p| DVec2::from(camera.project(*p)))
        .collect();
    let eyeball_depth: Vec<f64> = eyeball.0.iter().map(|p| p.dot(towards)).collect();
    let centre = outline_px.iter().copied().sum::<DVec2>() / outline_px.len() as f64;
    let (right, up) = (camera.rotation.row(0), camera.rotation.row(1));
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
            if let Some(front) = front_depth_at(&eyeball_px, &eyeball_depth, eyeball.1, target) {
                let over = front + LID_CLEARANCE_CM - moved.dot(towards);
                if over > 0.0 {
                    moved += towards * over;
                }
            }
            Some((v, moved - p))
        })
        .collect();
    HeadMoves { moves }
}

/// The depth (cm, towards the viewer) of the nearest of `triangles` over
/// image point `q` (pixels), their corners projected to `projected_px` at
/// depths `depth_cm`; `None` where none covers it. A handful of points
/// per eye: a plain loop over the eyeball's triangles.
fn front_depth_at(
    projected_px: &[DVec2],
    depth_cm: &[f64],
    triangles: &[[u32; 3]],
    q: DVec2,
) -> Option<f64> {
    let mut front: Option<f64> = None;
    for t in triangles {
        let [a, b, c] = t.map(|k| projected_px[k as usize]);
        if q.x < a.x.min(b.x).min(c.x)
            || q.x > a.x.max(b.x).max(c.x)
            || q.y < a.y.min(b.y).min(c.y)
            || q.y > a.y.max(b.y).max(c.y)
        {
            continue;
        }
        let area = (b - a).perp_dot(c - a);
        if area.abs() < 1e-12 {
            continue;
        }
        let wa = (b - q).perp_dot(c - q) / area;
        let wb = (c - q).perp_dot(a - q) / area;
        let wc = 1.0 - wa - wb;
        if wa < 0.0 || wb < 0.0 || wc < 0.0 {
            continue;
        }
        let [da, db, dc] = t.map(|k| depth_cm[k as usize]);
        let d = wa * da + wb * db + wc * dc;
        front = Some(front.map_or(d, |f: f64| f.max(d)));
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_depth_is_the_nearest_covering_triangle() {
        let projected = [
            DVec2::new(0.0, 0.0),
            DVec2::new(4.0, 0.0),
            DVec2::new(0.0, 4.0),
            DVec2::new(4.0, 4.0),
        ];
        let depth = [1.0, 1.0, 1.0, 3.0];
        let triangles = [[0, 1, 2], [1, 3, 2]];
        assert_eq!(
            front_depth_at(&projected, &depth, &triangles, DVec2::new(1.0, 1.0)),
            Some(1.0)
        );
        let far = front_depth_at(&projected, &depth, &triangles, DVec2::new(3.0, 3.0)).unwrap();
        assert!((far - 2.0).abs() < 1e-12);
        assert_eq!(
            front_depth_at(&projected, &depth, &triangles, DVec2::new(5.0, 1.0)),
            None
        );
    }
}
