//! The P'-step (Eq. 15): the vertices minimising `E_def + lambda E_lan` for
//! fixed `w` and camera:
//! `(2L + mu e_a e_a^T + lambda_e sum_k E_k M^T M E_k^T) P' = b(w) + mu e_a a^T + lambda_e sum_k E_k M^T (q_k - t)^T`
//! with `M = s Pi R` (2x3, pixels per cm), `E_k` the indicator of landmark k's
//! vertex, `b(w)` of Eq. 8, and the anchor of the reconstruction.
//!
//! The landmark term is a rank-136 addition to the fixed, factored `K`: the
//! fast path applies it by the Woodbury identity with precomputed columns
//! `K^-1 e_v` of the landmark vertices, so an iteration costs one sparse solve
//! with 3 right-hand sides and a 68x68 dense solve (`M M^T = s^2 I` splits the
//! 136x136 capacitance matrix into two equal 68x68 blocks). The plain path
//! assembles the 3n x 3n matrix and factors it anew.

use std::collections::HashMap;
use std::sync::{Arc, RwLock};

use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;
use faer::{Mat, Side};
use glam::{DVec2, DVec3};

use super::camera::Camera;
use crate::deformation::DeformationSpace;
use crate::deformation::reconstruct::{SolveError, add_anchor, factor_spd};

/// Columns `g_v = K^-1 e_v` (shape n) for landmark candidate vertices,
/// computed on first use and kept.
#[derive(Default)]
pub struct GreenColumns {
    columns: RwLock<HashMap<u32, Arc<Vec<f64>>>>,
}

impl GreenColumns {
    /// The columns for `vertices`, solving for the missing ones in one batch.
    pub fn get(&self, space: &DeformationSpace, vertices: &[u32]) -> Vec<Arc<Vec<f64>>> {
        let missing: Vec<u32> = {
            let have = self.columns.read().unwrap_or_else(|e| e.into_inner());
            let mut m: Vec<u32> = vertices
                .iter()
                .copied()
                .filter(|v| !have.contains_key(v))
                .collect();
            m.sort_unstable();
            m.dedup();
            m
        };
        if !missing.is_empty() {
            let n = space.vertex_count();
            let mut rhs = Mat::<f64>::zeros(n, missing.len());
            for (c, &v) in missing.iter().enumerate() {
                rhs[(v as usize, c)] = 1.0;
            }
            space.precomputation().solve_in_place(rhs.as_mut());
            let mut have = self.columns.write().unwrap_or_else(|e| e.into_inner());
            for (c, &v) in missing.iter().enumerate() {
                let col: Vec<f64> = (0..n).map(|i| rhs[(i, c)]).collect();
                have.insert(v, Arc::new(col));
            }
        }
        let have = self.columns.read().unwrap_or_else(|e| e.into_inner());
        vertices.iter().map(|v| have[v].clone()).collect()
    }
}

/// The landmark term of one P'-step.
pub struct LandmarkTerm<'a> {
    pub camera: &'a Camera,
    /// Landmark vertices (68).
    pub vertices: &'a [u32],
    /// Image landmarks in y-up pixels (68).
    pub targets_up: &'a [DVec2],
    /// `lambda_e`: the weight of `E_lan` (pixels^2) against `E_def` (cm^2).
    pub weight: f64,
}

