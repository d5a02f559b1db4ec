//! Closed lids that cross: the lid triangles an expression pushes through
//! each other, held apart by the same least change of Eq. 8's energy as
//! the facing gaps of [`FittedFrame::keep_gaps`].
//!
//! ICT's own closed lids cross (its `eyeBlink_L` / `_R` meshes: 38 / 36
//! pairs away from the lips), and the composed transfer, which holds the
//! lid landmark pairs at ICT's gap ratio, carried that overlap onto the
//! larger drawn eyes (up to 55 pairs). For an expression that closes a lid
//! (a lid landmark pair to less than [`CLOSING_RATIO`] of its gap on ICT's
//! meshes), each round finds the triangle pairs that cross near the closing
//! eyes, takes for each the nearest vertex pair (on the reference) that no
//! held gap uses yet, and holds it a little wider than it is now, along its
//! own gap on the head: `want = r gap_head` with `r = now + OPEN_STEP`
//! (`now`: the pair's gap along `gap_head`, over `|gap_head|`). A pair that
//! still crosses in the next round is opened by [`OPEN_GROWTH`] (at most
//! to `gap_head`). Rounds stop when nothing crosses, nothing is added or
//! opened, the count has not fallen for two rounds, or after
//! [`LID_ROUNDS`]. Following ICT's turned gap instead (as the facing pairs
//! do) carried ICT's overlap again: docs/expressions.md, "Closed lids".

use std::collections::{HashMap, HashSet};

use glam::DVec3;

use super::transfer::{FittedFrame, HeldGap, LID_PAIRS};
use crate::deformation::DeformationSpace;
use crate::mesh::crossing_triangle_pairs;

/// An expression closes a lid when ICT's meshes take a lid landmark pair to
/// less than this fraction of its neutral gap.
pub const CLOSING_RATIO: f64 = 0.5;

/// Rounds of crossing tests and holds per expression.
pub const LID_ROUNDS: usize = 6;

/// How much wider than it is a crossing pair is first held (fraction of
/// its gap on the head).
pub const OPEN_STEP: f64 = 0.1;

/// Factor by which a held pair that still crosses is opened further.
pub const OPEN_GROWTH: f64 = 1.5;

/// ICT's gap `(g_0, g_k)` of the vertex pair `(u, v)`: neutral and with
/// the expression (cm, ICT's frame).
pub(super) type IctGaps<'a> = dyn Fn(usize, usize) -> (DVec3, DVec3) + 'a;

