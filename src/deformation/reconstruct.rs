//! Model reconstruction from weights (Sec. 3.3.1, Eq. 7 and 8), split as in
//! libigl into a precomputation (the sparse matrix, factored once) and the
//! repeated solve.

use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, MatMut, Side};
use glam::{DMat3, DVec3};

use super::cholesky_factor::CholeskyFactor;
use super::cotangent_weights::EdgeWeights;

pub use super::cholesky_factor::SolveError;

/// Assembles an `n x n` symmetric positive definite matrix from its lower
/// triangle's `triplets` (duplicates summed) and factors it (symbolic, then
/// numeric Cholesky).
pub fn factor_spd(
    n: usize,
    triplets: &[Triplet<usize, usize, f64>],
) -> Result<Llt<usize, f64>, SolveError> {
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, triplets)
        .map_err(|e| SolveError::Build(format!("{e:?}")))?;
    let symbolic = SymbolicLlt::try_new(a.symbolic(), Side::Lower)
        .map_err(|e| SolveError::Build(format!("{e:?}")))?;
    Llt::try_new_with_symbolic(symbolic, a.as_ref(), Side::Lower)
        .map_err(|e| SolveError::NotPositiveDefinite(format!("{e:?}")))
}

/// The factored matrix `K = 2 L + mu e_a e_a^T` of Eq. 8, where
/// `(L x)_i = sum_j c_ij (x_i - x_j)` is the cotangent Laplacian of the
/// reference (shape n x n, the same for x, y and z) and the anchor term pins
/// vertex `a` (the constraint that makes the solution unique: Eq. 8 alone
/// determines the mesh only up to a translation). Because `1^T b = 0` for
/// every right-hand side of Eq. 8, the anchor changes only the translation of
/// the solution, never its shape, whatever `mu`.
pub struct ReconstructionPrecomputation {
    pub vertex_count: usize,
    /// The anchored vertex `a`.
    pub anchor: usize,
    /// `mu`, the mean diagonal of `2 L` (units of `c`).
    pub anchor_weight: f64,
    factor: CholeskyFactor,
}

impl ReconstructionPrecomputation {
    /// Assembles and factors `K` (symbolic, then numeric Cholesky).
    pub fn new(vertex_count: usize, w: &EdgeWeights, anchor: usize) -> Result<Self, SolveError> {
        let (triplets, anchor_weight) = stiffness_triplets(vertex_count, w, anchor);
        let factor = CholeskyFactor::factor(vertex_count, &triplets)?;
        Ok(Self {
            vertex_count,
            anchor,
            anchor_weight,
            factor,
        })
    }

    /// The same precomputation with `K`'s factor given (as a cache keeps
    /// it) instead of computed; `Err` if it is of another order.
    pub fn with_factor(
        vertex_count: usize,
        w: &EdgeWeights,
        anchor: usize,
        factor: CholeskyFactor,
    ) -> Result<Self, SolveError> {
        if factor.order() != vertex_count {
            return Err(SolveError::Build(format!(
                "a factor of order {} for {vertex_count} vertices",
                factor.order()
            )));
        }
        let anchor_weight = anchor_weight(&laplacian_diagonal(vertex_count, w));
        Ok(Self {
            vertex_count,
            anchor,
            anchor_weight,
            factor,
        })
    }

    /// `K`'s Cholesky factor.
    pub fn factor(&self) -> &CholeskyFactor {
        &self.factor
    }

    /// Solves `K X = B` in place; `rhs` is `(n x k)`.
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        self.factor.solve_in_place(rhs);
    }
}

/// The diagonal of `2 L` (shape n).
fn laplacian_diagonal(vertex_count: usize, w: &EdgeWeights) -> Vec<f64> {
    let mut diag = vec![0.0; vertex_count];
    for (&[i, j], &c) in w.edges.iter().zip(&w.weights) {
        diag[i as usize] += 2.0 * c;
        diag[j as usize] += 2.0 * c;
    }
    diag
}

/// `mu`, the mean of `2 L`'s diagonal `diag`.
fn anchor_weight(diag: &[f64]) -> f64 {
    diag.iter().sum::<f64>() / diag.len().max(1) as f64
}

/// The lower triangle of `K = 2 L + mu e_a e_a^T` as triplets, and `mu`.
fn stiffness_triplets(
    vertex_count: usize,
    w: &EdgeWeights,
    anchor: usize,
) -> (Vec<Triplet<usize, usize, f64>>, f64) {
    let mut diag = laplacian_diagonal(vertex_count, w);
    let mut triplets = Vec::with_capacity(w.edges.len() + vertex_count);
    for (&[i, j], &c) in w.edges.iter().zip(&w.weights) {
        // Lower triangle only: row > col.
        let (r, col) = (i.max(j) as usize, i.min(j) as usize);
        triplets.push(Triplet::new(r, col, -2.0 * c));
    }
    let anchor_weight = anchor_weight(&diag);
    diag[anchor] += anchor_weight;
    for (v, d) in diag.iter().enumerate() {
        triplets.push(Triplet::new(v, v, *d));
    }
    (triplets, anchor_weight)
}

/// Right-hand side of Eq. 8: `b_i = sum_{j in N_i} c_ij (T_i + T_j) e_ij`
/// (shape n x 3, model units), `e_ij = p_i - p_j` on the reference.
pub fn deformation_rhs(reference: &[DVec3], w: &EdgeWeights, gradients: &[DMat3]) -> Mat<f64> {
    let n = reference.len();
    let mut b = vec![DVec3::ZERO; n];
    for (&[i, j], &c) in w.edges.iter().zip(&w.weights) {
        let (i, j) = (i as usize, j as usize);
        let e = reference[i] - reference[j];
        let v = (gradients[i] + gradients[j]) * e * c;
        b[i] += v;
        b[j] -= v;
    }
    Mat::from_fn(n, 3, |i, k| b[i][k])
}

/// Adds the anchor term `mu * anchor_position` to row `a` of `rhs`.
pub fn add_anchor(pre: &ReconstructionPrecomputation, rhs: &mut Mat<f64>, anchor_position: DVec3) {
    for k in 0..3 {
        rhs[(pre.anchor, k)] += pre.anchor_weight * anchor_position[k];
    }
}

/// Solves Eq. 8 for the vertex positions given per-vertex gradients `T_i`
/// (shape n); vertex `a` lands on `anchor_position` (model units).
pub fn reconstruct_from_gradients(
    pre: &ReconstructionPrecomputation,
    reference: &[DVec3],
    w: &EdgeWeights,
    gradients: &[DMat3],
    anchor_position: DVec3,
) -> Vec<DVec3> {
    let mut rhs = deformation_rhs(reference, w, gradients);
    add_anchor(pre, &mut rhs, anchor_position);
    pre.solve_in_place(rhs.as_mut());
    mat_to_points(&rhs)
}

/// Rows of an `(n x 3)` matrix as points.
pub fn mat_to_points(m: &Mat<f64>) -> Vec<DVec3> {
    (0..m.nrows())
        .map(|i| DVec3::new(m[(i, 0)], m[(i, 1)], m[(i, 2)]))
        .collect()
}
