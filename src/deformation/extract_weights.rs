//! Weight extraction for a given deformed mesh (Sec. 3.3.2, Eq. 9 and 10):
//! `min_w E_def(w) = sum_i sum_{j in N_i} c_ij |e'_ij - T_i(w) e_ij|^2`
//! by Levenberg-Marquardt over `theta = (w_R, w_S)` (shape 2m).
//!
//! `E_def` depends on `P'` only through per-vertex 3x3 sums:
//! `E_i = C_i - 2 <T_i, B_i> + <T_i A_i, T_i>` with `A_i = sum_j c_ij e_ij e_ij^T`,
//! `B_i = sum_j c_ij e'_ij e_ij^T`, `C_i = sum_j c_ij |e'_ij|^2`.
//!
//! Derivatives (exact form of Eq. 10): with `phi_i = sum_l w_R,l log R_l,i`,
//! `R_i = exp(phi_i)` and `exp(phi + d) = exp(phi) exp(J_r(phi) d)` to first
//! order, `dT_i/dw_R,l = R_i [J_r(phi_i) omega_l,i]_x S_i` and
//! `dT_i/dw_S,l = R_i S'_l,i`. (Eq. 10 writes the first as
//! `exp(.) log R_l,i (I + ...)`, which is this with `J_r = I`: exact only when
//! the rotations commute; the exact form keeps the Jacobian true to finite
//! differences.)

use faer::{Accum, Col, Mat};
use glam::{DMat3, DVec3};

use super::blend::{Blend, Weights, blend};
use super::deformation_gradient::cross_moments;
use super::space::DeformationSpace;
use super::weight_hessian::{frob, local_basis, sym_basis};
use crate::geometry::rotation::right_jacobian_transpose_apply;
use crate::geometry::symmetric_eigen::symmetric_eigen;
use crate::lm::{LeastSquaresProblem, LmReport, LmSettings, levenberg_marquardt};

/// The deformed mesh `P'` as Eq. 9 sees it.
#[derive(Clone, Debug)]
pub struct DeformationTarget {
    /// `B_i` (shape n, cm^2).
    pub cross_moments: Vec<DMat3>,
    /// `sum_i C_i` (cm^2).
    pub edge_energy: f64,
}

impl DeformationTarget {
    /// `deformed` has shape n (ICT numbering, cm).
    pub fn new(space: &DeformationSpace, deformed: &[DVec3]) -> Self {
        let w = &space.edge_weights();
        let cross = cross_moments(deformed, &space.reference().positions, w);
        let edge_energy = w
            .edges
            .iter()
            .zip(&w.weights)
            .map(|(&[i, j], &c)| {
                2.0 * c * deformed[i as usize].distance_squared(deformed[j as usize])
            })
            .sum();
        Self {
            cross_moments: cross,
            edge_energy,
        }
    }
}

/// `E_def` (Eq. 6/9, cm^2) for per-vertex gradients `T_i` against `target`.
pub fn deformation_energy(
    space: &DeformationSpace,
    gradients: &[DMat3],
    target: &DeformationTarget,
) -> f64 {
    let mut e = target.edge_energy;
    for ((t, a), b) in gradients
        .iter()
        .zip(space.edge_moments())
        .zip(&target.cross_moments)
    {
        e += frob(*t * *a, *t) - 2.0 * frob(*t, *b);
    }
    e.max(0.0)
}

/// Per-vertex gradients of `E_def` in the local parameters: `g_phi_i`
/// (rotation vector, shape n x 3) and `g_s_i` (six stretch entries, n x 6).
///
/// With `G = dE_i/dT_i = 2 (T_i A_i - B_i)`: `dE = <G, R [J_r d]_x S> + <G, R dS>`,
/// so `g_phi = J_r^T (-2 vee(S G^T R))` and `g_s` the symmetric pairing of `R^T G`.
pub fn local_gradients(
    space: &DeformationSpace,
    blend: &Blend,
    target: &DeformationTarget,
) -> (Vec<[f64; 3]>, Vec<[f64; 6]>) {
    let n = space.vertex_count();
    let mut g_phi = Vec::with_capacity(n);
    let mut g_s = Vec::with_capacity(n);
    for i in 0..n {
        let (_, a, b) = local_energy_gradient(
            space,
            target,
            i,
            blend.rotation_vectors[i],
            blend.rotations[i],
            blend.stretches[i],
        );
        g_phi.push(a);
        g_s.push(b);
    }
    (g_phi, g_s)
}

