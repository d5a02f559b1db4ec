//! The editor: an eframe (wgpu) window with the caricature and its 68
//! draggable landmarks beside a live 3D preview; a background "solver"
//! thread refits the mesh whenever the landmarks move (docs/editor.md).
//!
//! One concern per file. The window: [`image_panel`] (the image and the
//! landmarks), [`viewport`] (the 3D view), `menus` (menu bar, toolbar,
//! status line and the unsaved-changes prompt, drawn from an
//! [`EditorView`] and returning [`EditorCommand`]s that
//! [`EditorApp::apply`] does), [`expressions_panel`],
//! [`expression_presets`] and [`expression_pose`] (the fit's expressions
//! posed on the preview). The
//! work: [`document`] (image, landmarks, unsaved state, autosave),
//! [`landmark_edit`] and [`undo`] (editing), [`unsaved`] (what waits on
//! "Unsaved changes"), `open_save` (opening, saving, exporting),
//! [`session`] and [`autosave`] (the files, crash-safe). In the
//! background: [`solver_worker`] (the solver thread), [`solve_sync`] (what
//! it was sent and what came back), [`detection`] (automatic landmarks),
//! `background` (their events). [`files`] and [`file_chooser`]: dialogs
//! and file kinds; [`notices`]: the status line's messages.

pub mod autosave;
mod background;
mod commands;
pub mod detection;
pub mod document;
pub mod expression_pose;
pub mod expression_presets;
pub mod expressions_panel;
pub mod file_chooser;
pub mod files;
pub mod image_panel;
pub mod landmark_edit;
mod menus;
pub mod notices;
mod open_save;
pub mod session;
pub mod solve_sync;
pub mod solver_worker;
pub mod undo;
pub mod unsaved;
mod view;
pub mod viewport;

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

pub use commands::EditorCommand;
pub use solve_sync::{DRAG_ITERATIONS, SolveStatus};
pub use view::EditorView;

use crate::landmarks::Landmarks;
use autosave::TestEdits;
use detection::{DetectionJob, SharedDetector};
use document::Document;
use expressions_panel::ExpressionsPanel;
use files::{DialogPurpose, FileDialogs, FileKind, file_kind};
use image_panel::ImagePanel;
use notices::Notices;
use session::EditorSettings;
use solve_sync::SolveSync;
use solver_worker::{SolverWorker, SpaceInfo, SpaceSource};
use unsaved::{PendingAction, UnsavedChanges};
use viewport::Viewport;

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

pub struct EditorApp {
    /// The window's context (textures, repaints, viewport commands).
    ctx: egui::Context,
    worker: SolverWorker,
    space_info: Option<Arc<SpaceInfo>>,
    viewport: Option<Viewport>,
    image_panel: ImagePanel,
    document: Document,
    /// The fit's settings and the symmetry switch (what a session keeps).
    pub settings: EditorSettings,
    dialogs: FileDialogs,
    unsaved: UnsavedChanges,
    notices: Notices,
    solve: SolveSync,
    /// The points the drag in progress moves.
    drag_indices: BTreeSet<usize>,
    detection: Option<DetectionJob>,
    /// dlib's model, read once and shared by every detection.
    detector: SharedDetector,
    test_edits: Option<TestEdits>,
    expressions: ExpressionsPanel,
}

impl EditorApp {
    pub fn new(cc: &eframe::CreationContext<'_>, options: EditorOptions) -> Self {
        let ctx = cc.egui_ctx.clone();
        let repaint_ctx = ctx.clone();
        let worker = SolverWorker::spawn(options.space, move || repaint_ctx.request_repaint());
        let viewport = cc.wgpu_render_state.as_ref().map(Viewport::new);
        let mut notices = Notices::default();
        notices.set_loading(Some("starting the solver".into()));
        let mut app = Self {
            ctx,
            worker,
            space_info: None,
            viewport,
            image_panel: ImagePanel::default(),
            document: Document::new(options.autosave_path, AUTOSAVE_INTERVAL),
            settings: EditorSettings::default(),
            dialogs: FileDialogs::default(),
            unsaved: UnsavedChanges::default(),
            notices,
            solve: SolveSync::default(),
            drag_indices: BTreeSet::new(),
            detection: None,
            detector: SharedDetector::default(),
            test_edits: TestEdits::from_env(),
            expressions: ExpressionsPanel::default(),
        };
        if let Some(path) = app.document.autosave_path().map(PathBuf::from) {
            // What a killed editor left half-written goes; the newest whole
            // autosave is offered.
            autosave::remove_stale_temporaries(&path);
            autosave::remove_stale_temporaries(&autosave::previous_autosave_path(&path));
            app.offer_autosave();
        }
        if app.viewport.is_none() {
            app.notices
                .error("no wgpu device: the 3D preview is off (the solver still runs)");
        }
        let (image, landmarks) = match (options.image, options.landmarks) {
            (Some(image), landmarks) => (Some(image), landmarks),
            (None, landmarks) => match example_paths() {
                Some((image, example_landmarks)) => {
                    (Some(image), Some(landmarks.unwrap_or(example_landmarks)))
                }
                None => {
                    app.notices
                        .error("the bundled example (assets/example) is missing: open an image");
                    (None, None)
                }
            },
        };
        match image {
            Some(session) if file_kind(&session) == Some(FileKind::Session) => {
                app.load_session(&session)
            }
            Some(image) => app.open_image_with(&image, landmarks.as_deref()),
            None => {}
        }
        app
    }

