//! Opening, saving and exporting: images, landmark files, sessions (and
//! the autosave), recordings, the OBJ / GLB export, and the file dialogs
//! that ask for them. An open that would replace unsaved work waits on
//! [`super::unsaved`]; errors show in the window and leave the work as it
//! was.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::EditorApp;
use super::expressions_panel::RECORDING_FPS;
use super::files::{DialogPurpose, FileKind, file_kind, with_default_extension};
use super::session::{self, Session};
use super::solver_worker::ExportRequest;
use super::unsaved::PendingAction;
use crate::expressions::read_recording;
use crate::io::image_file::load_image;
use crate::landmarks::Landmarks;

impl EditorApp {
    /// Looks for the newest whole autosave to offer (a damaged one is an
    /// error line and the previous one is offered); false if there is none.
    pub(super) fn offer_autosave(&mut self) -> bool {
        if let Some(damaged) = self.document.look_for_autosave() {
            self.notices
                .error(format!("the autosave is damaged: {damaged}"));
        }
        self.document.autosave_offer().is_some()
    }

    /// Opens the newest autosave that reads back whole (the previous one if
    /// the last is damaged); false if there is none. Saving it asks for a
    /// session file of its own.
    pub fn restore_autosave(&mut self) -> bool {
        if !self.offer_autosave() {
            self.notices
                .error("there is no autosaved session to restore");
            return false;
        }
        let Some(offer) = self.document.take_autosave_offer() else {
            return false;
        };
        self.open_session(&offer.path, false);
        self.notices
            .notice(format!("restored {}", offer.describe()));
        true
    }

    /// Opens a file by its kind (image, landmarks, session or recording);
    /// errors show in the window and leave the work as it was.
    pub fn open_path(&mut self, path: &Path) {
        match file_kind(path) {
            Some(FileKind::Image) => self.open_image_with(path, None),
            Some(FileKind::Landmarks) => self.load_landmarks(path),
            Some(FileKind::Session) => self.load_session(path),
            Some(FileKind::Recording) => self.open_recording(path),
            None => self.notices.error(format!(
                "{}: not an image (.png .jpg .webp .bmp .gif), landmarks (.txt .pts .json), session (*.session.json) or recording (.csv)",
                path.display()
            )),
        }
    }

    /// Opens the image at `path` with the landmarks at `landmarks` (None:
    /// the template, then the detected landmarks).
    pub(super) fn open_image_with(&mut self, path: &Path, landmarks: Option<&Path>) {
        let image = match load_image(path) {
            Ok(image) => image,
            Err(e) => return self.notices.error(e.to_string()),
        };
        let landmarks = match landmarks {
            Some(p) => match read_valid_landmarks(p, image.width(), image.height()) {
                Ok(l) => Some(l),
                Err(e) => return self.notices.error(e.to_string()),
            },
            None => None,
        };
        self.request(PendingAction::OpenImage {
            path: path.to_path_buf(),
            image,
            landmarks,
        });
    }