/// Vertex `i`'s term of [`deformation_energy`] (Eq. 9 without the edge
/// energy, `|T_i|^2_{A_i} - 2 <T_i, B_i>` with `T_i = R S`) and its
/// gradients as in [`local_gradients`], for its blend: rotation vector `v`,
/// `R = exp(v)` and `S`. The energy shares `T_i A_i` with the gradient.
pub fn local_energy_gradient(
    space: &DeformationSpace,
    target: &DeformationTarget,
    i: usize,
    v: DVec3,
    r: DMat3,
    s: DMat3,
) -> (f64, [f64; 3], [f64; 6]) {
    let t = r * s;
    let t_a = t * space.edge_moments()[i];
    let e = frob(t_a, t) - 2.0 * frob(t, target.cross_moments[i]);
    let g_t = (t_a - target.cross_moments[i]) * 2.0;
    let x = s * g_t.transpose() * r;
    let g_u = crate::geometry::rotation::vee_antisymmetric(x) * -2.0;
    let g = right_jacobian_transpose_apply(v, g_u);
    let h = r.transpose() * g_t;
    (
        e,
        g.to_array(),
        [
            h.x_axis.x,
            h.y_axis.y,
            h.z_axis.z,
            h.y_axis.x + h.x_axis.y,
            h.z_axis.x + h.x_axis.z,
            h.z_axis.y + h.y_axis.z,
        ],
    )
}

/// Gradient of `E_def` with respect to `theta = (w_R, w_S)` (shape 2m).
pub fn energy_gradient(
    space: &DeformationSpace,
    blend: &Blend,
    target: &DeformationTarget,
) -> Vec<f64> {
    // The f64 pull-back of the per-vertex gradients (the fast path does the
    // same in f32 through the compact basis).
    let (g_phi, g_s) = local_gradients(space, blend, target);
    let g_phi = Col::<f64>::from_fn(3 * g_phi.len(), |r| g_phi[r / 3][r % 3]);
    let g_s = Col::<f64>::from_fn(6 * g_s.len(), |r| g_s[r / 6][r % 6]);
    let gr: Col<f64> = space.log_rotations().transpose() * &g_phi;
    let gs: Col<f64> = space.stretches().transpose() * &g_s;
    gr.iter().chain(gs.iter()).copied().collect()
}

/// How the w-step linearises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WStepMethod {
    /// True energy and gradient; the model Hessian starts as the Gauss-Newton
    /// Hessian at `w = 0` (precomputed with the space) and is corrected by a
    /// BFGS update after every accepted step, so an iteration costs one blend
    /// and one gradient, O(n m), and convergence is superlinear. (Files
    /// written before the rename say `fixed_hessian`.)
    #[serde(alias = "fixed_hessian")]
    Bfgs,
    /// The plain path: the dense Jacobian of the 9n per-vertex residuals and
    /// `2 J^T J` rebuilt every iteration, O(n m^2).
    DenseJacobian,
}

/// The w-step / weight extraction problem.
pub struct WeightProblem<'a> {
    pub space: &'a DeformationSpace,
    pub target: &'a DeformationTarget,
    pub method: WStepMethod,
    /// The model Hessian state of `Bfgs` (start it with
    /// `QuasiNewton::new(&space.weight_hessian)`; keep it between w-steps).
    pub quasi_newton: QuasiNewton,
    pub stop: Option<&'a dyn Fn() -> bool>,
    /// The last blend (start it with `BlendMemo::default()`; keep it between
    /// w-steps of the same space).
    pub memo: BlendMemo,
    /// `gamma`: adds `gamma |theta|^2` to the energy (units of E_def, cm^2;
    /// 0 for Eq. 9 as it stands). The fit's w-step uses it to keep the
    /// weights from extrapolating into folds (docs/fitting.md, "The clean head").
    pub ridge: f64,
    /// The point of the last evaluation, `E_def` and `dE_def/dtheta` there
    /// (without the ridge), computed in the same pass as its blend: for this
    /// problem's `target` only, so start every problem with `None`.
    pub evaluation_memo: Option<Evaluation>,
}

/// `E_def` and its gradient (shape 2m, without the ridge) at `theta`.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub theta: Vec<f64>,
    pub e_def: f64,
    pub gradient: Vec<f64>,
}

