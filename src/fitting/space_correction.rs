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
//! `phi_j(x) = |x - x_cj| / W`, its tip rounded
//! (`sqrt(|x - x_cj|^2 / W^2 + eps^2)`, `kernel_sum::TIP_RADIUS`),
//! centred at the landmark vertices `c_j` and the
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

use super::gram_table::GramTable;
use super::kernel_sum::{KernelSum, kernel};
use super::p_step::LandmarkTerm;
use crate::deformation::DeformationSpace;

/// A column of `Phi`: the kernel of a landmark vertex, or an affine function
/// (0: the constant, 1-3: x, y, z).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(super) enum Column {
    Affine(u8),
    Kernel(u32),
}

/// A column `phi` (shape n) and `K phi`.
struct ColumnData {
    phi: Vec<f64>,
    k_phi: Vec<f64>,
}

/// The columns of `Phi` and their Gram entries `phi_a^T K phi_b`: from the
/// space's [`GramTable`] where it holds them, else computed on first use
/// and kept (the jaw line's silhouette vertices come from a few hundred
/// candidates per landmark). Every entry of columns `x < y` (in `Column`'s
/// order) is `phi_y . K phi_x` by `dot_in_lanes`, whoever computes it.
pub struct SpaceCorrectionBasis {
    /// Reference positions relative to their centroid, in face widths.
    scaled: Vec<DVec3>,
    /// Vertices away from the lips (farther than `LIP_MARGIN` mouth widths
    /// from every lip landmark vertex, on the reference): where the field
    /// must not fold space. The lips may crumple (closed and pursed mouths
    /// do), and their crossings are not counted.
    away_from_lips: Vec<bool>,
    columns: RwLock<HashMap<Column, Arc<ColumnData>>>,
    gram: RwLock<HashMap<(Column, Column), f64>>,
    table: Option<GramTable>,
}

impl SpaceCorrectionBasis {
    pub fn new(space: &DeformationSpace) -> Self {
        let r = &space.reference().positions;
        let centroid = r.iter().copied().sum::<DVec3>() / r.len().max(1) as f64;
        let lm = &space.landmark_sets().landmarks;
        let near = crate::mesh::near_lips(r, &lm[48..68], [lm[48], lm[54]], LIP_MARGIN);
        Self {
            away_from_lips: near.iter().map(|n| !n).collect(),
            scaled: r
                .iter()
                .map(|p| (*p - centroid) / space.face_width())
                .collect(),
            columns: RwLock::new(HashMap::new()),
            gram: RwLock::new(HashMap::new()),
            table: None,
        }
    }

    /// This basis reading its entries from `table` where it holds them.
    pub fn with_table(self, table: GramTable) -> Self {
        Self {
            table: Some(table),
            ..self
        }
    }

    /// Column `c`'s value at vertex `v`: `phi_c(x_v)`.
    fn column_value(&self, c: Column, v: usize) -> f64 {
        let x = self.scaled[v];
        match c {
            Column::Affine(0) => 1.0,
            Column::Affine(a) => x[a as usize - 1],
            Column::Kernel(centre) => kernel(x.distance_squared(self.scaled[centre as usize])),
        }
    }

    /// The entries of every column of `rows` with every column of `fixed`
    /// (row-major, shape rows x fixed), for the [`GramTable`]: the rows'
    /// columns computed on the two threads and dropped after use, the
    /// fixed ones kept.
    pub(super) fn gram_rows(
        &self,
        space: &DeformationSpace,
        rows: &[Column],
        fixed: &[Column],
    ) -> Vec<f64> {
        let fixed_data = self.columns(space, fixed);
        in_halves(rows, |&r| {
            let data = self.column_data(space, r);
            fixed
                .iter()
                .zip(&fixed_data)
                .map(|(&f, fd)| match r.cmp(&f) {
                    std::cmp::Ordering::Less => dot_in_lanes(&fd.phi, &data.k_phi),
                    _ => dot_in_lanes(&data.phi, &fd.k_phi),
                })
                .collect::<Vec<f64>>()
        })
        .into_iter()
        .flatten()
        .collect()
    }

    /// Per vertex (shape n): farther than `LIP_MARGIN` mouth widths from
    /// every lip landmark vertex on the reference.
    pub fn away_from_lips(&self) -> &[bool] {
        &self.away_from_lips
    }

