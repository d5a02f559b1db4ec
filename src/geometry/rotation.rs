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
    let (a, b) = if theta2 < SERIES_LIMIT {
        (
            series(theta2, &SIN_OVER_THETA),
            series(theta2, &ONE_MINUS_COS_OVER_THETA2),
        )
    } else {
        let theta = theta2.sqrt();
        (theta.sin() / theta, (1.0 - theta.cos()) / theta2)
    };
    let k = skew(phi);
    DMat3::IDENTITY + k * a + k * k * b
}

/// Below this `theta^2` (rad^2) the rotation coefficients come from their
/// power series in `theta^2`: ten terms leave a truncation error under
/// `1 / 21! < 2e-19` there, and no `sin`/`cos` call (the w-step evaluates
/// two sets of coefficients per vertex per pass; with the library's
/// `sincos` they were a tenth of the pass's instructions). The closed
/// forms above it, where their cancellation is harmless.
const SERIES_LIMIT: f64 = 1.0;

/// `sin(t) / t = sum_k (-1)^k t^2k / (2k+1)!`.
const SIN_OVER_THETA: [f64; 10] = series_coefficients(1);
/// `(1 - cos t) / t^2 = sum_k (-1)^k t^2k / (2k+2)!`.
const ONE_MINUS_COS_OVER_THETA2: [f64; 10] = series_coefficients(2);
/// `(t - sin t) / t^3 = sum_k (-1)^k t^2k / (2k+3)!`.
const T_MINUS_SIN_OVER_THETA3: [f64; 10] = series_coefficients(3);

/// `c_k = (-1)^k / (2k + first)!` for k < 10.
const fn series_coefficients(first: u32) -> [f64; 10] {
    let mut c = [0.0; 10];
    let mut factorial = 1.0;
    let mut n = 1;
    while n < first {
        n += 1;
        factorial *= n as f64;
    }
    let mut k = 0;
    while k < 10 {
        c[k] = if k % 2 == 0 { 1.0 } else { -1.0 } / factorial;
        factorial *= ((n + 1) * (n + 2)) as f64;
        n += 2;
        k += 1;
    }
    c
}

/// `sum_k c_k x^k` by Horner's rule.
fn series(x: f64, c: &[f64; 10]) -> f64 {
    c.iter().rev().fold(0.0, |acc, ck| acc * x + ck)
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
    if theta2 < SERIES_LIMIT {
        (
            series(theta2, &ONE_MINUS_COS_OVER_THETA2),
            series(theta2, &T_MINUS_SIN_OVER_THETA3),
        )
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

#[cfg(test)]
mod series_tests {
    use super::*;

    /// The series give the coefficients to rounding (against values to 20
    /// digits), agree with the closed forms where those have little
    /// cancellation, and meet them at the switch.
    #[test]
    fn the_series_match_the_closed_forms() {
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs();
        // theta, sin t / t, (1 - cos t) / t^2, (t - sin t) / t^3.
        let exact = [
            (
                0.01,
                0.9999833334166665,
                0.4999958333472222,
                0.16666583333531745,
            ),
            (
                0.5,
                0.958851077208406,
                0.48966975243850913,
                0.16459569116637598,
            ),
            (
                1.0 - 1e-16,
                0.8414709848078965,
                0.4596976941318603,
                0.1585290151921035,
            ),
        ];
        for (t, a, b, c) in exact {
            let x = t * t;
            assert!(close(series(x, &SIN_OVER_THETA), a, 3e-16), "{t}");
            assert!(
                close(series(x, &ONE_MINUS_COS_OVER_THETA2), b, 3e-16),
                "{t}"
            );
            assert!(close(series(x, &T_MINUS_SIN_OVER_THETA3), c, 5e-16), "{t}");
        }
        for k in 0..=300 {
            let t = 0.7 + 0.001 * k as f64;
            let x = t * t;
            assert!(close(series(x, &SIN_OVER_THETA), t.sin() / t, 1e-15), "{t}");
            let b = (1.0 - t.cos()) / x;
            assert!(
                close(series(x, &ONE_MINUS_COS_OVER_THETA2), b, 2e-15),
                "{t}"
            );
            let c = (t - t.sin()) / (x * t);
            assert!(close(series(x, &T_MINUS_SIN_OVER_THETA3), c, 2e-14), "{t}");
        }
        // Either side of the switch: the rotations agree to rounding.
        let axis = DVec3::new(0.36, -0.48, 0.8);
        let below = exp_rotation(axis * (1.0 - 1e-12));
        let above = exp_rotation(axis * (1.0 + 1e-12));
        assert!(
            (below - above)
                .to_cols_array()
                .iter()
                .all(|d| d.abs() < 1e-11)
        );
    }
}
