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

    /// Makes each lid pair's gap in `p` (a reconstruction, to be added to the
    /// head as `p - head_rebuilt`) what ICT's expression `k` does to it in
    /// proportion: `gap = (|gap_k| / |gap_0|) gap_head` on ICT's meshes and
    /// the head, by the least change of Eq. 8's energy (Lagrange multipliers
    /// on the pair differences, solved per coordinate). Poisson
    /// reconstruction alone spreads a lid's travel over the face, so a
    /// caricature's larger eyes would stay partly open.
    fn keep_lid_ratios(&self, basis: &ExpressionBasis, k: usize, p: &mut [DVec3]) {
        let c = self.lid_pairs.len();
        if c == 0 || basis.neutral.len() != p.len() {
            return;
        }
        let neutral = &basis.neutral;
        let offsets = &basis.offsets[k];
        let mut m = faer::Mat::<f64>::zeros(c, c);
        let mut r = faer::Mat::<f64>::zeros(c, 3);
        for (i, &(u, l)) in self.lid_pairs.iter().enumerate() {
            let g0 = neutral[u] - neutral[l];
            let gk = (neutral[u] + offsets[u]) - (neutral[l] + offsets[l]);
            let ratio = if g0.length() > 1e-9 {
                gk.length() / g0.length()
            } else {
                1.0
            };
            let head_gap = self.head[u] - self.head[l];
            let now = head_gap + (p[u] - p[l]) - (self.head_rebuilt[u] - self.head_rebuilt[l]);
            let want = ratio * head_gap;
            let need = want - now;
            for a in 0..3 {
                r[(i, a)] = need[a];
            }
            for (j, g) in self.lid_green.iter().enumerate() {
                m[(i, j)] = g[u] - g[l];
            }
        }
        use faer::linalg::solvers::Solve as _;
        let lu = m.as_ref().partial_piv_lu().solve(r.as_ref());
        if (0..c).any(|j| (0..3).any(|a| !lu[(j, a)].is_finite())) {
            return;
        }
        for (j, g) in self.lid_green.iter().enumerate() {
            let lambda = DVec3::new(lu[(j, 0)], lu[(j, 1)], lu[(j, 2)]);
            for (q, gi) in p.iter_mut().zip(g) {
                *q += *gi * lambda;
            }
        }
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
                self.keep_lid_ratios(basis, k, &mut p);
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
