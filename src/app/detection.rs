//! Automatic landmarks ([`crate::detect`]: SeetaFace + dlib's regression
//! trees) for the image being edited, on a short-lived "detect" thread so
//! the window stays live while the model loads and runs.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, TryRecvError};

use crate::detect::{DetectOptions, detect_landmarks};
use crate::io::landmarks::Landmarks;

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
                let result = detect_landmarks(&image, &DetectOptions::default())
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
