//! Fitting a 3D caricature to 68 image landmarks (Sec. 4, Algorithm 1):
//! from `w = 0`, each iteration updates the scaled orthographic camera
//! (Eq. 11, 12) and the silhouette landmark vertices, solves the P'-step
//! (Eq. 15), stops when `|Delta E_def| < epsilon`, else solves the w-step
//! (Sec. 3.3.2, LM).
//!
//! Normalisation (so that `lambda` means the same for any image size and any
//! face model scale): `E_def` is measured with lengths in units of the
//! reference face's width W (`E_def / W^2`), and `E_lan` with pixels in units
//! of the face's width in the image, scaled to a canonical 1000 pixels
//! (`E_lan * (1000 / (s W))^2`, s the camera scale in pixels per model unit).
//! Both are then dimensionless: `lambda = 0.01` weighs a landmark 1 px off in a
//! 1000-pixel face like 1% of a unit of squared relative edge distortion.

pub mod background;
pub mod camera;
pub mod gram_table;
mod kernel_sum;
mod outline_weight;
pub mod p_step;
pub mod reach_limit;
mod result;
mod settings;
pub mod silhouette;
pub mod skin;
pub mod space_correction;
pub mod stop;
pub mod texture;
mod texture_fill;
mod texture_mirror;
pub mod warm_start;

use glam::{DVec2, DVec3};
pub use result::{FitResult, IterationReport, Rms, Timing, landmark_rms};
pub use settings::{
    CANONICAL_FACE_PIXELS, CameraLandmarks, DEFAULT_WEIGHT_RIDGE, FitSettings, PStepMethod,
};
use std::time::Instant;
pub use stop::{FitPhase, StopCheck, StopToken, Termination};
pub use warm_start::FitStart;

use crate::deformation::extract_weights::{
    BlendMemo, DeformationTarget, QuasiNewton, WeightProblem, deformation_energy,
};
use crate::deformation::reconstruct::deformation_rhs;
use crate::deformation::{DeformationSpace, SpaceError, Weights};
use crate::landmarks::{InvalidLandmarks, Landmarks};
use crate::lm::{LmSettings, levenberg_marquardt};
pub use camera::{Camera, CameraReport, estimate_camera};
use p_step::{GreenColumns, LandmarkTerm, p_step_refactor, p_step_woodbury};
use silhouette::{JAW_LANDMARKS, SilhouetteLines};

