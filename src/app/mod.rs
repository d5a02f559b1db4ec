//! The editor: an eframe (wgpu) window with the caricature and its 68
//! draggable landmarks beside a live 3D preview; a background "solver"
//! thread refits the mesh whenever the landmarks move (README, "The editor").
//!
//! One concern per file: [`image_panel`] (the image and the landmarks),
//! [`viewport`] (the 3D view), [`solver_worker`] (the solver thread),
//! [`landmark_edit`] and [`undo`] (editing), [`session`] (session files and
//! autosave), [`document`] (crash-safe autosaves and their restore),
//! [`files`] (dialogs and file kinds), [`file_chooser`] (the in-window
//! chooser where no system dialog can open), [`expressions_panel`] and
//! [`expression_pose`] (the fit's expressions posed on the preview).

pub mod detection;
pub mod document;
pub mod expression_pose;
pub mod expressions_panel;
pub mod file_chooser;
pub mod files;
pub mod image_panel;
pub mod landmark_edit;
pub mod session;
pub mod solver_worker;
pub mod undo;
pub mod viewport;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::{Color32, Key, KeyboardShortcut, Modifiers, RichText};

use crate::fitting::Rms;
use crate::fitting::template::{place_in_box, place_in_image_centre};
use crate::io::image_file::load_image;
use crate::io::landmarks::{Landmarks, landmark_name};
use detection::DetectionJob;
use expressions_panel::ExpressionsPanel;
use files::{DialogPurpose, FileDialogs, FileKind, file_kind, with_default_extension};
use image_panel::{ImagePanel, PanelAction};
use landmark_edit::LandmarkEditor;
use session::{EditorSettings, Session};
use solver_worker::{
    ExportRequest, SolveKey, SolveKind, SolveRequest, SolvedMesh, SolverWorker, SpaceInfo,
    SpaceSource, WorkerEvent,
};
use viewport::Viewport;

/// Iterations of Algorithm 1 per preview solve while a point is being
/// dragged (the fit after the drag is `caricature3d fit`'s, in full).
pub const DRAG_ITERATIONS: usize = 1;

/// How often unsaved work is autosaved.
pub const AUTOSAVE_INTERVAL: Duration = Duration::from_secs(20);

/// What the editor opens with.
pub struct EditorOptions {
    /// The caricature (default: the bundled example).
    pub image: Option<PathBuf>,
    /// Its landmarks (default: the example's, or the template).
    pub landmarks: Option<PathBuf>,
    pub space: SpaceSource,
    /// Where unsaved work is autosaved (None: no autosave).
    pub autosave_path: Option<PathBuf>,
}

