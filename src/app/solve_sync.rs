//! Keeping the preview in step with the work: what the last solve request
//! was made from ([`SolveKey`]), a new request when any of it changes (a
//! one-iteration preview while a point is dragged, the final fit
//! otherwise), a new k on its own, and what came back (the mesh on show
//! and the figures of the status line).

use std::sync::Arc;
use std::time::Instant;

use super::landmark_edit::LandmarkEditor;
use super::session::EditorSettings;
use super::solver_worker::{SolveKind, SolveRequest, SolvedMesh, SolverWorker};
use crate::fitting::{FitSettings, Rms};

/// Iterations of Algorithm 1 per preview solve while a point is being
/// dragged (the fit after the drag is `caricature3d fit`'s, in full).
pub const DRAG_ITERATIONS: usize = 1;

/// What a solve request was made from: the editor sends a new one when any
/// of these changes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveKey {
    pub landmark_revision: u64,
    /// `lambda` of Eq. 14.
    pub lambda: f64,
    /// Maximum iterations of Algorithm 1.
    pub iterations: usize,
    /// A preview while a point is dragged, else the final fit.
    pub dragging: bool,
    /// The reach limit on the final fit.
    pub reach_limit: bool,
}

impl SolveKey {
    pub fn of(editor: &LandmarkEditor, settings: &EditorSettings) -> Self {
        Self {
            landmark_revision: editor.revision(),
            lambda: settings.lambda,
            iterations: settings.iterations,
            dragging: editor.is_dragging(),
            reach_limit: settings.reach_limit,
        }
    }
}

/// The fit settings: while a point is dragged, a preview of
/// [`DRAG_ITERATIONS`] (camera and P'-step from the previous solution)
/// without the reach limit's check (5-8 ms, near the preview's own solve),
/// so that it keeps up; otherwise the final fit with the settings
/// `caricature3d fit` takes.
pub fn solve_settings(settings: &EditorSettings, dragging: bool) -> (SolveKind, FitSettings) {
    let mut fit = settings.fit_settings();
    if dragging {
        fit.iterations = DRAG_ITERATIONS.min(fit.iterations);
        fit.reach_limit = false;
        (SolveKind::Preview, fit)
    } else {
        (SolveKind::Final, fit)
    }
}

/// The last solve, for the status line.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveStatus {
    pub solve_ms: f64,
    pub rms_px: Option<Rms>,
    /// The latency from the landmark change to the mesh being ready.
    pub latency_ms: f64,
    pub stopped: bool,
}

/// What was sent to the solver and what came back.
pub struct SolveSync {
    /// What the last solve was made from.
    sent: Option<SolveKey>,
    sent_exaggeration: f64,
    /// The newest request (a solve or a new k).
    last_request_id: Option<u64>,
    status: SolveStatus,
    last_mesh: Option<Box<SolvedMesh>>,
    meshes_received: u64,
}

impl Default for SolveSync {
    fn default() -> Self {
        Self {
            sent: None,
            sent_exaggeration: 1.0,
            last_request_id: None,
            status: SolveStatus::default(),
            last_mesh: None,
            meshes_received: 0,
        }
    }
}

impl SolveSync {
    /// Whether the landmarks or the fit settings differ from the last
    /// solve's.
    pub fn needs_solve(&self, editor: Option<&LandmarkEditor>, settings: &EditorSettings) -> bool {
        editor.is_some_and(|editor| self.sent != Some(SolveKey::of(editor, settings)))
    }

    /// A new image: its landmarks are solved whatever their revision.
    pub fn forget_sent(&mut self) {
        self.sent = None;
    }