impl FittedFrame {
    /// Adds to `held` the vertex pairs that keep closing lids from
    /// crossing, and returns the held reconstruction (shape 11248, cm; as
    /// `q`, to be added to the head as `q - head_rebuilt`), or `q` itself
    /// where the expression closes no lid. `offsets` (shape 11248, cm) is
    /// ICT's expression minus its neutral; `unheld` the reconstruction
    /// before any hold; `held_vertex` marks the vertices a held gap uses
    /// (one gap per vertex).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn hold_crossing_lids(
        &self,
        space: &DeformationSpace,
        ict_gaps: &IctGaps,
        offsets: &[DVec3],
        held: &mut Vec<HeldGap>,
        held_vertex: &mut [bool],
        unheld: &[DVec3],
        mut q: Vec<DVec3>,
    ) -> Vec<DVec3> {
        let region = match self.closing_eye_triangles(space, ict_gaps) {
            Some(region) => region,
            None => return q,
        };
        let tris = &space.reference().triangles;
        let reference = &space.reference().positions;
        // Along the pair's own gap on the head: ICT's gap turns where its
        // lids pass each other, and following that turn carried the
        // overlap (docs/expressions.md, "Closed lids").
        let want_at = |u: usize, v: usize, ratio: f64| ratio * (self.head[u] - self.head[v]);
        // Held crossing pairs: (u, v) -> (index in `held`, ratio).
        let mut ours: HashMap<(usize, usize), (usize, f64)> = HashMap::new();
        let (mut last_count, mut stalled) = (usize::MAX, 0);
        for _ in 0..LID_ROUNDS {
            let on_head: Vec<DVec3> = (0..q.len())
                .map(|i| self.head[i] + q[i] - self.head_rebuilt[i])
                .collect();
            let pairs = crossing_triangle_pairs(&on_head, tris, &|t| !region[t]);
            stalled = if pairs.len() >= last_count {
                stalled + 1
            } else {
                0
            };
            if pairs.is_empty() || stalled >= 2 {
                break;
            }
            last_count = pairs.len();
            let mut added: Vec<(usize, usize, DVec3)> = Vec::new();
            let mut opened: HashSet<(usize, usize)> = HashSet::new();
            for &(a, b) in &pairs {
                let mut nearest = (f64::INFINITY, 0, 0);
                let mut nearest_free = (f64::INFINITY, 0, 0);
                for &u in &tris[a] {
                    for &v in &tris[b] {
                        let (u, v) = (u as usize, v as usize);
                        let d = reference[u].distance(reference[v]);
                        if d < nearest.0 {
                            nearest = (d, u, v);
                        }
                        if !held_vertex[u] && !held_vertex[v] && d < nearest_free.0 {
                            nearest_free = (d, u, v);
                        }
                    }
                }
                let key = (nearest.1.min(nearest.2), nearest.1.max(nearest.2));
                if let Some(&(i, ratio)) = ours.get(&key) {
                    // Opened at most once a round, and not in the round
                    // that added it.
                    if i < held.len() && ratio < 1.0 && opened.insert(key) {
                        let ratio = (ratio * OPEN_GROWTH).min(1.0);
                        held[i].want = want_at(held[i].u, held[i].v, ratio);
                        ours.insert(key, (i, ratio));
                    }
                    continue;
                }
                let (d, u, v) = nearest_free;
                if !d.is_finite() || offsets[u].length() + offsets[v].length() < 1e-4 {
                    continue;
                }
                held_vertex[u] = true;
                held_vertex[v] = true;
                let head_gap = self.head[u] - self.head[v];
                let now = (on_head[u] - on_head[v]).dot(head_gap) / head_gap.length_squared();
                let ratio = (now + OPEN_STEP).clamp(OPEN_STEP, 1.0);
                ours.insert((u.min(v), u.max(v)), (held.len() + added.len(), ratio));
                added.push((u, v, want_at(u, v, ratio)));
            }
            if added.is_empty() && opened.is_empty() {
                break;
            }
            held.extend(self.held_gaps(space, &added));
            match self.hold(held, unheld) {
                Some(next) => q = next,
                None => break,
            }
        }
        q
    }

    /// Triangles (shape: the reference's triangles) with a vertex within
    /// one eye width (its corners' distance) of a closing eye's landmark
    /// vertices, on the reference; `None` where the expression closes no
    /// lid.
    fn closing_eye_triangles(
        &self,
        space: &DeformationSpace,
        ict_gaps: &IctGaps,
    ) -> Option<Vec<bool>> {
        let reference = &space.reference().positions;
        let landmarks = space.landmark_sets().landmarks;
        let vertex = |k: usize| reference[landmarks[k] as usize];
        let mut near = vec![false; reference.len()];
        let mut any = false;
        for (first, pairs) in [(36, &LID_PAIRS[..2]), (42, &LID_PAIRS[2..])] {
            let closes = pairs.iter().any(|&(upper, lower)| {
                let (g0, gk) = ict_gaps(landmarks[upper] as usize, landmarks[lower] as usize);
                gk.length() < CLOSING_RATIO * g0.length()
            });
            if !closes {
                continue;
            }
            any = true;
            let width = vertex(first).distance(vertex(first + 3));
            for (n, p) in near.iter_mut().zip(reference) {
                *n |= (first..first + 6).any(|k| vertex(k).distance(*p) < width);
            }
        }
        any.then(|| {
            space
                .reference()
                .triangles
                .iter()
                .map(|t| t.iter().any(|&v| near[v as usize]))
                .collect()
        })
    }
}