impl<'a> WeightProblem<'a> {
    /// Eq. 9 for `target` in `space`, from a fresh state: the quasi-Newton
    /// model Hessian started at the space's `H(0)`, an empty blend memo, no
    /// ridge and no stop. Change fields with struct update syntax, e.g.
    /// `WeightProblem { ridge, ..WeightProblem::new(space, &target, method) }`.
    pub fn new(
        space: &'a DeformationSpace,
        target: &'a DeformationTarget,
        method: WStepMethod,
    ) -> Self {
        Self {
            space,
            target,
            method,
            quasi_newton: QuasiNewton::new(space.weight_hessian()),
            stop: None,
            memo: BlendMemo::default(),
            ridge: 0.0,
            evaluation_memo: None,
        }
    }

    fn ridge_energy(&self, theta: &[f64]) -> f64 {
        self.ridge * theta.iter().map(|t| t * t).sum::<f64>()
    }
}

/// The last blend evaluated: LM evaluates the energy at a trial point and,
/// when it accepts the step, linearises at the same point, and the next
/// w-step starts where the last ended. Owned by whoever owns the problem (a
/// fit keeps one across its w-steps, as it keeps the quasi-Newton state), so
/// it always belongs to one space; keyed by the method and the point.
#[derive(Default)]
pub struct BlendMemo {
    last: std::cell::RefCell<Option<MemoEntry>>,
}

/// The method, the point and the blend there.
type MemoEntry = (WStepMethod, Vec<f64>, std::sync::Arc<Blend>);

impl BlendMemo {
    /// The kept blend, if it is `method`'s at `theta`.
    fn blend(&self, method: WStepMethod, theta: &[f64]) -> Option<std::sync::Arc<Blend>> {
        self.last
            .borrow()
            .as_ref()
            .filter(|(m, t, _)| *m == method && t.as_slice() == theta)
            .map(|(_, _, b)| b.clone())
    }

    fn keep(&self, method: WStepMethod, theta: &[f64], blend: std::sync::Arc<Blend>) {
        *self.last.borrow_mut() = Some((method, theta.to_vec(), blend));
    }
}

/// The quasi-Newton state of the fast w-step: the current model Hessian and
/// the last point and gradient, for the BFGS update.
#[derive(Clone, Debug, Default)]
pub struct QuasiNewton {
    hessian: Option<Mat<f64>>,
    last: Option<(Vec<f64>, Vec<f64>)>,
}

impl QuasiNewton {
    /// Starts from `h0` (2m x 2m).
    pub fn new(h0: &Mat<f64>) -> Self {
        Self {
            hessian: Some(h0.clone()),
            last: None,
        }
    }

    /// Keeps the model Hessian but forgets the last point: call it when the
    /// energy changes (a new w-step target), so no update mixes two functions.
    pub fn forget_last_step(&mut self) {
        self.last = None;
    }

    /// The model Hessian after a BFGS update with the step to `theta`, where
    /// the gradient is `g`: `H += y y^T / (y^T s) - (H s)(H s)^T / (s^T H s)`
    /// with `s = theta - theta_prev`, `y = g - g_prev`, skipped unless `y^T s > 0`.
    pub fn update(&mut self, theta: &[f64], g: &[f64]) -> Mat<f64> {
        let h = self
            .hessian
            .get_or_insert_with(|| Mat::zeros(theta.len(), theta.len()));
        if let Some((t0, g0)) = &self.last {
            let n = theta.len();
            let s: Vec<f64> = theta.iter().zip(t0).map(|(a, b)| a - b).collect();
            let y: Vec<f64> = g.iter().zip(g0).map(|(a, b)| a - b).collect();
            let ys: f64 = y.iter().zip(&s).map(|(a, b)| a * b).sum();
            let mut hs = vec![0.0; n];
            for j in 0..n {
                for i in 0..n {
                    hs[i] += h[(i, j)] * s[j];
                }
            }
            let shs: f64 = s.iter().zip(&hs).map(|(a, b)| a * b).sum();
            let ss: f64 = s.iter().map(|a| a * a).sum();
            if ys > 1e-12 * ss.sqrt() * y.iter().map(|a| a * a).sum::<f64>().sqrt() && shs > 0.0 {
                for j in 0..n {
                    for i in 0..n {
                        h[(i, j)] += y[i] * y[j] / ys - hs[i] * hs[j] / shs;
                    }
                }
            }
        }
        self.last = Some((theta.to_vec(), g.to_vec()));
        h.clone()
    }
}

