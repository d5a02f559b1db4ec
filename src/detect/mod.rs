//! Automatic 68-point landmarks for a new caricature, with a fallback that
//! always works.
//!
//! - [`face_detector`]: face boxes from SeetaFace (the `rustface` crate, its
//!   model embedded);
//! - [`shape_predictor`]: dlib's 68-point ensemble of regression trees
//!   (Kazemi and Sullivan 2014), our own code reading dlib's
//!   `shape_predictor_68_face_landmarks.dat` (not shipped: Debian's
//!   `libdlib-data` or a path the user gives; its iBUG 300-W training data
//!   allows no commercial use, see [`LICENCE_NOTE`]);
//! - [`refine`]: the trees run from a placement of the mean template
//!   ([`crate::landmarks::template`]: from two eye centres or a face box).
//!
//! [`LandmarkDetector`] holds both models for repeated use (the editor);
//! [`detect_landmarks`] is the one-call form.
//!
//! Coordinates everywhere: image pixels, x right, y down, origin at the
//! top-left pixel's centre (the convention of [`crate::landmarks`] and of dlib).

pub mod face_detector;
pub mod refine;
pub mod shape_predictor;

use std::path::PathBuf;

use image::{GrayImage, RgbaImage};

use crate::landmarks::Landmarks;

pub use face_detector::{DetectedFace, DetectorSettings, FaceDetector};
pub use shape_predictor::{ModelError, ShapePredictor, locate_model};

/// The licence warning to show wherever the automatic landmarks are offered.
pub const LICENCE_NOTE: &str = "Automatic landmarks use dlib's shape_predictor_68_face_landmarks.dat, \
     trained on the iBUG 300-W data set, whose licence excludes commercial use.";

/// A face box in image pixels with dlib's `rectangle` semantics: `left`,
/// `top`, `right`, `bottom` are the coordinates of the first and last pixel
/// centres covered (inclusive), so the width in pixels is
/// `right - left + 1`. The shape predictor maps the box-normalised point
/// (0, 0) to (left, top) and (1, 1) to (right, bottom).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceBox {
    pub left: f64,
    pub top: f64,
    pub right: f64,
    pub bottom: f64,
}

impl FaceBox {
    /// From a top-left pixel and a size in pixels (`x, y, width, height`).
    pub fn from_xywh(x: f64, y: f64, width: f64, height: f64) -> Self {
        Self {
            left: x,
            top: y,
            right: x + width - 1.0,
            bottom: y + height - 1.0,
        }
    }

    /// Width in pixels (`right - left + 1`).
    pub fn width(&self) -> f64 {
        self.right - self.left + 1.0
    }

    /// Height in pixels (`bottom - top + 1`).
    pub fn height(&self) -> f64 {
        self.bottom - self.top + 1.0
    }

    /// Area in square pixels.
    pub fn area(&self) -> f64 {
        self.width() * self.height()
    }

    /// The centre (pixels).
    pub fn centre(&self) -> [f64; 2] {
        [
            0.5 * (self.left + self.right),
            0.5 * (self.top + self.bottom),
        ]
    }

    /// `[x0, y0, x1, y1]` = `[left, top, right, bottom]`.
    pub fn to_array(&self) -> [f64; 4] {
        [self.left, self.top, self.right, self.bottom]
    }
}

/// dlib's intensity of an RGBA image: `(r + g + b) / 3` (integer division;
/// alpha ignored), what dlib's predictor reads from an RGB image.
pub fn to_dlib_gray(image: &RgbaImage) -> GrayImage {
    GrayImage::from_fn(image.width(), image.height(), |x, y| {
        let p = image.get_pixel(x, y).0;
        image::Luma([((p[0] as u32 + p[1] as u32 + p[2] as u32) / 3) as u8])
    })
}

/// SeetaFace's box (square, roughly brows to chin) mapped to the box dlib's
/// predictor expects (that of dlib's own HOG detector, which it was trained
/// with): the side scaled by [`DLIB_BOX_SCALE`], the centre moved down by
/// [`DLIB_BOX_DY`] of the new side. The first refine pass then corrects what
/// the two conventions differ by on a given face.
pub fn dlib_box_from_detector(b: FaceBox) -> FaceBox {
    let side = 0.5 * (b.width() + b.height()) * DLIB_BOX_SCALE;
    let [cx, cy] = b.centre();
    let cy = cy + DLIB_BOX_DY * side;
    FaceBox::from_xywh(cx - 0.5 * (side - 1.0), cy - 0.5 * (side - 1.0), side, side)
}

/// Side of dlib's box over SeetaFace's for the same face: the mean over the
/// three fixture images on which both detectors found the face (0.91, 1.00,
/// 0.92; tools/record_dlib_reference.py records dlib's boxes).
pub const DLIB_BOX_SCALE: f64 = 0.94;
/// Downward shift of dlib's box centre from SeetaFace's, in dlib box sides
/// (same images: 0.08, -0.01, 0.15).
pub const DLIB_BOX_DY: f64 = 0.07;

/// Options of [`detect_landmarks`] / [`LandmarkDetector`].
#[derive(Clone, Debug, PartialEq)]
pub struct DetectOptions {
    /// The dlib model file; `None` searches the default places
    /// ([`shape_predictor::default_model_paths`]).
    pub model_path: Option<PathBuf>,
    /// Face detector settings.
    pub detector: DetectorSettings,
    /// Refine passes after the first prediction in the detector's box: each
    /// re-runs the cascade in an upright frame fitted to the previous
    /// points ([`refine::refine`]). 0 gives dlib's plain output.
    pub refine_passes: usize,
}

