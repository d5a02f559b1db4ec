//! The reach limit: a clean head before a met landmark.
//!
//! Eq. 15 meets every landmark wherever it is drawn. A landmark dragged far
//! (an eye corner into its eye, a brow point onto its neighbour) asks for
//! skin squeezed thinner than the mesh's triangles can follow, and the
//! P'-step's head then crosses its own triangles however smooth the
//! correction is (docs/fitting.md, "Known limits"). After the fit's final
//! P'-step this checks the head for crossing triangle pairs away from the
//! lips; where there are some, the landmarks within [`HOLD_RADII`] of the
//! crossing triangles are held back: each one's residual on the weights'
//! face `P_w` (its target minus `P_w`'s projection, pixels) is capped at a
//! length found by bisection, the largest of [`CAP_HALVINGS`] halvings whose
//! P'-step has no crossing; then up to [`RELEASE_TRIALS`] of them, the
//! least shortened first, get their targets back where the head stays
//! clean without holding them. A cap of 0 leaves those landmarks where the
//! weights' face puts them; if even that crosses, the landmarks within the
//! next radius are held back, then all of them, and if `P_w` itself
//! crosses, nothing is held and the crossings are reported. Landmarks
//! farther from the crossings are met as before, and a head with no
//! crossing is returned untouched.

use glam::{DVec2, DVec3};
use serde::Serialize;

use super::p_step::LandmarkTerm;
use super::space_correction::{SpaceCorrectionBasis, p_step_space};
use crate::deformation::DeformationSpace;
use crate::mesh::{crossing_triangle_pairs, near_lips};

/// Landmarks whose vertex lies within the first of these distances (face
/// widths, on the reference) of a crossing triangle's vertex are held back;
/// where holding them back entirely still crosses, those within the next.
pub const HOLD_RADII: [f64; 2] = [0.1, 0.2];

/// Held landmarks tried for release after the bisection (the least
/// shortened first), each one P'-step.
pub const RELEASE_TRIALS: usize = 8;

/// Halvings of the bisection on the residual cap.
pub const CAP_HALVINGS: usize = 7;

/// What the reach limit did to one fit (in the JSON report as
/// `reach_limit`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReachLimit {
    /// Crossing triangle pairs away from the lips of the P'-step as Eq. 15
    /// solves it.
    pub crossing_before: usize,
    /// The landmarks held back (0-67, ascending): those whose residual the
    /// cap shortened; empty when the weights' face itself crosses and
    /// holding back cannot help.
    pub held: Vec<usize>,
    /// The held landmarks' residuals on the weights' face were capped at
    /// this length (pixels); `None` where nothing was held.
    pub cap_px: Option<f64>,
    /// Crossing pairs away from the lips of the head returned.
    pub crossing_after: usize,
    /// P'-steps the limit solved (the bisection and the release).
    pub solves: usize,
}

/// Crossing triangle pairs of `positions` (shape n, cm) away from the lips:
/// triangles with a vertex near a lip landmark vertex (within a quarter of
/// the mouth width) on the reference or on `positions` are skipped, as in
/// the tests and docs.
pub fn crossings_away_from_lips(
    space: &DeformationSpace,
    basis: &SpaceCorrectionBasis,
    positions: &[DVec3],
) -> Vec<(usize, usize)> {
    let lm = space.landmark_sets().landmarks;
    let near = near_lips(positions, &lm[48..68], [lm[48], lm[54]], 0.25);
    let away = basis.away_from_lips();
    let tris = &space.reference().triangles;
    let skip = |t: usize| {
        tris[t]
            .iter()
            .any(|&v| near[v as usize] || !away[v as usize])
    };
    crossing_triangle_pairs(positions, tris, &skip)
}

