//! The Gauss-Newton Hessian of `E_def` (Eq. 9) in the weights
//! `theta = (w_R, w_S)` (2m x 2m), from the basis fields alone: the w-step's
//! fixed model Hessian is this at `w = 0`, computed when the space is built
//! ([`hessian_at_zero`]) and stored in the cache.

use faer::{Accum, Mat, MatRef};
use glam::DMat3;

use super::blend::{Blend, Weights, blend, sym_from6};
use crate::geometry::rotation::{right_jacobian, skew};

/// `<a, b>`, the Frobenius inner product.
pub(crate) fn frob(a: DMat3, b: DMat3) -> f64 {
    a.x_axis.dot(b.x_axis) + a.y_axis.dot(b.y_axis) + a.z_axis.dot(b.z_axis)
}

/// The six symmetric basis matrices matching `sym_from6`.
pub(crate) fn sym_basis() -> [DMat3; 6] {
    let mut out = [DMat3::ZERO; 6];
    for (k, o) in out.iter_mut().enumerate() {
        let mut s = [0.0; 6];
        s[k] = 1.0;
        *o = sym_from6(s);
    }
    out
}

/// `dT_i / dp_k` for the nine local parameters `p = (d phi (3), d s (6))`.
#[allow(clippy::needless_range_loop)]
pub(crate) fn local_basis(blend: &Blend, i: usize, sym: &[DMat3; 6]) -> [DMat3; 9] {
    let r = blend.rotations[i];
    let s = blend.stretches[i];
    let jr = right_jacobian(blend.rotation_vectors[i]);
    let mut e = [DMat3::ZERO; 9];
    for k in 0..3 {
        e[k] = r * skew(jr.col(k)) * s;
    }
    for k in 0..6 {
        e[3 + k] = r * sym[k];
    }
    e
}

/// Gauss-Newton Hessian of `E_def` (= its exact Hessian in `T`, pulled back
/// through the linearised blend) at `blend` (2m x 2m), from the basis fields
/// (`log_rotations` 3n x m, `stretches` 6n x m, as in the space) and the
/// reference's edge moments `A_i` (shape n, cm^2).
pub fn gauss_newton_hessian(
    log_rotations: MatRef<f64>,
    stretches: MatRef<f64>,
    edge_moments: &[DMat3],
    blend: &Blend,
) -> Mat<f64> {
    let n = edge_moments.len();
    let m = log_rotations.ncols();
    let sym = sym_basis();
    // Y = D B for the per-vertex 9x9 D_i = 2 <E_k A_i, E_l>.
    let mut y_rr = Mat::<f64>::zeros(3 * n, m);
    let mut y_rs = Mat::<f64>::zeros(3 * n, m);
    let mut y_ss = Mat::<f64>::zeros(6 * n, m);
    let wr = log_rotations;
    let ws = stretches;
    for i in 0..n {
        let e = local_basis(blend, i, &sym);
        let a = edge_moments[i];
        let mut d = [[0.0f64; 9]; 9];
        for k in 0..9 {
            let ea = e[k] * a;
            for l in k..9 {
                let v = 2.0 * frob(ea, e[l]);
                d[k][l] = v;
                d[l][k] = v;
            }
        }
        for c in 0..m {
            let wr_i = [wr[(3 * i, c)], wr[(3 * i + 1, c)], wr[(3 * i + 2, c)]];
            let mut ws_i = [0.0; 6];
            for k in 0..6 {
                ws_i[k] = ws[(6 * i + k, c)];
            }
            for k in 0..3 {
                y_rr[(3 * i + k, c)] = (0..3).map(|q| d[k][q] * wr_i[q]).sum();
                y_rs[(3 * i + k, c)] = (0..6).map(|q| d[k][3 + q] * ws_i[q]).sum();
            }
            for k in 0..6 {
                y_ss[(6 * i + k, c)] = (0..6).map(|q| d[3 + k][3 + q] * ws_i[q]).sum();
            }
        }
    }
    let par = faer::get_global_parallelism();
    let mut h = Mat::<f64>::zeros(2 * m, 2 * m);
    faer::linalg::matmul::matmul(
        h.as_mut().submatrix_mut(0, 0, m, m),
        Accum::Replace,
        wr.transpose(),
        &y_rr,
        1.0,
        par,
    );
    faer::linalg::matmul::matmul(
        h.as_mut().submatrix_mut(0, m, m, m),
        Accum::Replace,
        wr.transpose(),
        &y_rs,
        1.0,
        par,
    );
    faer::linalg::matmul::matmul(
        h.as_mut().submatrix_mut(m, m, m, m),
        Accum::Replace,
        ws.transpose(),
        &y_ss,
        1.0,
        par,
    );
    for r in 0..m {
        for c in 0..m {
            h[(m + c, r)] = h[(r, m + c)];
        }
    }
    h
}

/// The Gauss-Newton Hessian at `w = 0` (2m x 2m): fixed for the space, so it
/// is computed once when the space is built and stored in the cache.
pub fn hessian_at_zero(
    log_rotations: MatRef<f64>,
    stretches: MatRef<f64>,
    edge_moments: &[DMat3],
) -> Mat<f64> {
    let b = blend(
        log_rotations,
        stretches,
        &Weights::zeros(log_rotations.ncols()),
    );
    gauss_newton_hessian(log_rotations, stretches, edge_moments, &b)
}
