//! File dialogs (rfd, on a short-lived "file-dialog" thread so the UI never
//! freezes) and what a path is by its name.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver};

use super::session::{SESSION_SUFFIX, is_session_path};

/// What a dialog is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogPurpose {
    OpenImage,
    OpenLandmarks,
    SaveLandmarks,
    ExportObj,
    ExportGlb,
    OpenSession,
    SaveSession,
    OpenRecording,
}

/// The kinds of file the editor opens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Image,
    Landmarks,
    Session,
    /// A face-capture recording (Live Link Face or plain CSV).
    Recording,
}

pub const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "webp", "bmp", "gif"];
pub const LANDMARK_EXTENSIONS: [&str; 3] = ["txt", "pts", "json"];

/// A file's kind by its name (`*.session.json` is a session, other `.json`
/// landmarks).
pub fn file_kind(path: &Path) -> Option<FileKind> {
    if is_session_path(path) {
        return Some(FileKind::Session);
    }
    let ext = path.extension()?.to_string_lossy().to_lowercase();
    if IMAGE_EXTENSIONS.contains(&ext.as_str()) {
        Some(FileKind::Image)
    } else if LANDMARK_EXTENSIONS.contains(&ext.as_str()) {
        Some(FileKind::Landmarks)
    } else if ext == "csv" {
        Some(FileKind::Recording)
    } else {
        None
    }
}

/// At most one dialog open at a time.
#[derive(Default)]
pub struct FileDialogs {
    pending: Option<(DialogPurpose, Receiver<Option<PathBuf>>)>,
}

impl FileDialogs {
    pub fn is_open(&self) -> bool {
        self.pending.is_some()
    }

    /// Opens a dialog; `repaint` wakes the UI when it closes. Returns false
    /// if one is already open.
    pub fn open(
        &mut self,
        purpose: DialogPurpose,
        start_dir: Option<PathBuf>,
        suggested_name: Option<String>,
        repaint: impl Fn() + Send + 'static,
    ) -> bool {
        if self.pending.is_some() {
            return false;
        }
        let (sender, receiver) = mpsc::sync_channel(1);
        let spawned = std::thread::Builder::new()
            .name("file-dialog".into())
            .spawn(move || {
                let mut dialog = rfd::FileDialog::new();
                if let Some(dir) = start_dir {
                    dialog = dialog.set_directory(dir);
                }
                if let Some(name) = suggested_name {
                    dialog = dialog.set_file_name(name);
                }
                let session_ext = SESSION_SUFFIX.trim_start_matches('.');
                let picked = match purpose {
                    DialogPurpose::OpenImage => dialog
                        .set_title("Open a caricature image")
                        .add_filter("images", &IMAGE_EXTENSIONS)
                        .pick_file(),
                    DialogPurpose::OpenLandmarks => dialog
                        .set_title("Open landmarks")
                        .add_filter("landmarks", &LANDMARK_EXTENSIONS)
                        .pick_file(),
                    DialogPurpose::SaveLandmarks => dialog
                        .set_title("Save landmarks (.txt, .pts or .json)")
                        .add_filter("landmarks", &LANDMARK_EXTENSIONS)
                        .save_file(),
                    DialogPurpose::ExportObj => dialog
                        .set_title("Export OBJ")
                        .add_filter("Wavefront OBJ", &["obj"])
                        .save_file(),
                    DialogPurpose::ExportGlb => dialog
                        .set_title("Export GLB")
                        .add_filter("glTF binary", &["glb"])
                        .save_file(),
                    DialogPurpose::OpenSession => dialog
                        .set_title("Open a session")
                        .add_filter("session", &[session_ext, "json"])
                        .pick_file(),
                    DialogPurpose::SaveSession => dialog
                        .set_title("Save the session")
                        .add_filter("session", &[session_ext, "json"])
                        .save_file(),
                    DialogPurpose::OpenRecording => dialog
                        .set_title("Open a recording (Live Link Face or plain CSV)")
                        .add_filter("recording", &["csv"])
                        .pick_file(),
                };
                let _ = sender.send(picked);
                repaint();
            });
        if spawned.is_err() {
            return false;
        }
        self.pending = Some((purpose, receiver));
        true
    }

    /// A closed dialog's purpose and choice (None: cancelled).
    pub fn poll(&mut self) -> Option<(DialogPurpose, Option<PathBuf>)> {
        let (purpose, receiver) = self.pending.as_ref()?;
        let purpose = *purpose;
        match receiver.try_recv() {
            Ok(picked) => {
                self.pending = None;
                Some((purpose, picked))
            }
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => {
                self.pending = None;
                Some((purpose, None))
            }
        }
    }
}

/// `path` with `extension` if it has none (dialogs may return bare names).
pub fn with_default_extension(path: PathBuf, extension: &str) -> PathBuf {
    if path.extension().is_some() {
        path
    } else {
        path.with_extension(extension)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_by_name() {
        assert_eq!(file_kind(Path::new("a/b.PNG")), Some(FileKind::Image));
        assert_eq!(file_kind(Path::new("b.pts")), Some(FileKind::Landmarks));
        assert_eq!(file_kind(Path::new("b.json")), Some(FileKind::Landmarks));
        assert_eq!(
            file_kind(Path::new("b.session.json")),
            Some(FileKind::Session)
        );
        assert_eq!(file_kind(Path::new("b.obj")), None);
        assert_eq!(file_kind(Path::new("take.CSV")), Some(FileKind::Recording));
        assert_eq!(
            with_default_extension("x".into(), "glb"),
            PathBuf::from("x.glb")
        );
    }
}
