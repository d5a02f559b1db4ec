//! Linear morphable-model fits (Sec. 5.2, Eq. 16-18) on ICT's shapes:
//! `P = P_mean + A_id a_id + A_exp a_exp` with ICT's identity PCA modes
//! (each column one standard deviation, so sigma_id = 1) and its expression
//! offsets (unit blendshape weights, sigma_exp = 1), fitted to the landmarks
//! with the same camera and silhouette machinery as our method, minimising
//! `E_lan (pixels^2) + lambda_reg E_reg` (Eq. 18).
//!
//! - "3DMM": lambda_reg = 3000; "3DMM(-)": lambda_reg = 0 (the paper's two).
//! - "FWH" (standing in for FaceWarehouse's bilinear model): the same linear
//!   model with the expression weights kept in [0, 1] as blendshapes are
//!   (active-set least squares), lambda_reg = 3000 on the identity.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use glam::{DVec2, DVec3};

use crate::face_model::{FaceModel, FaceModelError};
use crate::fitting::silhouette::JAW_LANDMARKS;
use crate::fitting::{
    Camera, CameraLandmarks, FitError, FitPrecomputation, Rms, estimate_camera, landmark_rms,
};
use crate::landmarks::Landmarks;

/// The linear model: mean and (3n x K) basis, identities first.
pub struct LinearModel {
    pub mean: Vec<DVec3>,
    pub basis: Mat<f64>,
    pub identity_count: usize,
    pub expression_count: usize,
}

impl LinearModel {
    /// ICT's first `identity_modes` identity modes and all its expressions.
    pub fn load(model: &FaceModel, identity_modes: usize) -> Result<Self, FaceModelError> {
        let mean = model.reference.positions.clone();
        let n = mean.len();
        let names: Vec<&String> = model
            .identity_names
            .iter()
            .take(identity_modes)
            .chain(model.expression_names.iter())
            .collect();
        let mut basis = Mat::<f64>::zeros(3 * n, names.len());
        for (c, name) in names.iter().enumerate() {
            let p = model.load_positions(name)?;
            for i in 0..n {
                let d = p[i] - mean[i];
                for k in 0..3 {
                    basis[(3 * i + k, c)] = d[k];
                }
            }
        }
        Ok(Self {
            mean,
            identity_count: identity_modes.min(model.identity_names.len()),
            expression_count: model.expression_names.len(),
            basis,
        })
    }

    /// `P_mean + A alpha` (shape n, cm).
    pub fn shape(&self, alpha: &[f64]) -> Vec<DVec3> {
        let mut out = self.mean.clone();
        for (c, &a) in alpha.iter().enumerate() {
            if a == 0.0 {
                continue;
            }
            let col = self.basis.col(c);
            for (i, p) in out.iter_mut().enumerate() {
                *p += DVec3::new(col[3 * i], col[3 * i + 1], col[3 * i + 2]) * a;
            }
        }
        out
    }

    fn rows(&self, v: usize) -> [Vec<f64>; 3] {
        std::array::from_fn(|k| {
            (0..self.basis.ncols())
                .map(|c| self.basis[(3 * v + k, c)])
                .collect()
        })
    }
}

/// A baseline's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearFitSettings {
    /// `lambda_reg` of Eq. 18 (E_lan in pixels^2).
    pub lambda_reg: f64,
    /// Keep expression weights in [0, 1] (the blendshape stand-in for FWH).
    pub expression_box: bool,
    /// Alternations of camera, silhouette and coefficients.
    pub iterations: usize,
    pub camera_landmarks: CameraLandmarks,
}

/// A fitted linear model.
pub struct LinearFit {
    pub positions: Vec<DVec3>,
    pub coefficients: Vec<f64>,
    pub camera: Camera,
    pub landmark_vertices: [u32; 68],
    pub rms_px: Rms,
}

