//! The P'-step (Eq. 15) over smooth space deformations of the weights' face.
//!
//! Eq. 15 minimises `E_def(P') + lambda E_lan(P')` over every vertex
//! position. Written around the face of the current weights, `P_w` (Eq. 8,
//! `K P_w = b(w)` with `K = 2L + mu e_a e_a^T`), it is
//! `min_D 1/2 tr(D^T K D) + lambda_e/2 sum_k |M (p_w,k + d_k) + t - q_k|^2`
//! for the correction `D = P' - P_w` (shape n x 3, cm). Free per vertex, the
//! minimiser is a membrane pulled at 68 single vertices: where the face of
//! the weights misses a landmark by a centimetre (eye corners, nostrils), the
//! pinned vertex travels through its neighbours and through the fold behind
//! it (the eyelid's inner surface, the nostril), which lie close in space
//! but far along the surface.
//!
//! Here the same energy is minimised over corrections that are smooth
//! fields of space rather than of the surface:
//! `d_i = sum_j b_j phi_j(x_i)` with the 3D biharmonic kernel
//! `phi_j(x) = |x - x_cj| / W` centred at the landmark vertices `c_j` and the
//! affine functions `1, (x - xbar) / W`, all evaluated on the reference
//! positions `x_i` (cm; W the reference face width). Points close in space
//! then move together, so folds move as a whole. With `Phi` (n x m, m = the
//! distinct landmark vertices + 4) and `B` (m x 3) in the camera frame
//! (`d_i = R^T (Phi B)_i`), the normal equations are, for the camera's x and
//! y columns,
//! `(Phi^T K Phi + lambda_e s^2 Phi_L^T Phi_L) B_c = lambda_e s Phi_L^T r_c`,
//! with `Phi_L` the rows of the landmark vertices and `r_k = q_k - t - M
//! p_w,k` the landmarks' residuals on `P_w` (pixels, y up); the depth column
//! is zero (nothing but `K` acts on it), as in Eq. 15 itself.

use std::collections::HashMap;
use std::sync::{Arc, RwLock};

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use glam::{DVec2, DVec3};

use super::p_step::LandmarkTerm;
use crate::deformation::DeformationSpace;

/// A column of `Phi`: the kernel of a landmark vertex, or an affine function
/// (0: the constant, 1-3: x, y, z).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Column {
    Affine(u8),
    Kernel(u32),
}

/// A column `phi` (shape n) and `K phi`.
struct ColumnData {
    phi: Vec<f64>,
    k_phi: Vec<f64>,
}

/// The columns of `Phi` and their Gram entries `phi_a^T K phi_b`, computed on
/// first use and kept (the inner landmark vertices never change, and the
/// jaw line's silhouette vertices come from a few hundred candidates).
pub struct SpaceCorrectionBasis {
    /// Reference positions relative to their centroid, in face widths.
    scaled: Vec<DVec3>,
    columns: RwLock<HashMap<Column, Arc<ColumnData>>>,
    gram: RwLock<HashMap<(Column, Column), f64>>,
}

impl SpaceCorrectionBasis {
    pub fn new(space: &DeformationSpace) -> Self {
        let r = &space.reference.positions;
        let centroid = r.iter().copied().sum::<DVec3>() / r.len().max(1) as f64;
        Self {
            scaled: r
                .iter()
                .map(|p| (*p - centroid) / space.face_width)
                .collect(),
            columns: RwLock::new(HashMap::new()),
            gram: RwLock::new(HashMap::new()),
        }
    }

    /// Computes (and keeps) the columns of `vertices`, the affine ones and
    /// their Gram entries.
    pub fn prepare(&self, space: &DeformationSpace, vertices: &[u32]) {
        let columns: Vec<Column> = (0..4)
            .map(Column::Affine)
            .chain(vertices.iter().map(|&v| Column::Kernel(v)))
            .collect();
        let data: Vec<Arc<ColumnData>> = columns.iter().map(|&c| self.column(space, c)).collect();
        for a in 0..columns.len() {
            for b in 0..=a {
                self.gram_entry(columns[a], columns[b], &data[a], &data[b]);
            }
        }
    }