    /// Does an action the user confirmed (or that replaced nothing unsaved).
    pub(super) fn perform(&mut self, action: PendingAction) {
        match action {
            PendingAction::OpenImage {
                path,
                image,
                landmarks,
            } => self.show_image(path, image, landmarks),
            PendingAction::LoadSession {
                session,
                image,
                session_path,
            } => {
                let path = session.image_path.clone().unwrap_or_default();
                self.settings = session.settings.clone();
                self.expressions
                    .restore_pose(session.expression_pose.clone());
                self.show_image(path, image, Some(session.landmarks()));
                self.document.set_session_path(session_path);
            }
            PendingAction::Close => self.ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }

    fn show_image(&mut self, path: PathBuf, image: image::RgbaImage, landmarks: Option<Landmarks>) {
        self.image_panel.set_image(&self.ctx, &image);
        if let Some(viewport) = &mut self.viewport {
            viewport.clear_textures();
            viewport.reframe();
        }
        self.document.set_image(path, image);
        self.solve.forget_sent();
        match landmarks {
            Some(landmarks) => {
                // A detection still running must not replace these.
                self.detection = None;
                // Reset returns to the landmarks the image came with.
                self.document.set_landmarks(landmarks);
            }
            None => {
                self.document.await_template();
                self.place_template();
            }
        }
    }

    /// The template in the middle of an image that came without landmarks,
    /// once the space is ready; the detected landmarks follow.
    pub(super) fn place_template(&mut self) {
        let (true, Some(info), Some([w, h])) = (
            self.document.awaits_template(),
            &self.space_info,
            self.document.image_size(),
        ) else {
            return;
        };
        let template = info.template.place_in_image_centre(w, h);
        self.document.set_landmarks(template);
        self.start_detection(true);
    }

    fn load_landmarks(&mut self, path: &Path) {
        let Some([w, h]) = self.document.image_size() else {
            return self.notices.error("open an image before its landmarks");
        };
        match read_valid_landmarks(path, w, h) {
            Ok(l) => match self.document.editor_mut() {
                Some(editor) => {
                    editor.set_all("load landmarks", l);
                    self.notices.notice(format!("loaded {}", path.display()));
                }
                None => self.document.set_landmarks(l),
            },
            Err(e) => self.notices.error(e.to_string()),
        }
    }

    pub(super) fn load_session(&mut self, path: &Path) {
        self.open_session(path, true);
    }

    /// Opens the session at `path`; `is_its_file`: Save writes back there
    /// (not for an autosave).
    fn open_session(&mut self, path: &Path, is_its_file: bool) {
        let session = match Session::read(path) {
            Ok(s) => s,
            Err(e) => {
                // A damaged session: the last good autosave is offered.
                let offered = self.document.autosave_path() != Some(path) && self.offer_autosave();
                return self.notices.error(if offered {
                    format!("{e}; the last good autosave can be restored")
                } else {
                    e.to_string()
                });
            }
        };
        let Some(image_path) = session.image_path.clone() else {
            return self
                .notices
                .error(format!("{}: the session names no image", path.display()));
        };
        let image = match load_image(&image_path) {
            Ok(i) => i,
            Err(e) => return self.notices.error(format!("{}: {e}", path.display())),
        };
        if let Err(e) = session.landmarks().validate(image.width(), image.height()) {
            return self.notices.error(format!("{}: {e}", path.display()));
        }
        self.request(PendingAction::LoadSession {
            session,
            image,
            session_path: is_its_file.then(|| path.to_path_buf()),
        });
    }

    /// Saves the session to `path` (which becomes its file).
    pub fn save_session(&mut self, path: &Path) -> bool {
        self.document
            .set_expression_pose(self.expressions.pose_by_name());
        match self.document.save_session(path, &self.settings) {
            Ok(()) => {
                self.notices.notice(format!("saved {}", path.display()));
                true
            }
            Err(e) => {
                self.notices.error(e.to_string());
                false
            }
        }
    }

    /// Saves the session to the file it was opened from or last saved to,
    /// or asks for one; an action waiting on the save follows it.
    pub(super) fn save_session_to_its_file(&mut self) {
        match self.document.session_path().map(Path::to_path_buf) {
            Some(path) => {
                let saved = self.save_session(&path);
                self.finish_flow_save(saved);
            }
            None => {
                if !self.open_dialog(DialogPurpose::SaveSession) {
                    self.finish_flow_save(false);
                }
            }
        }
    }

    /// A session save ended: what waited on it is done (saved) or asked
    /// about again.
    fn finish_flow_save(&mut self, saved: bool) {
        if let Some(action) = self.unsaved.save_finished(saved) {
            self.perform(action);
        }
    }

    /// Saves the landmarks (format by extension).
    pub fn save_landmarks(&mut self, path: &Path) -> bool {
        match self.document.save_landmarks(path) {
            Ok(()) => {
                self.notices.notice(format!("saved {}", path.display()));
                true
            }
            Err(e) => {
                self.notices.error(e.to_string());
                false
            }
        }
    }

    /// Exports the current fit (as `caricature3d fit` writes it); the result
    /// is reported when the solver has written it.
    pub fn export(&mut self, path: &Path) {
        let Some(image) = self.document.image().cloned() else {
            return self.notices.error("nothing to export yet");
        };
        let Some(landmarks) = self.document.landmarks() else {
            return self.notices.error("nothing is fitted yet");
        };
        // The final fit of the landmarks as they are now (the worker fits
        // them first if it has not yet).
        let request = ExportRequest {
            path: path.to_path_buf(),
            image,
            landmarks: landmarks.clone(),
            settings: self.settings.fit_settings(),
            exaggeration: self.settings.exaggeration,
            animation: self.expressions.recording().cloned(),
        };
        if !self.worker.request_export(request) {
            self.notices
                .error("the solver is busy: try the export again");
        } else {
            self.notices
                .notice(format!("exporting {}…", path.display()));
        }
    }

    /// Reads a recording (Live Link Face or plain CSV) for the Expressions
    /// panel and the exports; a bad file is one error and the loaded one
    /// stays.
    pub fn open_recording(&mut self, path: &Path) {
        match read_recording(path, RECORDING_FPS) {
            Ok(recording) => {
                let name = path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into(),
                );
                self.notices.notice(match recording.warnings.len() {
                    0 => format!("loaded the recording {}", path.display()),
                    n => format!(
                        "loaded the recording {} ({n} unknown columns ignored: {})",
                        path.display(),
                        recording.warnings.join("; ")
                    ),
                });
                self.expressions.set_recording(Arc::new(recording), name);
                self.expressions.open = true;
            }
            Err(e) => self.notices.error(e.to_string()),
        }
    }

