//! The document: the caricature image, the landmarks being edited (their
//! undo history and revision, [`LandmarkEditor`]), whether they changed
//! since the last save, the session file they were last saved to or opened
//! from, and the autosave of unsaved work (the files in
//! [`super::autosave`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::autosave::{self, AutosaveOffer};
use super::landmark_edit::LandmarkEditor;
use super::session::{EditorSettings, Session, SessionError};
use crate::io::landmarks::LandmarkError;
use crate::landmarks::Landmarks;

/// Why the document could not be saved.
#[derive(Debug, thiserror::Error)]
pub enum DocumentError {
    #[error("nothing to save yet")]
    Empty,
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error(transparent)]
    Landmarks(#[from] LandmarkError),
}

/// When and where unsaved work is autosaved.
struct Autosave {
    /// None: no autosave.
    path: Option<PathBuf>,
    /// The landmark revision last autosaved.
    saved_revision: Option<u64>,
    last: Instant,
    interval: Duration,
    /// The autosave the status line offers to restore.
    offer: Option<AutosaveOffer>,
}

/// The work being edited.
pub struct Document {
    image: Option<Arc<image::RgbaImage>>,
    image_path: Option<PathBuf>,
    editor: Option<LandmarkEditor>,
    /// The image came without landmarks before the space (and so the
    /// template) was ready: the template is placed when it is.
    template_pending: bool,
    /// The session file the work was last saved to or opened from (Save
    /// writes there without a dialog).
    session_path: Option<PathBuf>,
    autosave: Autosave,
    /// The Expressions panel's pose as sessions keep it (name to weight);
    /// a view setting: changing it alone marks nothing unsaved.
    expression_pose: BTreeMap<String, f32>,
}

impl Document {
    /// An empty document autosaved to `autosave_path` every `interval`.
    pub fn new(autosave_path: Option<PathBuf>, interval: Duration) -> Self {
        Self {
            image: None,
            image_path: None,
            editor: None,
            template_pending: false,
            session_path: None,
            autosave: Autosave {
                path: autosave_path,
                saved_revision: None,
                last: Instant::now(),
                interval,
                offer: None,
            },
            expression_pose: BTreeMap::new(),
        }
    }

    /// The pose that saved sessions (and autosaves) will carry.
    pub fn set_expression_pose(&mut self, pose: BTreeMap<String, f32>) {
        self.expression_pose = pose;
    }

    pub fn image(&self) -> Option<&Arc<image::RgbaImage>> {
        self.image.as_ref()
    }

    pub fn image_path(&self) -> Option<&Path> {
        self.image_path.as_deref()
    }

    pub fn image_size(&self) -> Option<[u32; 2]> {
        self.image.as_ref().map(|i| [i.width(), i.height()])
    }

    pub fn editor(&self) -> Option<&LandmarkEditor> {
        self.editor.as_ref()
    }

    pub fn editor_mut(&mut self) -> Option<&mut LandmarkEditor> {
        self.editor.as_mut()
    }

    pub fn landmarks(&self) -> Option<&Landmarks> {
        self.editor.as_ref().map(LandmarkEditor::landmarks)
    }

    /// Whether the landmarks differ from what was last saved.
    pub fn has_unsaved_changes(&self) -> bool {
        self.editor
            .as_ref()
            .is_some_and(LandmarkEditor::is_modified)
    }

    pub fn session_path(&self) -> Option<&Path> {
        self.session_path.as_deref()
    }

    /// Another image (its landmarks follow with [`Self::set_landmarks`] or
    /// [`Self::await_template`]); it has no session file until one is
    /// saved or opened.
    pub fn set_image(&mut self, path: PathBuf, image: image::RgbaImage) {
        self.image = Some(Arc::new(image));
        self.image_path = Some(path);
        self.session_path = None;
    }

    /// Edits `landmarks` from here (reset returns to them); no history,
    /// nothing unsaved.
    pub fn set_landmarks(&mut self, landmarks: Landmarks) {
        self.editor = Some(LandmarkEditor::new(landmarks));
        self.template_pending = false;
    }

    /// No landmarks until the template can be placed.
    pub fn await_template(&mut self) {
        self.editor = None;
        self.template_pending = true;
    }

    /// Whether the image waits for the template.
    pub fn awaits_template(&self) -> bool {
        self.template_pending
    }

    /// The work opened from (or saved to) the session file `path`.
    pub fn set_session_path(&mut self, path: Option<PathBuf>) {
        self.session_path = path;
    }

    /// The session as it would be saved now.
    pub fn current_session(&self, settings: &EditorSettings) -> Option<Session> {
        let editor = self.editor.as_ref()?;
        Some(
            Session::new(
                self.image_path.clone(),
                editor.landmarks(),
                settings.clone(),
            )
            .with_pose(&self.expression_pose),
        )
    }

    /// Saves the session to `path`, which becomes the session's file.
    pub fn save_session(
        &mut self,
        path: &Path,
        settings: &EditorSettings,
    ) -> Result<(), DocumentError> {
        let session = self.current_session(settings).ok_or(DocumentError::Empty)?;
        session.write(path)?;
        if let Some(editor) = &mut self.editor {
            editor.mark_saved();
        }
        self.session_path = Some(path.to_path_buf());
        Ok(())
    }

