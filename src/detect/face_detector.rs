//! Face boxes from SeetaFace's funnel-structured cascade (the `rustface`
//! crate), with its frontal model embedded at build time from the rustface
//! package (BSD 2-Clause, see `SEETAFACE-LICENSE.txt` beside this file and
//! `build.rs`).
//!
//! Images are shrunk before detection (triangle filter) to the smallest size at
//! which a face of `min_face_fraction` of the shorter image side still fills
//! SeetaFace's 40 px window, and at most [`DetectorSettings::max_side`] on the
//! longest side; the boxes are scaled back. Faces smaller than that fraction
//! are not searched for. This keeps a detection near 0.1 s whatever the
//! image size.

use image::GrayImage;

use crate::detect::FaceBox;

/// SeetaFace's detection window (pixels).
const WINDOW: f64 = 40.0;

/// SeetaFace's frontal face model, as shipped in the rustface crate.
static SEETA_MODEL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/seeta_fd_frontal_v1.0.bin"));

/// Settings of the face detector.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectorSettings {
    /// Longest image side (pixels) the detector works at at most.
    pub max_side: u32,
    /// Smallest face searched for, as a fraction of the shorter image side
    /// (the image is shrunk until such a face is 40 px wide).
    pub min_face_fraction: f64,
    /// SeetaFace's score threshold (its README suggests 2.0; smaller finds
    /// more faces and more false ones).
    pub score_threshold: f64,
    /// Scale step between pyramid levels, in (0.1, 0.99).
    pub pyramid_scale: f32,
    /// Sliding window step (pixels at each pyramid level).
    pub window_step: u32,
}

impl Default for DetectorSettings {
    fn default() -> Self {
        Self {
            max_side: 800,
            min_face_fraction: 0.05,
            score_threshold: 2.0,
            pyramid_scale: 0.8,
            window_step: 4,
        }
    }
}

/// One face found by the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectedFace {
    /// SeetaFace's square box in image pixels (dlib-style inclusive corners,
    /// see [`FaceBox`]).
    pub face_box: FaceBox,
    /// SeetaFace's confidence score (larger is surer; those returned are at
    /// least the threshold).
    pub score: f64,
}

/// The SeetaFace detector (the embedded model, parsed once).
pub struct FaceDetector {
    model: rustface::Model,
    settings: DetectorSettings,
}

impl FaceDetector {
    /// The detector with the embedded model.
    pub fn new(settings: DetectorSettings) -> Self {
        let model = rustface::read_model(SEETA_MODEL)
            .expect("the embedded SeetaFace model is valid (it ships with the program)");
        Self { model, settings }
    }

    /// The settings in use.
    pub fn settings(&self) -> &DetectorSettings {
        &self.settings
    }

    /// Faces in a gray image (any size), largest first.
    pub fn detect(&self, gray: &GrayImage) -> Vec<DetectedFace> {
        let (w, h) = gray.dimensions();
        if w == 0 || h == 0 {
            return Vec::new();
        }
        // SeetaFace scans every pyramid level from the full size down, so
        // the work size is the smallest at which the smallest face searched
        // for still fills its 40 px window.
        let (longest, shortest) = (w.max(h) as f64, w.min(h) as f64);
        let smallest_face = self.settings.min_face_fraction.max(1e-3) * shortest;
        let scale = (self.settings.max_side as f64 / longest)
            .min(WINDOW / smallest_face)
            .min(1.0);
        let work = if scale < 1.0 {
            let nw = ((w as f64 * scale).round() as u32).max(1);
            let nh = ((h as f64 * scale).round() as u32).max(1);
            image::imageops::resize(gray, nw, nh, image::imageops::FilterType::Triangle)
        } else {
            gray.clone()
        };
        let (ww, wh) = work.dimensions();
        // Smaller than the window: no face SeetaFace can see.
        if (ww.min(wh) as f64) < WINDOW {
            return Vec::new();
        }
        let min_face = ((self.settings.min_face_fraction * ww.min(wh) as f64).round() as u32)
            .clamp(20, ww.min(wh));
        let mut detector = rustface::create_detector_with_model(self.model.clone());
        detector.set_min_face_size(min_face);
        detector.set_score_thresh(self.settings.score_threshold.max(1e-6));
        detector.set_pyramid_scale_factor(self.settings.pyramid_scale.clamp(0.1, 0.99));
        detector.set_slide_window_step(
            self.settings.window_step.max(1),
            self.settings.window_step.max(1),
        );
        let data = rustface::ImageData::new(work.as_raw(), ww, wh);
        let mut faces: Vec<DetectedFace> = detector
            .detect(&data)
            .into_iter()
            .map(|f| {
                let b = f.bbox();
                let inv = 1.0 / scale;
                let (x, y) = (b.x() as f64 * inv, b.y() as f64 * inv);
                let (bw, bh) = (b.width() as f64 * inv, b.height() as f64 * inv);
                DetectedFace {
                    face_box: FaceBox::from_xywh(x, y, bw, bh),
                    score: f.score(),
                }
            })
            .collect();
        faces.sort_by(|a, b| b.face_box.area().total_cmp(&a.face_box.area()));
        faces
    }
}