    /// The editor's state, read-only (for tests and tools).
    pub fn view(&self) -> EditorView<'_> {
        EditorView::new(self)
    }

    /// How often unsaved work is autosaved (default [`AUTOSAVE_INTERVAL`]).
    pub fn set_autosave_interval(&mut self, interval: Duration) {
        self.document.set_autosave_interval(interval);
    }

    /// The file dialogs (tests set the in-window chooser).
    #[doc(hidden)]
    pub fn file_dialogs_mut(&mut self) -> &mut FileDialogs {
        &mut self.dialogs
    }

    /// Writes the autosave file now if the work has unsaved changes.
    pub fn autosave_now(&mut self) {
        self.autosave(true);
    }

    fn autosave(&mut self, force: bool) {
        self.document
            .set_expression_pose(self.expressions.pose_by_name());
        if let Err(e) = self.document.autosave(&self.settings, force) {
            self.notices.error(format!("autosave failed: {e}"));
        }
    }

    /// The user asked for `action`: done now, or once they answered about
    /// the unsaved changes.
    fn request(&mut self, action: PendingAction) {
        let has_unsaved = self.document.has_unsaved_changes();
        if let Some(action) = self.unsaved.request(action, has_unsaved) {
            self.perform(action);
        }
    }

    /// Draws the 3D view's column: its toolbar, the Expressions panel and
    /// the view; true when the user asked to open a recording.
    fn viewport_column_ui(&mut self, ui: &mut egui::Ui) -> bool {
        let Some(viewport) = &mut self.viewport else {
            ui.label("The 3D preview needs a wgpu device.");
            return false;
        };
        viewport.toolbar_ui(ui);
        let mesh = self.solve.last_mesh();
        let open_recording = match self.expressions.expressions_side_ui(ui, viewport, mesh) {
            Ok(wants_file) => wants_file,
            Err(e) => {
                self.notices.error(e);
                false
            }
        };
        viewport.viewport_ui(ui);
        open_recording
    }

    /// Draws the image with the landmarks and does what the user did there;
    /// landmarks the fit held back show where the head reached.
    fn image_column_ui(&mut self, ui: &mut egui::Ui) {
        self.image_panel.held_back_in_image = self
            .solve
            .last_mesh()
            .map(|mesh| held_back_in_image(&mesh.fit))
            .unwrap_or_default();
        let actions = match self.document.editor() {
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
    }

    /// Sends what changed to the solver.
    fn sync_solver(&mut self) {
        if self.space_info.is_some()
            && let (Some(editor), Some(image_size)) =
                (self.document.editor(), self.document.image_size())
        {
            self.solve.send_solve(
                &mut self.worker,
                editor,
                &self.settings,
                image_size,
                self.document.image().cloned(),
            );
        }
        self.solve
            .send_exaggeration(&mut self.worker, self.settings.exaggeration);
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.handle_worker_events();
        self.dialogs.dialogs_ui(&ctx);
        self.handle_dialogs();
        self.handle_detection();
        if ctx.input(|i| i.viewport().close_requested()) && !self.unsaved.close_allowed() {
            self.autosave(true);
            if self.document.has_unsaved_changes() {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.request(PendingAction::Close);
            }
        }
        let mut commands = Vec::new();
        if !self.unsaved.is_waiting() {
            commands.extend(menus::shortcut_commands(&ctx));
        }
        for command in commands.drain(..) {
            self.apply(command);
        }

        egui::Panel::top("menu").show(ui, |ui| commands.extend(menus::menu_ui(ui, &self.view())));
        egui::Panel::top("toolbar").show(ui, |ui| {
            commands.extend(menus::toolbar_ui(ui, &self.view()))
        });
        egui::Panel::bottom("status")
            .show(ui, |ui| commands.extend(menus::status_ui(ui, &self.view())));
        for command in commands.drain(..) {
            self.apply(command);
        }
        let half = ui.available_width() * 0.5;
        let open_recording = egui::Panel::right("viewport")
            .resizable(true)
            .default_size(half)
            .show(ui, |ui| self.viewport_column_ui(ui))
            .inner;
        egui::CentralPanel::no_frame().show(ui, |ui| self.image_column_ui(ui));
        if open_recording {
            self.apply(EditorCommand::OpenDialog(DialogPurpose::OpenRecording));
        }
        if let Some(answer) = menus::unsaved_prompt_ui(&ctx, &self.view()) {
            self.apply(EditorCommand::AnswerUnsaved(answer));
        }

        self.sync_solver();
        if let Some(edits) = &mut self.test_edits {
            if let (Some(delta), Some(editor)) = (edits.due(), self.document.editor_mut())
                && !editor.is_dragging()
            {
                editor.move_points(&BTreeSet::from([48]), delta, self.settings.symmetry);
            }
            ctx.request_repaint_after(edits.every);
        }
        self.autosave(false);
        if self.document.has_unsaved_changes() {
            ctx.request_repaint_after(self.document.autosave_interval());
        }
    }

    fn on_exit(&mut self) {
        self.autosave(true);
    }
}

/// The landmarks `fit` held back (the reach limit) that its head does not
/// meet, each with where its landmark vertex projects (image pixels).
fn held_back_in_image(fit: &crate::fitting::FitResult) -> Vec<(usize, [f64; 2])> {
    let Some(reach) = &fit.reach_limit else {
        return Vec::new();
    };
    reach
        .held
        .iter()
        .filter_map(|&k| Some((k, *fit.projected_px.get(k)?)))
        .collect()
}