/// Fits the linear model to `landmarks` (image pixels, y down; 68 points
/// inside the image, else an error).
pub fn fit_linear(
    model: &LinearModel,
    pre: &FitPrecomputation,
    landmark_vertices: &[u32; 68],
    landmarks: &Landmarks,
    image_size: [u32; 2],
    settings: &LinearFitSettings,
) -> Result<LinearFit, FitError> {
    landmarks.validate(image_size[0], image_size[1])?;
    let k = model.basis.ncols();
    let targets: Vec<DVec2> = landmarks
        .points
        .iter()
        .map(|p| DVec2::new(p[0], -p[1]))
        .collect();
    let mut vertices = *landmark_vertices;
    let mut alpha = vec![0.0; k];
    let mut shape = model.mean.clone();
    let set: Vec<usize> = settings.camera_landmarks.indices().collect();
    let mut camera = estimate_camera(
        &set.iter()
            .map(|&i| shape[vertices[i] as usize])
            .collect::<Vec<_>>(),
        &set.iter().map(|&i| targets[i]).collect::<Vec<_>>(),
        image_size[1] as f64,
    );
    for _ in 0..settings.iterations.max(1) {
        let pts = |vs: &[u32; 68]| {
            set.iter()
                .map(|&i| shape[vs[i] as usize])
                .collect::<Vec<_>>()
        };
        let tg: Vec<DVec2> = set.iter().map(|&i| targets[i]).collect();
        camera = estimate_camera(&pts(&vertices), &tg, image_size[1] as f64);
        let jaw = pre.silhouette.update(&shape, &camera);
        vertices[..JAW_LANDMARKS].copy_from_slice(&jaw);
        camera = estimate_camera(&pts(&vertices), &tg, image_size[1] as f64);
        // Normal equations of |M (mean_k + A_k alpha) + t - q_k|^2 + lambda |alpha|^2.
        let [m0, m1] = camera.linear();
        let mut n_mat = Mat::<f64>::zeros(k, k);
        let mut rhs = vec![0.0; k];
        for (kk, &v) in vertices.iter().enumerate() {
            let rows = model.rows(v as usize);
            let base = model.mean[v as usize];
            let q = targets[kk] - camera.translation_up;
            for (m, qv) in [(m0, q.x), (m1, q.y)] {
                let r: Vec<f64> = (0..k)
                    .map(|c| m.x * rows[0][c] + m.y * rows[1][c] + m.z * rows[2][c])
                    .collect();
                let y = qv - m.dot(base);
                for a in 0..k {
                    rhs[a] += r[a] * y;
                    for b in 0..k {
                        n_mat[(a, b)] += r[a] * r[b];
                    }
                }
            }
        }
        alpha = solve_coefficients(&n_mat, &rhs, settings, model.identity_count);
        shape = model.shape(&alpha);
    }
    let projected: Vec<[f64; 2]> = vertices
        .iter()
        .map(|&v| camera.project(shape[v as usize]))
        .collect();
    Ok(LinearFit {
        rms_px: landmark_rms(&projected, &landmarks.points)?,
        positions: shape,
        coefficients: alpha,
        camera,
        landmark_vertices: vertices,
    })
}

/// Ridge solution; with `expression_box`, active-set iterations clamp the
/// expression weights into [0, 1] and re-solve the rest.
fn solve_coefficients(
    n_mat: &Mat<f64>,
    rhs: &[f64],
    s: &LinearFitSettings,
    identities: usize,
) -> Vec<f64> {
    let k = rhs.len();
    let scale = (0..k)
        .map(|i| n_mat[(i, i)])
        .fold(0.0f64, f64::max)
        .max(1e-300);
    let mut fixed: Vec<Option<f64>> = vec![None; k];
    let mut alpha = vec![0.0; k];
    for _ in 0..(if s.expression_box { 20 } else { 1 }) {
        let free: Vec<usize> = (0..k).filter(|&i| fixed[i].is_none()).collect();
        let mut a = Mat::<f64>::zeros(free.len(), free.len());
        let mut b = Mat::<f64>::zeros(free.len(), 1);
        for (fi, &i) in free.iter().enumerate() {
            let mut r = rhs[i];
            for (j, f) in fixed.iter().enumerate() {
                if let Some(v) = f {
                    r -= n_mat[(i, j)] * v;
                }
            }
            b[(fi, 0)] = r;
            for (fj, &j) in free.iter().enumerate() {
                a[(fi, fj)] = n_mat[(i, j)];
            }
            // The prior: lambda_reg on every coefficient (sigma = 1), and a
            // whisper of damping so lambda_reg = 0 stays solvable.
            a[(fi, fi)] += s.lambda_reg + 1e-9 * scale;
        }
        match a.llt(Side::Lower) {
            Ok(llt) => llt.solve_in_place(b.as_mut()),
            Err(_) => a.partial_piv_lu().solve_in_place(b.as_mut()),
        }
        for (fi, &i) in free.iter().enumerate() {
            alpha[i] = b[(fi, 0)];
        }
        for (i, f) in fixed.iter().enumerate() {
            if let Some(v) = f {
                alpha[i] = *v;
            }
        }
        if !s.expression_box {
            break;
        }
        let mut changed = false;
        for i in identities..k {
            if fixed[i].is_none() && !(0.0..=1.0).contains(&alpha[i]) {
                fixed[i] = Some(alpha[i].clamp(0.0, 1.0));
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    alpha
}
