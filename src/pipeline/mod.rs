//! The whole job on files: read an image and its landmarks, fit, write the
//! textured mesh and the report. Shared by `caricature3d fit`, `batch` and
//! the editor's export, so they write exactly the same files.
//!
//! Here: [`fit_for_export`] (the one fit of `fit`, `batch` and the editor's
//! final solve), the exaggeration and the report. [`assemble`]: the head and
//! its parts as named objects; [`write`](mod@write): OBJ / glTF with morph targets and
//! animation; [`head_objects`](mod@head_objects): what the editor's viewport shows (the same
//! objects). Their items are re-exported here. [`drawn_head_agreement`](mod@drawn_head_agreement):
//! how much of the drawing the head gives back from the fitted camera.

pub mod assemble;
pub mod batch;
pub mod drawn_head_agreement;
pub mod head_objects;
pub mod write;

pub use assemble::*;
pub use head_objects::*;
pub use write::*;

use serde::Serialize;

use crate::deformation::DeformationSpace;
use crate::export::ExportError;
use crate::expressions::ExpressionError;
use crate::fitting::reach_limit::ReachLimit;
use crate::fitting::{
    CameraReport, FitError, FitPrecomputation, FitResult, FitSettings, IterationReport, Rms,
    Timing, fit,
};
use crate::landmarks::Landmarks;
use crate::parts::PartsError;

/// The JSON report of a fit (schema in docs/fitting.md, "The report").
#[derive(Serialize)]
pub struct FitReport<'a> {
    pub image_size: [u32; 2],
    pub settings: &'a FitSettings,
    pub camera: CameraReport,
    pub landmark_vertices: Vec<u32>,
    pub landmarks_px: &'a [[f64; 2]],
    pub projected_px: &'a [[f64; 2]],
    pub rms_px: Rms,
    pub iterations: &'a [IterationReport],
    pub weights: WeightsReport<'a>,
    pub timing_ms: Timing,
    /// What the reach limit held back (`null` where the head did not cross).
    pub reach_limit: Option<&'a ReachLimit>,
}

#[derive(Serialize)]
pub struct WeightsReport<'a> {
    pub names: &'a [String],
    pub rotation: &'a [f64],
    pub scale: &'a [f64],
}

/// The report of `result` for `landmarks_px`.
pub fn fit_report<'a>(
    space: &'a DeformationSpace,
    result: &'a FitResult,
    landmarks_px: &'a [[f64; 2]],
    settings: &'a FitSettings,
) -> FitReport<'a> {
    FitReport {
        image_size: result.image_size,
        settings,
        camera: result.camera.report(),
        landmark_vertices: result.landmark_vertices.to_vec(),
        landmarks_px,
        projected_px: &result.projected_px,
        rms_px: result.rms_px,
        iterations: &result.iterations,
        weights: WeightsReport {
            names: space.basis_names(),
            rotation: &result.weights.rotation,
            scale: &result.weights.scale,
        },
        timing_ms: result.timing_ms,
        reach_limit: result.reach_limit.as_ref(),
    }
}

/// The face rebuilt from `k * w`, moved (best similarity on the landmark
/// vertices) onto the fitted mesh so it stays in the camera frame.
pub fn exaggerated_positions(
    space: &DeformationSpace,
    result: &FitResult,
    k: f64,
) -> Result<Vec<glam::DVec3>, PipelineError> {
    let p = space.reconstruct(&result.weights.scaled(k))?;
    let from: Vec<glam::DVec3> = result
        .landmark_vertices
        .iter()
        .map(|&v| p[v as usize])
        .collect();
    let to: Vec<glam::DVec3> = result
        .landmark_vertices
        .iter()
        .map(|&v| result.positions[v as usize])
        .collect();
    let (s, r, t) = crate::mesh::similarity_transform(&from, &to, true);
    Ok(p.iter().map(|q| s * (r * *q) + t).collect())
}

/// Errors of the file pipeline.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Export(#[from] ExportError),
    #[error(transparent)]
    Space(#[from] crate::deformation::SpaceError),
    #[error(transparent)]
    Parts(#[from] PartsError),
    #[error(transparent)]
    Expressions(#[from] ExpressionError),
    #[error("no texture was baked for the object {0:?}")]
    MissingTexture(String),
    #[error("an animation needs the expression morph targets (drop --no-expressions)")]
    AnimationWithoutTargets,
}

/// Fits `landmarks` exactly as `caricature3d fit` does: from `w = 0`, with
/// `settings` as given, to the end unless `should_stop` says so (the
/// result's `termination` then says where; the CLI never stops). The
/// editor's fit after a drag is this call too, so its preview is the export.
pub fn fit_for_export(
    space: &DeformationSpace,
    pre: &FitPrecomputation,
    landmarks: &Landmarks,
    image_size: [u32; 2],
    settings: &FitSettings,
    should_stop: &dyn crate::fitting::StopCheck,
) -> Result<FitResult, FitError> {
    fit(
        space,
        pre,
        landmarks,
        image_size,
        settings,
        None,
        should_stop,
    )
}