/// The bundled example caricature (made by the project) and its landmarks:
/// `assets/example/` beside the crate, or beside the executable.
pub fn example_paths() -> Option<(PathBuf, PathBuf)> {
    let mut dirs = vec![PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/example")];
    if let Ok(exe) = std::env::current_exe()
        && let Some(dir) = exe.parent()
    {
        dirs.push(dir.join("assets/example"));
    }
    dirs.into_iter().find_map(|d| {
        let image = d.join("caricature.png");
        let landmarks = d.join("caricature.txt");
        (image.is_file() && landmarks.is_file()).then_some((image, landmarks))
    })
}

/// Opens the editor window (blocks until it closes).
pub fn run_editor(options: EditorOptions) -> Result<(), eframe::Error> {
    run_editor_with(options, |_| {})
}

/// [`run_editor`], with `setup` applied to the editor once it is created
/// (restore the autosave, another autosave interval).
pub fn run_editor_with(
    options: EditorOptions,
    setup: impl FnOnce(&mut EditorApp) + 'static,
) -> Result<(), eframe::Error> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("caricature3d")
            .with_inner_size([1280.0, 760.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "caricature3d",
        native,
        Box::new(move |cc| {
            let mut app = EditorApp::new(cc, options);
            setup(&mut app);
            Ok(Box::new(app))
        }),
    )
}

/// An action waiting for the user's answer about unsaved changes.
enum Pending {
    OpenImage {
        path: PathBuf,
        image: image::RgbaImage,
        landmarks: Option<Landmarks>,
    },
    LoadSession {
        session: Session,
        image: image::RgbaImage,
    },
    Close,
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

pub struct EditorApp {
    worker: SolverWorker,
    space_info: Option<Arc<SpaceInfo>>,
    viewport: Option<Viewport>,
    image_panel: ImagePanel,
    editor: Option<LandmarkEditor>,
    /// Needs the template once the space is ready.
    template_pending: bool,
    image: Option<Arc<image::RgbaImage>>,
    image_path: Option<PathBuf>,
    pub settings: EditorSettings,
    dialogs: FileDialogs,
    pending: Option<Pending>,
    allow_close: bool,
    errors: Vec<String>,
    notice: Option<String>,
    loading: Option<String>,
    status: SolveStatus,
    last_mesh: Option<Box<SolvedMesh>>,
    meshes_received: u64,
    /// What the last solve was made from.
    sent: Option<SolveKey>,
    sent_exaggeration: f64,
    drag_indices: BTreeSet<usize>,
    autosave_path: Option<PathBuf>,
    autosaved_revision: Option<u64>,
    last_autosave: Instant,
    session_path: Option<PathBuf>,
    last_request_id: Option<u64>,
    /// A loaded session to apply on the next frame (nothing unsaved).
    pending_unprompted: Option<Pending>,
    /// What to do once the "save session" dialog has saved.
    after_save: Option<Pending>,
    detection: Option<DetectionJob>,
    /// dlib's model, read once and shared by every detection.
    detector: detection::SharedDetector,
    autosave_interval: Duration,
    /// The autosave the status line offers to restore.
    autosave_offer: Option<document::AutosaveOffer>,
    test_edits: Option<document::TestEdits>,
    expressions: ExpressionsPanel,
}

impl EditorApp {
    pub fn new(cc: &eframe::CreationContext<'_>, options: EditorOptions) -> Self {
        let ctx = cc.egui_ctx.clone();
        let worker = SolverWorker::spawn(options.space, move || ctx.request_repaint());
        let viewport = cc.wgpu_render_state.as_ref().map(Viewport::new);
        let mut app = Self {
            worker,
            space_info: None,
            viewport,
            image_panel: ImagePanel::default(),
            editor: None,
            template_pending: false,
            image: None,
            image_path: None,
            settings: EditorSettings::default(),
            dialogs: FileDialogs::default(),
            pending: None,
            allow_close: false,
            errors: Vec::new(),
            notice: None,
            loading: Some("starting the solver".into()),
            status: SolveStatus::default(),
            last_mesh: None,
            meshes_received: 0,
            sent: None,
            sent_exaggeration: 1.0,
            drag_indices: BTreeSet::new(),
            autosave_path: options.autosave_path,
            autosaved_revision: None,
            last_autosave: Instant::now(),
            session_path: None,
            last_request_id: None,
            pending_unprompted: None,
            after_save: None,
            detection: None,
            detector: detection::SharedDetector::default(),
            autosave_interval: AUTOSAVE_INTERVAL,
            autosave_offer: None,
            test_edits: document::TestEdits::from_env(),
            expressions: ExpressionsPanel::default(),
        };
        if let Some(path) = app.autosave_path.clone() {
            // What a killed editor left half-written goes; the newest whole
            // autosave is offered.
            document::remove_stale_temporaries(&path);
            app.offer_autosave();
        }
        if app.viewport.is_none() {
            app.errors
                .push("no wgpu device: the 3D preview is off (the solver still runs)".into());
        }
        let (image, landmarks) = match (options.image, options.landmarks) {
            (Some(image), landmarks) => (Some(image), landmarks),
            (None, landmarks) => match example_paths() {
                Some((image, example_landmarks)) => {
                    (Some(image), Some(landmarks.unwrap_or(example_landmarks)))
                }
                None => {
                    app.errors.push(
                        "the bundled example (assets/example) is missing: open an image".into(),
                    );
                    (None, None)
                }
            },
        };
        match image {
            Some(session) if file_kind(&session) == Some(FileKind::Session) => {
                app.load_session(&session)
            }
            Some(image) => app.open_image_with(&cc.egui_ctx, &image, landmarks.as_deref()),
            None => {}
        }
        app
    }

    // ----- autosaves -----

    /// Looks for the newest whole autosave to offer (a damaged one is an
    /// error line and the previous one is offered).
    fn offer_autosave(&mut self) -> bool {
        let Some(path) = &self.autosave_path else {
            return false;
        };
        let (offer, damaged) = document::last_good_autosave(path);
        if let Some(damaged) = damaged {
            self.error(format!("the autosave is damaged: {damaged}"));
        }
        self.autosave_offer = offer;
        self.autosave_offer.is_some()
    }

    /// The autosave the status line offers to restore.
    pub fn autosave_offer(&self) -> Option<&document::AutosaveOffer> {
        self.autosave_offer.as_ref()
    }

    /// Opens the newest autosave that reads back whole (the previous one if
    /// the last is damaged); false if there is none.
    pub fn restore_autosave(&mut self) -> bool {
        if !self.offer_autosave() {
            self.error("there is no autosaved session to restore".into());
            return false;
        }
        let Some(offer) = self.autosave_offer.take() else {
            return false;
        };
        self.load_session(&offer.path);
        // Saving asks for a session file of its own.
        self.session_path = None;
        self.notice = Some(format!("restored {}", offer.describe()));
        true
    }

    /// How often unsaved work is autosaved (default [`AUTOSAVE_INTERVAL`]).
    pub fn set_autosave_interval(&mut self, interval: Duration) {
        self.autosave_interval = interval;
    }

    /// The solver's handle (tests use its hooks).
    #[doc(hidden)]
    pub fn solver_worker(&self) -> &SolverWorker {
        &self.worker
    }

    /// The file dialogs (tests set the in-window chooser).
    pub fn file_dialogs_mut(&mut self) -> &mut FileDialogs {
        &mut self.dialogs
    }

    // ----- state for tests and tools -----

    pub fn landmarks(&self) -> Option<&Landmarks> {
        self.editor.as_ref().map(LandmarkEditor::landmarks)
    }

    pub fn landmark_editor(&self) -> Option<&LandmarkEditor> {
        self.editor.as_ref()
    }

    pub fn landmark_editor_mut(&mut self) -> Option<&mut LandmarkEditor> {
        self.editor.as_mut()
    }

    pub fn image_panel(&self) -> &ImagePanel {
        &self.image_panel
    }

    pub fn viewport(&self) -> Option<&Viewport> {
        self.viewport.as_ref()
    }

    pub fn viewport_mut(&mut self) -> Option<&mut Viewport> {
        self.viewport.as_mut()
    }

    pub fn errors(&self) -> &[String] {
        &self.errors
    }

    /// The last message that is not an error.
    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    pub fn image_path(&self) -> Option<&Path> {
        self.image_path.as_deref()
    }

    pub fn image_size(&self) -> Option<[u32; 2]> {
        self.image.as_ref().map(|i| [i.width(), i.height()])
    }

    /// The mesh the viewport shows now.
    pub fn last_mesh(&self) -> Option<&SolvedMesh> {
        self.last_mesh.as_deref()
    }

    /// Meshes received from the solver so far.
    pub fn meshes_received(&self) -> u64 {
        self.meshes_received
    }

    pub fn status(&self) -> SolveStatus {
        self.status
    }

    pub fn is_space_ready(&self) -> bool {
        self.space_info.is_some()
    }

    /// The space is loaded, nothing waits to be sent, and the solver is idle
    /// with the final fit (what `caricature3d fit` writes) of the current
    /// landmarks on show.
    pub fn is_idle(&self) -> bool {
        self.space_info.is_some()
            && !self.worker.is_busy()
            && !self.needs_solve()
            && self
                .last_mesh
                .as_ref()
                .is_some_and(|m| m.is_final() && Some(m.id) == self.last_sent_id())
    }

    fn last_sent_id(&self) -> Option<u64> {
        self.last_request_id
    }

    /// Whether the work differs from what was last saved.
    pub fn has_unsaved_changes(&self) -> bool {
        self.editor
            .as_ref()
            .is_some_and(LandmarkEditor::is_modified)
    }

    // ----- opening and saving -----

    /// Opens a file by its kind (image, landmarks or session); errors show
    /// in the window and leave the work as it was.
    pub fn open_path(&mut self, ctx: &egui::Context, path: &Path) {
        match file_kind(path) {
            Some(FileKind::Image) => self.open_image_with(ctx, path, None),
            Some(FileKind::Landmarks) => self.load_landmarks(path),
            Some(FileKind::Session) => self.load_session(path),
            Some(FileKind::Recording) => self.open_recording(path),
            None => self.error(format!(
                "{}: not an image (.png .jpg .webp .bmp .gif), landmarks (.txt .pts .json), session (*.session.json) or recording (.csv)",
                path.display()
            )),
        }
    }

    fn error(&mut self, message: String) {
        // The same failure on every frame of a drag shows once.
        if self.errors.last() == Some(&message) {
            return;
        }
        self.errors.push(message);
        if self.errors.len() > 8 {
            self.errors.remove(0);
        }
    }

    fn open_image_with(&mut self, ctx: &egui::Context, path: &Path, landmarks: Option<&Path>) {
        let image = match load_image(path) {
            Ok(image) => image,
            Err(e) => return self.error(e.to_string()),
        };
        let landmarks = match landmarks {
            Some(p) => match Landmarks::read(p)
                .and_then(|l| l.validate(image.width(), image.height()).map(|()| l))
            {
                Ok(l) => Some(l),
                Err(e) => return self.error(e.to_string()),
            },
            None => None,
        };
        let pending = Pending::OpenImage {
            path: path.to_path_buf(),
            image,
            landmarks,
        };
        if self.has_unsaved_changes() {
            self.pending = Some(pending);
        } else {
            self.perform(ctx, pending);
        }
    }

    fn perform(&mut self, ctx: &egui::Context, pending: Pending) {
        match pending {
            Pending::OpenImage {
                path,
                image,
                landmarks,
            } => {
                self.set_image(ctx, path, image, landmarks);
                self.session_path = None;
            }
            Pending::LoadSession { session, image } => {
                let path = session.image_path.clone().unwrap_or_default();
                self.settings = session.settings.clone();
                self.set_image(ctx, path, image, Some(session.landmarks()));
                if let Some(editor) = &mut self.editor {
                    editor.symmetry = self.settings.symmetry;
                }
            }
            Pending::Close => {
                self.allow_close = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }

    fn set_image(
        &mut self,
        ctx: &egui::Context,
        path: PathBuf,
        image: image::RgbaImage,
        landmarks: Option<Landmarks>,
    ) {
        self.image_panel.set_image(ctx, &image);
        if let Some(viewport) = &mut self.viewport {
            viewport.clear_textures();
            viewport.reframe();
        }
        let [w, h] = [image.width(), image.height()];
        self.image = Some(Arc::new(image));
        self.image_path = Some(path);
        self.sent = None;
        let symmetry = self.settings.symmetry;
        match landmarks {
            Some(l) => {
                // A detection still running must not replace these.
                self.detection = None;
                // Reset returns to the landmarks the image came with.
                let mut editor = LandmarkEditor::new(l);
                editor.symmetry = symmetry;
                self.editor = Some(editor);
                self.template_pending = false;
            }
            None => match &self.space_info {
                Some(info) => {
                    let mut editor = LandmarkEditor::new(place_in_image_centre(
                        &info.template,
                        w,
                        h,
                        info.template_aspect,
                    ));
                    editor.symmetry = symmetry;
                    self.editor = Some(editor);
                    self.template_pending = false;
                    // The template now; detected landmarks when they come.
                    self.start_detection(ctx, true);
                }
                None => {
                    self.editor = None;
                    self.template_pending = true;
                }
            },
        }
    }

    /// Detects landmarks on the current image in the background.
    pub fn start_detection(&mut self, ctx: &egui::Context, automatic: bool) {
        let (Some(image), Some(path), Some(editor)) =
            (self.image.clone(), self.image_path.clone(), &self.editor)
        else {
            return;
        };
        let ctx = ctx.clone();
        self.detection = DetectionJob::start(
            self.detector.clone(),
            image,
            path,
            automatic,
            editor.revision(),
            move || ctx.request_repaint(),
        );
        if self.detection.is_none() {
            self.error("cannot start the landmark detection".into());
        }
    }

    /// The detector the detections share.
    pub fn detector(&self) -> &detection::SharedDetector {
        &self.detector
    }

    /// Whether a detection is running.
    pub fn is_detecting(&self) -> bool {
        self.detection.is_some()
    }

    fn handle_detection(&mut self) {
        let Some(result) = self.detection.as_ref().and_then(DetectionJob::poll) else {
            return;
        };
        let Some(job) = self.detection.take() else {
            return;
        };
        if self.image_path.as_ref() != Some(&job.image_path) {
            return;
        }
        let Some(editor) = &mut self.editor else {
            return;
        };
        match result {
            Ok(landmarks) => {
                if job.automatic {
                    // Only over an untouched template.
                    if editor.revision() == job.revision {
                        editor.replace(landmarks);
                        self.notice = Some("landmarks detected".into());
                    }
                } else {
                    editor.set_all("detect landmarks", landmarks.clone());
                    editor.set_automatic(landmarks);
                    self.notice = Some("landmarks detected".into());
                }
            }
            Err(e) if job.automatic => {
                self.notice = Some(format!(
                    "no automatic landmarks ({e}): the template is placed"
                ))
            }
            Err(e) => self.error(format!("landmark detection failed: {e}")),
        }
    }

    fn load_landmarks(&mut self, path: &Path) {
        let Some([w, h]) = self.image_size() else {
            return self.error("open an image before its landmarks".into());
        };
        match Landmarks::read(path).and_then(|l| l.validate(w, h).map(|()| l)) {
            Ok(l) => match &mut self.editor {
                Some(editor) => {
                    editor.set_all("load landmarks", l);
                    self.notice = Some(format!("loaded {}", path.display()));
                }
                None => self.editor = Some(LandmarkEditor::new(l)),
            },
            Err(e) => self.error(e.to_string()),
        }
    }

    fn load_session(&mut self, path: &Path) {
        let session = match Session::read(path) {
            Ok(s) => s,
            Err(e) => {
                // A damaged session: the last good autosave is offered.
                let offered = self.autosave_path.as_deref() != Some(path) && self.offer_autosave();
                return self.error(if offered {
                    format!("{e}; the last good autosave can be restored")
                } else {
                    e.to_string()
                });
            }
        };
        let Some(image_path) = session.image_path.clone() else {
            return self.error(format!("{}: the session names no image", path.display()));
        };
        let image = match load_image(&image_path) {
            Ok(i) => i,
            Err(e) => return self.error(format!("{}: {e}", path.display())),
        };
        if let Err(e) = session.landmarks().validate(image.width(), image.height()) {
            return self.error(format!("{}: {e}", path.display()));
        }
        self.session_path = Some(path.to_path_buf());
        let pending = Pending::LoadSession { session, image };
        if self.has_unsaved_changes() {
            self.pending = Some(pending);
        } else {
            // No ctx needed beyond textures: done on the next frame.
            self.pending_unprompted = Some(pending);
        }
    }

    fn current_session(&self) -> Option<Session> {
        let editor = self.editor.as_ref()?;
        let mut settings = self.settings.clone();
        settings.symmetry = editor.symmetry;
        Some(Session::new(
            self.image_path.clone(),
            editor.landmarks(),
            settings,
        ))
    }

    /// Saves the session to `path`.
    pub fn save_session(&mut self, path: &Path) -> bool {
        let Some(session) = self.current_session() else {
            self.error("nothing to save yet".into());
            return false;
        };
        match session.write(path) {
            Ok(()) => {
                if let Some(editor) = &mut self.editor {
                    editor.mark_saved();
                }
                self.session_path = Some(path.to_path_buf());
                self.notice = Some(format!("saved {}", path.display()));
                true
            }
            Err(e) => {
                self.error(e.to_string());
                false
            }
        }
    }

    /// Saves the landmarks (format by extension).
    pub fn save_landmarks(&mut self, path: &Path) -> bool {
        let (Some(editor), Some(size)) = (&self.editor, self.image_size()) else {
            self.error("nothing to save yet".into());
            return false;
        };
        match editor.landmarks().write(path, Some(size)) {
            Ok(()) => {
                if let Some(editor) = &mut self.editor {
                    editor.mark_saved();
                }
                self.notice = Some(format!("saved {}", path.display()));
                true
            }
            Err(e) => {
                self.error(e.to_string());
                false
            }
        }
    }

    /// Exports the current fit (as `caricature3d fit` writes it); the result
    /// is reported when the solver has written it.
    pub fn export(&mut self, path: &Path) {
        let Some(image) = self.image.clone() else {
            return self.error("nothing to export yet".into());
        };
        let Some(editor) = &self.editor else {
            return self.error("nothing is fitted yet".into());
        };
        // The final fit of the landmarks as they are now (the worker fits
        // them first if it has not yet).
        let request = ExportRequest {
            path: path.to_path_buf(),
            image,
            landmarks: editor.landmarks().clone(),
            settings: self.settings.fit_settings(),
            exaggeration: self.settings.exaggeration,
            animation: self.expressions.recording().cloned(),
        };
        if !self.worker.request_export(request) {
            self.error("the solver is busy: try the export again".into());
        } else {
            self.notice = Some(format!("exporting {}…", path.display()));
        }
    }

    /// Writes the autosave file now if the work has unsaved changes.
    pub fn autosave_now(&mut self) {
        self.autosave(true);
    }

    fn autosave(&mut self, force: bool) {
        let (Some(path), Some(editor)) = (self.autosave_path.clone(), &self.editor) else {
            return;
        };
        let revision = editor.revision();
        if self.autosaved_revision == Some(revision) || !editor.is_modified() {
            return;
        }
        if !force && self.last_autosave.elapsed() < self.autosave_interval {
            return;
        }
        self.last_autosave = Instant::now();
        if let Some(session) = self.current_session() {
            match document::write_autosave(&path, &session) {
                Ok(()) => {
                    self.autosaved_revision = Some(revision);
                    // The autosave offered at start is now the previous one.
                    self.autosave_offer = None;
                }
                Err(e) => self.error(format!("autosave failed: {e}")),
            }
        }
    }

    // ----- the solver -----

    fn needs_solve(&self) -> bool {
        let Some(editor) = &self.editor else {
            return false;
        };
        self.sent != Some(self.solve_key(editor))
    }

    fn solve_key(&self, editor: &LandmarkEditor) -> SolveKey {
        SolveKey {
            landmark_revision: editor.revision(),
            lambda: self.settings.lambda,
            iterations: self.settings.iterations,
            dragging: editor.is_dragging(),
        }
    }

    /// The fit settings: while a point is dragged, a preview of one
    /// iteration (camera and P'-step from the previous solution) so that it
    /// keeps up; otherwise the final fit with the settings `caricature3d
    /// fit` takes.
    fn fit_settings(&self, dragging: bool) -> (SolveKind, crate::fitting::FitSettings) {
        let mut settings = self.settings.fit_settings();
        if dragging {
            settings.iterations = DRAG_ITERATIONS.min(settings.iterations);
            (SolveKind::Preview, settings)
        } else {
            (SolveKind::Final, settings)
        }
    }

    fn send_solve(&mut self) {
        if self.space_info.is_none() || !self.needs_solve() {
            return;
        }
        let (Some(editor), Some(image_size)) = (&self.editor, self.image_size()) else {
            return;
        };
        let id = self.worker.next_request_id();
        let key = self.solve_key(editor);
        let (kind, settings) = self.fit_settings(editor.is_dragging());
        let request = SolveRequest {
            id,
            landmarks: editor.landmarks().clone(),
            image_size,
            settings,
            exaggeration: self.settings.exaggeration,
            kind,
            image: self.image.clone(),
            changed_at: Instant::now(),
        };
        self.sent = Some(key);
        self.sent_exaggeration = self.settings.exaggeration;
        self.last_request_id = Some(id);
        self.worker.request_solve(request);
    }

    fn handle_worker_events(&mut self, ctx: &egui::Context) {
        for event in self.worker.poll() {
            match event {
                WorkerEvent::Loading(what) => self.loading = Some(what),
                WorkerEvent::LoadFailed(e) => {
                    self.loading = None;
                    self.error(format!("the face model could not be loaded: {e}"));
                }
                WorkerEvent::Ready(info) => {
                    self.loading = None;
                    if let Some(viewport) = &mut self.viewport {
                        viewport.set_topology(&info.space.reference.triangles);
                        if self.last_mesh.is_none()
                            && let Err(e) = viewport.set_mesh(&info.reference_mesh, &[])
                        {
                            self.error(e);
                        }
                    }
                    self.space_info = Some(info);
                    if self.template_pending
                        && let (Some(image), Some(path)) =
                            (self.image.clone(), self.image_path.clone())
                    {
                        self.set_image(ctx, path, (*image).clone(), None);
                    }
                }
                WorkerEvent::Solved(mesh) => {
                    self.meshes_received += 1;
                    if let Some(viewport) = &mut self.viewport
                        && let Err(e) = self.expressions.show_on(viewport, &mesh)
                    {
                        self.error(e);
                    }
                    if mesh.solve_ms > 0.0 {
                        self.status.solve_ms = mesh.solve_ms;
                    }
                    self.status.rms_px = Some(mesh.fit.rms_px);
                    self.status.latency_ms = mesh.changed_at.elapsed().as_secs_f64() * 1e3;
                    self.status.stopped = mesh.stopped;
                    self.last_mesh = Some(mesh);
                }
                WorkerEvent::Expressions(solved) => self.expressions.set_targets(&solved),
                WorkerEvent::ExpressionsFailed { message, .. } => {
                    self.error(format!("the expressions could not be computed: {message}"))
                }
                WorkerEvent::SolveFailed { message, .. } => {
                    self.error(format!("the fit failed: {message}"))
                }
                WorkerEvent::Exported { path, result } => match result {
                    Ok(()) => self.notice = Some(format!("exported {}", path.display())),
                    Err(e) => self.error(format!("export failed: {e}")),
                },
            }
        }
    }

    // ----- input -----

    fn apply_panel_actions(&mut self, actions: Vec<PanelAction>) {
        let template = self.space_info.as_ref().map(|i| i.template.clone());
        let Some(editor) = &mut self.editor else {
            return;
        };
        for action in actions {
            match action {
                PanelAction::BeginDrag { indices } => {
                    editor.begin_drag();
                    self.drag_indices = indices;
                }
                PanelAction::DragBy { delta_in_image } => {
                    editor.drag_by(&self.drag_indices, delta_in_image)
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
                        let placed = place_in_box(template, face_box);
                        editor.set_all("place the template in the face box", placed.clone());
                        editor.set_automatic(placed);
                    }
                }
            }
        }
    }

    fn handle_shortcuts(&mut self, ctx: &egui::Context) {
        let redo = ctx.input_mut(|i| {
            i.consume_shortcut(&KeyboardShortcut::new(
                Modifiers::COMMAND | Modifiers::SHIFT,
                Key::Z,
            )) || i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Y))
        });
        let undo = ctx
            .input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Z)));
        let escape = ctx.input(|i| i.key_pressed(Key::Escape));
        if let Some(editor) = &mut self.editor {
            if redo {
                editor.redo();
            } else if undo {
                editor.undo();
            }
            if escape {
                editor.selection.clear();
            }
        }
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        for path in dropped {
            self.open_path(ctx, &path);
        }
    }

    fn open_dialog(&mut self, ctx: &egui::Context, purpose: DialogPurpose) {
        let start_dir = self
            .image_path
            .as_ref()
            .and_then(|p| p.parent().map(Path::to_path_buf));
        let stem = self
            .image_path
            .as_ref()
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
        let ctx = ctx.clone();
        if !self
            .dialogs
            .open(purpose, start_dir, suggested, move || ctx.request_repaint())
        {
            self.notice = Some("a file dialog is already open".into());
        } else if let Some(reason) = self.dialogs.take_notice() {
            self.notice = Some(reason);
        }
    }

    fn handle_dialogs(&mut self, ctx: &egui::Context) {
        let Some((purpose, Some(path))) = self.dialogs.poll() else {
            return;
        };
        match purpose {
            DialogPurpose::OpenImage => self.open_image_with(ctx, &path, None),
            DialogPurpose::OpenLandmarks => self.load_landmarks(&path),
            DialogPurpose::SaveLandmarks => {
                self.save_landmarks(&with_default_extension(path, "txt"));
            }
            DialogPurpose::ExportObj => self.export(&with_default_extension(path, "obj")),
            DialogPurpose::ExportGlb => self.export(&with_default_extension(path, "glb")),
            DialogPurpose::OpenSession => self.load_session(&path),
            DialogPurpose::OpenRecording => self.open_recording(&path),
            DialogPurpose::SaveSession => {
                let path = if session::is_session_path(&path) {
                    path
                } else {
                    let name = path
                        .file_name()
                        .map(|n| n.to_string_lossy().trim_end_matches(".json").to_string())
                        .unwrap_or_else(|| "caricature".into());
                    path.with_file_name(format!("{name}{}", session::SESSION_SUFFIX))
                };
                if self.save_session(&path)
                    && let Some(pending) = self.after_save.take()
                {
                    self.perform(ctx, pending);
                }
            }
        }
    }

    // ----- drawing -----

    fn menu_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                let fitted = self.last_mesh.is_some();
                let has_image = self.image.is_some();
                if ui.button("Open image…").clicked() {
                    self.open_dialog(&ctx, DialogPurpose::OpenImage);
                }
                if ui
                    .add_enabled(has_image, egui::Button::new("Open landmarks…"))
                    .clicked()
                {
                    self.open_dialog(&ctx, DialogPurpose::OpenLandmarks);
                }
                if ui
                    .add_enabled(has_image, egui::Button::new("Save landmarks…"))
                    .clicked()
                {
                    self.open_dialog(&ctx, DialogPurpose::SaveLandmarks);
                }
                ui.separator();
                if ui
                    .add_enabled(fitted, egui::Button::new("Export OBJ…"))
                    .clicked()
                {
                    self.open_dialog(&ctx, DialogPurpose::ExportObj);
                }
                if ui
                    .add_enabled(fitted, egui::Button::new("Export GLB…"))
                    .clicked()
                {
                    self.open_dialog(&ctx, DialogPurpose::ExportGlb);
                }
                ui.separator();
                if ui.button("Open session…").clicked() {
                    self.open_dialog(&ctx, DialogPurpose::OpenSession);
                }
                if ui
                    .add_enabled(has_image, egui::Button::new("Save session…"))
                    .clicked()
                {
                    self.open_dialog(&ctx, DialogPurpose::SaveSession);
                }
                ui.separator();
                if ui.button("Open recording…").clicked() {
                    self.open_dialog(&ctx, DialogPurpose::OpenRecording);
                }
                if let Some(path) = self.autosave_path.clone()
                    && (path.is_file() || document::previous_autosave_path(&path).is_file())
                    && ui.button("Restore the autosaved session").clicked()
                {
                    self.restore_autosave();
                }
            });
            ui.menu_button("Edit", |ui| {
                let (can_undo, can_redo) = self
                    .editor
                    .as_ref()
                    .map(|e| (e.can_undo(), e.can_redo()))
                    .unwrap_or_default();
                if ui
                    .add_enabled(can_undo, egui::Button::new("Undo").shortcut_text("Ctrl+Z"))
                    .clicked()
                    && let Some(e) = &mut self.editor
                {
                    e.undo();
                }
                if ui
                    .add_enabled(
                        can_redo,
                        egui::Button::new("Redo").shortcut_text("Ctrl+Shift+Z / Ctrl+Y"),
                    )
                    .clicked()
                    && let Some(e) = &mut self.editor
                {
                    e.redo();
                }
                if ui.button("Reset landmarks").clicked()
                    && let Some(e) = &mut self.editor
                {
                    e.reset_to_automatic();
                }
            });
        });
    }

    fn toolbar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let (can_undo, can_redo) = self
                .editor
                .as_ref()
                .map(|e| (e.can_undo(), e.can_redo()))
                .unwrap_or_default();
            if ui
                .add_enabled(can_undo, egui::Button::new("Undo"))
                .clicked()
                && let Some(e) = &mut self.editor
            {
                e.undo();
            }
            if ui
                .add_enabled(can_redo, egui::Button::new("Redo"))
                .clicked()
                && let Some(e) = &mut self.editor
            {
                e.redo();
            }
            if let Some(editor) = &mut self.editor {
                ui.checkbox(&mut editor.symmetry, "Symmetry");
                self.settings.symmetry = editor.symmetry;
                if ui.button("Reset landmarks").clicked() {
                    editor.reset_to_automatic();
                }
            }
            let can_detect = self.image.is_some() && self.detection.is_none();
            let detect_label = if self.detection.is_some() {
                "Detecting…"
            } else {
                "Detect landmarks"
            };
            if ui
                .add_enabled(can_detect, egui::Button::new(detect_label))
                .clicked()
            {
                let ctx = ui.ctx().clone();
                self.start_detection(&ctx, false);
            }
            ui.toggle_value(&mut self.image_panel.face_box_mode, "Drag a face box");
            if ui.button("Fit image").clicked() {
                self.image_panel.fit_to_panel();
            }
            // The fit's settings on a row of their own, each slider with
            // its label on a new row when it would not fit (a slider and
            // its label are one widget that the wrapping layout cannot
            // break).
            ui.end_row();
            ui.label("Fit:");
            wrapped_slider_ui(
                ui,
                egui::Slider::new(&mut self.settings.lambda, 1e-4..=1.0).logarithmic(true),
                "lambda",
            );
            wrapped_slider_ui(
                ui,
                egui::Slider::new(&mut self.settings.iterations, 1..=10),
                "iterations",
            );
            wrapped_slider_ui(
                ui,
                egui::Slider::new(&mut self.settings.exaggeration, 0.0..=3.0),
                "exaggeration k",
            );
        });
    }

    fn status_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let state = if let Some(what) = &self.loading {
                format!("loading: {what}")
            } else if self.worker.is_busy() || self.needs_solve() {
                "solving…".to_string()
            } else {
                "idle".to_string()
            };
            ui.label(state);
            ui.separator();
            if self.last_mesh.is_some() {
                ui.label(format!("last solve {:.0} ms", self.status.solve_ms));
                if let Some(rms) = self.status.rms_px {
                    ui.separator();
                    ui.label(format!(
                        "landmark RMS {:.2} px (inner {:.2}, jaw {:.2})",
                        rms.all, rms.inner, rms.jaw
                    ));
                }
            }
            if let (Some(k), Some(editor)) = (self.image_panel.hovered, &self.editor) {
                ui.separator();
                let p = editor.point(k);
                ui.label(format!(
                    "point {k}: {} ({:.1}, {:.1})",
                    landmark_name(k),
                    p[0],
                    p[1]
                ));
            }
            if let Some(editor) = &self.editor
                && !editor.selection.is_empty()
            {
                ui.separator();
                ui.label(format!("{} selected", editor.selection.len()));
            }
            if self.has_unsaved_changes() {
                ui.separator();
                ui.label("unsaved changes");
            }
            if let Some(notice) = &self.notice {
                ui.separator();
                ui.label(notice.as_str());
            }
        });
        if let Some(offer) = &self.autosave_offer {
            let what = offer.describe();
            let mut restore = false;
            ui.horizontal(|ui| {
                ui.label(format!("{what} is there"));
                restore = ui.small_button("Restore").clicked();
                if ui.small_button("Ignore").clicked() {
                    self.autosave_offer = None;
                }
            });
            if restore {
                self.restore_autosave();
            }
        }
        let mut dismiss = None;
        for (i, e) in self.errors.iter().enumerate() {
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new(format!("Error: {e}")).color(Color32::from_rgb(255, 110, 100)),
                );
                if ui.small_button("Dismiss").clicked() {
                    dismiss = Some(i);
                }
            });
        }
        if let Some(i) = dismiss {
            self.errors.remove(i);
        }
    }

    fn prompt_ui(&mut self, ctx: &egui::Context) {
        if self.pending.is_none() {
            return;
        }
        let mut choice = None;
        egui::Modal::new(egui::Id::unique("unsaved changes")).show(ctx, |ui| {
            ui.heading("Unsaved changes");
            ui.label("The landmarks have changed since they were last saved.");
            ui.horizontal(|ui| {
                if ui.button("Save session…").clicked() {
                    choice = Some(0);
                }
                if ui.button("Discard changes").clicked() {
                    choice = Some(1);
                }
                if ui.button("Cancel").clicked() {
                    choice = Some(2);
                }
            });
        });
        match choice {
            Some(0) => {
                self.after_save = self.pending.take();
                self.open_dialog(ctx, DialogPurpose::SaveSession);
            }
            Some(1) => {
                if let Some(pending) = self.pending.take() {
                    self.perform(ctx, pending);
                }
            }
            Some(2) => self.pending = None,
            _ => {}
        }
    }
}

