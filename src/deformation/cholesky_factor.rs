//! The sparse Cholesky factor of Eq. 8's matrix `K` as plain arrays, so
//! that the space's cache can keep it: a loaded space then solves Eq. 8
//! without factoring `K` (the fill-reducing ordering and the numeric
//! factorisation were a ninth of a `fit --example` process's instructions).
//!
//! `P K P^T = L L^T` with `L` lower triangular (shape n x n, stored by
//! columns, each column's diagonal entry first and its other rows
//! ascending) and the permutation `P` given as `perm` (row `i` of `P K P^T`
//! is row `perm[i]` of `K`). The factor comes from faer's simplicial
//! Cholesky with its approximate-minimum-degree ordering; the solves are
//! written here, all right-hand sides of a row together.

use faer::MatMut;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholeskyRaw, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Par, Side};

use super::shared_array::SharedArray;

/// Errors of the sparse factorisation.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    #[error("building the sparse system failed: {0}")]
    Build(String),
    #[error("the sparse system is not positive definite: {0}")]
    NotPositiveDefinite(String),
}

/// `L` and `P` of `P K P^T = L L^T` (see the module's documentation).
pub struct CholeskyFactor {
    perm: Vec<u32>,
    /// Shape n + 1: column j's entries are `col_ptr[j]..col_ptr[j + 1]`.
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    values: SharedArray<f64>,
}