impl WeightProblem<'_> {
    /// Eq. 5 at `theta`: the f32 compact basis on the fast path, the f64
    /// matrices on the plain path; the last result is kept, since LM
    /// linearises at the very point whose energy accepted the step.
    pub fn blend_at(&self, theta: &[f64]) -> std::sync::Arc<Blend> {
        if let Some(b) = self.memo.blend(self.method, theta) {
            return b;
        }
        let b = std::sync::Arc::new(match self.method {
            WStepMethod::Bfgs => self.space.compact().blend(theta),
            WStepMethod::DenseJacobian => blend(
                self.space.log_rotations(),
                self.space.stretches(),
                &Weights::from_slice(theta),
            ),
        });
        self.memo.keep(self.method, theta, b.clone());
        b
    }
}

impl WeightProblem<'_> {
    /// `E_def` and its gradient at `theta` on the fast path: kept from the
    /// last call at the same point, else one pass over the compact basis
    /// (the blend too, unless the blend memo has it).
    fn evaluate(&mut self, theta: &[f64]) -> &Evaluation {
        let kept = self
            .evaluation_memo
            .as_ref()
            .is_some_and(|m| m.theta.as_slice() == theta);
        if !kept {
            let (space, target) = (self.space, self.target);
            let local = |i: usize, v: DVec3, r: DMat3, s: DMat3| {
                local_energy_gradient(space, target, i, v, r, s)
            };
            let (gradient, sum) = match self.memo.blend(self.method, theta) {
                Some(b) => space.compact().pull_back_local(&b, &local),
                None => {
                    let (b, g, e) = space.compact().blend_and_pull_back(theta, &local);
                    self.memo.keep(self.method, theta, std::sync::Arc::new(b));
                    (g, e)
                }
            };
            self.evaluation_memo = Some(Evaluation {
                theta: theta.to_vec(),
                e_def: (target.edge_energy + sum).max(0.0),
                gradient,
            });
        }
        self.evaluation_memo.as_ref().expect("kept just above")
    }
}

impl LeastSquaresProblem for WeightProblem<'_> {
    fn dim(&self) -> usize {
        2 * self.space.basis_len()
    }
    fn energy(&mut self, theta: &[f64]) -> f64 {
        let e = match self.method {
            // The trial point's gradient comes with its blend and energy in
            // one pass over the basis (most trials are accepted, and LM
            // linearises there next).
            WStepMethod::Bfgs => self.evaluate(theta).e_def,
            WStepMethod::DenseJacobian => {
                let b = self.blend_at(theta);
                deformation_energy(self.space, &b.gradients(), self.target)
            }
        };
        e + self.ridge_energy(theta)
    }
    fn linearize(&mut self, theta: &[f64]) -> (f64, Vec<f64>, Mat<f64>) {
        let (e, mut g, mut h) = match self.method {
            WStepMethod::Bfgs => {
                let Evaluation {
                    e_def, gradient, ..
                } = self.evaluate(theta).clone();
                let h = self.quasi_newton.update(theta, &gradient);
                (e_def, gradient, h)
            }
            WStepMethod::DenseJacobian => {
                let b = self.blend_at(theta);
                let e = deformation_energy(self.space, &b.gradients(), self.target);
                let (r, _) = residuals(self.space, &b, self.target);
                let j = residual_jacobian(self.space, &b, self.target);
                let par = faer::get_global_parallelism();
                let mut h = Mat::<f64>::zeros(j.ncols(), j.ncols());
                faer::linalg::matmul::matmul(&mut h, Accum::Replace, j.transpose(), &j, 2.0, par);
                let rc = Col::<f64>::from_fn(r.len(), |i| r[i]);
                let g: Col<f64> = j.transpose() * &rc;
                (e, g.iter().map(|v| 2.0 * v).collect(), h)
            }
        };
        if self.ridge > 0.0 {
            for (k, (gk, t)) in g.iter_mut().zip(theta).enumerate() {
                *gk += 2.0 * self.ridge * t;
                h[(k, k)] += 2.0 * self.ridge;
            }
        }
        (e + self.ridge_energy(theta), g, h)
    }
    fn should_stop(&self) -> bool {
        self.stop.is_some_and(|f| f())
    }
}