/// Applies the reach limit to `positions`, the P'-step's result for the
/// weights' face `base` (both shape n, cm, camera world frame) and the
/// landmark term `lm` it was solved with. Returns the head to keep and,
/// where `positions` crossed, what was done.
pub fn limit_reach(
    space: &DeformationSpace,
    basis: &SpaceCorrectionBasis,
    base: &[DVec3],
    lm: &LandmarkTerm,
    positions: Vec<DVec3>,
) -> (Vec<DVec3>, Option<ReachLimit>) {
    let crossing = |p: &[DVec3]| crossings_away_from_lips(space, basis, p);
    // A trial is kept only when finite and free of crossings.
    let is_clean = |p: &[DVec3]| p.iter().all(|x| x.is_finite()) && crossing(p).is_empty();
    let before = crossing(&positions);
    if before.is_empty() {
        return (positions, None);
    }
    let [m0, m1] = lm.camera.linear();
    let residual = |k: usize| {
        let p = base[lm.vertices[k] as usize];
        lm.targets_up[k] - lm.camera.translation_up - DVec2::new(m0.dot(p), m1.dot(p))
    };
    let mut solves = 0;
    let mut capped_step = |held: &[usize], cap_px: f64| {
        solves += 1;
        let targets: Vec<DVec2> = (0..lm.vertices.len())
            .map(|k| {
                let r = residual(k);
                if held.binary_search(&k).is_err() || r.length() <= cap_px {
                    lm.targets_up[k]
                } else {
                    lm.targets_up[k] - r + r * (cap_px / r.length())
                }
            })
            .collect();
        let term = LandmarkTerm {
            targets_up: &targets,
            ..*lm
        };
        p_step_space(space, basis, base, &term)
    };
    // The landmarks near the crossings, then farther ones, then all.
    let mut tiers = HOLD_RADII
        .iter()
        .map(|&radius| landmarks_near(space, &before, lm.vertices, radius))
        .chain(std::iter::once((0..lm.vertices.len()).collect::<Vec<_>>()));
    let (mut held, mut clean) = loop {
        let Some(held) = tiers.next() else {
            let report = ReachLimit {
                crossing_before: before.len(),
                held: Vec::new(),
                cap_px: None,
                crossing_after: before.len(),
                solves,
            };
            return (positions, Some(report));
        };
        let clean = capped_step(&held, 0.0);
        if is_clean(&clean) {
            break (held, clean);
        }
    };
    let (mut lo, mut hi) = (
        0.0,
        held.iter()
            .map(|&k| residual(k).length())
            .fold(0.0, f64::max),
    );
    for _ in 0..CAP_HALVINGS {
        let mid = 0.5 * (lo + hi);
        let trial = capped_step(&held, mid);
        if is_clean(&trial) {
            (lo, clean) = (mid, trial);
        } else {
            hi = mid;
        }
    }
    // Held are those the cap shortened; the rest of the tier kept their
    // targets.
    held.retain(|&k| residual(k).length() > lo);
    // Then each held landmark, the least shortened first, is given its
    // target back where the head stays clean without it.
    if held.len() > 1 {
        let mut by_residual = held.clone();
        by_residual.sort_by(|&a, &b| residual(a).length().total_cmp(&residual(b).length()));
        for &k in by_residual.iter().take(RELEASE_TRIALS) {
            let without: Vec<usize> = held.iter().copied().filter(|&j| j != k).collect();
            let trial = capped_step(&without, lo);
            if is_clean(&trial) {
                (held, clean) = (without, trial);
            }
        }
    }
    let report = ReachLimit {
        crossing_before: before.len(),
        held,
        cap_px: Some(lo),
        crossing_after: 0,
        solves,
    };
    (clean, Some(report))
}

/// The landmarks (indices into `vertices`, ascending) whose vertex lies
/// within `radius` face widths of a vertex of the crossing triangles
/// `pairs`, on the reference; the nearest one where none does.
fn landmarks_near(
    space: &DeformationSpace,
    pairs: &[(usize, usize)],
    vertices: &[u32],
    radius: f64,
) -> Vec<usize> {
    let (rp, tris) = (&space.reference().positions, &space.reference().triangles);
    let radius2 = (radius * space.face_width()).powi(2);
    let mut corners: Vec<u32> = pairs
        .iter()
        .flat_map(|&(s, t)| tris[s].into_iter().chain(tris[t]))
        .collect();
    corners.sort_unstable();
    corners.dedup();
    let distance2 = |k: usize| {
        let p = rp[vertices[k] as usize];
        corners
            .iter()
            .map(|&v| rp[v as usize].distance_squared(p))
            .fold(f64::INFINITY, f64::min)
    };
    let near: Vec<usize> = (0..vertices.len())
        .filter(|&k| distance2(k) <= radius2)
        .collect();
    if !near.is_empty() {
        return near;
    }
    (0..vertices.len())
        .min_by(|&a, &b| distance2(a).total_cmp(&distance2(b)))
        .into_iter()
        .collect()
}