    fn column(&self, space: &DeformationSpace, c: Column) -> Arc<ColumnData> {
        if let Some(d) = self
            .columns
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(&c)
        {
            return d.clone();
        }
        let phi: Vec<f64> = match c {
            Column::Affine(0) => vec![1.0; self.scaled.len()],
            Column::Affine(a) => self.scaled.iter().map(|p| p[a as usize - 1]).collect(),
            Column::Kernel(v) => {
                let centre = self.scaled[v as usize];
                self.scaled.iter().map(|p| p.distance(centre)).collect()
            }
        };
        let k_phi = apply_stiffness(space, &phi);
        let d = Arc::new(ColumnData { phi, k_phi });
        self.columns
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(c, d.clone());
        d
    }

    fn gram_entry(&self, a: Column, b: Column, da: &ColumnData, db: &ColumnData) -> f64 {
        let key = if a <= b { (a, b) } else { (b, a) };
        if let Some(v) = self
            .gram
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
        {
            return *v;
        }
        let v: f64 = da.phi.iter().zip(&db.k_phi).map(|(x, y)| x * y).sum();
        self.gram
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(key, v);
        v
    }
}

/// `K x` for `K = 2L + mu e_a e_a^T` of Eq. 8 (x shape n, one coordinate).
fn apply_stiffness(space: &DeformationSpace, x: &[f64]) -> Vec<f64> {
    let mut y = space.edge_weights.apply_laplacian(x);
    for v in &mut y {
        *v *= 2.0;
    }
    let anchor = space.precomputation.anchor;
    y[anchor] += space.precomputation.anchor_weight * x[anchor];
    y
}

/// The P'-step over space deformations: `P' = P_w + D` for the face of the
/// weights `base` (`P_w`, shape n, cm, camera world frame).
pub fn p_step_space(
    space: &DeformationSpace,
    basis: &SpaceCorrectionBasis,
    base: &[DVec3],
    lm: &LandmarkTerm,
) -> Vec<DVec3> {
    let mut centres: Vec<u32> = lm.vertices.to_vec();
    centres.sort_unstable();
    centres.dedup();
    let columns: Vec<Column> = (0..4)
        .map(Column::Affine)
        .chain(centres.iter().map(|&v| Column::Kernel(v)))
        .collect();
    let data: Vec<Arc<ColumnData>> = columns.iter().map(|&c| basis.column(space, c)).collect();
    let m = columns.len();
    let mut g = Mat::<f64>::zeros(m, m);
    for a in 0..m {
        for b in 0..=a {
            let v = basis.gram_entry(columns[a], columns[b], &data[a], &data[b]);
            g[(a, b)] = v;
            g[(b, a)] = v;
        }
    }
    let [m0, m1] = lm.camera.linear();
    let s = lm.camera.scale;
    let mut rhs = Mat::<f64>::zeros(m, 2);
    let mut row = vec![0.0; m];
    for (k, &v) in lm.vertices.iter().enumerate() {
        let p = base[v as usize];
        let r = lm.targets_up[k] - lm.camera.translation_up - DVec2::new(m0.dot(p), m1.dot(p));
        for (a, d) in data.iter().enumerate() {
            row[a] = d.phi[v as usize];
        }
        for a in 0..m {
            let fa = lm.weight * s * row[a];
            rhs[(a, 0)] += fa * r.x;
            rhs[(a, 1)] += fa * r.y;
            for b in 0..m {
                g[(a, b)] += fa * s * row[b];
            }
        }
    }
    match g.llt(Side::Lower) {
        Ok(llt) => llt.solve_in_place(rhs.as_mut()),
        Err(_) => g.partial_piv_lu().solve_in_place(rhs.as_mut()),
    }
    // D = Phi B in the camera's x and y (cm), back to the world frame.
    let (ex, ey) = (m0 / s, m1 / s);
    let mut out = base.to_vec();
    for (a, d) in data.iter().enumerate() {
        let v = ex * rhs[(a, 0)] + ey * rhs[(a, 1)];
        for (o, &f) in out.iter_mut().zip(&d.phi) {
            *o += v * f;
        }
    }
    out
}
