//! What the user asks of the editor from the menu bar, the toolbar, the
//! status line, the keyboard and the unsaved-changes prompt
//! ([`super::menus`] returns these): one [`EditorCommand`] each, done in one
//! place, [`EditorApp::apply`]; and what the user did in the image panel
//! ([`PanelAction`]).

use std::path::PathBuf;

use super::EditorApp;
use super::files::DialogPurpose;
use super::image_panel::PanelAction;
use super::unsaved::{AfterAnswer, UnsavedAnswer};
use crate::landmarks::template::place_in_box;

/// One thing the user asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum EditorCommand {
    /// Open the file dialog for this purpose.
    OpenDialog(DialogPurpose),
    /// Open a file by its kind (a dropped file).
    OpenPath(PathBuf),
    /// Save the session to its file (the dialog when it has none yet).
    SaveSession,
    /// Restore the newest whole autosave.
    RestoreAutosave,
    /// Forget the autosave the status line offers.
    IgnoreAutosave,
    Undo,
    Redo,
    /// Back to the automatic placement (undoable).
    ResetLandmarks,
    ClearSelection,
    /// The symmetry switch ([`super::session::EditorSettings::symmetry`]).
    SetSymmetry(bool),
    /// Detect the landmarks of the image (replacing the current ones).
    DetectLandmarks,
    /// Dragging in the image draws a face box for the template.
    SetFaceBoxMode(bool),
    /// Zoom the image to fit its panel.
    FitImage,
    /// `lambda` of Eq. 14.
    SetLambda(f64),
    /// Maximum iterations of Algorithm 1.
    SetIterations(usize),
    /// The exaggeration factor k.
    SetExaggeration(f64),
    /// Hold back points the skin cannot follow (the reach limit).
    SetReachLimit(bool),
    /// Remove error line `index`.
    DismissError(usize),
    /// The answer to "Unsaved changes".
    AnswerUnsaved(UnsavedAnswer),
}

impl EditorApp {
    /// Does what the user asked.
    pub fn apply(&mut self, command: EditorCommand) {
        match command {
            EditorCommand::OpenDialog(purpose) => {
                self.open_dialog(purpose);
            }
            EditorCommand::OpenPath(path) => self.open_path(&path),
            EditorCommand::SaveSession => self.save_session_to_its_file(),
            EditorCommand::RestoreAutosave => {
                self.restore_autosave();
            }
            EditorCommand::IgnoreAutosave => {
                self.document.take_autosave_offer();
            }
            EditorCommand::Undo => {
                if let Some(editor) = self.document.editor_mut() {
                    editor.undo();
                }
            }
            EditorCommand::Redo => {
                if let Some(editor) = self.document.editor_mut() {
                    editor.redo();
                }
            }
            EditorCommand::ResetLandmarks => {
                if let Some(editor) = self.document.editor_mut() {
                    editor.reset_to_automatic();
                }
            }
            EditorCommand::ClearSelection => {
                if let Some(editor) = self.document.editor_mut() {
                    editor.selection.clear();
                }
            }
            EditorCommand::SetSymmetry(on) => self.settings.symmetry = on,
            EditorCommand::DetectLandmarks => self.start_detection(false),
            EditorCommand::SetFaceBoxMode(on) => self.image_panel.face_box_mode = on,
            EditorCommand::FitImage => self.image_panel.fit_to_panel(),
            EditorCommand::SetLambda(lambda) => self.settings.lambda = lambda,
            EditorCommand::SetIterations(iterations) => self.settings.iterations = iterations,
            EditorCommand::SetExaggeration(k) => self.settings.exaggeration = k,
            EditorCommand::SetReachLimit(on) => self.settings.reach_limit = on,
            EditorCommand::DismissError(index) => self.notices.dismiss(index),
            EditorCommand::AnswerUnsaved(answer) => match self.unsaved.answer(answer) {
                AfterAnswer::Nothing => {}
                AfterAnswer::Save => self.save_session_to_its_file(),
                AfterAnswer::Perform(action) => self.perform(action),
            },
        }
    }
}

impl EditorApp {
    /// Does what the user did in the image panel.
    pub(super) fn apply_panel_actions(&mut self, actions: Vec<PanelAction>) {
        let template = self.space_info.as_ref().map(|i| i.template.clone());
        let symmetric = self.settings.symmetry;
        let Some(editor) = self.document.editor_mut() else {
            return;
        };
        for action in actions {
            match action {
                PanelAction::BeginDrag { indices } => {
                    editor.begin_drag();
                    self.drag_indices = indices;
                }
                PanelAction::DragBy { delta_in_image } => {
                    editor.drag_by(&self.drag_indices, delta_in_image, symmetric)
                }
                PanelAction::EndDrag => editor.end_drag(),
                PanelAction::Select { indices, additive } => {
                    if !additive {
                        editor.selection.clear();
                    }
                    editor.selection.extend(indices);
                }
                PanelAction::ToggleSelected(k) => {
                    if !editor.selection.remove(&k) {
                        editor.selection.insert(k);
                    }
                }
                PanelAction::ClearSelection => editor.selection.clear(),
                PanelAction::FaceBox(face_box) => {
                    if let Some(template) = &template {
                        let placed = place_in_box(template.points(), face_box);
                        editor.set_all("place the template in the face box", placed.clone());
                        editor.set_automatic(placed);
                    }
                }
            }
        }
    }
}
