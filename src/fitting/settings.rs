//! The settings of Algorithm 1 (`FitSettings`) and their choices: the
//! P'-step's method, the camera's landmarks, the w-step's ridge.

use serde::Serialize;

use crate::deformation::extract_weights::WStepMethod;

/// Canonical face width in pixels for normalising `E_lan`.
pub const CANONICAL_FACE_PIXELS: f64 = 1000.0;

/// How the P'-step is solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PStepMethod {
    /// Woodbury update of the fixed factorisation.
    Woodbury,
    /// Assemble and factor the full 3n x 3n matrix every iteration.
    Refactor,
    /// Over smooth space deformations of the weights' face
    /// (`space_correction`; docs/fitting.md, "The clean head").
    Space,
}

/// Which landmarks the camera update fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraLandmarks {
    /// All 68 (the paper).
    All,
    /// The inner landmarks (17-67): the jaw line is a silhouette that moves
    /// with the pose and the jaw with expression, and fitting the pose to it
    /// biases the pose (docs/fitting.md, "Camera from the weights' face": rotation error 2.1-3.3 degrees with
    /// all 68, 2.4-2.8 with these).
    Inner,
    /// Brows, nose and eyes (17-47).
    UpperFace,
}

impl CameraLandmarks {
    pub fn indices(self) -> std::ops::Range<usize> {
        match self {
            Self::All => 0..68,
            Self::Inner => 17..68,
            Self::UpperFace => 17..48,
        }
    }
}

/// Default `gamma / W^2` of the w-step's ridge (docs/fitting.md, "The clean head": crossing
/// triangles and folds against gamma).
pub const DEFAULT_WEIGHT_RIDGE: f64 = 3e-2;

/// Settings of Algorithm 1.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct FitSettings {
    /// `lambda` of Eq. 14 (paper: 0.01), on the normalised energies.
    pub lambda: f64,
    /// Maximum iterations (paper: 4).
    pub iterations: usize,
    /// Stop when `|Delta E_def|` (normalised) falls below this (paper: 1e-2).
    pub epsilon: f64,
    /// Update the jaw-line landmarks along the silhouette (Sec. 5.1).
    pub silhouette: bool,
    /// The landmarks the camera update fits.
    pub camera_landmarks: CameraLandmarks,
    pub p_step: PStepMethod,
    pub w_step: WStepMethod,
    /// LM iterations allowed in one w-step.
    pub w_step_iterations: usize,
    /// A w-step's LM stops when an accepted step lowers E_def by less than
    /// this fraction.
    pub w_step_tolerance: f64,
    /// `gamma / W^2`: the w-step minimises `E_def + gamma |w|^2` (on the
    /// normalised energy); 0 is the paper's w-step.
    pub weight_ridge: f64,
    /// Hold back the landmarks next to where the final P' would cross its
    /// own triangles away from the lips, by as little as clears them
    /// (`reach_limit`; docs/fitting.md, "The reach limit"); off, every
    /// landmark is met as Eq. 15 alone meets it, crossings or not.
    #[serde(default = "enabled")]
    pub reach_limit: bool,
    /// Run the fit's split passes (blend, pull-back, space correction) on
    /// the calling thread alone instead of two threads: for fits run side by
    /// side (`batch`'s workers). The results are bit-identical either way, so
    /// it is not written into reports.
    #[serde(skip)]
    pub single_thread: bool,
}

fn enabled() -> bool {
    true
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            lambda: 0.01,
            iterations: 4,
            epsilon: 1e-2,
            silhouette: true,
            camera_landmarks: CameraLandmarks::Inner,
            p_step: PStepMethod::Space,
            w_step: WStepMethod::Bfgs,
            w_step_iterations: 30,
            w_step_tolerance: 1e-4,
            weight_ridge: DEFAULT_WEIGHT_RIDGE,
            reach_limit: true,
            single_thread: false,
        }
    }
}

impl FitSettings {
    /// The plain path: the dense-Jacobian LM w-step (the same P'-step as the
    /// default, so both solve the same problem; the benchmarks' ratio).
    pub fn plain() -> Self {
        Self {
            p_step: PStepMethod::Space,
            w_step: WStepMethod::DenseJacobian,
            ..Self::default()
        }
    }
}