    /// Computes (and keeps) the columns of `vertices`, the affine ones and
    /// their Gram entries.
    pub fn prepare(&self, space: &DeformationSpace, vertices: &[u32]) {
        let mut columns: Vec<Column> = (0..4)
            .map(Column::Affine)
            .chain(vertices.iter().map(|&v| Column::Kernel(v)))
            .collect();
        columns.sort_unstable();
        columns.dedup();
        self.gram(space, &columns);
    }

    /// The columns' data, those not kept yet computed on the two threads
    /// (each column depends on its vertex alone) and kept.
    fn columns(&self, space: &DeformationSpace, columns: &[Column]) -> Vec<Arc<ColumnData>> {
        let kept = self.columns.read().unwrap_or_else(|e| e.into_inner());
        let found: Vec<Option<Arc<ColumnData>>> =
            columns.iter().map(|c| kept.get(c).cloned()).collect();
        drop(kept);
        let missing: Vec<Column> = columns
            .iter()
            .zip(&found)
            .filter(|(_, f)| f.is_none())
            .map(|(c, _)| *c)
            .collect();
        let computed: Vec<(Column, Arc<ColumnData>)> =
            in_halves(&missing, |&c| (c, Arc::new(self.column_data(space, c))));
        let computed: HashMap<Column, Arc<ColumnData>> = computed.into_iter().collect();
        if !computed.is_empty() {
            self.columns
                .write()
                .unwrap_or_else(|e| e.into_inner())
                .extend(computed.iter().map(|(c, d)| (*c, d.clone())));
        }
        columns
            .iter()
            .zip(found)
            .map(|(c, f)| f.unwrap_or_else(|| computed[c].clone()))
            .collect()
    }

    fn column_data(&self, space: &DeformationSpace, c: Column) -> ColumnData {
        let phi: Vec<f64> = match c {
            Column::Affine(0) => vec![1.0; self.scaled.len()],
            Column::Affine(a) => self.scaled.iter().map(|p| p[a as usize - 1]).collect(),
            Column::Kernel(v) => {
                let centre = self.scaled[v as usize];
                self.scaled
                    .iter()
                    .map(|p| kernel(p.distance_squared(centre)))
                    .collect()
            }
        };
        let k_phi = apply_stiffness(space, &phi);
        ColumnData { phi, k_phi }
    }

    /// The Gram matrix `G_ab = phi_a^T K phi_b` of `columns` (m x m;
    /// sorted, distinct). An entry neither the table nor this basis holds
    /// yet is computed as `phi_a . K phi_b` with `a` the later of the two,
    /// on the two threads, and kept; only the columns of such entries are
    /// computed.
    fn gram(&self, space: &DeformationSpace, columns: &[Column]) -> Mat<f64> {
        debug_assert!(columns.windows(2).all(|w| w[0] < w[1]));
        let m = columns.len();
        let mut g = Mat::<f64>::zeros(m, m);
        let mut missing = Vec::new();
        {
            let kept = self.gram.read().unwrap_or_else(|e| e.into_inner());
            for a in 0..m {
                for b in 0..=a {
                    let (x, y) = (columns[b], columns[a]);
                    let found = self
                        .table
                        .as_ref()
                        .and_then(|t| t.get(x, y))
                        .or_else(|| kept.get(&(x, y)).copied());
                    match found {
                        Some(v) => {
                            g[(a, b)] = v;
                            g[(b, a)] = v;
                        }
                        None => missing.push((a, b)),
                    }
                }
            }
        }
        if missing.is_empty() {
            return g;
        }
        let mut needed: Vec<usize> = missing.iter().flat_map(|&(a, b)| [a, b]).collect();
        needed.sort_unstable();
        needed.dedup();
        let needed_columns: Vec<Column> = needed.iter().map(|&k| columns[k]).collect();
        let data: HashMap<Column, Arc<ColumnData>> = needed_columns
            .iter()
            .copied()
            .zip(self.columns(space, &needed_columns))
            .collect();
        let computed = in_halves(&missing, |&(a, b)| {
            dot_in_lanes(&data[&columns[a]].phi, &data[&columns[b]].k_phi)
        });
        let mut kept = self.gram.write().unwrap_or_else(|e| e.into_inner());
        for (&(a, b), v) in missing.iter().zip(computed) {
            // Another fit may have kept it meanwhile: the kept value wins.
            let v = *kept.entry((columns[b], columns[a])).or_insert(v);
            g[(a, b)] = v;
            g[(b, a)] = v;
        }
        g
    }
}