    /// Sends a solve of `editor`'s landmarks if they or the settings
    /// changed since the last one.
    pub fn send_solve(
        &mut self,
        worker: &mut SolverWorker,
        editor: &LandmarkEditor,
        settings: &EditorSettings,
        image_size: [u32; 2],
        image: Option<Arc<image::RgbaImage>>,
    ) {
        if !self.needs_solve(Some(editor), settings) {
            return;
        }
        let id = worker.next_request_id();
        let (kind, fit_settings) = solve_settings(settings, editor.is_dragging());
        let request = SolveRequest {
            id,
            landmarks: editor.landmarks().clone(),
            image_size,
            settings: fit_settings,
            exaggeration: settings.exaggeration,
            kind,
            image,
            changed_at: Instant::now(),
        };
        self.sent = Some(SolveKey::of(editor, settings));
        self.sent_exaggeration = settings.exaggeration;
        self.last_request_id = Some(id);
        worker.request_solve(request);
    }

    /// Asks for the mesh on show with another k when k changed alone.
    pub fn send_exaggeration(&mut self, worker: &mut SolverWorker, exaggeration: f64) {
        if (exaggeration - self.sent_exaggeration).abs() > 1e-12 && self.last_mesh.is_some() {
            self.sent_exaggeration = exaggeration;
            // The mesh that answers it carries its id (is_settled waits for
            // it).
            self.last_request_id = Some(worker.request_exaggeration(exaggeration));
        }
    }

    /// A mesh from the solver: it is the one on show now.
    pub fn received(&mut self, mesh: Box<SolvedMesh>) {
        self.meshes_received += 1;
        if mesh.solve_ms > 0.0 {
            self.status.solve_ms = mesh.solve_ms;
        }
        self.status.rms_px = Some(mesh.fit.rms_px);
        self.status.latency_ms = mesh.changed_at.elapsed().as_secs_f64() * 1e3;
        self.status.stopped = mesh.stopped;
        self.last_mesh = Some(mesh);
    }

    /// Nothing waits to be sent, the solver is idle, and the mesh on show
    /// answers the newest request with a final fit (what `caricature3d fit`
    /// writes).
    pub fn is_settled(
        &self,
        worker: &SolverWorker,
        editor: Option<&LandmarkEditor>,
        settings: &EditorSettings,
    ) -> bool {
        !worker.is_busy()
            && !self.needs_solve(editor, settings)
            && self
                .last_mesh
                .as_ref()
                .is_some_and(|m| m.is_final() && Some(m.id) == self.last_request_id)
    }

    /// The id of the newest request sent (None before the first).
    pub fn last_request_id(&self) -> Option<u64> {
        self.last_request_id
    }

    /// The mesh the viewport shows now.
    pub fn last_mesh(&self) -> Option<&SolvedMesh> {
        self.last_mesh.as_deref()
    }

    pub fn meshes_received(&self) -> u64 {
        self.meshes_received
    }

    pub fn status(&self) -> SolveStatus {
        self.status
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::{LANDMARK_COUNT, Landmarks};

    #[test]
    fn a_drag_asks_for_a_short_preview_and_any_change_for_a_new_solve() {
        let settings = EditorSettings::default();
        let (kind, fit) = solve_settings(&settings, true);
        assert_eq!(kind, SolveKind::Preview);
        assert_eq!(fit.iterations, DRAG_ITERATIONS);
        let (kind, fit) = solve_settings(&settings, false);
        assert_eq!(kind, SolveKind::Final);
        assert_eq!(fit, settings.fit_settings());

        let mut editor = LandmarkEditor::new(Landmarks {
            points: vec![[10.0, 10.0]; LANDMARK_COUNT],
        });
        let mut sync = SolveSync::default();
        assert!(!sync.needs_solve(None, &settings));
        assert!(sync.needs_solve(Some(&editor), &settings));
        sync.sent = Some(SolveKey::of(&editor, &settings));
        assert!(!sync.needs_solve(Some(&editor), &settings));
        let lambda = EditorSettings {
            lambda: settings.lambda * 2.0,
            ..settings.clone()
        };
        assert!(sync.needs_solve(Some(&editor), &lambda));
        editor.begin_drag();
        assert!(sync.needs_solve(Some(&editor), &settings));
        editor.end_drag();
        editor.move_points(&[0].into(), [1.0, 0.0], false);
        assert!(sync.needs_solve(Some(&editor), &settings));
        sync.forget_sent();
        assert!(sync.needs_solve(Some(&editor), &settings));
    }
}