impl Default for DetectOptions {
    fn default() -> Self {
        Self {
            model_path: None,
            detector: DetectorSettings::default(),
            refine_passes: 1,
        }
    }
}

/// One face: its boxes, score and 68 landmarks.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceLandmarks {
    /// The box SeetaFace found (image pixels).
    pub detector_box: FaceBox,
    /// The box the predictor ran in ([`dlib_box_from_detector`]).
    pub face_box: FaceBox,
    /// SeetaFace's score.
    pub score: f64,
    /// 68 points, image pixels, not rounded.
    pub landmarks: Landmarks,
}

/// Every face found in an image, largest first (never empty: no face is
/// [`DetectError::NoFace`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    pub faces: Vec<FaceLandmarks>,
    /// Image width and height (pixels).
    pub image_size: [u32; 2],
}

impl Detection {
    /// The largest face.
    pub fn largest(&self) -> &FaceLandmarks {
        &self.faces[0]
    }
}

/// Why automatic landmarks failed; every case has the eye-click or face-box
/// fallback ([`crate::landmarks::template::place_from_eyes`], [`crate::landmarks::template::place_in_box`]).
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// The dlib model file is not at any place tried.
    #[error(
        "dlib's landmark model {} was not found (tried {}); {}",
        shape_predictor::MODEL_FILE_NAME,
        tried.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
        shape_predictor::MODEL_HINT
    )]
    ModelMissing { tried: Vec<PathBuf> },
    /// The model file exists but cannot be read or is not a valid model.
    #[error(
        "{}: dlib's landmark model is unreadable ({reason}); replace it: {}",
        path.display(),
        shape_predictor::MODEL_HINT
    )]
    ModelUnreadable { path: PathBuf, reason: String },
    /// The detector found no face.
    #[error("no face found in the {width}x{height} image")]
    NoFace { width: u32, height: u32 },
    /// A start shape for the cascade with the wrong number of points.
    #[error("the start shape has {found} points, the landmark model needs {expected}")]
    PointCount { expected: usize, found: usize },
}

impl From<ModelError> for DetectError {
    fn from(e: ModelError) -> Self {
        match e {
            ModelError::NotFound { tried } => Self::ModelMissing { tried },
            ModelError::Read { path, source } => Self::ModelUnreadable {
                path,
                reason: source.to_string(),
            },
            ModelError::Corrupt { path, offset, what } => Self::ModelUnreadable {
                path,
                reason: format!(
                    "not a valid dlib 68-point shape predictor: at byte {offset}: {what}"
                ),
            },
        }
    }
}

/// Both models, loaded once: SeetaFace (embedded) and dlib's predictor.
/// `Send + Sync`: one detector can serve a worker thread.
pub struct LandmarkDetector {
    detector: FaceDetector,
    predictor: ShapePredictor,
    options: DetectOptions,
}

impl LandmarkDetector {
    /// Loads the dlib model (about a second for its 100 MB) and prepares the
    /// face detector.
    pub fn new(options: DetectOptions) -> Result<Self, DetectError> {
        let predictor = ShapePredictor::locate_and_load(options.model_path.as_deref())?;
        Ok(Self::with_predictor(predictor, options))
    }

    /// With a predictor already loaded.
    pub fn with_predictor(predictor: ShapePredictor, options: DetectOptions) -> Self {
        Self {
            detector: FaceDetector::new(options.detector.clone()),
            predictor,
            options,
        }
    }

    /// The dlib predictor (for [`refine::refine`] and its mean shape).
    pub fn predictor(&self) -> &ShapePredictor {
        &self.predictor
    }

    /// The face detector.
    pub fn face_detector(&self) -> &FaceDetector {
        &self.detector
    }

    /// Every face in the image with its 68 landmarks, largest first.
    pub fn detect(&self, image: &RgbaImage) -> Result<Detection, DetectError> {
        self.detect_gray(&to_dlib_gray(image))
    }

    /// [`LandmarkDetector::detect`] on a gray image (dlib intensities).
    pub fn detect_gray(&self, gray: &GrayImage) -> Result<Detection, DetectError> {
        let found = self.detector.detect(gray);
        if found.is_empty() {
            return Err(DetectError::NoFace {
                width: gray.width(),
                height: gray.height(),
            });
        }
        let faces = found
            .into_iter()
            .map(|f| {
                let face_box = dlib_box_from_detector(f.face_box);
                FaceLandmarks {
                    detector_box: f.face_box,
                    face_box,
                    score: f.score,
                    landmarks: self.landmarks_in_box(gray, face_box),
                }
            })
            .collect();
        Ok(Detection {
            faces,
            image_size: [gray.width(), gray.height()],
        })
    }

    /// The predictor in a given box, then the refine passes of the options.
    pub fn landmarks_in_box(&self, gray: &GrayImage, face_box: FaceBox) -> Landmarks {
        let mut lm = self.predictor.predict(gray, face_box);
        for _ in 0..self.options.refine_passes {
            lm = refine::refine(&self.predictor, gray, &lm)
                .expect("predict gives the model's number of points, which refine takes");
        }
        lm
    }
}

// The editor detects on a worker thread and may share one detector.
const _: fn() = || {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<LandmarkDetector>();
};

/// Every face in `image` with its 68 landmarks (image pixels), largest
/// first. Loads the models on each call; keep a [`LandmarkDetector`] to
/// detect in several images.
pub fn detect_landmarks(
    image: &RgbaImage,
    options: &DetectOptions,
) -> Result<Detection, DetectError> {
    LandmarkDetector::new(options.clone())?.detect(image)
}
