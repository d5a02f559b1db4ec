//! Automatic landmarks ([`crate::detect`]: SeetaFace + dlib's regression
//! trees) for the image being edited, on a short-lived "detect" thread so
//! the window stays live while the model loads and runs. dlib's model
//! (about 100 MB) is read on the first detection and shared by the later
//! ones ([`SharedDetector`]).

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};

use crate::detect::{DetectError, DetectOptions, LandmarkDetector};
use crate::landmarks::Landmarks;

/// The detector (SeetaFace and dlib's model), loaded once, on the first
/// detection's thread, and shared by every later detection. A failed load
/// (no model yet) is not kept: the next detection tries again.
#[derive(Clone, Default)]
pub struct SharedDetector {
    detector: Arc<Mutex<Option<Arc<LandmarkDetector>>>>,
    loads: Arc<AtomicUsize>,
}

impl SharedDetector {
    /// The loaded detector, loading it first if needed (a concurrent caller
    /// waits for the same load).
    pub fn get_or_load(&self) -> Result<Arc<LandmarkDetector>, DetectError> {
        let mut slot = self.detector.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(detector) = &*slot {
            return Ok(detector.clone());
        }
        let detector = Arc::new(LandmarkDetector::new(DetectOptions::default())?);
        self.loads.fetch_add(1, Ordering::SeqCst);
        *slot = Some(detector.clone());
        Ok(detector)
    }

    /// How many times the model was read (1 after any number of
    /// successful detections).
    pub fn loads(&self) -> usize {
        self.loads.load(Ordering::SeqCst)
    }
}

/// A detection running for one image.
pub struct DetectionJob {
    /// The image it runs on (its result is dropped if another is open).
    pub image_path: PathBuf,
    /// Started on its own when the image was opened: the result replaces
    /// the template only if the landmarks were not edited meanwhile.
    pub automatic: bool,
    /// The landmark revision when it started.
    pub revision: u64,
    receiver: Receiver<Result<Landmarks, String>>,
}

impl DetectionJob {
    /// Starts detecting; `repaint` wakes the UI when done. None if the
    /// thread could not start.
    pub fn start(
        detector: SharedDetector,
        image: Arc<image::RgbaImage>,
        image_path: PathBuf,
        automatic: bool,
        revision: u64,
        repaint: impl Fn() + Send + 'static,
    ) -> Option<Self> {
        let (sender, receiver) = mpsc::sync_channel(1);
        std::thread::Builder::new()
            .name("detect".into())
            .spawn(move || {
                let result = detector
                    .get_or_load()
                    .and_then(|d| d.detect(&image))
                    .map(|d| d.largest().landmarks.clone())
                    .map_err(|e| e.to_string());
                let _ = sender.send(result);
                repaint();
            })
            .ok()?;
        Some(Self {
            image_path,
            automatic,
            revision,
            receiver,
        })
    }

    /// The outcome once it is there.
    pub fn poll(&self) -> Option<Result<Landmarks, String>> {
        match self.receiver.try_recv() {
            Ok(result) => Some(result),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err("the detection thread ended".into())),
        }
    }
}
