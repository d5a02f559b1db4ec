//! The scaled orthographic camera of Eq. 11, 12: `q = s [1 0 0; 0 1 0] R p + t`.
//!
//! Internally image points are in "y-up" pixels `(x, -y)` so that a frontal
//! view of the model (+y up, +z towards the viewer) has `R = I`. The report
//! and the projection matrix use the image's own y-down pixels.

use glam::{DMat3, DVec2, DVec3};
use serde::Serialize;

use crate::geometry::symmetric_eigen::symmetric_eigen;

/// `q_up = scale * (R p).xy + translation_up` (pixels, y up; p in cm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// `s`, pixels per model unit (cm).
    pub scale: f64,
    /// `R`, world (model) to camera; its third row is the viewing axis
    /// pointing towards the viewer.
    pub rotation: DMat3,
    /// `t` in y-up pixels.
    pub translation_up: DVec2,
    /// Image height (pixels), for converting to y-down pixels.
    pub image_height: f64,
}

/// The camera in the report's terms.
#[derive(Clone, Debug, Serialize)]
pub struct CameraReport {
    pub scale: f64,
    /// R, rows.
    pub rotation: [[f64; 3]; 3],
    /// t in image pixels (x right, y down) of the model origin.
    pub translation: [f64; 2],
    /// 2x4 P with [x, y] = P [v; 1] in image pixels (x right, y down).
    pub projection: [[f64; 4]; 2],
    /// Euler angles (degrees): R = Rz(roll) Ry(yaw) Rx(pitch).
    pub pitch_deg: f64,
    pub yaw_deg: f64,
    pub roll_deg: f64,
}

impl Camera {
    /// The 2x3 matrix `M = s Pi R` (pixels per cm, y up).
    pub fn linear(&self) -> [DVec3; 2] {
        let r = self.rotation.transpose(); // rows of R as columns
        [r.x_axis * self.scale, r.y_axis * self.scale]
    }

    /// Projects `p` (cm) to y-up pixels.
    pub fn project_up(&self, p: DVec3) -> DVec2 {
        let [m0, m1] = self.linear();
        DVec2::new(m0.dot(p), m1.dot(p)) + self.translation_up
    }

    /// Projects `p` (cm) to image pixels (x right, y down).
    pub fn project(&self, p: DVec3) -> [f64; 2] {
        let q = self.project_up(p);
        [q.x, -q.y]
    }

    /// Viewing direction towards the viewer, in model coordinates.
    pub fn towards_viewer(&self) -> DVec3 {
        self.rotation.transpose().z_axis
    }

    pub fn report(&self) -> CameraReport {
        let r = self.rotation.transpose(); // columns = rows of R
        let rows = [
            r.x_axis.to_array(),
            r.y_axis.to_array(),
            r.z_axis.to_array(),
        ];
        let [m0, m1] = self.linear();
        let t = self.translation_up;
        // y_down = -(m1 . p + t.y)
        let projection = [[m0.x, m0.y, m0.z, t.x], [-m1.x, -m1.y, -m1.z, -t.y]];
        let (pitch, yaw, roll) = euler_angles(self.rotation);
        CameraReport {
            scale: self.scale,
            rotation: rows,
            translation: [t.x, -t.y],
            projection,
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
            roll_deg: roll.to_degrees(),
        }
    }
}

/// `(pitch, yaw, roll)` (radians) with `R = Rz(roll) Ry(yaw) Rx(pitch)`.
pub fn euler_angles(r: DMat3) -> (f64, f64, f64) {
    // r[row][col] = r.col(col)[row]
    let r20 = r.x_axis.z;
    let yaw = (-r20).clamp(-1.0, 1.0).asin();
    let pitch = r.y_axis.z.atan2(r.z_axis.z);
    let roll = r.x_axis.y.atan2(r.x_axis.x);
    (pitch, yaw, roll)
}

/// `Rz(roll) Ry(yaw) Rx(pitch)`.
pub fn rotation_from_euler(pitch: f64, yaw: f64, roll: f64) -> DMat3 {
    DMat3::from_rotation_z(roll) * DMat3::from_rotation_y(yaw) * DMat3::from_rotation_x(pitch)
}

/// Estimates the camera from correspondences `points` (cm) and `targets`
/// (y-up pixels): the affine camera by linear least squares, made a true
/// scaled rotation (closest orthonormal rows, third row their cross product),
/// then refined by Gauss-Newton on `E_lan` (Eq. 13) over `(s, R, t)`.
pub fn estimate_camera(points: &[DVec3], targets: &[DVec2], image_height: f64) -> Camera {
    let mut camera = linear_camera(points, targets, image_height);
    refine_camera(&mut camera, points, targets, 10);
    camera
}

fn lan_energy(camera: &Camera, points: &[DVec3], targets: &[DVec2]) -> f64 {
    points
        .iter()
        .zip(targets)
        .map(|(p, q)| (camera.project_up(*p) - *q).length_squared())
        .sum()
}

