//! Eigen-decomposition of a symmetric 3x3 matrix (cyclic Jacobi), used by
//! the polar decomposition, the camera's rotation fit and the parts' frames.

use glam::{DMat3, DVec3};

/// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations.
/// Returns eigenvalues sorted in descending order and the matching unit
/// eigenvectors as the columns of a proper rotation matrix.
#[allow(clippy::needless_range_loop)] // index form mirrors the textbook Jacobi update
pub fn symmetric_eigen(a: DMat3) -> (DVec3, DMat3) {
    let mut m = a.to_cols_array_2d(); // m[col][row]; symmetric so m[i][j] = a_ij
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..32 {
        let off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
        let scale = m[0][0] * m[0][0] + m[1][1] * m[1][1] + m[2][2] * m[2][2] + off;
        if off <= 1e-30 * scale || off == 0.0 {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            let apq = m[p][q];
            if apq == 0.0 {
                continue;
            }
            let theta = (m[q][q] - m[p][p]) / (2.0 * apq);
            let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
            let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let mkp = m[k][p];
                let mkq = m[k][q];
                m[k][p] = c * mkp - s * mkq;
                m[k][q] = s * mkp + c * mkq;
            }
            for k in 0..3 {
                let mpk = m[p][k];
                let mqk = m[q][k];
                m[p][k] = c * mpk - s * mqk;
                m[q][k] = s * mpk + c * mqk;
            }
            for row in &mut v {
                let vp = row[p];
                let vq = row[q];
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    // v[row][col]: column `col` is an eigenvector.
    let mut pairs: Vec<(f64, DVec3)> = (0..3)
        .map(|c| (m[c][c], DVec3::new(v[0][c], v[1][c], v[2][c])))
        .collect();
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut vecs = DMat3::from_cols(pairs[0].1, pairs[1].1, pairs[2].1);
    if vecs.determinant() < 0.0 {
        vecs.z_axis = -vecs.z_axis;
    }
    (DVec3::new(pairs[0].0, pairs[1].0, pairs[2].0), vecs)
}
