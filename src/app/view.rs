//! The editor's state, read-only: what the menus, toolbar and status line
//! draw from ([`super::menus`]), and what tests and tools look at.

use std::path::Path;

use super::EditorApp;
use super::autosave::AutosaveOffer;
use super::detection::SharedDetector;
use super::expressions_panel::ExpressionsPanel;
use super::image_panel::ImagePanel;
use super::landmark_edit::LandmarkEditor;
use super::session::EditorSettings;
use super::solve_sync::SolveStatus;
use super::solver_worker::{SolvedMesh, SolverWorker};
use super::viewport::Viewport;
use crate::landmarks::Landmarks;

/// A read-only look at an [`EditorApp`] ([`EditorApp::view`]).
#[derive(Clone, Copy)]
pub struct EditorView<'a> {
    app: &'a EditorApp,
}

impl<'a> EditorView<'a> {
    pub(super) fn new(app: &'a EditorApp) -> Self {
        Self { app }
    }

    // ----- the work -----

    pub fn landmarks(&self) -> Option<&'a Landmarks> {
        self.app.document.landmarks()
    }

    pub fn landmark_editor(&self) -> Option<&'a LandmarkEditor> {
        self.app.document.editor()
    }

    pub fn image_path(&self) -> Option<&'a Path> {
        self.app.document.image_path()
    }

    pub fn image_size(&self) -> Option<[u32; 2]> {
        self.app.document.image_size()
    }

    /// The session file Save writes to (the one opened or last saved).
    pub fn session_path(&self) -> Option<&'a Path> {
        self.app.document.session_path()
    }

    pub fn settings(&self) -> &'a EditorSettings {
        &self.app.settings
    }

    /// Whether the work differs from what was last saved.
    pub fn has_unsaved_changes(&self) -> bool {
        self.app.document.has_unsaved_changes()
    }

    /// Whether "Unsaved changes" is asked now.
    pub fn is_asking_about_unsaved_changes(&self) -> bool {
        self.app.unsaved.is_asking()
    }

    /// The autosave the status line offers to restore.
    pub fn autosave_offer(&self) -> Option<&'a AutosaveOffer> {
        self.app.document.autosave_offer()
    }

    /// Whether an autosave is on disk to restore.
    pub fn has_autosave_file(&self) -> bool {
        self.app.document.has_autosave_file()
    }

    // ----- the window -----

    pub fn image_panel(&self) -> &'a ImagePanel {
        &self.app.image_panel
    }

    pub fn viewport(&self) -> Option<&'a Viewport> {
        self.app.viewport.as_ref()
    }

    /// The Expressions panel (its pose and targets).
    pub fn expressions(&self) -> &'a ExpressionsPanel {
        &self.app.expressions
    }

    pub fn errors(&self) -> &'a [String] {
        self.app.notices.errors()
    }

    /// The last message that is not an error.
    pub fn notice(&self) -> Option<&'a str> {
        self.app.notices.last_notice()
    }

    /// What the solver is loading.
    pub fn loading(&self) -> Option<&'a str> {
        self.app.notices.loading()
    }

    // ----- the background -----

    /// The mesh the viewport shows now.
    pub fn last_mesh(&self) -> Option<&'a SolvedMesh> {
        self.app.solve.last_mesh()
    }

    /// Meshes received from the solver so far.
    pub fn meshes_received(&self) -> u64 {
        self.app.solve.meshes_received()
    }

    /// The id of the newest request sent to the solver (None before the
    /// first): unchanged while only the pose changes.
    pub fn last_request_id(&self) -> Option<u64> {
        self.app.solve.last_request_id()
    }

    pub fn status(&self) -> SolveStatus {
        self.app.solve.status()
    }

    /// A request is queued or running, or one waits to be sent.
    pub fn is_solving(&self) -> bool {
        self.app.worker.is_busy()
            || self
                .app
                .solve
                .needs_solve(self.app.document.editor(), &self.app.settings)
    }

    /// The space is loaded, nothing waits to be sent, and the solver is idle
    /// with the final fit (what `caricature3d fit` writes) of the current
    /// landmarks on show.
    pub fn is_idle(&self) -> bool {
        self.app.space_info.is_some()
            && self.app.solve.is_settled(
                &self.app.worker,
                self.app.document.editor(),
                &self.app.settings,
            )
    }

    /// The solver's handle (tests use its hooks).
    #[doc(hidden)]
    pub fn solver_worker(&self) -> &'a SolverWorker {
        &self.app.worker
    }

    /// The detector the detections share.
    pub fn detector(&self) -> &'a SharedDetector {
        &self.app.detector
    }

    /// Whether a detection is running.
    pub fn is_detecting(&self) -> bool {
        self.app.detection.is_some()
    }
}
