//! As-rigid-as-possible deformation (Sorkine and Alexa 2007), split into a
//! precomputation (the constrained system, factored once) and the repeated
//! local/global solve.
//!
//! `E = sum_i sum_{j in N_i} c_ij |(p'_i - p'_j) - R_i (p_i - p_j)|^2`
//!   `+ w_h sum_h |p'_h - a_h|^2` (3D handles)
//!   `+ w_l sum_k |M p'_k + t - q_k|^2` (projected landmarks, pixels),
//! with `p` the rest mesh (cm), `c_ij` its cotangent weights. Local step:
//! `R_i` = the rotation of the polar decomposition of
//! `sum_j c_ij e'_ij e_ij^T`; global step: the sparse linear system in P'
//! (3n x 3n, vertex-major), whose matrix does not change between iterations.

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;
use faer::sparse::linalg::solvers::Llt;
use glam::{DMat3, DVec2, DVec3};

use crate::deformation::cotangent_weights::{EdgeWeights, cotangent_weights};
use crate::deformation::deformation_gradient::cross_moments;
use crate::deformation::reconstruct::{SolveError, factor_spd};
use crate::fitting::Camera;
use crate::geometry::polar::polar_decomposition;

/// Constraints of an ARAP solve.
pub struct ArapConstraints<'a> {
    /// 3D handles: (vertex, target position in cm).
    pub handles: &'a [(u32, DVec3)],
    /// Projected landmarks: (vertex, target in y-up pixels) seen by `camera`.
    pub landmarks: &'a [(u32, DVec2)],
    pub camera: Option<&'a Camera>,
    /// Weight of the handle term, relative to the mean diagonal of `2L`.
    pub handle_weight: f64,
    /// Weight of the landmark term, relative to the mean diagonal of `2L`
    /// per squared pixel-per-cm of the camera.
    pub landmark_weight: f64,
}

/// The factored ARAP system for a rest mesh and constraints.
pub struct ArapPrecomputation {
    rest: Vec<DVec3>,
    weights: EdgeWeights,
    llt: Llt<usize, f64>,
    rhs_constraints: Mat<f64>,
}

impl ArapPrecomputation {
    /// Assembles and factors the global step's matrix.
    pub fn new(
        rest: &[DVec3],
        triangles: &[[u32; 3]],
        c: &ArapConstraints,
    ) -> Result<Self, SolveError> {
        let n = rest.len();
        let weights = cotangent_weights(rest, triangles);
        let mut diag = vec![0.0; n];
        let mut triplets = Vec::with_capacity(3 * (weights.edges.len() + n));
        for (&[i, j], &w) in weights.edges.iter().zip(&weights.weights) {
            diag[i as usize] += 2.0 * w;
            diag[j as usize] += 2.0 * w;
            let (r, col) = (i.max(j) as usize, i.min(j) as usize);
            for d in 0..3 {
                triplets.push(Triplet::new(3 * r + d, 3 * col + d, -2.0 * w));
            }
        }
        let mean = diag.iter().sum::<f64>() / n.max(1) as f64;
        let mut rhs = Mat::<f64>::zeros(3 * n, 1);
        let wh = c.handle_weight * mean;
        for &(v, a) in c.handles {
            diag[v as usize] += wh;
            for d in 0..3 {
                rhs[(3 * v as usize + d, 0)] += wh * a[d];
            }
        }
        // With no handle the translation is free: pin the mean softly.
        let pin = if c.handles.is_empty() {
            1e-6 * mean
        } else {
            0.0
        };
        for (v, dv) in diag.iter().enumerate() {
            for d in 0..3 {
                triplets.push(Triplet::new(3 * v + d, 3 * v + d, *dv + pin));
                rhs[(3 * v + d, 0)] += pin * rest[v][d];
            }
        }
        if let Some(cam) = c.camera {
            let [m0, m1] = cam.linear();
            let wl = c.landmark_weight * mean / (cam.scale * cam.scale);
            for &(v, q) in c.landmarks {
                let v = v as usize;
                for a in 0..3 {
                    for b in 0..=a {
                        triplets.push(Triplet::new(
                            3 * v + a,
                            3 * v + b,
                            wl * (m0[a] * m0[b] + m1[a] * m1[b]),
                        ));
                    }
                }
                let qq = q - cam.translation_up;
                let f = (m0 * qq.x + m1 * qq.y) * wl;
                for d in 0..3 {
                    rhs[(3 * v + d, 0)] += f[d];
                }
            }
        }
        let llt = factor_spd(3 * n, &triplets)?;
        Ok(Self {
            rest: rest.to_vec(),
            weights,
            llt,
            rhs_constraints: rhs,
        })
    }

    /// A starting pose: the rest mesh moved by the rigid motion that best
    /// fits the handles (Kabsch), or the rest mesh with fewer than 3 handles.
    pub fn initial_guess(&self, handles: &[(u32, DVec3)]) -> Vec<DVec3> {
        if handles.len() < 3 {
            return self.rest.clone();
        }
        let from: Vec<DVec3> = handles
            .iter()
            .map(|(v, _)| self.rest[*v as usize])
            .collect();
        let to: Vec<DVec3> = handles.iter().map(|(_, a)| *a).collect();
        let (_, r, t) = crate::mesh::similarity_transform(&from, &to, false);
        self.rest.iter().map(|p| r * *p + t).collect()
    }

    /// `iterations` local/global steps from `initial` (shape n, cm).
    pub fn solve(&self, initial: &[DVec3], iterations: usize) -> Vec<DVec3> {
        let n = self.rest.len();
        let mut p = initial.to_vec();
        for _ in 0..iterations {
            // Local step: the best rotation per vertex.
            let s = cross_moments(&p, &self.rest, &self.weights);
            let r: Vec<DMat3> = s.iter().map(|m| polar_decomposition(*m).rotation).collect();
            // Global step: b_i = sum_j c_ij (R_i + R_j) e_ij, plus the constraints.
            let mut b = self.rhs_constraints.clone();
            for (&[i, j], &w) in self.weights.edges.iter().zip(&self.weights.weights) {
                let (i, j) = (i as usize, j as usize);
                let e = self.rest[i] - self.rest[j];
                let v = (r[i] + r[j]) * e * w;
                for d in 0..3 {
                    b[(3 * i + d, 0)] += v[d];
                    b[(3 * j + d, 0)] -= v[d];
                }
            }
            self.llt.solve_in_place(b.as_mut());
            p = (0..n)
                .map(|i| DVec3::new(b[(3 * i, 0)], b[(3 * i + 1, 0)], b[(3 * i + 2, 0)]))
                .collect();
        }
        p
    }
}