    /// Saves the landmarks (format by extension).
    pub fn save_landmarks(&mut self, path: &Path) -> Result<(), DocumentError> {
        let size = self.image_size();
        let (Some(editor), Some(size)) = (&mut self.editor, size) else {
            return Err(DocumentError::Empty);
        };
        editor.landmarks().write(path, Some(size))?;
        editor.mark_saved();
        Ok(())
    }

    // ----- autosave -----

    pub fn autosave_path(&self) -> Option<&Path> {
        self.autosave.path.as_deref()
    }

    pub fn autosave_interval(&self) -> Duration {
        self.autosave.interval
    }

    pub fn set_autosave_interval(&mut self, interval: Duration) {
        self.autosave.interval = interval;
    }

    /// Whether an autosave (or the one before it) is on disk to restore.
    pub fn has_autosave_file(&self) -> bool {
        self.autosave
            .path
            .as_deref()
            .is_some_and(|p| p.is_file() || autosave::previous_autosave_path(p).is_file())
    }

    /// Looks for the newest whole autosave to offer; returns why the
    /// newest is damaged, when it is.
    pub fn look_for_autosave(&mut self) -> Option<String> {
        let path = self.autosave.path.as_deref()?;
        let (offer, damaged) = autosave::last_good_autosave(path);
        self.autosave.offer = offer;
        damaged
    }

    /// The autosave the status line offers to restore.
    pub fn autosave_offer(&self) -> Option<&AutosaveOffer> {
        self.autosave.offer.as_ref()
    }

    /// The offer, taken (restored or ignored).
    pub fn take_autosave_offer(&mut self) -> Option<AutosaveOffer> {
        self.autosave.offer.take()
    }

    /// Writes the autosave if the work has unsaved changes not yet
    /// autosaved, and the interval has passed or `force`.
    pub fn autosave(&mut self, settings: &EditorSettings, force: bool) -> Result<(), SessionError> {
        let (Some(path), Some(editor)) = (&self.autosave.path, &self.editor) else {
            return Ok(());
        };
        let revision = editor.revision();
        if self.autosave.saved_revision == Some(revision) || !editor.is_modified() {
            return Ok(());
        }
        if !force && self.autosave.last.elapsed() < self.autosave.interval {
            return Ok(());
        }
        self.autosave.last = Instant::now();
        let Some(session) = self.current_session(settings) else {
            return Ok(());
        };
        autosave::write_autosave(path, &session)?;
        self.autosave.saved_revision = Some(revision);
        // The autosave offered at start is now the previous one.
        self.autosave.offer = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::LANDMARK_COUNT;

    fn document(dir: &Path) -> Document {
        let mut document = Document::new(
            Some(crate::app::session::autosave_path_in(dir)),
            Duration::from_secs(3600),
        );
        document.set_image(dir.join("face.png"), image::RgbaImage::new(100, 80));
        document.set_landmarks(Landmarks {
            points: vec![[10.0, 20.0]; LANDMARK_COUNT],
        });
        document
    }

    #[test]
    fn saving_clears_the_unsaved_state_and_names_the_session_file() {
        let dir = tempfile::tempdir().unwrap();
        let mut document = document(dir.path());
        let settings = EditorSettings::default();
        assert!(!document.has_unsaved_changes());
        assert!(document.session_path().is_none());
        let moved = [3usize].into();
        let editor = document.editor_mut().unwrap();
        editor.move_points(&moved, [1.0, 0.0], false);
        assert!(document.has_unsaved_changes());

        // A failed save changes nothing.
        let blocked = dir.path().join("file");
        std::fs::write(&blocked, b"").unwrap();
        let bad = blocked.join("a.session.json");
        assert!(document.save_session(&bad, &settings).is_err());
        assert!(document.has_unsaved_changes() && document.session_path().is_none());

        let path = dir.path().join("work.session.json");
        document.save_session(&path, &settings).unwrap();
        assert!(!document.has_unsaved_changes());
        assert_eq!(document.session_path(), Some(path.as_path()));
        let saved = Session::read(&path).unwrap();
        assert_eq!(saved.landmarks[3], [11.0, 20.0]);
        // Another image has no session file.
        document.set_image(dir.path().join("b.png"), image::RgbaImage::new(4, 4));
        assert!(document.session_path().is_none());
    }

    #[test]
    fn the_autosave_waits_for_the_interval_unless_forced() {
        let dir = tempfile::tempdir().unwrap();
        let mut document = document(dir.path());
        let settings = EditorSettings::default();
        let path = document.autosave_path().unwrap().to_path_buf();
        // Nothing unsaved: nothing written.
        document.autosave(&settings, true).unwrap();
        assert!(!path.exists());
        let moved = [5usize].into();
        let editor = document.editor_mut().unwrap();
        editor.move_points(&moved, [2.0, 0.0], false);
        document.autosave(&settings, false).unwrap();
        assert!(!path.exists(), "before the interval");
        document.autosave(&settings, true).unwrap();
        assert_eq!(Session::read(&path).unwrap().landmarks[5], [12.0, 20.0]);
        assert!(document.has_autosave_file());
        assert!(document.look_for_autosave().is_none());
        assert!(document.autosave_offer().is_some());
        // Still unsaved: autosaving is not saving.
        assert!(document.has_unsaved_changes());
    }
}
