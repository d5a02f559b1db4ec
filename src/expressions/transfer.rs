//! The fitted caricature with one ICT expression: in the deformation space
//! (default) or by ICT's per-vertex offsets (naive, for comparison).

use glam::{DMat3, DVec3};

use super::{ExpressionBasis, ExpressionError};
use crate::deformation::deformation_gradient::deformation_gradients;
use crate::deformation::reconstruct::reconstruct_from_gradients;
use crate::deformation::{DeformationSpace, Weights};
use crate::fitting::FitResult;
use crate::geometry::rotation::exp_rotation;

/// How an expression is carried onto the caricature.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Transfer {
    /// The expression's own fields blended with the fit's as one more basis
    /// model at weight 1 (Eq. 5: `exp(sum_l w_R,l log R_l,i + log R_k,i)
    /// (I + sum_l w_S,l S'_l,i + S'_k,i)`), reconstructed (Eq. 7-8), moved
    /// onto the fit by the fit's own alignment, plus the fit's landmark
    /// correction: the expression bends and scales with the caricature's
    /// exaggerated features.
    DeformationSpace,
    /// The expression applied first, then the whole caricature: per vertex
    /// `T_i = T_head,i T_k,i`, with `T_head` the exported head's own
    /// deformation gradients against the reference (Eq. 1, landmark
    /// correction included) and `T_k` the expression's; the target is
    /// `head + reconstruct(T) - reconstruct(T_head)` (Eq. 7-8, same anchor),
    /// so weight 0 is the head exactly. An opening the caricature stretches
    /// is closed in the reference first, so it closes on the caricature too.
    #[default]
    Composed,
    /// `reconstruct(w + e_k)` with `e_k` the expression's weights in the
    /// space's basis (Eq. 9-10), otherwise as [`Transfer::DeformationSpace`].
    /// Needs the basis extracted with `project`.
    Projected,
    /// ICT's per-vertex offsets `expression_k - neutral` added to the head
    /// (rotated into the head's frame, not scaled).
    Naive,
}

/// The frame of an exported head: its weights `w_b` (the fit's, times the
/// exaggeration), the similarity `(s, R, t)` that puts `reconstruct(w_b)`
/// on the fit (best on the 68 landmark vertices, as
/// [`crate::pipeline::exaggerated_positions`]), and the correction
/// `head - (s R reconstruct(w_b) + t)` (the P-step's landmark correction at
/// exaggeration 1, zero otherwise), so that every expression at weight 0 is
/// exactly the exported head.
#[derive(Clone, Debug)]
pub struct FittedFrame {
    pub weights: Weights,
    pub scale: f64,
    pub rotation: DMat3,
    pub translation: DVec3,
    /// Shape 11248, cm, the fitted camera's world frame, +y up.
    pub correction: Vec<DVec3>,
    /// The exported head (shape 11248, cm, +y up).
    pub head: Vec<DVec3>,
    /// The head's deformation gradients against the reference (Eq. 1,
    /// shape 11248).
    pub head_gradients: Vec<DMat3>,
    /// `reconstruct(head_gradients)` (Eq. 7-8; shape 11248, cm).
    pub head_rebuilt: Vec<DVec3>,
    /// The lid landmark vertex pairs (upper, lower) of both eyes.
    pub lid_pairs: Vec<(usize, usize)>,
    /// Per pair, `K^-1 (e_upper - e_lower)` (shape 11248) with `K` the
    /// anchored Poisson matrix of Eq. 8.
    pub lid_green: Vec<Vec<f64>>,
}

/// A gap held by [`FittedFrame::keep_gaps`]: `p_u - p_v` on the head
/// becomes `want` (cm), through `green = K^-1 (e_u - e_v)` (shape 11248).
pub(super) struct HeldGap {
    pub(super) u: usize,
    pub(super) v: usize,
    pub(super) want: DVec3,
    green: Vec<f64>,
}

/// Rounds of `FittedFrame::keep_gaps` that look for closed gaps.
pub const GAP_ROUNDS: usize = 6;

/// The most gaps one expression holds (each costs one solve with `K`).
pub const GAP_MAX_HELD: usize = 400;

/// A facing pair is held once the transfer has closed it to less than this
/// fraction of the gap ICT's expression leaves (measured along that gap).
pub const GAP_CLOSED_FRACTION: f64 = 0.5;

/// Landmark pairs (upper lid, lower lid) of the 68-point scheme.
pub const LID_PAIRS: [(usize, usize); 4] = [(37, 41), (38, 40), (43, 47), (44, 46)];

