//! Lids kept off a turned eyeball.
//!
//! An `eyeLook*` target turns its eyeball in place ([`super::targets`]),
//! and ICT's lids for it, made for ICT's eyeball, let a caricature's
//! stretched cornea pass under the lid edge (dev 3 at full weight: up to
//! 172 crossing triangle pairs between the head and the eyeball). Each lid
//! vertex in front of the eyeball ([`EyeClearance::lids`]) must keep the
//! clearance it has on the neutral head from the unturned eyeball, at most
//! [`LID_GAP_CM`], measured along its ray from the eyeball's centre in the
//! reference eyeball's frame, where the eyeball's reach by angle is
//! [`EyeballExtent`] (the cornea included).
//!
//! Where lid vertices come closer, space around the eyeball is pushed out
//! along the rays from its centre: a point at direction `w` and distance
//! `s` outside the eyeball's surface moves out by `m(w) f(s)`, with `m(w)`
//! the largest push a lid vertex within [`SPREAD_DEG`] of `w` needs
//! (weighted by a bump that falls smoothly to 0 there) and `f` 1 up to the
//! lid gap, fading smoothly to 0 over [`FADE_MIN_CM`] or four times the
//! largest push. In spherical coordinates about the centre the map only
//! changes the radius, by a profile that stays increasing along each ray
//! (`m |f'| <= 3/8`), so it is one-to-one: every layer of a lid (its inner
//! surface on the eyeball, its skin in front) moves out together and keeps
//! its order, and no triangles that did not cross come to cross. Holding
//! the pushed vertices by the least change of Eq. 8's energy instead
//! (harmonic on the surface) moved a lid's inner surface through its own
//! skin, 1-2 mm away in space but far across the mesh:
//! docs/expressions.md, "Lids over a turned eyeball".

use glam::{DMat3, DVec3};

use crate::parts::eyeball_extent::EyeballExtent;
use crate::parts::model::{EyeClearance, LID_GAP_CM};

/// Angle (degrees) over which one lid vertex's push spreads to its
/// neighbouring directions.
pub const SPREAD_DEG: f64 = 15.0;

/// The least distance (cm, reference frame) over which a push fades out
/// in front of the eyeball.
pub const FADE_MIN_CM: f64 = 0.8;

/// A vertex needs a push when its clearance falls this far (cm) below
/// what it must keep.
const TOLERANCE_CM: f64 = 1e-4;

/// An eyeball placed on the neutral head and turned in place.
pub struct TurnedEyeball<'a> {
    /// The placed eyeball's centre (cm, world).
    pub centre: DVec3,
    /// `A`: the placement's linear part, world from the reference eyeball.
    pub placement: DMat3,
    /// `R`: the turn in the reference eyeball's frame (the turned eyeball
    /// is `c + A R A^-1 (x - c)`).
    pub turn: DMat3,
    pub clearance: &'a EyeClearance,
}

/// What [`keep_lids_off_eyeball`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LidPushReport {
    /// Lid vertices that needed a push.
    pub pushed: usize,
    /// The largest push a lid vertex needed (cm, reference frame).
    pub largest_cm: f64,
    /// Head vertices the map moved.
    pub moved: usize,
}

/// `(1 - t)^2` for `t = (1 - cos a) / (1 - cos SPREAD_DEG)` below 1, 0
/// beyond: 1 at angle `a = 0`, falling smoothly to 0 at [`SPREAD_DEG`].
fn bump(cos_angle: f64, cos_spread: f64) -> f64 {
    let t = (1.0 - cos_angle) / (1.0 - cos_spread);
    if t >= 1.0 { 0.0 } else { (1.0 - t) * (1.0 - t) }
}

/// 1 up to `start`, `1 - smoothstep` over `[start, start + width]`, 0
/// beyond (its slope at most `1.5 / width`).
fn fade(s: f64, start: f64, width: f64) -> f64 {
    if s <= start {
        return 1.0;
    }
    let x = (s - start) / width;
    if x >= 1.0 {
        0.0
    } else {
        1.0 - x * x * (3.0 - 2.0 * x)
    }
}

/// Moves `head` (shape 11248, cm, world: the neutral head `neutral` with an
/// expression) so that no lid vertex comes closer to `eyeball` than it is
/// on `neutral` to the unturned eyeball, capped at [`LID_GAP_CM`] (see the
/// module's documentation for the map).
pub fn keep_lids_off_eyeball(
    neutral: &[DVec3],
    head: &mut [DVec3],
    eyeball: &TurnedEyeball,
) -> LidPushReport {
    let a = eyeball.placement;
    if a.determinant().abs() < 1e-12 || neutral.len() != head.len() {
        return LidPushReport::default();
    }
    let inverse = a.inverse();
    let extent: &EyeballExtent = &eyeball.clearance.extent;
    // In the turned eyeball's reference frame: `R^T A^-1 (p - c)`.
    let offset = |p: DVec3| eyeball.turn.transpose() * (inverse * (p - eyeball.centre));
    // Per lid vertex that comes too close: its direction and its push.
    let needs: Vec<(DVec3, f64)> = eyeball
        .clearance
        .lids
        .iter()
        .filter_map(|&(v, _)| {
            let v = v as usize;
            let keep = extent
                .clearance_cm(inverse * (neutral[v] - eyeball.centre))
                .min(LID_GAP_CM);
            let u = offset(head[v]);
            let need = keep - extent.clearance_cm(u);
            (need > TOLERANCE_CM && u.length() > 1e-9).then(|| (u.normalize(), need))
        })
        .collect();
    let largest = needs.iter().map(|&(_, m)| m).fold(0.0, f64::max);
    let mut report = LidPushReport {
        pushed: needs.len(),
        largest_cm: largest,
        moved: 0,
    };
    if needs.is_empty() {
        return report;
    }
    let width = FADE_MIN_CM.max(4.0 * largest);
    let cos_spread = SPREAD_DEG.to_radians().cos();
    for p in head.iter_mut() {
        let u = offset(*p);
        let r = u.length();
        if r < 1e-9 {
            continue;
        }
        let s = r - extent.reach_cm(u);
        let f = fade(s, LID_GAP_CM, width);
        if f <= 0.0 {
            continue;
        }
        let w = u / r;
        let m = needs
            .iter()
            .map(|&(d, need)| need * bump(w.dot(d), cos_spread))
            .fold(0.0, f64::max);
        if m <= 0.0 {
            continue;
        }
        let pushed = u + w * (m * f);
        *p = eyeball.centre + a * (eyeball.turn * pushed);
        report.moved += 1;
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_push_profile_keeps_every_ray_in_order() {
        // Along a ray, r -> r + m f(r): increasing for the largest push the
        // fade is widened for.
        let m = 0.5;
        let width = FADE_MIN_CM.max(4.0 * m);
        let mut last = f64::NEG_INFINITY;
        for k in 0..4000 {
            let s = -0.5 + k as f64 * 1e-3;
            let moved = s + m * fade(s, LID_GAP_CM, width);
            assert!(moved > last, "at {s}: {moved} <= {last}");
            last = moved;
        }
        assert_eq!(fade(LID_GAP_CM, LID_GAP_CM, width), 1.0);
        assert_eq!(fade(LID_GAP_CM + width, LID_GAP_CM, width), 0.0);
        let c = SPREAD_DEG.to_radians().cos();
        assert_eq!(bump(1.0, c), 1.0);
        assert_eq!(bump(c, c), 0.0);
        assert!(bump((0.5 * SPREAD_DEG).to_radians().cos(), c) > 0.3);
    }
}