/// Per-vertex square roots `L_i = V sqrt(Lambda)` of `A_i = L_i L_i^T` and the
/// matching `Z_i = B_i V pinv(sqrt(Lambda))`, so that
/// `E_i = |T_i L_i - Z_i|^2 + C_i - |Z_i|^2`.
fn residual_factors(
    space: &DeformationSpace,
    target: &DeformationTarget,
) -> (Vec<DMat3>, Vec<DMat3>, f64) {
    let mut ls = Vec::with_capacity(space.vertex_count());
    let mut zs = Vec::with_capacity(space.vertex_count());
    let mut offset = target.edge_energy;
    for (a, b) in space.edge_moments().iter().zip(&target.cross_moments) {
        let (lambda, v) = symmetric_eigen(*a);
        let top = lambda.x.max(0.0);
        let root = |x: f64| if x > 1e-12 * top { x.sqrt() } else { 0.0 };
        let inv = |x: f64| if x > 1e-12 * top { 1.0 / x.sqrt() } else { 0.0 };
        let l =
            v * DMat3::from_diagonal(DVec3::new(root(lambda.x), root(lambda.y), root(lambda.z)));
        let z =
            *b * v * DMat3::from_diagonal(DVec3::new(inv(lambda.x), inv(lambda.y), inv(lambda.z)));
        offset -= frob(z, z);
        ls.push(l);
        zs.push(z);
    }
    (ls, zs, offset)
}

/// The 9n residuals `vec(T_i L_i - Z_i)` (column-major per vertex) and the
/// constant with `E_def = |r|^2 + constant`.
pub fn residuals(
    space: &DeformationSpace,
    blend: &Blend,
    target: &DeformationTarget,
) -> (Vec<f64>, f64) {
    let (ls, zs, offset) = residual_factors(space, target);
    let mut r = Vec::with_capacity(9 * space.vertex_count());
    for i in 0..space.vertex_count() {
        let m = blend.rotations[i] * blend.stretches[i] * ls[i] - zs[i];
        r.extend_from_slice(&m.to_cols_array());
    }
    (r, offset)
}

/// Dense Jacobian `dr/dtheta` (9n x 2m) of [`residuals`].
pub fn residual_jacobian(
    space: &DeformationSpace,
    blend: &Blend,
    target: &DeformationTarget,
) -> Mat<f64> {
    let n = space.vertex_count();
    let m = space.basis_len();
    let (ls, _, _) = residual_factors(space, target);
    let sym = sym_basis();
    let mut j = Mat::<f64>::zeros(9 * n, 2 * m);
    for i in 0..n {
        let e = local_basis(blend, i, &sym);
        let f: Vec<[f64; 9]> = e.iter().map(|ek| (*ek * ls[i]).to_cols_array()).collect();
        for l in 0..m {
            let w = [
                space.log_rotations()[(3 * i, l)],
                space.log_rotations()[(3 * i + 1, l)],
                space.log_rotations()[(3 * i + 2, l)],
            ];
            let mut s = [0.0; 6];
            for (k, sk) in s.iter_mut().enumerate() {
                *sk = space.stretches()[(6 * i + k, l)];
            }
            for q in 0..9 {
                j[(9 * i + q, l)] = (0..3).map(|k| f[k][q] * w[k]).sum();
                j[(9 * i + q, m + l)] = (0..6).map(|k| f[3 + k][q] * s[k]).sum();
            }
        }
    }
    j
}

/// Extracts the weights that best represent `deformed` (shape n, cm), from
/// `w = 0`, with the fixed-Hessian LM.
pub fn extract_weights(
    space: &DeformationSpace,
    deformed: &[DVec3],
    initial_hessian: &Mat<f64>,
    settings: &LmSettings,
) -> (Weights, LmReport) {
    let target = DeformationTarget::new(space, deformed);
    let mut problem = WeightProblem {
        quasi_newton: QuasiNewton::new(initial_hessian),
        ..WeightProblem::new(space, &target, WStepMethod::Bfgs)
    };
    let mut theta = vec![0.0; 2 * space.basis_len()];
    let report = levenberg_marquardt(&mut problem, &mut theta, settings);
    (Weights::from_slice(&theta), report)
}

#[cfg(test)]
mod method_name_tests {
    use super::WStepMethod;

    /// Settings and sessions written before the method was named for what it
    /// does (a BFGS-updated model Hessian) still read.
    #[test]
    fn the_old_name_of_the_bfgs_w_step_still_reads() {
        let old: WStepMethod = serde_json::from_str("\"fixed_hessian\"").unwrap();
        assert_eq!(old, WStepMethod::Bfgs);
        assert_eq!(
            serde_json::to_string(&WStepMethod::Bfgs).unwrap(),
            "\"bfgs\""
        );
        let dense: WStepMethod = serde_json::from_str("\"dense_jacobian\"").unwrap();
        assert_eq!(dense, WStepMethod::DenseJacobian);
    }
}