impl FittedFrame {
    /// The frame of `head` (the exported head of `result` at
    /// `exaggeration`, e.g. [`crate::pipeline::head_positions`]).
    pub fn new(
        space: &DeformationSpace,
        result: &FitResult,
        head: &[DVec3],
        exaggeration: f64,
    ) -> Result<Self, ExpressionError> {
        let n = space.vertex_count();
        if head.len() != n || result.positions.len() != n {
            return Err(ExpressionError::HeadSize {
                expected: n,
                found: head.len().min(result.positions.len()),
            });
        }
        let weights = result.weights.scaled(exaggeration);
        let p = space.reconstruct(&weights)?;
        let pick = |q: &[DVec3]| -> Vec<DVec3> {
            result
                .landmark_vertices
                .iter()
                .map(|&v| q[v as usize])
                .collect()
        };
        let (scale, rotation, translation) =
            crate::mesh::similarity_transform(&pick(&p), &pick(&result.positions), true);
        let correction = head
            .iter()
            .zip(&p)
            .map(|(h, q)| *h - (scale * (rotation * *q) + translation))
            .collect();
        let head_gradients = deformation_gradients(
            &space.reference().positions,
            head,
            &space.reference().triangles,
            space.edge_weights(),
        );
        let lm = space.landmark_sets().landmarks;
        let lid_pairs: Vec<(usize, usize)> = LID_PAIRS
            .iter()
            .map(|&(u, l)| (lm[u] as usize, lm[l] as usize))
            .collect();
        let mut rhs = faer::Mat::<f64>::zeros(n, lid_pairs.len());
        for (c, &(u, l)) in lid_pairs.iter().enumerate() {
            rhs[(u, c)] += 1.0;
            rhs[(l, c)] -= 1.0;
        }
        space.precomputation().solve_in_place(rhs.as_mut());
        let lid_green = (0..lid_pairs.len())
            .map(|c| (0..n).map(|i| rhs[(i, c)]).collect())
            .collect();
        let mut frame = Self {
            weights,
            scale,
            rotation,
            translation,
            correction,
            head: head.to_vec(),
            head_gradients,
            head_rebuilt: Vec::new(),
            lid_pairs,
            lid_green,
        };
        frame.head_rebuilt = frame.rebuild(space, &frame.head_gradients);
        Ok(frame)
    }

    /// Eq. 7-8 for per-vertex gradients `t`, the anchor on the head.
    fn rebuild(&self, space: &DeformationSpace, t: &[DMat3]) -> Vec<DVec3> {
        reconstruct_from_gradients(
            space.precomputation(),
            &space.reference().positions,
            space.edge_weights(),
            t,
            self.head[space.anchor()],
        )
    }