/// Adds `slider` labelled `label` in a wrapping layout, on a new row when
/// the slider, its value and its label would not fit in this one.
fn wrapped_slider_ui(ui: &mut egui::Ui, slider: egui::Slider<'_>, label: &str) -> egui::Response {
    let label_width_pt = egui::WidgetText::from(label)
        .into_galley(
            ui,
            Some(egui::TextWrapMode::Extend),
            f32::INFINITY,
            egui::TextStyle::Button,
        )
        .size()
        .x;
    let spacing = ui.spacing();
    let needed_pt = spacing.slider_width
        + 2.0 * spacing.interact_size.x
        + label_width_pt
        + 3.0 * spacing.item_spacing.x;
    if ui.available_width() < needed_pt {
        ui.end_row();
    }
    ui.add(slider.text(label))
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        if let Some(pending) = self.pending_unprompted.take() {
            self.perform(&ctx, pending);
        }
        self.handle_worker_events(&ctx);
        self.dialogs.dialogs_ui(&ctx);
        self.handle_dialogs(&ctx);
        self.handle_detection();
        if ctx.input(|i| i.viewport().close_requested()) && !self.allow_close {
            self.autosave(true);
            if self.has_unsaved_changes() {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.pending = Some(Pending::Close);
            }
        }
        if self.pending.is_none() {
            self.handle_shortcuts(&ctx);
        }

        egui::Panel::top("menu").show(ui, |ui| self.menu_ui(ui));
        egui::Panel::top("toolbar").show(ui, |ui| self.toolbar_ui(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_ui(ui));
        let half = ui.available_width() * 0.5;
        let mut open_recording = false;
        egui::Panel::right("viewport")
            .resizable(true)
            .default_size(half)
            .show(ui, |ui| match &mut self.viewport {
                Some(viewport) => {
                    viewport.toolbar_ui(ui);
                    let mesh = self.last_mesh.as_deref();
                    match self.expressions.expressions_side_ui(ui, viewport, mesh) {
                        Ok(wants_file) => open_recording = wants_file,
                        Err(e) => self.errors.push(e),
                    }
                    viewport.viewport_ui(ui);
                }
                None => {
                    ui.label("The 3D preview needs a wgpu device.");
                }
            });
        egui::CentralPanel::no_frame().show(ui, |ui| {
            let actions = match &self.editor {
                Some(editor) => {
                    let landmarks = editor.landmarks().clone();
                    let selection = editor.selection.clone();
                    self.image_panel.image_panel_ui(ui, &landmarks, &selection)
                }
                None => self.image_panel.image_panel_ui(
                    ui,
                    &Landmarks { points: Vec::new() },
                    &BTreeSet::new(),
                ),
            };
            self.apply_panel_actions(actions);
        });
        if open_recording {
            self.open_dialog(&ctx, DialogPurpose::OpenRecording);
        }
        self.prompt_ui(&ctx);

        self.send_solve();
        if (self.settings.exaggeration - self.sent_exaggeration).abs() > 1e-12
            && self.last_mesh.is_some()
        {
            self.sent_exaggeration = self.settings.exaggeration;
            // The mesh that answers it carries its id (is_idle waits for it).
            self.last_request_id =
                Some(self.worker.request_exaggeration(self.settings.exaggeration));
        }
        if let Some(edits) = &mut self.test_edits {
            if let (Some(delta), Some(editor)) = (edits.due(), &mut self.editor)
                && !editor.is_dragging()
            {
                editor.move_points(&BTreeSet::from([48]), delta);
            }
            ctx.request_repaint_after(edits.every);
        }
        self.autosave(false);
        if self
            .editor
            .as_ref()
            .is_some_and(LandmarkEditor::is_modified)
        {
            ctx.request_repaint_after(self.autosave_interval);
        }
    }

    fn on_exit(&mut self) {
        self.autosave(true);
    }
}