/// Gauss-Newton on `sum_k |s Pi R p_k + t - q_k|^2` with `R <- exp([d]_x) R`;
/// a step is kept only when it lowers the energy.
pub fn refine_camera(camera: &mut Camera, points: &[DVec3], targets: &[DVec2], iterations: usize) {
    let mut energy = lan_energy(camera, points, targets);
    for _ in 0..iterations {
        // Parameters: (ds, d (3), dt (2)).
        let mut h = [[0.0f64; 6]; 6];
        let mut g = [0.0f64; 6];
        for (p, q) in points.iter().zip(targets) {
            let rp = camera.rotation * *p;
            let r = DVec2::new(rp.x, rp.y) * camera.scale + camera.translation_up - *q;
            // d(Pi exp([d]) R p)/dd = Pi (-[Rp]_x) = rows (0, z, -y), (-z, 0, x)
            let jx = [
                rp.x,
                0.0,
                camera.scale * rp.z,
                -camera.scale * rp.y,
                1.0,
                0.0,
            ];
            let jy = [
                rp.y,
                -camera.scale * rp.z,
                0.0,
                camera.scale * rp.x,
                0.0,
                1.0,
            ];
            for a in 0..6 {
                g[a] += jx[a] * r.x + jy[a] * r.y;
                for b in 0..6 {
                    h[a][b] += jx[a] * jx[b] + jy[a] * jy[b];
                }
            }
        }
        let Some(step) = solve6(h, g) else { return };
        let mut trial = *camera;
        trial.scale -= step[0];
        trial.rotation =
            crate::geometry::rotation::exp_rotation(DVec3::new(-step[1], -step[2], -step[3]))
                * camera.rotation;
        trial.translation_up -= DVec2::new(step[4], step[5]);
        let e = lan_energy(&trial, points, targets);
        if e.is_nan() || e >= energy || trial.scale <= 0.0 {
            return;
        }
        let done = energy - e <= 1e-12 * energy;
        *camera = trial;
        energy = e;
        if done {
            return;
        }
    }
}

/// Solves the 6x6 system `h x = g` by Gaussian elimination with pivoting.
#[allow(clippy::needless_range_loop)] // index form mirrors the elimination
fn solve6(mut h: [[f64; 6]; 6], mut g: [f64; 6]) -> Option<[f64; 6]> {
    for c in 0..6 {
        let p = (c..6).max_by(|&a, &b| h[a][c].abs().total_cmp(&h[b][c].abs()))?;
        if h[p][c].abs() < 1e-300 {
            return None;
        }
        h.swap(c, p);
        g.swap(c, p);
        for r in c + 1..6 {
            let f = h[r][c] / h[c][c];
            for k in c..6 {
                h[r][k] -= f * h[c][k];
            }
            g[r] -= f * g[c];
        }
    }
    let mut x = [0.0; 6];
    for c in (0..6).rev() {
        let s: f64 = (c + 1..6).map(|k| h[c][k] * x[k]).sum();
        x[c] = (g[c] - s) / h[c][c];
    }
    Some(x)
}

/// The linear estimate: affine camera by least squares, nearest scaled rotation.
pub fn linear_camera(points: &[DVec3], targets: &[DVec2], image_height: f64) -> Camera {
    let n = points.len().max(1) as f64;
    let pc = points.iter().copied().sum::<DVec3>() / n;
    let qc = targets.iter().copied().sum::<DVec2>() / n;
    // A (2x3) = Q^T X (X^T X)^-1 over centred data.
    let mut xtx = DMat3::ZERO;
    let mut qx = [DVec3::ZERO; 2];
    for (p, q) in points.iter().zip(targets) {
        let x = *p - pc;
        let y = *q - qc;
        xtx += crate::mesh::outer(x, x);
        qx[0] += x * y.x;
        qx[1] += x * y.y;
    }
    let inv = if xtx.determinant().abs() > 1e-12 * xtx.x_axis.length().powi(3).max(1e-300) {
        xtx.inverse()
    } else {
        (xtx + DMat3::IDENTITY * 1e-9 * (xtx.x_axis.x + xtx.y_axis.y + xtx.z_axis.z)).inverse()
    };
    let a0 = inv * qx[0];
    let a1 = inv * qx[1];
    // Closest pair of orthonormal rows: (A A^T)^(-1/2) A.
    let aat = [[a0.dot(a0), a0.dot(a1)], [a1.dot(a0), a1.dot(a1)]];
    let m = DMat3::from_cols(
        DVec3::new(aat[0][0], aat[1][0], 0.0),
        DVec3::new(aat[0][1], aat[1][1], 0.0),
        DVec3::new(0.0, 0.0, 1.0),
    );
    let (lambda, v) = symmetric_eigen(m);
    let inv_sqrt = |x: f64| if x > 1e-300 { 1.0 / x.sqrt() } else { 0.0 };
    let d = DMat3::from_diagonal(DVec3::new(
        inv_sqrt(lambda.x),
        inv_sqrt(lambda.y),
        inv_sqrt(lambda.z),
    ));
    let w = v * d * v.transpose(); // (A A^T)^(-1/2) in its top-left 2x2
    let mut r0 = a0 * w.x_axis.x + a1 * w.y_axis.x;
    let mut r1 = a0 * w.x_axis.y + a1 * w.y_axis.y;
    r0 = r0.normalize_or(DVec3::X);
    r1 = (r1 - r0 * r0.dot(r1)).normalize_or(DVec3::Y);
    let r2 = r0.cross(r1);
    let rotation = DMat3::from_cols(r0, r1, r2).transpose(); // rows r0, r1, r2
    // Scale and translation for this rotation.
    let mut num = 0.0;
    let mut den = 0.0;
    for (p, q) in points.iter().zip(targets) {
        let x = *p - pc;
        let u = DVec2::new(r0.dot(x), r1.dot(x));
        num += u.dot(*q - qc);
        den += u.length_squared();
    }
    let scale = if den > 0.0 {
        (num / den).max(1e-12)
    } else {
        1.0
    };
    let translation_up = qc - DVec2::new(r0.dot(pc), r1.dot(pc)) * scale;
    Camera {
        scale,
        rotation,
        translation_up,
        image_height,
    }
}