    /// Holds gaps of `p` (a reconstruction, to be added to the head as
    /// `p - head_rebuilt`) where ICT's expression `k` says they should be.
    ///
    /// - Each lid pair's gap becomes `(|gap_k| / |gap_0|) gap_head` (on
    ///   ICT's meshes and the head): Poisson reconstruction alone spreads a
    ///   lid's travel over the face, so a caricature's larger eyes would
    ///   stay partly open.
    /// - Each of the basis's facing pairs (two sides of an air gap) that the
    ///   transfer has closed to less than half of what ICT's expression
    ///   leaves of it, `want = (|gap_k| / |gap_0|) R R_k R^T gap_head` with
    ///   `R_k` the turn of ICT's gap and `R` the head's rotation, is held at
    ///   `want` too, pairs found round by round (at most [`GAP_ROUNDS`]):
    ///   a caricature's chin drawn close to its neck would otherwise fold
    ///   into the neck when the jaw opens.
    /// - Where the expression closes a lid, the lid triangles that still
    ///   cross are held apart ([`FittedFrame::hold_crossing_lids`]).
    ///
    /// Every held gap is met by the least change of Eq. 8's energy:
    /// Lagrange multipliers on the pair differences, through `K^-1 (e_u -
    /// e_v)` with `K` the anchored Poisson matrix, solved per coordinate
    /// from the unheld `p`.
    fn keep_gaps(
        &self,
        space: &DeformationSpace,
        basis: &ExpressionBasis,
        k: usize,
        p: &mut [DVec3],
    ) {
        if basis.neutral.len() != p.len() {
            return;
        }
        let neutral = &basis.neutral;
        let offsets = &basis.offsets[k];
        let ict_gaps = |u: usize, v: usize| {
            let g0 = neutral[u] - neutral[v];
            (g0, g0 + offsets[u] - offsets[v])
        };
        let mut held: Vec<HeldGap> = self
            .lid_pairs
            .iter()
            .zip(&self.lid_green)
            .map(|(&(u, v), green)| {
                let (g0, gk) = ict_gaps(u, v);
                let ratio = if g0.length() > 1e-9 {
                    gk.length() / g0.length()
                } else {
                    1.0
                };
                HeldGap {
                    u,
                    v,
                    want: ratio * (self.head[u] - self.head[v]),
                    green: green.clone(),
                }
            })
            .collect();
        let unheld = p.to_vec();
        let mut q = self.hold(&held, &unheld).unwrap_or_else(|| unheld.clone());
        // One held gap per vertex: two gaps sharing a vertex can ask for
        // contradicting moves. The bound on how far holding may move a
        // vertex guards against a near-singular set of gaps.
        let mut held_vertex = vec![false; p.len()];
        for g in &held {
            held_vertex[g.u] = true;
            held_vertex[g.v] = true;
        }
        let reach =
            2.0 * offsets.iter().map(|d| d.length()).fold(0.0, f64::max) * self.scale.max(1.0);
        for _ in 0..GAP_ROUNDS {
            let closed: Vec<(usize, usize, DVec3)> = basis
                .facing_pairs
                .iter()
                .map(|&(u, v)| (u as usize, v as usize))
                .filter(|&(u, v)| !held_vertex[u] && !held_vertex[v])
                .filter_map(|(u, v)| {
                    let (g0, gk) = ict_gaps(u, v);
                    let (l0, lk) = (g0.length(), gk.length());
                    // Only gaps ICT's expression does not open: an opening
                    // (the lips under jawOpen) is the caricature's own.
                    if l0 <= 1e-9 || lk <= 1e-9 || lk > l0 {
                        return None;
                    }
                    let turn =
                        glam::DMat3::from_quat(glam::DQuat::from_rotation_arc(g0 / l0, gk / lk));
                    let head_gap = self.head[u] - self.head[v];
                    let want =
                        (lk / l0) * (self.rotation * turn * self.rotation.transpose() * head_gap);
                    let now =
                        head_gap + (q[u] - q[v]) - (self.head_rebuilt[u] - self.head_rebuilt[v]);
                    let len = want.length();
                    (len > 1e-9 && now.dot(want / len) < GAP_CLOSED_FRACTION * len)
                        .then_some((u, v, want))
                })
                .collect();
            let mut closed_once = Vec::with_capacity(closed.len());
            for (u, v, want) in closed {
                if closed_once.len() + held.len() < GAP_MAX_HELD
                    && !held_vertex[u]
                    && !held_vertex[v]
                {
                    held_vertex[u] = true;
                    held_vertex[v] = true;
                    closed_once.push((u, v, want));
                }
            }
            let closed = closed_once;
            if closed.is_empty() {
                break;
            }
            held.extend(self.held_gaps(space, &closed));
            match self.hold(&held, &unheld) {
                Some(next)
                    if next
                        .iter()
                        .zip(&unheld)
                        .all(|(a, b)| a.distance(*b) <= reach) =>
                {
                    q = next
                }
                _ => break,
            }
        }
        let q = self.hold_crossing_lids(
            space,
            &ict_gaps,
            offsets,
            &mut held,
            &mut held_vertex,
            &unheld,
            q,
        );
        p.copy_from_slice(&q);
    }

    /// The gaps `(u, v, want)` with their `K^-1 (e_u - e_v)`, one solve of
    /// Eq. 8's matrix for all.
    pub(super) fn held_gaps(
        &self,
        space: &DeformationSpace,
        gaps: &[(usize, usize, DVec3)],
    ) -> Vec<HeldGap> {
        let n = self.head.len();
        let mut rhs = faer::Mat::<f64>::zeros(n, gaps.len());
        for (c, &(u, v, _)) in gaps.iter().enumerate() {
            rhs[(u, c)] += 1.0;
            rhs[(v, c)] -= 1.0;
        }
        space.precomputation().solve_in_place(rhs.as_mut());
        gaps.iter()
            .enumerate()
            .map(|(c, &(u, v, want))| HeldGap {
                u,
                v,
                want,
                green: (0..n).map(|i| rhs[(i, c)]).collect(),
            })
            .collect()
    }

