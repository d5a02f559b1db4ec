//! Least-squares transforms from reference head vertices to fitted ones.

use glam::{DMat3, DVec3};

use crate::geometry::symmetric_eigen::symmetric_eigen;
use crate::mesh::{outer, similarity_transform};

/// `x -> linear x + translation` (cm to cm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    pub linear: DMat3,
    pub translation: DVec3,
}

impl Affine {
    pub const IDENTITY: Affine = Affine {
        linear: DMat3::IDENTITY,
        translation: DVec3::ZERO,
    };

    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.linear * p + self.translation
    }

    /// `(1 - t) self + t other`, entry by entry (linear blend skinning).
    pub fn blend(&self, other: &Affine, t: f64) -> Affine {
        Affine {
            linear: self.linear * (1.0 - t) + other.linear * t,
            translation: self.translation * (1.0 - t) + other.translation * t,
        }
    }
}

/// The similarity `s R x + t` minimising `sum |s R from_i + t - to_i|^2`
/// (Umeyama 1991), `from`/`to` shape k, cm.
pub fn fit_similarity(from: &[DVec3], to: &[DVec3]) -> Affine {
    let (s, r, t) = similarity_transform(from, to, true);
    Affine {
        linear: r * s,
        translation: t,
    }
}

/// A similarity with an extra stretch in the plane of a (nearly planar) ring
/// of points, such as an eye opening's rim: `L = s R E diag(S, sqrt(det S))
/// E^T`, with `E` the ring's principal axes in the reference (the third its
/// normal), `S` the symmetric 2x2 least-squares stretch in the ring's plane
/// left after the similarity (eigenvalues clamped to `[1/3, 3]`), and the
/// depth scaled by the stretch's geometric mean. The ring's centroid maps to
/// the fitted ring's centroid.
pub fn fit_ring_affine(from: &[DVec3], to: &[DVec3]) -> Affine {
    let n = from.len().max(1) as f64;
    let ca = from.iter().copied().sum::<DVec3>() / n;
    let cb = to.iter().copied().sum::<DVec3>() / n;
    let (s, r, _) = similarity_transform(from, to, true);
    let mut cov = DMat3::ZERO;
    for p in from {
        cov += outer(*p - ca, *p - ca);
    }
    let (lambda, axes) = symmetric_eigen(cov);
    // Columns of `axes` sorted by decreasing variance.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| lambda[j].total_cmp(&lambda[i]));
    let e = DMat3::from_cols(
        axes.col(order[0]),
        axes.col(order[1]),
        axes.col(order[0]).cross(axes.col(order[1])),
    );
    // Residual coordinates in the ring's frame.
    let (mut aa, mut ba) = ([[0.0f64; 2]; 2], [[0.0f64; 2]; 2]);
    for (p, q) in from.iter().zip(to) {
        let a = e.transpose() * (*p - ca);
        let b = e.transpose() * (r.transpose() * (*q - cb) / s.max(1e-12));
        for i in 0..2 {
            for j in 0..2 {
                aa[i][j] += a[i] * a[j];
                ba[i][j] += b[i] * a[j];
            }
        }
    }
    let det = aa[0][0] * aa[1][1] - aa[0][1] * aa[1][0];
    let stretch = if det.abs() > 1e-12 {
        let inv = [
            [aa[1][1] / det, -aa[0][1] / det],
            [-aa[1][0] / det, aa[0][0] / det],
        ];
        let m: [[f64; 2]; 2] = std::array::from_fn(|i| {
            std::array::from_fn(|j| ba[i][0] * inv[0][j] + ba[i][1] * inv[1][j])
        });
        let sym = 0.5 * (m[0][1] + m[1][0]);
        let (l, v) = symmetric_eigen(DMat3::from_cols(
            DVec3::new(m[0][0], sym, 0.0),
            DVec3::new(sym, m[1][1], 0.0),
            DVec3::new(0.0, 0.0, 1.0),
        ));
        let l = DVec3::new(
            l.x.clamp(1.0 / 3.0, 3.0),
            l.y.clamp(1.0 / 3.0, 3.0),
            l.z.clamp(1.0 / 3.0, 3.0),
        );
        v * DMat3::from_diagonal(l) * v.transpose()
    } else {
        DMat3::IDENTITY
    };
    let det2 =
        (stretch.x_axis.x * stretch.y_axis.y - stretch.y_axis.x * stretch.x_axis.y).max(1e-6);
    let mut local = stretch;
    local.z_axis = DVec3::new(0.0, 0.0, det2.sqrt());
    local.x_axis.z = 0.0;
    local.y_axis.z = 0.0;
    let linear = r * s * e * local * e.transpose();
    Affine {
        linear,
        translation: cb - linear * ca,
    }
}