    /// Opens the dialog for `purpose`, in the image's folder with a name
    /// made from the image's; false if another dialog is open.
    pub(super) fn open_dialog(&mut self, purpose: DialogPurpose) -> bool {
        let image_path = self.document.image_path();
        let start_dir = image_path.and_then(|p| p.parent().map(Path::to_path_buf));
        let stem = image_path
            .and_then(|p| p.file_stem())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "caricature".into());
        let suggested = match purpose {
            DialogPurpose::SaveLandmarks => Some(format!("{stem}.txt")),
            DialogPurpose::ExportObj => Some(format!("{stem}.obj")),
            DialogPurpose::ExportGlb => Some(format!("{stem}.glb")),
            DialogPurpose::SaveSession => Some(format!("{stem}{}", session::SESSION_SUFFIX)),
            _ => None,
        };
        let ctx = self.ctx.clone();
        if !self
            .dialogs
            .open(purpose, start_dir, suggested, move || ctx.request_repaint())
        {
            self.notices.notice("a file dialog is already open");
            return false;
        }
        if let Some(reason) = self.dialogs.take_notice() {
            self.notices.notice(reason);
        }
        true
    }

    /// Does what a closed dialog chose.
    pub(super) fn handle_dialogs(&mut self) {
        let Some((purpose, chosen)) = self.dialogs.poll() else {
            return;
        };
        let Some(path) = chosen else {
            // Cancelled: an action waiting on this save is asked about again.
            if purpose == DialogPurpose::SaveSession {
                self.finish_flow_save(false);
            }
            return;
        };
        match purpose {
            DialogPurpose::OpenImage => self.open_image_with(&path, None),
            DialogPurpose::OpenLandmarks => self.load_landmarks(&path),
            DialogPurpose::SaveLandmarks => {
                self.save_landmarks(&with_default_extension(path, "txt"));
            }
            DialogPurpose::ExportObj => self.export(&with_default_extension(path, "obj")),
            DialogPurpose::ExportGlb => self.export(&with_default_extension(path, "glb")),
            DialogPurpose::OpenSession => self.load_session(&path),
            DialogPurpose::OpenRecording => self.open_recording(&path),
            DialogPurpose::SaveSession => {
                let saved = self.save_session(&session_file_name(path));
                self.finish_flow_save(saved);
            }
        }
    }
}

/// `path`, ending in [`session::SESSION_SUFFIX`] (a `.json` the user typed
/// is replaced).
fn session_file_name(path: PathBuf) -> PathBuf {
    if session::is_session_path(&path) {
        return path;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().trim_end_matches(".json").to_string())
        .unwrap_or_else(|| "caricature".into());
    path.with_file_name(format!("{name}{}", session::SESSION_SUFFIX))
}

/// The landmarks of `path`, checked against a `width x height` image; the
/// error as the one line the editor shows.
fn read_valid_landmarks(path: &Path, width: u32, height: u32) -> Result<Landmarks, String> {
    let landmarks = Landmarks::read(path).map_err(|e| e.to_string())?;
    landmarks
        .validate(width, height)
        .map_err(|e| e.to_string())?;
    Ok(landmarks)
}