    /// `p` changed by the least Eq. 8 energy so that every gap in `held`
    /// is its `want` on the head; `None` where the multipliers' system is
    /// singular.
    pub(super) fn hold(&self, held: &[HeldGap], p: &[DVec3]) -> Option<Vec<DVec3>> {
        let c = held.len();
        if c == 0 {
            return Some(p.to_vec());
        }
        let mut m = faer::Mat::<f64>::zeros(c, c);
        let mut r = faer::Mat::<f64>::zeros(c, 3);
        for (i, g) in held.iter().enumerate() {
            let now = (self.head[g.u] - self.head[g.v]) + (p[g.u] - p[g.v])
                - (self.head_rebuilt[g.u] - self.head_rebuilt[g.v]);
            let need = g.want - now;
            for a in 0..3 {
                r[(i, a)] = need[a];
            }
            for (j, h) in held.iter().enumerate() {
                m[(i, j)] = h.green[g.u] - h.green[g.v];
            }
        }
        // `m` is `D K^-1 D^T` (D the pair differences): symmetric positive
        // definite while the pairs are independent.
        use faer::linalg::solvers::Solve as _;
        let lambda = m.as_ref().llt(faer::Side::Lower).ok()?.solve(r.as_ref());
        if (0..c).any(|j| (0..3).any(|a| !lambda[(j, a)].is_finite())) {
            return None;
        }
        let mut q = p.to_vec();
        for (j, h) in held.iter().enumerate() {
            let l = DVec3::new(lambda[(j, 0)], lambda[(j, 1)], lambda[(j, 2)]);
            for (qi, gi) in q.iter_mut().zip(&h.green) {
                *qi += *gi * l;
            }
        }
        Some(q)
    }

    /// `s R p + t + correction` (shape 11248, cm).
    fn onto_fit(&self, p: &[DVec3]) -> Vec<DVec3> {
        p.iter()
            .zip(&self.correction)
            .map(|(q, c)| self.scale * (self.rotation * *q) + self.translation + *c)
            .collect()
    }

    /// The head with ICT expression `k` at weight 1 (shape 11248, cm).
    pub fn expression_head(
        &self,
        space: &DeformationSpace,
        basis: &ExpressionBasis,
        k: usize,
        transfer: Transfer,
    ) -> Result<Vec<DVec3>, ExpressionError> {
        match transfer {
            Transfer::DeformationSpace => {
                let blend = space.blend(&self.weights)?;
                let f = &basis.fields[k];
                let t: Vec<DMat3> = blend
                    .rotation_vectors
                    .iter()
                    .zip(&blend.stretches)
                    .zip(f.log_rotations.iter().zip(&f.stretches))
                    .map(|((phi, s), (phi_k, s_k))| exp_rotation(*phi + *phi_k) * (*s + *s_k))
                    .collect();
                let p = reconstruct_from_gradients(
                    space.precomputation(),
                    &space.reference().positions,
                    space.edge_weights(),
                    &t,
                    space.reference().positions[space.anchor()],
                );
                Ok(self.onto_fit(&p))
            }
            Transfer::Composed => {
                let f = &basis.fields[k];
                let t: Vec<DMat3> = self
                    .head_gradients
                    .iter()
                    .zip(f.log_rotations.iter().zip(&f.stretches))
                    .map(|(t_head, (phi_k, s_k))| {
                        *t_head * (exp_rotation(*phi_k) * (DMat3::IDENTITY + *s_k))
                    })
                    .collect();
                let mut p = self.rebuild(space, &t);
                self.keep_gaps(space, basis, k, &mut p);
                Ok(self
                    .head
                    .iter()
                    .zip(p.iter().zip(&self.head_rebuilt))
                    .map(|(h, (q, q0))| *h + (*q - *q0))
                    .collect())
            }
            Transfer::Projected => {
                let e = basis
                    .weights
                    .as_ref()
                    .map(|w| &w[k])
                    .ok_or(ExpressionError::NotProjected)?;
                let w = Weights {
                    rotation: add(&self.weights.rotation, &e.rotation),
                    scale: add(&self.weights.scale, &e.scale),
                };
                Ok(self.onto_fit(&space.reconstruct(&w)?))
            }
            Transfer::Naive => Ok(self
                .head
                .iter()
                .zip(&basis.offsets[k])
                .map(|(h, d)| *h + self.rotation * *d)
                .collect()),
        }
    }
}

fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}