/// `[f(x) for x in items]`, the two halves on two threads (or in turn
/// inside [`crate::util::on_one_thread`]); each result depends on its item
/// alone, so the result does not depend on the scheduling.
fn in_halves<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    if items.len() < 2 {
        return items.iter().map(f).collect();
    }
    let (a, b) = items.split_at(items.len() / 2);
    crate::util::map_parts(vec![a, b], |part| part.iter().map(&f).collect::<Vec<R>>())
        .into_iter()
        .flatten()
        .collect()
}

/// `sum_i a_i b_i` over four independent lanes (the order of the sums is
/// fixed, so the result does not depend on the machine: compiled for AVX2
/// where the CPU has it, one register per four lanes, no FMA, the same
/// bits).
fn dot_in_lanes(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { dot_in_lanes_avx2(a, b) };
    }
    dot_in_lanes_baseline(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dot_in_lanes_avx2(a: &[f64], b: &[f64]) -> f64 {
    dot_in_lanes_baseline(a, b)
}

#[inline(always)]
fn dot_in_lanes_baseline(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// `K x` for `K = 2L + mu e_a e_a^T` of Eq. 8 (x shape n, one coordinate).
fn apply_stiffness(space: &DeformationSpace, x: &[f64]) -> Vec<f64> {
    let mut y = space.edge_weights().apply_laplacian(x);
    for v in &mut y {
        *v *= 2.0;
    }
    let anchor = space.precomputation().anchor;
    y[anchor] += space.precomputation().anchor_weight * x[anchor];
    y
}

/// The fitted field of one P'-step: the columns of `Phi` and `B` (m x 2,
/// the camera's x and y, cm).
struct Field {
    columns: Vec<Column>,
    coefficients: Mat<f64>,
    /// The camera's x and y axes in the world frame, per cm of the field.
    axes: [DVec3; 2],
}

impl Field {
    /// `w_a = ex B_a,x + ey B_a,y` (cm) of column `a`.
    fn weight(&self, a: usize) -> DVec3 {
        self.axes[0] * self.coefficients[(a, 0)] + self.axes[1] * self.coefficients[(a, 1)]
    }
}

/// Solves the normal equations above for `base` (shape n, cm): `B` with the
/// columns it multiplies.
fn solve_field(
    space: &DeformationSpace,
    basis: &SpaceCorrectionBasis,
    base: &[DVec3],
    lm: &LandmarkTerm,
) -> Field {
    let mut centres: Vec<u32> = lm.vertices.to_vec();
    centres.sort_unstable();
    centres.dedup();
    let columns: Vec<Column> = (0..4)
        .map(Column::Affine)
        .chain(centres.iter().map(|&v| Column::Kernel(v)))
        .collect();
    let mut g = basis.gram(space, &columns);
    let m = columns.len();
    let [m0, m1] = lm.camera.linear();
    let s = lm.camera.scale;
    let mut rhs = Mat::<f64>::zeros(m, 2);
    let mut row = vec![0.0; m];
    let mut scaled_row = vec![0.0; m];
    for (k, &v) in lm.vertices.iter().enumerate() {
        let p = base[v as usize];
        let r = lm.targets_up[k] - lm.camera.translation_up - DVec2::new(m0.dot(p), m1.dot(p));
        for (a, &c) in columns.iter().enumerate() {
            row[a] = basis.column_value(c, v as usize);
        }
        for a in 0..m {
            let fa = lm.weight * s * row[a];
            rhs[(a, 0)] += fa * r.x;
            rhs[(a, 1)] += fa * r.y;
            scaled_row[a] = fa * s;
        }
        // `G_ab += (fa s) phi_b(x_v)`, column by column over G's storage.
        for (b, &rb) in row.iter().enumerate() {
            let column = g
                .col_mut(b)
                .try_as_col_major_mut()
                .expect("a Mat's columns are contiguous")
                .as_slice_mut();
            for (gab, fs) in column.iter_mut().zip(&scaled_row) {
                *gab += fs * rb;
            }
        }
    }
    match g.llt(Side::Lower) {
        Ok(llt) => llt.solve_in_place(rhs.as_mut()),
        Err(_) => g.partial_piv_lu().solve_in_place(rhs.as_mut()),
    }
    Field {
        columns,
        coefficients: rhs,
        axes: [m0 / s, m1 / s],
    }
}

/// The field at every vertex: `base + Phi B` (cm; the field applied at
/// once) and its Jacobian `J_i = sum_a w_a grad phi_a(x_i)^T / W`
/// (dimensionless; `x` the scaled reference positions, shape n). The map
/// `x -> x + t D(x)` folds space over itself where `det(I + t J_i) <= 0`.
fn apply_field(
    field: &Field,
    basis: &SpaceCorrectionBasis,
    base: &[DVec3],
    face_width: f64,
) -> (Vec<DVec3>, Vec<glam::DMat3>) {
    let mut affine = [DVec3::ZERO; 4];
    let mut kernels: Vec<(DVec3, DVec3)> = Vec::new();
    for (a, c) in field.columns.iter().enumerate() {
        match *c {
            Column::Affine(axis) => affine[axis as usize] = field.weight(a),
            Column::Kernel(v) => kernels.push((basis.scaled[v as usize], field.weight(a))),
        }
    }
    let kernels = KernelSum::new(kernels);
    let affine_jacobian = glam::DMat3::from_cols(affine[1], affine[2], affine[3]) / face_width;
    let inputs: Vec<(DVec3, DVec3)> = basis
        .scaled
        .iter()
        .copied()
        .zip(base.iter().copied())
        .collect();
    let out = in_halves(&inputs, |&(x, b)| {
        let (u, j) = kernels.value_and_jacobian(x);
        let linear = affine[0] + affine[1] * x.x + affine[2] * x.y + affine[3] * x.z;
        (b + linear + u, affine_jacobian + j / face_width)
    });
    out.into_iter().unzip()
}

/// How far from the lip landmark vertices the field is checked for folds
/// (mouth widths).
const LIP_MARGIN: f64 = 0.25;

/// `min_i det(I + t J_i)` over the vertices away from the lips.
fn min_determinant(basis: &SpaceCorrectionBasis, jacobians: &[glam::DMat3], t: f64) -> f64 {
    jacobians
        .iter()
        .zip(&basis.away_from_lips)
        .filter(|(_, away)| **away)
        .map(|(j, _)| (glam::DMat3::IDENTITY + *j * t).determinant())
        .fold(f64::INFINITY, f64::min)
}

fn frobenius(m: &glam::DMat3) -> f64 {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

/// Moves the kernel centres (the landmark vertices) by `displacement_cm`
/// (one per centre, in the order of `field`'s kernel columns) as a flow of
/// `steps` smooth fields: each step interpolates an equal share of what is
/// left with the 3D biharmonic spline (`|x - c|`, its tip rounded as the
/// field's, plus affine terms, side
/// conditions `sum b = 0`, `sum b c = 0`) on the *current* positions, and
/// moves every vertex along it. A composition of small smooth maps is
/// one-to-one, so the skin ahead of a dragged landmark is pushed along
/// instead of folded under it; the centres end exactly at their targets.
/// The flow moves the mesh where it is, `positions_cm` (shape n; in face
/// widths inside): one-to-one on those positions, it keeps that mesh's
/// sheets apart (the eyelid's, the nostril's), where the same flow of the
/// reference's positions added to them did not (docs/fitting.md, "Drags").
/// Returns `positions_cm` plus the flow's displacement.
fn flow_to_targets(
    positions_cm: &[DVec3],
    centres: &[u32],
    displacement_cm: &[DVec3],
    face_width: f64,
    steps: usize,
) -> Vec<DVec3> {
    let k = centres.len();
    let x_start: Vec<DVec3> = positions_cm.iter().map(|p| *p / face_width).collect();
    let mut x = x_start.clone();
    let start: Vec<DVec3> = centres.iter().map(|&v| x[v as usize]).collect();
    let goal: Vec<DVec3> = start
        .iter()
        .zip(displacement_cm)
        .map(|(p, d)| *p + *d / face_width)
        .collect();
    for step in 0..steps {
        let c: Vec<DVec3> = centres.iter().map(|&v| x[v as usize]).collect();
        let share = 1.0 / (steps - step) as f64;
        // [A P; P^T 0] [b; a] = [delta; 0], A_jk = phi(c_j - c_k), P = [1 c].
        let n = k + 4;
        let mut system = Mat::<f64>::zeros(n, n);
        let mut rhs = Mat::<f64>::zeros(n, 3);
        for j in 0..k {
            for l in 0..k {
                system[(j, l)] = kernel(c[j].distance_squared(c[l]));
            }
            let row = [1.0, c[j].x, c[j].y, c[j].z];
            for (a, &r) in row.iter().enumerate() {
                system[(j, k + a)] = r;
                system[(k + a, j)] = r;
            }
            let delta = (goal[j] - c[j]) * share;
            for d in 0..3 {
                rhs[(j, d)] = delta[d];
            }
        }
        system.partial_piv_lu().solve_in_place(rhs.as_mut());
        let b: Vec<DVec3> = (0..n)
            .map(|j| DVec3::new(rhs[(j, 0)], rhs[(j, 1)], rhs[(j, 2)]))
            .collect();
        let kernels = KernelSum::new(c.iter().copied().zip(b[..k].iter().copied()));
        let spline = |xi: &DVec3| {
            b[k] + b[k + 1] * xi.x + b[k + 2] * xi.y + b[k + 3] * xi.z + kernels.value(*xi)
        };
        let velocity = in_halves(&x, spline);
        for (xi, v) in x.iter_mut().zip(&velocity) {
            *xi += *v;
        }
    }
    positions_cm
        .iter()
        .zip(x.iter().zip(&x_start))
        .map(|(p, (x1, x0))| *p + (*x1 - *x0) * face_width)
        .collect()
}

/// The smallest `det(I + J)` the correction may reach when applied at once
/// (a tenth of the reference volume kept everywhere); below it, the rest of
/// the correction is integrated as a flow.
pub const MIN_FIELD_DETERMINANT: f64 = 0.2;

/// Flow steps per unit of the field's largest Jacobian norm (Frobenius):
/// each step's own Jacobian stays near 1/6 of it (docs/fitting.md, "Drags":
/// the choice measured against 2 and 20).
const FLOW_STEPS_PER_JACOBIAN: f64 = 6.0;

/// The P'-step over space deformations: `P' = P_w + D` for the face of the
/// weights `base` (`P_w`, shape n, cm, camera world frame).
///
/// Where the minimiser's field `D` would fold space
/// (`det(I + J) < MIN_FIELD_DETERMINANT` at some vertex, as when a landmark
/// is dragged far), the largest fraction `t` of it that does not is applied
/// at once, and the landmark vertices are carried the rest of the way to
/// the same targets by a flow (`flow_to_targets`): the result stays
/// one-to-one and the landmarks are met as before.
pub fn p_step_space(
    space: &DeformationSpace,
    basis: &SpaceCorrectionBasis,
    base: &[DVec3],
    lm: &LandmarkTerm,
) -> Vec<DVec3> {
    let min_det = MIN_FIELD_DETERMINANT;
    let field = solve_field(space, basis, base, lm);
    let (one_shot, jacobians) = apply_field(&field, basis, base, space.face_width());
    let det = min_determinant(basis, &jacobians, 1.0);
    if det >= min_det {
        return one_shot;
    }
    let t = [0.75, 0.5, 0.25]
        .into_iter()
        .find(|&t| min_determinant(basis, &jacobians, t) >= min_det)
        .unwrap_or(0.0);
    let partial: Vec<DVec3> = base
        .iter()
        .zip(&one_shot)
        .map(|(b, o)| *b + (*o - *b) * t)
        .collect();
    let centres: Vec<u32> = field
        .columns
        .iter()
        .filter_map(|c| match *c {
            Column::Kernel(v) => Some(v),
            Column::Affine(_) => None,
        })
        .collect();
    let displacement: Vec<DVec3> = centres
        .iter()
        .map(|&v| one_shot[v as usize] - partial[v as usize])
        .collect();
    let steepest = jacobians.iter().map(frobenius).fold(0.0, f64::max);
    let steps = ((FLOW_STEPS_PER_JACOBIAN * (1.0 - t) * steepest).ceil() as usize).clamp(2, 32);
    flow_to_targets(&partial, &centres, &displacement, space.face_width(), steps)
}
