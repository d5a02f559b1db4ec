//! Rotation logarithm and exponential (Eq. 2): `log R = theta [omega]_x`,
//! stored as the rotation vector `theta * omega` (radians). Stable near
//! `theta = 0` (series) and near `theta = pi` (axis from the symmetric part).

use glam::{DMat3, DVec3};

/// `[v]_x`, the cross-product matrix: `[v]_x u = v x u`.
pub fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
}

/// The vector of the antisymmetric part: `vee(M) = (m32 - m23, m13 - m31, m21 - m12) / 2`.
pub fn vee_antisymmetric(m: DMat3) -> DVec3 {
    DVec3::new(
        m.y_axis.z - m.z_axis.y,
        m.z_axis.x - m.x_axis.z,
        m.x_axis.y - m.y_axis.x,
    ) * 0.5
}

/// `exp([phi]_x)` by Rodrigues' formula; `phi` is a rotation vector (radians).
pub fn exp_rotation(phi: DVec3) -> DMat3 {
    let theta2 = phi.length_squared();
    let (a, b) = if theta2 < 1e-8 {
        // sin(t)/t and (1 - cos t)/t^2 by Taylor series.
        (
            1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0,
            0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0,
        )
    } else {
        let theta = theta2.sqrt();
        (theta.sin() / theta, (1.0 - theta.cos()) / theta2)
    };
    let k = skew(phi);
    DMat3::IDENTITY + k * a + k * k * b
}

/// `log R` as a rotation vector with angle in `[0, pi]`.
pub fn log_rotation(r: DMat3) -> DVec3 {
    let trace = r.x_axis.x + r.y_axis.y + r.z_axis.z;
    let cos_theta = ((trace - 1.0) * 0.5).clamp(-1.0, 1.0);
    let w = vee_antisymmetric(r); // = sin(theta) * axis
    let sin_theta = w.length();
    let theta = sin_theta.atan2(cos_theta);
    if theta < 1e-4 {
        // theta / sin(theta) ~ 1 + theta^2 / 6
        return w * (1.0 + theta * theta / 6.0);
    }
    if std::f64::consts::PI - theta > 1e-3 {
        return w * (theta / sin_theta);
    }
    // Near pi: R + R^T = 2 cos(t) I + 2 (1 - cos t) a a^T.
    let b = (r + r.transpose()) * 0.5 - DMat3::IDENTITY * cos_theta;
    let cols = [b.x_axis, b.y_axis, b.z_axis];
    let k = (0..3)
        .max_by(|&i, &j| cols[i][i].total_cmp(&cols[j][j]))
        .expect("three columns");
    let mut axis = cols[k].normalize();
    if axis.dot(w) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

/// Right Jacobian of SO(3): `exp(phi + d) ~= exp(phi) exp(J_r(phi) d)` to first order.
/// `J_r = I - (1 - cos t)/t^2 [phi]_x + (t - sin t)/t^3 [phi]_x^2`.
pub fn right_jacobian(phi: DVec3) -> DMat3 {
    let (a, b) = right_jacobian_coefficients(phi);
    let k = skew(phi);
    DMat3::IDENTITY - k * a + k * k * b
}

/// `(a, b)` of `J_r = I - a K + b K^2`: `(1 - cos t) / t^2` and
/// `(t - sin t) / t^3` for `t = |phi|` (their series below `t^2 = 1e-6`).
fn right_jacobian_coefficients(phi: DVec3) -> (f64, f64) {
    let theta2 = phi.length_squared();
    if theta2 < 1e-6 {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        let theta = theta2.sqrt();
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    }
}

/// `J_r(phi)^T x` for [`right_jacobian`]'s `J_r = I - a K + b K^2`
/// (`K = [phi]_x`): since `K^T = -K`, it is
/// `x + a (phi x x) + b (phi x (phi x x))`, two cross products instead of
/// the matrix (the w-step's per-vertex gradient, Eq. 9).
pub fn right_jacobian_transpose_apply(phi: DVec3, x: DVec3) -> DVec3 {
    let (a, b) = right_jacobian_coefficients(phi);
    let k_x = phi.cross(x);
    x + k_x * a + phi.cross(k_x) * b
}
