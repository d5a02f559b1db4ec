//! What a fit returns: the head, its weights and camera, the landmark RMS,
//! per-iteration energies and timings, and what the reach limit did.

use glam::DVec3;
use serde::Serialize;

use super::camera::Camera;
use super::reach_limit::ReachLimit;
use super::{FitError, Termination};
use crate::deformation::Weights;
use crate::landmarks::InvalidLandmarks;
use crate::lm::LmReport;

/// Per-iteration figures.
#[derive(Clone, Debug, Serialize)]
pub struct IterationReport {
    /// Normalised `E_def` after the P'-step.
    pub e_def: f64,
    /// Normalised `E_lan` after the P'-step.
    pub e_lan: f64,
    /// Landmark RMS after the P'-step (pixels).
    pub rms_px: f64,
    pub camera_ms: f64,
    pub p_step_ms: f64,
    pub w_step_ms: f64,
    pub time_ms: f64,
    /// The w-step's LM outcome (none on the last iteration).
    pub w_step: Option<LmReport>,
}

/// Landmark RMS (pixels).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Rms {
    pub all: f64,
    /// Landmarks 17-67.
    pub inner: f64,
    /// Landmarks 0-16.
    pub jaw: f64,
}

/// Time spent in a fit (milliseconds; the report's `timing_ms` object keeps
/// the plain keys `total`, `camera`, `p_step`, `w_step`).
#[derive(Clone, Copy, Debug, Serialize, Default, PartialEq)]
pub struct Timing {
    /// The whole fit.
    #[serde(rename = "total")]
    pub total_ms: f64,
    /// Camera updates (Eq. 11-13), all iterations.
    #[serde(rename = "camera")]
    pub camera_ms: f64,
    /// P'-steps (Eq. 15), all iterations.
    #[serde(rename = "p_step")]
    pub p_step_ms: f64,
    /// w-steps (Eq. 9-10), all iterations.
    #[serde(rename = "w_step")]
    pub w_step_ms: f64,
}

/// The fitted caricature.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// P' (shape n, cm, ICT numbering), in the camera's world frame.
    pub positions: Vec<DVec3>,
    pub weights: Weights,
    pub camera: Camera,
    /// The 68 landmark vertices at the end (after the silhouette update).
    pub landmark_vertices: [u32; 68],
    /// Projected landmark vertices (image pixels, y down).
    pub projected_px: Vec<[f64; 2]>,
    pub rms_px: Rms,
    pub iterations: Vec<IterationReport>,
    pub timing_ms: Timing,
    /// Why the fit ended.
    pub termination: Termination,
    pub image_size: [u32; 2],
    /// What the reach limit held back, where the final P' crossed its own
    /// triangles away from the lips (`reach_limit`); `None` for a head
    /// that did not.
    pub reach_limit: Option<ReachLimit>,
}

impl FitResult {
    /// Whether the fit's [`StopCheck`](super::StopCheck) cut it short.
    pub fn stopped(&self) -> bool {
        matches!(self.termination, Termination::Stopped { .. })
    }
}

/// `sum_k |projected_k - targets_k|^2` over `range` (pixels^2): `E_lan` of
/// Eq. 14 before normalisation.
pub(super) fn squared_error_px(
    projected: &[[f64; 2]],
    targets: &[[f64; 2]],
    range: std::ops::Range<usize>,
) -> f64 {
    range
        .map(|k| {
            (projected[k][0] - targets[k][0]).powi(2) + (projected[k][1] - targets[k][1]).powi(2)
        })
        .sum()
}

fn rms_of(projected: &[[f64; 2]], targets: &[[f64; 2]], range: std::ops::Range<usize>) -> f64 {
    let n = range.len().max(1) as f64;
    (squared_error_px(projected, targets, range) / n).sqrt()
}

/// Landmark RMS of `projected` against `targets` (image pixels, 68 each).
pub fn landmark_rms(projected: &[[f64; 2]], targets: &[[f64; 2]]) -> Result<Rms, FitError> {
    for (what, points) in [("projected", projected), ("target", targets)] {
        if points.len() != 68 {
            return Err(FitError::Landmarks(InvalidLandmarks(format!(
                "landmark RMS needs 68 {what} points, got {}",
                points.len()
            ))));
        }
    }
    Ok(Rms {
        all: rms_of(projected, targets, 0..68),
        inner: rms_of(projected, targets, 17..68),
        jaw: rms_of(projected, targets, 0..17),
    })
}