impl CholeskyFactor {
    /// Assembles the symmetric positive definite `n x n` matrix from its
    /// lower triangle's `triplets` (duplicates summed) and factors it.
    pub fn factor(n: usize, triplets: &[Triplet<usize, usize, f64>]) -> Result<Self, SolveError> {
        let build = |e: String| SolveError::Build(e);
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, triplets)
            .map_err(|e| build(format!("{e:?}")))?;
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
                ..Default::default()
            },
        )
        .map_err(|e| build(format!("{e:?}")))?;
        let mut values = vec![0.0f64; symbolic.len_val()];
        let par = Par::Seq;
        symbolic
            .factorize_numeric_llt::<f64>(
                &mut values,
                a.as_ref(),
                Side::Lower,
                Default::default(),
                par,
                MemStack::new(&mut MemBuffer::new(
                    symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
                )),
                Default::default(),
            )
            .map_err(|e| SolveError::NotPositiveDefinite(format!("{e:?}")))?;
        let SymbolicCholeskyRaw::Simplicial(l) = symbolic.raw() else {
            return Err(build("not a simplicial factor".into()));
        };
        let to_u32 = |v: &[usize]| v.iter().map(|&x| x as u32).collect::<Vec<u32>>();
        let perm = match symbolic.perm() {
            Some(p) => p.arrays().0.iter().map(|&i| i as u32).collect(),
            None => (0..n as u32).collect(),
        };
        Self::from_parts(
            perm,
            to_u32(l.col_ptr()),
            to_u32(l.row_idx()),
            SharedArray::Owned(values),
        )
        .map_err(build)
    }

    /// A factor from its arrays (as [`Self::parts`] gives them), or why
    /// they are not one: `perm` a permutation of `0..n`, `col_ptr`
    /// non-decreasing from 0 to `row_idx.len() == values.len()`, each
    /// column's first row its own and the others ascending below it, the
    /// diagonal positive. A factor that passes solves without panicking.
    pub fn from_parts(
        perm: Vec<u32>,
        col_ptr: Vec<u32>,
        row_idx: Vec<u32>,
        values: SharedArray<f64>,
    ) -> Result<Self, String> {
        let n = perm.len();
        let mut seen = vec![false; n];
        for &p in &perm {
            match seen.get_mut(p as usize) {
                Some(s) if !*s => *s = true,
                _ => return Err("the factor's permutation is not one".into()),
            }
        }
        if col_ptr.len() != n + 1
            || col_ptr[0] != 0
            || col_ptr[n] as usize != row_idx.len()
            || row_idx.len() != values.len()
        {
            return Err("the factor's column pointers do not match its entries".into());
        }
        for j in 0..n {
            let (start, end) = (col_ptr[j] as usize, col_ptr[j + 1] as usize);
            if start >= end || end > row_idx.len() {
                return Err("a column of the factor is empty or out of range".into());
            }
            let rows = &row_idx[start..end];
            let positive = values[start].is_finite() && values[start] > 0.0;
            if rows[0] as usize != j || !positive {
                return Err("a column of the factor has no positive diagonal".into());
            }
            if rows.windows(2).any(|w| w[0] >= w[1]) || rows[rows.len() - 1] as usize >= n {
                return Err("a column of the factor has rows out of order".into());
            }
        }
        Ok(Self {
            perm,
            col_ptr,
            row_idx,
            values,
        })
    }

    /// The arrays: `perm`, `col_ptr`, `row_idx`, `values`.
    pub fn parts(&self) -> (&[u32], &[u32], &[u32], &[f64]) {
        (&self.perm, &self.col_ptr, &self.row_idx, &self.values)
    }

    /// The order n.
    pub fn order(&self) -> usize {
        self.perm.len()
    }

    /// Solves `K X = B` in place (`rhs` shape n x k): `y = P b`, then
    /// `L z = y` forward and `L^T x' = z` backward, then `x = P^T x'`; the
    /// columns are done in groups of up to four, each entry of `L` read
    /// once per group and direction.
    pub fn solve_in_place(&self, mut rhs: MatMut<'_, f64>) {
        assert_eq!(rhs.nrows(), self.order(), "right-hand side rows");
        for first in (0..rhs.ncols()).step_by(4) {
            let k = (rhs.ncols() - first).min(4);
            let mut y: Vec<[f64; 4]> = self
                .perm
                .iter()
                .map(|&p| {
                    std::array::from_fn(|c| {
                        if c < k {
                            rhs[(p as usize, first + c)]
                        } else {
                            0.0
                        }
                    })
                })
                .collect();
            self.solve_rows(&mut y);
            for (i, &p) in self.perm.iter().enumerate() {
                for c in 0..k {
                    rhs[(p as usize, first + c)] = y[i][c];
                }
            }
        }
    }

    /// `L L^T z = y` in place, four right-hand sides per row. Runs
    /// compiled for AVX2 where the CPU has it: only AVX2, not FMA, so every
    /// operation rounds as in the baseline build and the results are bit
    /// for bit the same on every machine, a row's four lanes in one
    /// instruction instead of two (Eq. 8's solves in dev 1's fit: 43.5 ->
    /// 33.0 M instructions).
    fn solve_rows(&self, y: &mut [[f64; 4]]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.solve_rows_avx2(y) };
        }
        self.solve_rows_baseline(y)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn solve_rows_avx2(&self, y: &mut [[f64; 4]]) {
        self.solve_rows_baseline(y)
    }

    #[inline(always)]
    fn solve_rows_baseline(&self, y: &mut [[f64; 4]]) {
        let n = self.order();
        let (ptr, rows, l) = (&self.col_ptr, &self.row_idx, &*self.values);
        for j in 0..n {
            let (start, end) = (ptr[j] as usize, ptr[j + 1] as usize);
            let d = l[start];
            let yj = y[j].map(|v| v / d);
            y[j] = yj;
            for p in start + 1..end {
                let (i, lij) = (rows[p] as usize, l[p]);
                for c in 0..4 {
                    y[i][c] -= lij * yj[c];
                }
            }
        }
        for j in (0..n).rev() {
            let (start, end) = (ptr[j] as usize, ptr[j + 1] as usize);
            let mut s = y[j];
            for p in start + 1..end {
                let (i, lij) = (rows[p] as usize, l[p]);
                for c in 0..4 {
                    s[c] -= lij * y[i][c];
                }
            }
            let d = l[start];
            y[j] = s.map(|v| v / d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    /// A path graph's Laplacian plus a diagonal (positive definite), its
    /// lower triangle.
    fn triplets(n: usize) -> Vec<Triplet<usize, usize, f64>> {
        let mut t = Vec::new();
        for i in 0..n {
            t.push(Triplet::new(i, i, 2.5 + (i % 3) as f64));
            if i + 1 < n {
                t.push(Triplet::new(i + 1, i, -1.0));
            }
            if i + 7 < n {
                t.push(Triplet::new(i + 7, i, -0.5));
            }
        }
        t
    }

    /// The solve inverts the matrix it factored, for one to six
    /// right-hand sides (a partial group of four included).
    #[test]
    fn the_solve_inverts_the_factored_matrix() {
        let n = 40;
        let t = triplets(n);
        let factor = CholeskyFactor::factor(n, &t).unwrap();
        let k_times = |x: &Mat<f64>| {
            let mut y = Mat::<f64>::zeros(n, x.ncols());
            for e in &t {
                for c in 0..x.ncols() {
                    y[(e.row, c)] += e.val * x[(e.col, c)];
                    if e.row != e.col {
                        y[(e.col, c)] += e.val * x[(e.row, c)];
                    }
                }
            }
            y
        };
        for k in 1..=6 {
            let b = Mat::<f64>::from_fn(n, k, |i, c| ((i * 7 + c * 3) % 11) as f64 - 5.0);
            let mut x = b.clone();
            factor.solve_in_place(x.as_mut());
            let r = k_times(&x) - &b;
            assert!(
                r.norm_max() < 1e-12,
                "{k} columns: residual {}",
                r.norm_max()
            );
        }
    }

    /// The AVX2 build of the solve gives the baseline build's bits (no
    /// fused operations, the same order), on a factor with fill.
    #[test]
    fn the_avx2_solve_has_the_baseline_bits() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let n = 300;
            let factor = CholeskyFactor::factor(n, &triplets(n)).unwrap();
            let y: Vec<[f64; 4]> = (0..n)
                .map(|i| std::array::from_fn(|c| ((i * 13 + c * 5) % 17) as f64 / 7.0 - 1.1))
                .collect();
            let (mut a, mut b) = (y.clone(), y);
            factor.solve_rows_baseline(&mut a);
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { factor.solve_rows_avx2(&mut b) };
            let bits = |v: &[[f64; 4]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b));
        }
    }

    /// Arrays that are not a factor are refused, not trusted.
    #[test]
    fn broken_arrays_are_refused() {
        let factor = CholeskyFactor::factor(10, &triplets(10)).unwrap();
        let (perm, ptr, rows, values) = factor.parts();
        let parts = || (perm.to_vec(), ptr.to_vec(), rows.to_vec(), values.to_vec());
        let try_parts = |(p, c, r, v): (Vec<u32>, Vec<u32>, Vec<u32>, Vec<f64>)| {
            CholeskyFactor::from_parts(p, c, r, SharedArray::Owned(v)).is_ok()
        };
        assert!(try_parts(parts()));
        let mut bad = parts();
        bad.0[0] = bad.0[1];
        assert!(!try_parts(bad), "a repeated index in the permutation");
        let mut bad = parts();
        bad.1[3] += 1;
        bad.1[4] = bad.1[3] - 1;
        assert!(!try_parts(bad), "column pointers going back");
        let mut bad = parts();
        let last = bad.2.len() - 1;
        bad.2[last] = 10;
        assert!(!try_parts(bad), "a row out of range");
        let mut bad = parts();
        bad.3[0] = -1.0;
        assert!(!try_parts(bad), "a negative diagonal");
        let mut bad = parts();
        bad.3.pop();
        assert!(!try_parts(bad), "fewer values than entries");
    }
}