/// Fast P'-step by the Woodbury identity. `b_def` is `(n x 3)` of Eq. 8;
/// `anchor_target` is where the anchor vertex is pulled (cm).
pub fn p_step_woodbury(
    space: &DeformationSpace,
    green: &GreenColumns,
    mut b_def: Mat<f64>,
    anchor_target: DVec3,
    lm: &LandmarkTerm,
) -> Vec<DVec3> {
    let n = space.vertex_count();
    let k = lm.vertices.len();
    let [m0, m1] = lm.camera.linear();
    let s2 = lm.camera.scale * lm.camera.scale;
    let t = lm.camera.translation_up;
    add_anchor(space.precomputation(), &mut b_def, anchor_target);
    space.precomputation().solve_in_place(b_def.as_mut());
    let g = green.get(space, lm.vertices);
    // X0' = K^-1 b + lambda_e sum_k g_k (M^T q^_k)^T
    let mut x = b_def;
    for (kk, gk) in g.iter().enumerate() {
        let q = lm.targets_up[kk] - t;
        let v = (m0 * q.x + m1 * q.y) * lm.weight;
        for i in 0..n {
            let gi = gk[i];
            x[(i, 0)] += gi * v.x;
            x[(i, 1)] += gi * v.y;
            x[(i, 2)] += gi * v.z;
        }
    }
    // Capacitance C = I / lambda_e + s^2 G_ll (k x k), right-hand sides Z (k x 2).
    let mut c = Mat::<f64>::zeros(k, k);
    let mut z = Mat::<f64>::zeros(k, 2);
    for a in 0..k {
        let va = lm.vertices[a] as usize;
        for b in 0..k {
            c[(a, b)] = s2 * g[b][va];
        }
        c[(a, a)] += 1.0 / lm.weight;
        let xa = DVec3::new(x[(va, 0)], x[(va, 1)], x[(va, 2)]);
        z[(a, 0)] = m0.dot(xa);
        z[(a, 1)] = m1.dot(xa);
    }
    // Symmetrise against round-off, then solve.
    for a in 0..k {
        for b in 0..a {
            let v = 0.5 * (c[(a, b)] + c[(b, a)]);
            c[(a, b)] = v;
            c[(b, a)] = v;
        }
    }
    match c.llt(Side::Lower) {
        Ok(llt) => llt.solve_in_place(z.as_mut()),
        Err(_) => {
            let lu = c.partial_piv_lu();
            lu.solve_in_place(z.as_mut());
        }
    }
    for (kk, gk) in g.iter().enumerate() {
        let v = m0 * z[(kk, 0)] + m1 * z[(kk, 1)];
        for i in 0..n {
            let gi = gk[i];
            x[(i, 0)] -= gi * v.x;
            x[(i, 1)] -= gi * v.y;
            x[(i, 2)] -= gi * v.z;
        }
    }
    (0..n)
        .map(|i| DVec3::new(x[(i, 0)], x[(i, 1)], x[(i, 2)]))
        .collect()
}

/// Plain P'-step: assembles the 3n x 3n matrix of Eq. 15 (x, y, z of vertex i
/// at rows 3i..3i+3) and factors it anew (symbolic and numeric).
pub fn p_step_refactor(
    space: &DeformationSpace,
    b_def: &Mat<f64>,
    anchor_target: DVec3,
    lm: &LandmarkTerm,
) -> Result<Vec<DVec3>, SolveError> {
    let n = space.vertex_count();
    let pre = &space.precomputation();
    let [m0, m1] = lm.camera.linear();
    let t = lm.camera.translation_up;
    let mut diag = vec![0.0; n];
    let mut triplets =
        Vec::with_capacity(3 * (space.edge_weights().edges.len() + n) + 9 * lm.vertices.len());
    for (&[i, j], &c) in space
        .edge_weights()
        .edges
        .iter()
        .zip(&space.edge_weights().weights)
    {
        diag[i as usize] += 2.0 * c;
        diag[j as usize] += 2.0 * c;
        let (r, col) = (i.max(j) as usize, i.min(j) as usize);
        for d in 0..3 {
            triplets.push(Triplet::new(3 * r + d, 3 * col + d, -2.0 * c));
        }
    }
    diag[pre.anchor] += pre.anchor_weight;
    for (v, dv) in diag.iter().enumerate() {
        for d in 0..3 {
            triplets.push(Triplet::new(3 * v + d, 3 * v + d, *dv));
        }
    }
    let mut rhs = Mat::<f64>::zeros(3 * n, 1);
    for i in 0..n {
        for d in 0..3 {
            rhs[(3 * i + d, 0)] = b_def[(i, d)];
        }
    }
    for d in 0..3 {
        rhs[(3 * pre.anchor + d, 0)] += pre.anchor_weight * anchor_target[d];
    }
    let mtm = |a: usize, b: usize| lm.weight * (m0[a] * m0[b] + m1[a] * m1[b]);
    for (kk, &v) in lm.vertices.iter().enumerate() {
        let v = v as usize;
        for a in 0..3 {
            for b in 0..=a {
                triplets.push(Triplet::new(3 * v + a, 3 * v + b, mtm(a, b)));
            }
        }
        let q = lm.targets_up[kk] - t;
        let f = (m0 * q.x + m1 * q.y) * lm.weight;
        for d in 0..3 {
            rhs[(3 * v + d, 0)] += f[d];
        }
    }
    let llt = factor_spd(3 * n, &triplets)?;
    llt.solve_in_place(rhs.as_mut());
    Ok((0..n)
        .map(|i| DVec3::new(rhs[(3 * i, 0)], rhs[(3 * i + 1, 0)], rhs[(3 * i + 2, 0)]))
        .collect())
}
