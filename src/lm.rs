//! Levenberg-Marquardt (More 1978), kept apart from the problems it solves.
//!
//! A problem supplies its energy `E(theta) = |r(theta)|^2` and, at a point, the
//! gradient `g = dE/dtheta` and a positive semi-definite model Hessian `H`
//! (Gauss-Newton: `2 J^T J`, or any fixed approximation of it). A step solves
//! `(H + mu diag(H)) delta = -g` and is taken when the energy really falls.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// A nonlinear least-squares problem.
pub trait LeastSquaresProblem {
    /// Number of parameters.
    fn dim(&self) -> usize;
    /// `E(theta)`.
    fn energy(&mut self, theta: &[f64]) -> f64;
    /// `(E, g, H)` at `theta`: the energy, its gradient (shape dim) and the
    /// model Hessian (dim x dim, symmetric positive semi-definite).
    fn linearize(&mut self, theta: &[f64]) -> (f64, Vec<f64>, Mat<f64>);
    /// Polled between iterations: `true` stops the solve (newer input arrived).
    fn should_stop(&self) -> bool {
        false
    }
}

/// When to stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmSettings {
    pub max_iterations: usize,
    /// Stop when the relative energy decrease of an accepted step is below this.
    pub energy_tolerance: f64,
    /// Stop when `|delta|_inf` is below this (parameter units).
    pub step_tolerance: f64,
    /// Stop when `|g|_inf` is below this times the initial `|g|_inf`.
    pub gradient_tolerance: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            energy_tolerance: 1e-10,
            step_tolerance: 1e-10,
            gradient_tolerance: 1e-10,
        }
    }
}

/// Why the solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    EnergyConverged,
    StepSmall,
    GradientSmall,
    MaxIterations,
    /// The model Hessian could not be factored even with large damping.
    NumericalFailure,
    /// `should_stop` asked to stop.
    Stopped,
}

/// The outcome of a solve.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LmReport {
    pub termination: Termination,
    pub iterations: usize,
    pub initial_energy: f64,
    pub final_energy: f64,
    /// Energy evaluations (trial steps included).
    pub evaluations: usize,
}

/// Minimises `problem` from `theta` (updated in place).
pub fn levenberg_marquardt(
    problem: &mut dyn LeastSquaresProblem,
    theta: &mut [f64],
    settings: &LmSettings,
) -> LmReport {
    let n = problem.dim();
    let (mut energy, mut g, mut h) = problem.linearize(theta);
    let initial_energy = energy;
    let g0 = inf_norm(&g).max(f64::MIN_POSITIVE);
    let mut mu = 1e-4;
    let mut nu = 2.0;
    let mut evaluations = 1;
    let mut iterations = 0;
    let report = |termination, iterations, final_energy, evaluations| LmReport {
        termination,
        iterations,
        initial_energy,
        final_energy,
        evaluations,
    };
    if inf_norm(&g) == 0.0 {
        return report(Termination::GradientSmall, 0, energy, evaluations);
    }
    loop {
        if iterations >= settings.max_iterations {
            return report(Termination::MaxIterations, iterations, energy, evaluations);
        }
        if problem.should_stop() {
            return report(Termination::Stopped, iterations, energy, evaluations);
        }
        iterations += 1;
        // Solve (H + mu D) delta = -g with D = diag(H) (floored).
        let dmax = (0..n).map(|i| h[(i, i)]).fold(0.0f64, f64::max).max(1e-300);
        let mut attempts = 0;
        let delta = loop {
            let mut damped = h.clone();
            for i in 0..n {
                let d = h[(i, i)].max(1e-12 * dmax);
                damped[(i, i)] += mu * d;
            }
            match damped.llt(Side::Lower) {
                Ok(llt) => {
                    let mut rhs = Mat::from_fn(n, 1, |i, _| -g[i]);
                    llt.solve_in_place(rhs.as_mut());
                    break Some((0..n).map(|i| rhs[(i, 0)]).collect::<Vec<f64>>());
                }
                Err(_) => {
                    mu *= 10.0;
                    attempts += 1;
                    if attempts > 30 {
                        break None;
                    }
                }
            }
        };
        let Some(delta) = delta else {
            return report(
                Termination::NumericalFailure,
                iterations,
                energy,
                evaluations,
            );
        };
        if inf_norm(&delta) < settings.step_tolerance {
            return report(Termination::StepSmall, iterations, energy, evaluations);
        }
        // Predicted decrease of the quadratic model.
        let mut h_delta = vec![0.0; n];
        for j in 0..n {
            let dj = delta[j];
            for i in 0..n {
                h_delta[i] += h[(i, j)] * dj;
            }
        }
        let predicted = -(dot(&g, &delta) + 0.5 * dot(&delta, &h_delta));
        let trial: Vec<f64> = theta.iter().zip(&delta).map(|(t, d)| t + d).collect();
        let trial_energy = problem.energy(&trial);
        evaluations += 1;
        let actual = energy - trial_energy;
        let rho = if predicted > 0.0 {
            actual / predicted
        } else {
            -1.0
        };
        if rho > 1e-4 && trial_energy.is_finite() {
            theta.copy_from_slice(&trial);
            let previous = energy;
            let lin = problem.linearize(theta);
            evaluations += 1;
            energy = lin.0;
            g = lin.1;
            h = lin.2;
            mu *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
            nu = 2.0;
            if (previous - energy) <= settings.energy_tolerance * previous.abs() {
                return report(
                    Termination::EnergyConverged,
                    iterations,
                    energy,
                    evaluations,
                );
            }
            if inf_norm(&g) <= settings.gradient_tolerance * g0 {
                return report(Termination::GradientSmall, iterations, energy, evaluations);
            }
        } else {
            mu *= nu;
            nu *= 2.0;
            if mu > 1e12 {
                return report(Termination::StepSmall, iterations, energy, evaluations);
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn inf_norm(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}