/// Errors of fitting.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error(transparent)]
    Landmarks(#[from] InvalidLandmarks),
    #[error(transparent)]
    Space(#[from] SpaceError),
    #[error(transparent)]
    Solve(#[from] crate::deformation::reconstruct::SolveError),
    #[error("invalid settings: {0}")]
    Settings(String),
    #[error("the fit diverged (non-finite result)")]
    NonFinite,
}

/// Everything about the space that fitting reuses between fits.
pub struct FitPrecomputation {
    pub silhouette: SilhouetteLines,
    pub green: GreenColumns,
    pub space_basis: space_correction::SpaceCorrectionBasis,
}

impl FitPrecomputation {
    pub fn new(space: &DeformationSpace) -> Self {
        let silhouette = silhouette_lines(space);
        // K^-1 columns of the per-vertex Woodbury P'-step: solved on its
        // first use (the default P'-step does not need them).
        let green = GreenColumns::default();
        // The inner landmark vertices never change: their kernel columns and
        // Gram entries now, the jaw's silhouette vertices on first use.
        let space_basis = space_correction::SpaceCorrectionBasis::new(space);
        space_basis.prepare(space, &space.landmark_sets().landmarks);
        Self {
            silhouette,
            green,
            space_basis,
        }
    }

    /// [`Self::new`] with the space correction's Gram entries read from
    /// the [`gram_table::GramTable`] kept in `cache_dir` (built and kept
    /// there on first use, about 0.3 s): a fresh process's first fit then
    /// computes only the entries between jaw columns, with the same
    /// results.
    pub fn cached(space: &DeformationSpace, cache_dir: &std::path::Path) -> Self {
        let silhouette = silhouette_lines(space);
        let basis = space_correction::SpaceCorrectionBasis::new(space);
        let table = gram_table::GramTable::load_or_build(cache_dir, space, &basis, &silhouette);
        Self {
            silhouette,
            green: GreenColumns::default(),
            space_basis: basis.with_table(table),
        }
    }
}

/// The jaw landmarks' silhouette lines on the space's reference.
fn silhouette_lines(space: &DeformationSpace) -> SilhouetteLines {
    SilhouetteLines::new(
        &space.reference().positions,
        &space.landmark_sets().landmarks,
    )
}

/// Runs Algorithm 1. `landmarks` are image pixels (y down) of an image of
/// `image_size`; `warm_start` starts from given weights instead of `w = 0`;
/// `stop` is asked between steps, with the phase the fit is in (the result's
/// `termination` says whether and where it stopped; a plain `&|| false`
/// never stops). With `settings.single_thread` every pass runs on the
/// calling thread ([`crate::util::on_one_thread`]), with the same result.
pub fn fit(
    space: &DeformationSpace,
    pre: &FitPrecomputation,
    landmarks: &Landmarks,
    image_size: [u32; 2],
    settings: &FitSettings,
    warm_start: Option<&Weights>,
    stop: &dyn StopCheck,
) -> Result<FitResult, FitError> {
    let start = warm_start
        .map(|w| {
            if settings.single_thread {
                crate::util::on_one_thread(|| FitStart::warm(space, w))
            } else {
                FitStart::warm(space, w)
            }
        })
        .transpose()?;
    fit_from(
        space,
        pre,
        landmarks,
        image_size,
        settings,
        start.as_ref(),
        stop,
    )
}

/// [`fit`] from a prepared warm start (`None`: `w = 0`), the same result
/// as `fit` from `start`'s weights; `start` must come from this `space`.
pub fn fit_from(
    space: &DeformationSpace,
    pre: &FitPrecomputation,
    landmarks: &Landmarks,
    image_size: [u32; 2],
    settings: &FitSettings,
    start: Option<&FitStart>,
    stop: &dyn StopCheck,
) -> Result<FitResult, FitError> {
    let run = || {
        let job = FitJob {
            space,
            pre,
            landmarks,
            image_size,
            settings,
            from: start,
            stop,
        };
        let once = |each_step| fit_on_threads(&job, each_step);
        let first = once(false)?;
        // The weights' face itself crossed, so holding landmarks back on the
        // final P'-step could not clear it: the w-steps had fitted heads
        // that crossed. Fit again holding back on every P'-step.
        let crossed = |r: &FitResult| r.reach_limit.as_ref().map_or(0, |l| l.crossing_after);
        if crossed(&first) == 0 || first.stopped() {
            return Ok(first);
        }
        let mut second = once(true)?;
        if crossed(&second) >= crossed(&first) {
            return Ok(first);
        }
        second.timing_ms.total_ms += first.timing_ms.total_ms;
        Ok(second)
    };
    if settings.single_thread {
        crate::util::on_one_thread(run)
    } else {
        run()
    }
}

/// The inputs of one run of Algorithm 1 (as [`fit_from`] takes them).
#[derive(Clone, Copy)]
struct FitJob<'a> {
    space: &'a DeformationSpace,
    pre: &'a FitPrecomputation,
    landmarks: &'a Landmarks,
    image_size: [u32; 2],
    settings: &'a FitSettings,
    from: Option<&'a FitStart>,
    stop: &'a dyn StopCheck,
}

/// Algorithm 1 on `job`; `limit_each_step`: the reach limit on every
/// P'-step rather than on the final one alone.
fn fit_on_threads(job: &FitJob, limit_each_step: bool) -> Result<FitResult, FitError> {
    let FitJob {
        space,
        pre,
        landmarks,
        image_size,
        settings,
        from,
        stop,
    } = *job;
    landmarks.validate(image_size[0], image_size[1])?;
    if !(settings.lambda.is_finite() && settings.lambda > 0.0) {
        return Err(FitError::Settings(format!(
            "lambda must be positive, got {}",
            settings.lambda
        )));
    }
    if settings.iterations == 0 {
        return Err(FitError::Settings(
            "at least one iteration is needed".into(),
        ));
    }
    if !(settings.weight_ridge.is_finite() && settings.weight_ridge >= 0.0) {
        return Err(FitError::Settings(format!(
            "weight_ridge must be >= 0, got {}",
            settings.weight_ridge
        )));
    }
    if !(settings.epsilon.is_finite() && settings.epsilon >= 0.0) {
        return Err(FitError::Settings(format!(
            "epsilon must be >= 0, got {}",
            settings.epsilon
        )));
    }
    let start = Instant::now();
    let m = space.basis_len();
    let w_norm2 = space.face_width() * space.face_width();
    let mut weights = match from {
        Some(s) => {
            space.check_weights(&s.weights)?;
            if s.positions.len() != space.vertex_count() {
                return Err(FitError::Settings(
                    "the warm start was prepared for another space".into(),
                ));
            }
            s.weights.clone()
        }
        None => Weights::zeros(m),
    };
    let targets_up: Vec<DVec2> = landmarks
        .points
        .iter()
        .map(|p| DVec2::new(p[0], -p[1]))
        .collect();
    let image_height = image_size[1] as f64;
    let mut vertices = space.landmark_sets().landmarks;
    let (mut gradients, mut positions) = match from {
        Some(s) => (s.gradients.clone(), s.positions.clone()),
        None => (
            space.blend(&weights)?.gradients(),
            space.reference().positions.clone(),
        ),
    };
    let mut quasi_newton = QuasiNewton::new(space.weight_hessian());
    let mut blend_memo = BlendMemo::default();
    // The face the current weights describe, once a w-step has run.
    let mut model_shape: Option<Vec<DVec3>> = None;
    let mut timing = Timing::default();
    let mut reports = Vec::new();
    let mut previous_e_def: Option<f64> = None;
    // The final P'-step's weights' face, `lambda_e` and `E_lan`'s pixel
    // normalisation, for the reach limit.
    let mut last_space_step: Option<(Vec<DVec3>, f64, f64)> = None;
    let mut reach = None;
    // With the limit on every P'-step: the last clean head and what it was
    // fitted with (positions, camera, landmark vertices, weights, limit).
    type CleanState = (
        Vec<DVec3>,
        Camera,
        [u32; 68],
        Weights,
        Option<reach_limit::ReachLimit>,
    );
    let mut last_clean: Option<CleanState> = None;
    // The first phase in which `stop` said stop (it may say so again later).
    let stopped_in = std::cell::Cell::new(None::<FitPhase>);
    let should_stop = |phase: FitPhase| {
        let stop_now = stop.should_stop(phase);
        if stop_now && stopped_in.get().is_none() {
            stopped_in.set(Some(phase));
        }
        stop_now
    };
    let mut termination = Termination::MaxIterations;
    let mut camera = estimate_camera(
        &vertices
            .iter()
            .map(|&v| positions[v as usize])
            .collect::<Vec<_>>(),
        &targets_up,
        image_height,
    );
    for iteration in 0..settings.iterations {
        if should_stop(FitPhase::BeforeIteration { iteration }) {
            termination = Termination::Stopped {
                phase: stopped_in
                    .get()
                    .unwrap_or(FitPhase::BeforeIteration { iteration }),
            };
            break;
        }
        let t0 = Instant::now();
        // Camera (Eq. 11-13 by linear least squares) from the landmark
        // vertices of the face the weights describe (`shape`: the reference
        // at w = 0, else the reconstruction from w), then the silhouette
        // update of the jaw vertices, then the camera again. P' itself meets
        // the landmarks almost exactly for the previous camera, so fitting
        // the camera to P' would return that camera unchanged and freeze the
        // pose at its first estimate (docs/fitting.md, "Camera from the weights' face").
        let shape: &[DVec3] = match &model_shape {
            Some(s) => s,
            None => &positions,
        };
        let camera_set: Vec<usize> = settings.camera_landmarks.indices().collect();
        let points = |vs: &[u32; 68]| {
            camera_set
                .iter()
                .map(|&k| shape[vs[k] as usize])
                .collect::<Vec<_>>()
        };
        let cam_targets: Vec<DVec2> = camera_set.iter().map(|&k| targets_up[k]).collect();
        camera = estimate_camera(&points(&vertices), &cam_targets, image_height);
        if settings.silhouette {
            let jaw = pre.silhouette.update(shape, &camera);
            vertices[..JAW_LANDMARKS].copy_from_slice(&jaw);
            camera = estimate_camera(&points(&vertices), &cam_targets, image_height);
        }
        let camera_ms = t0.elapsed().as_secs_f64() * 1e3;
        // P'-step.
        let t1 = Instant::now();
        let s_face = camera.scale * space.face_width();
        let lan_norm = (CANONICAL_FACE_PIXELS / s_face).powi(2);
        // E = E_def / W^2 + lambda E_lan lan_norm  =>  multiply by W^2:
        let lambda_e = settings.lambda * lan_norm * w_norm2;
        let term = LandmarkTerm {
            camera: &camera,
            vertices: &vertices,
            targets_up: &targets_up,
            weight: lambda_e,
        };
        // The per-vertex paths solve for P' from Eq. 8's right-hand side;
        // the space correction moves the weights' face `shape` itself.
        let rhs = || {
            deformation_rhs(
                &space.reference().positions,
                space.edge_weights(),
                &gradients,
            )
        };
        let anchor_target = positions[space.anchor()];
        if settings.reach_limit && settings.p_step == PStepMethod::Space {
            last_space_step = Some((shape.to_vec(), lambda_e, lan_norm));
        }
        positions = match settings.p_step {
            PStepMethod::Woodbury => {
                p_step_woodbury(space, &pre.green, rhs(), anchor_target, &term)
            }
            PStepMethod::Refactor => p_step_refactor(space, &rhs(), anchor_target, &term)?,
            PStepMethod::Space => {
                space_correction::p_step_space(space, &pre.space_basis, shape, &term)
            }
        };
        if let (true, Some((base, ..))) = (limit_each_step, &last_space_step) {
            let limited = reach_limit::limit_reach(space, &pre.space_basis, base, &term, positions);
            let still_crossed = limited.1.as_ref().is_some_and(|r| r.crossing_after > 0);
            if let (true, Some(clean)) = (still_crossed, last_clean.take()) {
                // This iteration's weights' face crosses: keep the last
                // clean head, with the camera and weights it was fitted for.
                (positions, camera, vertices, weights, reach) = clean;
                termination = Termination::KeptClean;
                break;
            }
            (positions, reach) = limited;
            last_clean = Some((
                positions.clone(),
                camera,
                vertices,
                weights.clone(),
                reach.clone(),
            ));
        }
        if positions.iter().any(|p| !p.is_finite()) {
            return Err(FitError::NonFinite);
        }
        let p_step_ms = t1.elapsed().as_secs_f64() * 1e3;
        let target = DeformationTarget::new(space, &positions);
        let e_def = deformation_energy(space, &gradients, &target) / w_norm2;
        let projected: Vec<[f64; 2]> = vertices
            .iter()
            .map(|&v| camera.project(positions[v as usize]))
            .collect();
        let e_lan_px = result::squared_error_px(&projected, &landmarks.points, 0..68);
        let e_lan = e_lan_px * lan_norm;
        let rms_px = (e_lan_px / 68.0).sqrt();
        let converged =
            previous_e_def.is_some_and(|prev: f64| (prev - e_def).abs() < settings.epsilon);
        previous_e_def = Some(e_def);
        let last = reports.len() + 1 == settings.iterations;
        // w-step.
        let t2 = Instant::now();
        let mut w_report = None;
        if !converged && !last && !should_stop(FitPhase::BeforeWStep { iteration }) {
            let mut theta = weights.to_vec();
            let w_step_stop = || should_stop(FitPhase::WStep { iteration });
            quasi_newton.forget_last_step();
            let mut problem = WeightProblem {
                ridge: settings.weight_ridge * w_norm2,
                quasi_newton: std::mem::take(&mut quasi_newton),
                memo: std::mem::take(&mut blend_memo),
                stop: Some(&w_step_stop as &dyn Fn() -> bool),
                ..WeightProblem::new(space, &target, settings.w_step)
            };
            let lm = LmSettings {
                max_iterations: settings.w_step_iterations,
                energy_tolerance: settings.w_step_tolerance,
                ..LmSettings::default()
            };
            let report = levenberg_marquardt(&mut problem, &mut theta, &lm);
            // The blend at the final weights is the one LM evaluated last.
            gradients = problem.blend_at(&theta).gradients();
            quasi_newton = problem.quasi_newton;
            blend_memo = problem.memo;
            weights = Weights::from_slice(&theta);
            model_shape = Some(crate::deformation::reconstruct::reconstruct_from_gradients(
                space.precomputation(),
                &space.reference().positions,
                space.edge_weights(),
                &gradients,
                positions[space.anchor()],
            ));
            w_report = Some(report);
        }
        let w_step_ms = t2.elapsed().as_secs_f64() * 1e3;
        timing.camera_ms += camera_ms;
        timing.p_step_ms += p_step_ms;
        timing.w_step_ms += w_step_ms;
        reports.push(IterationReport {
            e_def,
            e_lan,
            rms_px,
            camera_ms,
            p_step_ms,
            w_step_ms,
            time_ms: t0.elapsed().as_secs_f64() * 1e3,
            w_step: w_report,
        });
        if converged {
            termination = Termination::Converged;
            break;
        }
        if !last && should_stop(FitPhase::AfterIteration { iteration }) {
            termination = Termination::Stopped {
                phase: stopped_in
                    .get()
                    .unwrap_or(FitPhase::AfterIteration { iteration }),
            };
            break;
        }
    }
    // The reach limit on the P'-step that gave the head returned; where it
    // changed the head, the last iteration's figures are of the new head.
    let mut limited_lan_norm = None;
    if let (false, Some((base, weight, lan_norm))) = (limit_each_step, &last_space_step) {
        let t = Instant::now();
        let term = LandmarkTerm {
            camera: &camera,
            vertices: &vertices,
            targets_up: &targets_up,
            weight: *weight,
        };
        let (limited, report) =
            reach_limit::limit_reach(space, &pre.space_basis, base, &term, positions);
        positions = limited;
        if report.is_some() {
            limited_lan_norm = Some(*lan_norm);
        }
        timing.p_step_ms += t.elapsed().as_secs_f64() * 1e3;
        reach = report;
    }
    let projected_px: Vec<[f64; 2]> = vertices
        .iter()
        .map(|&v| camera.project(positions[v as usize]))
        .collect();
    if let (Some(lan_norm), Some(last)) = (limited_lan_norm, reports.last_mut()) {
        let target = DeformationTarget::new(space, &positions);
        last.e_def = deformation_energy(space, &gradients, &target) / w_norm2;
        let e_lan_px = result::squared_error_px(&projected_px, &landmarks.points, 0..68);
        last.e_lan = e_lan_px * lan_norm;
        last.rms_px = (e_lan_px / 68.0).sqrt();
    }
    let rms_px = landmark_rms(&projected_px, &landmarks.points)?;
    timing.total_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(FitResult {
        positions,
        weights,
        camera,
        landmark_vertices: vertices,
        projected_px,
        rms_px,
        iterations: reports,
        timing_ms: timing,
        termination,
        image_size,
        reach_limit: reach,
    })
}
