//! The solver: one named worker thread ("solver") that loads the deformation
//! space, fits the mesh to the landmarks it is sent and builds the mesh the
//! viewport shows. The UI thread never waits for it.
//!
//! - Requests go through a bounded channel; before each solve the worker
//!   drains it and keeps only the newest solve (the latest wins).
//! - Every solve request carries an increasing id; the UI publishes the
//!   newest id in an atomic before sending, and a running fit polls it
//!   between its steps and stops when a newer one exists. A stopped fit
//!   still yields a valid mesh (the last completed step), which is shown.
//! - Two kinds of solve ([`SolveKind`]). While a point is dragged, a
//!   preview: from the previous solution's weights, few iterations, and
//!   stopped by newer landmarks. Otherwise (the drag has ended, an undo, a
//!   new image or setting) the final fit: [`crate::pipeline::fit_for_export`]
//!   from `w = 0` with the full settings, exactly what `caricature3d fit`
//!   writes, shown with the export's objects and baked textures. A final fit
//!   stopped by newer landmarks comes back marked `stopped`, as a preview.
//! - A fit is never stopped before its first P'-step
//!   ([`crate::fitting::StopToken`]), so a continuous drag still gets a mesh
//!   per solve.
//! - A new k ([`SolverWorker::request_exaggeration`]) is a request of its
//!   own: its id is answered by a mesh with that id (and the id of the fit
//!   it shows); one the full channel could not take is kept and sent later.
//! - A panic inside a fit, an export or a mesh rebuild is caught: the
//!   request is answered with [`WorkerEvent::SolveFailed`] (or a failed
//!   export), the worker restarts its fit state from the loaded space, keeps
//!   the last good fit and serves the next request.
//! - Exports write the final fit of the landmarks and settings they name,
//!   fitting them first if the last final fit was for others.
//! - Results come back through a bounded channel with a repaint request.
//! - After a final fit that ran to its end (and after a new k on it), the
//!   worker computes the head's morph targets for the Expressions panel
//!   ([`SolvedExpressions`]) while no command waits; any command stops
//!   that and it starts again once the worker is idle ([`expression_job`]).

mod expression_job;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use glam::DVec3;

use crate::deformation::cache::load_or_build;
use crate::deformation::{BasisSpec, DeformationSpace, Weights};
use crate::expressions::{
    ExpressionBasis, ExpressionNames, ExpressionTargets, Transfer, expression_basis,
};
use crate::face_model::FaceModel;
use crate::fitting::{
    FitPhase, FitPrecomputation, FitResult, FitSettings, StopCheck, StopToken, fit,
};
use crate::io::landmarks::Landmarks;
use crate::parts::PartsModel;
use crate::pipeline::{
    FACE_OBJECT, HeadTextures, bake_head_textures, fit_for_export, head_objects,
};
use crate::render::RenderMesh;

/// Requests the UI may queue before it keeps the newest itself.
const REQUEST_CAPACITY: usize = 16;
/// Results waiting for the UI.
const RESULT_CAPACITY: usize = 8;

/// Where the worker gets the deformation space.
#[derive(Clone)]
pub enum SpaceSource {
    /// Already loaded (tests, benchmarks).
    Loaded(Arc<DeformationSpace>),
    /// Open the face model and load (or build) the cached space.
    Open {
        face_model: Option<PathBuf>,
        cache_dir: PathBuf,
    },
}

/// What a solve is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveKind {
    /// While a point is dragged: from the previous solution's weights, with
    /// the request's (few) iterations, stopped early by newer landmarks; the
    /// face only, with the texture the viewport already has.
    Preview,
    /// What `caricature3d fit` writes for these landmarks and settings
    /// ([`crate::pipeline::fit_for_export`], from `w = 0`), with the
    /// export's objects and their baked textures.
    Final,
}

/// Fit these landmarks.
#[derive(Clone, Debug)]
pub struct SolveRequest {
    pub id: u64,
    pub landmarks: Landmarks,
    pub image_size: [u32; 2],
    pub settings: FitSettings,
    /// k: the shown mesh is rebuilt from the fitted weights times k.
    pub exaggeration: f64,
    pub kind: SolveKind,
    /// The image a final fit's textures are baked from (none: untextured).
    pub image: Option<Arc<image::RgbaImage>>,
    /// When the landmarks changed (for the latency figures).
    pub changed_at: Instant,
}

impl SolveRequest {
    /// Whether this asks for the fit of `landmarks` in an image of
    /// `image_size` with `settings`.
    fn same_fit(
        &self,
        landmarks: &Landmarks,
        image_size: [u32; 2],
        settings: &FitSettings,
    ) -> bool {
        self.landmarks == *landmarks && self.image_size == image_size && self.settings == *settings
    }
}

/// What a solve request was made from: the editor sends a new one when any
/// of these changes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveKey {
    pub landmark_revision: u64,
    /// `lambda` of Eq. 14.
    pub lambda: f64,
    pub iterations: usize,
    /// A preview while a point is dragged, else the final fit.
    pub dragging: bool,
}

/// Write the final fit of these landmarks and settings, textured from
/// `image`, as `caricature3d fit` does.
#[derive(Clone, Debug)]
pub struct ExportRequest {
    pub path: PathBuf,
    pub image: Arc<image::RgbaImage>,
    pub landmarks: Landmarks,
    pub settings: FitSettings,
    pub exaggeration: f64,
    /// The recording loaded in the Expressions panel, written as the glTF
    /// animation (.glb/.gltf; an OBJ gets none), as `fit --animation` does.
    pub animation: Option<Arc<crate::expressions::Recording>>,
}

/// Rebuild the last fit's mesh with another k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExaggerationRequest {
    pub id: u64,
    pub exaggeration: f64,
}

enum Command {
    Solve(SolveRequest),
    Exaggerate(ExaggerationRequest),
    Export(ExportRequest),
}

/// What the space looks like, for the viewport before the first fit.
pub struct SpaceInfo {
    pub space: Arc<DeformationSpace>,
    pub reference_mesh: RenderMesh,
    /// The mean template (unit box) and its height / width.
    pub template: Vec<[f64; 2]>,
    pub template_aspect: f64,
}

/// One named object for the viewport.
#[derive(Clone)]
pub struct ViewObject {
    pub name: String,
    pub mesh: RenderMesh,
    pub triangles: Arc<Vec<[u32; 3]>>,
    /// Its texture; none: keep the one the viewport has (a preview).
    pub texture: Option<Arc<image::RgbaImage>>,
}

/// Meshes ready for the viewport.
pub struct SolvedMesh {
    /// The request this mesh answers (a solve, or a new k).
    pub id: u64,
    /// The solve whose fit it shows (`id` itself for a solve).
    pub fit_id: u64,
    pub fit: Arc<FitResult>,
    pub kind: SolveKind,
    /// The objects to show, the face first (for a final fit, the objects
    /// the export writes); the viewport shows exactly these.
    pub objects: Vec<ViewObject>,
    /// The landmark vertices in the shown mesh.
    pub markers_in_world: Vec<[f32; 3]>,
    pub exaggeration: f64,
    /// The fit alone (0 for a new k only).
    pub solve_ms: f64,
    /// Baking the export's textures (0 for a preview or a new k).
    pub bake_ms: f64,
    /// The fit was cut short by newer landmarks before its last iteration.
    pub stopped: bool,
    pub changed_at: Instant,
}

impl SolvedMesh {
    /// The face's mesh as shown.
    pub fn face(&self) -> &RenderMesh {
        &self.objects[0].mesh
    }

    /// What `caricature3d fit` writes for its landmarks: a final fit that
    /// ran to its end.
    pub fn is_final(&self) -> bool {
        self.kind == SolveKind::Final && !self.stopped
    }
}

/// The morph targets of a shown mesh's head, for the Expressions panel.
pub struct SolvedExpressions {
    /// The mesh (its id) whose head they move.
    pub id: u64,
    pub fit: Arc<FitResult>,
    pub exaggeration: f64,
    pub targets: Arc<ExpressionTargets>,
    /// The same in the form a pose sums (made on the solver thread too).
    pub pose: Arc<super::expression_pose::PoseTargets>,
    /// Computing them on the solver thread.
    pub compute_ms: f64,
}

pub enum WorkerEvent {
    Loading(String),
    Ready(Arc<SpaceInfo>),
    LoadFailed(String),
    Solved(Box<SolvedMesh>),
    Expressions(Box<SolvedExpressions>),
    ExpressionsFailed {
        id: u64,
        message: String,
    },
    SolveFailed {
        id: u64,
        message: String,
    },
    Exported {
        path: PathBuf,
        result: Result<(), String>,
    },
}

/// The UI's handle on the worker.
pub struct SolverWorker {
    commands: Option<SyncSender<Command>>,
    /// A solve the full channel could not take yet (only the newest).
    deferred: Option<SolveRequest>,
    /// A new k the full channel could not take yet (only the newest).
    deferred_exaggeration: Option<ExaggerationRequest>,
    events: Receiver<WorkerEvent>,
    newest_id: Arc<AtomicU64>,
    next_id: u64,
    /// The newest id sent, and the newest answered.
    newest_sent: u64,
    newest_answered: u64,
    in_flight: Arc<Mutex<Option<u64>>>,
    /// Test hook: the next fit panics inside [`fit`].
    panic_next_fit: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl SolverWorker {
    /// Starts the "solver" thread; `repaint` is called after every event.
    pub fn spawn(source: SpaceSource, repaint: impl Fn() + Send + 'static) -> Self {
        let (command_tx, command_rx) = mpsc::sync_channel(REQUEST_CAPACITY);
        let (event_tx, event_rx) = mpsc::sync_channel(RESULT_CAPACITY);
        let newest_id = Arc::new(AtomicU64::new(0));
        let in_flight = Arc::new(Mutex::new(None));
        let panic_next_fit = Arc::new(AtomicBool::new(false));
        let thread = {
            let newest_id = newest_id.clone();
            let in_flight = in_flight.clone();
            let panic_next_fit = panic_next_fit.clone();
            std::thread::Builder::new()
                .name("solver".into())
                .spawn(move || {
                    run(
                        source,
                        command_rx,
                        &Events {
                            sender: event_tx,
                            repaint: Box::new(repaint),
                        },
                        &Shared {
                            newest_id: &newest_id,
                            in_flight: &in_flight,
                            panic_next_fit: &panic_next_fit,
                        },
                    )
                })
                .expect("spawning the solver thread")
        };
        Self {
            commands: Some(command_tx),
            deferred: None,
            deferred_exaggeration: None,
            events: event_rx,
            newest_id,
            next_id: 1,
            newest_sent: 0,
            newest_answered: 0,
            in_flight,
            panic_next_fit,
            thread: Some(thread),
        }
    }

    /// Test hook: makes the next fit panic inside [`fit`] (at its first
    /// stop check), to show that the worker survives it.
    #[doc(hidden)]
    pub fn inject_panic_in_next_fit(&self) {
        self.panic_next_fit.store(true, Ordering::SeqCst);
    }

    /// A new id for a request (increasing).
    pub fn next_request_id(&mut self) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// Sends landmarks to fit; never blocks. A running fit with an older id
    /// stops at its next step.
    pub fn request_solve(&mut self, request: SolveRequest) {
        self.newest_id.fetch_max(request.id, Ordering::SeqCst);
        self.newest_sent = self.newest_sent.max(request.id);
        self.deferred = None;
        // The solve carries its own k.
        self.deferred_exaggeration = None;
        self.send_solve(request);
    }

    fn send_solve(&mut self, request: SolveRequest) {
        let Some(commands) = &self.commands else {
            return;
        };
        match commands.try_send(Command::Solve(request)) {
            Ok(()) => {}
            Err(TrySendError::Full(Command::Solve(r))) => self.deferred = Some(r),
            Err(_) => {}
        }
    }

    /// Asks for the last fit's mesh with another k; never blocks, never
    /// drops it (a full channel takes it on a later [`SolverWorker::poll`]).
    /// Returns the request's id: the mesh that answers it has this id.
    pub fn request_exaggeration(&mut self, exaggeration: f64) -> u64 {
        let id = self.next_request_id();
        self.newest_sent = self.newest_sent.max(id);
        self.deferred_exaggeration = None;
        self.send_exaggeration(ExaggerationRequest { id, exaggeration });
        id
    }

    fn send_exaggeration(&mut self, request: ExaggerationRequest) {
        let Some(commands) = &self.commands else {
            return;
        };
        match commands.try_send(Command::Exaggerate(request)) {
            Ok(()) => {}
            Err(TrySendError::Full(Command::Exaggerate(r))) => self.deferred_exaggeration = Some(r),
            Err(_) => {}
        }
    }

    /// Asks for an export of the final fit of `request`'s landmarks; the
    /// outcome comes back as [`WorkerEvent::Exported`]. False if the request
    /// could not be queued.
    pub fn request_export(&mut self, request: ExportRequest) -> bool {
        match &self.commands {
            Some(commands) => commands.try_send(Command::Export(request)).is_ok(),
            None => false,
        }
    }

    /// Events so far (never blocks); retries a deferred request.
    pub fn poll(&mut self) -> Vec<WorkerEvent> {
        if let Some(request) = self.deferred.take() {
            self.send_solve(request);
        }
        if self.deferred.is_none()
            && let Some(request) = self.deferred_exaggeration.take()
        {
            self.send_exaggeration(request);
        }
        let mut events = Vec::new();
        while let Ok(event) = self.events.try_recv() {
            match &event {
                WorkerEvent::Solved(m) => self.newest_answered = self.newest_answered.max(m.id),
                WorkerEvent::SolveFailed { id, .. } => {
                    self.newest_answered = self.newest_answered.max(*id)
                }
                WorkerEvent::LoadFailed(_) => self.newest_answered = u64::MAX,
                _ => {}
            }
            events.push(event);
        }
        events
    }

    /// The id of the fit running now, if any.
    pub fn solving(&self) -> Option<u64> {
        *self.in_flight.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Whether a request is queued or running (sent and not yet answered).
    pub fn is_busy(&self) -> bool {
        self.solving().is_some()
            || self.deferred.is_some()
            || self.deferred_exaggeration.is_some()
            || self.newest_answered < self.newest_sent
    }
}

impl Drop for SolverWorker {
    fn drop(&mut self) {
        // Stop a running fit, close the channel, and let the thread end.
        self.newest_id.store(u64::MAX, Ordering::SeqCst);
        self.commands = None;
        // Drain so that a worker blocked on a full result channel wakes up.
        while self.events.try_recv().is_ok() {}
        // The thread ends on its own (detached): joining could wait for a
        // space still loading.
        self.thread.take();
    }
}

struct Events {
    sender: SyncSender<WorkerEvent>,
    repaint: Box<dyn Fn() + Send>,
}

impl Events {
    /// False when the UI is gone.
    fn send(&self, event: WorkerEvent) -> bool {
        let ok = self.sender.send(event).is_ok();
        (self.repaint)();
        ok
    }
}

/// What the worker loads: the space, and when the face model is at hand
/// the parts placed on the head and the expressions the export carries (a
/// loaded space comes without them: the head alone, no morph targets).
type Loaded = (
    Arc<DeformationSpace>,
    Option<Arc<PartsModel>>,
    Option<Arc<ExpressionBasis>>,
);

fn load_space(source: SpaceSource, events: &Events) -> Result<Loaded, String> {
    match source {
        SpaceSource::Loaded(space) => Ok((space, None, None)),
        SpaceSource::Open {
            face_model,
            cache_dir,
        } => {
            events.send(WorkerEvent::Loading("opening the face model".into()));
            let model = FaceModel::open(face_model.as_deref()).map_err(|e| e.to_string())?;
            events.send(WorkerEvent::Loading("loading the deformation space".into()));
            let mut last_report = Instant::now();
            let (space, _) = load_or_build(
                &model,
                &BasisSpec::default(),
                &cache_dir,
                &mut |done, total, name| {
                    if last_report.elapsed().as_millis() > 100 {
                        last_report = Instant::now();
                        events.send(WorkerEvent::Loading(format!(
                            "building the deformation space {done}/{total} ({name})"
                        )));
                    }
                },
            )
            .map_err(|e| e.to_string())?;
            let parts = PartsModel::new(&model).map_err(|e| e.to_string())?;
            events.send(WorkerEvent::Loading("reading the expressions".into()));
            let expressions = expression_basis(&space, &model, false).map_err(|e| e.to_string())?;
            Ok((Arc::new(space), Some(Arc::new(parts)), Some(expressions)))
        }
    }
}

/// What the worker shares with the UI's handle.
struct Shared<'a> {
    /// The newest solve id sent (a running fit stops for a newer one).
    newest_id: &'a AtomicU64,
    in_flight: &'a Mutex<Option<u64>>,
    panic_next_fit: &'a AtomicBool,
}

/// The newest solve, other commands in order.
struct Drained {
    solve: Option<SolveRequest>,
    exaggerate: Option<ExaggerationRequest>,
    exports: Vec<ExportRequest>,
}

fn fold(drained: &mut Drained, command: Command) {
    match command {
        Command::Solve(r) => {
            drained.solve = Some(r);
            drained.exaggerate = None;
        }
        Command::Exaggerate(request) => drained.exaggerate = Some(request),
        Command::Export(export) => drained.exports.push(export),
    }
}

/// A fit the worker keeps.
#[derive(Clone)]
struct Kept {
    fit: Arc<FitResult>,
    request: SolveRequest,
    /// The export's textures (final fits with an image).
    textures: Option<HeadTextures>,
}

struct State {
    space: Arc<DeformationSpace>,
    /// The eyes and mouth parts (none: the head alone).
    parts: Option<Arc<PartsModel>>,
    /// The expressions exports carry as morph targets, as `fit` writes them.
    expressions: Option<Arc<ExpressionBasis>>,
    pre: FitPrecomputation,
    /// The last fit of either kind (for a new k).
    last: Option<Kept>,
    /// The last final fit that ran to its end (for exports).
    last_final: Option<Kept>,
    warm_start: Option<Weights>,
    /// The shown mesh (id, k) of `last` whose targets are still to compute.
    targets_owed: Option<(u64, f64)>,
}

fn run(source: SpaceSource, commands: Receiver<Command>, events: &Events, shared: &Shared<'_>) {
    let loaded = catch_unwind(AssertUnwindSafe(|| load_space(source, events)))
        .unwrap_or_else(|panic| Err(format!("the loader panicked: {}", panic_message(&*panic))));
    let (space, parts, expressions) = match loaded {
        Ok(loaded) => loaded,
        Err(e) => {
            events.send(WorkerEvent::LoadFailed(e));
            return;
        }
    };
    let pre = match FitPrecomputation::new(&space) {
        Ok(pre) => pre,
        Err(e) => {
            events.send(WorkerEvent::LoadFailed(e.to_string()));
            return;
        }
    };
    let info = SpaceInfo {
        reference_mesh: RenderMesh::from_positions(
            &space.reference.positions,
            &space.reference.triangles,
            None,
        ),
        template: crate::fitting::template::mean_template(&space),
        template_aspect: crate::fitting::template::template_aspect(&space),
        space: space.clone(),
    };
    if !events.send(WorkerEvent::Ready(Arc::new(info))) {
        return;
    }
    let mut state = State {
        space,
        parts,
        expressions,
        pre,
        last: None,
        last_final: None,
        warm_start: None,
        targets_owed: None,
    };
    loop {
        let Some(first) = expression_job::next_command(&mut state, &commands, events) else {
            return;
        };
        let mut drained = Drained {
            solve: None,
            exaggerate: None,
            exports: Vec::new(),
        };
        fold(&mut drained, first);
        loop {
            match commands.try_recv() {
                Ok(c) => fold(&mut drained, c),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        for export in drained.exports {
            let path = export.path.clone();
            let result =
                guarded(&mut state, |state| export_final(state, &export)).unwrap_or_else(Err);
            if !events.send(WorkerEvent::Exported { path, result }) {
                return;
            }
        }
        if let Some(request) = drained.solve {
            let id = request.id;
            *shared.in_flight.lock().unwrap_or_else(|e| e.into_inner()) = Some(id);
            let event = guarded(&mut state, |state| solve(state, request, shared))
                .unwrap_or_else(|message| WorkerEvent::SolveFailed { id, message });
            *shared.in_flight.lock().unwrap_or_else(|e| e.into_inner()) = None;
            if !events.send(event) {
                return;
            }
        }
        if let Some(request) = drained.exaggerate {
            let event =
                guarded(&mut state, |state| exaggerate(state, request)).unwrap_or_else(|message| {
                    WorkerEvent::SolveFailed {
                        id: request.id,
                        message,
                    }
                });
            if let WorkerEvent::Solved(mesh) = &event {
                expression_job::owe_targets(&mut state, mesh.id, request.exaggeration);
            }
            if !events.send(event) {
                return;
            }
        }
    }
}

/// Runs `work` on the state; a panic inside it comes back as an error and
/// restarts the fit state (the precomputation is rebuilt from the loaded
/// space, as a fresh worker would; the last good fits are kept).
fn guarded<T>(state: &mut State, work: impl FnOnce(&mut State) -> T) -> Result<T, String> {
    match catch_unwind(AssertUnwindSafe(|| work(state))) {
        Ok(value) => Ok(value),
        Err(panic) => {
            let what = panic_message(&*panic);
            state.warm_start = None;
            let restarted = match FitPrecomputation::new(&state.space) {
                Ok(pre) => {
                    state.pre = pre;
                    "the solver was restarted"
                }
                Err(_) => "the solver could not be restarted",
            };
            Err(format!(
                "the solver panicked ({what}); {restarted}, the last good mesh is kept"
            ))
        }
    }
}

/// A panic's message, when it has one.
fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "no message".into()
    }
}

/// The last fit's mesh with another k.
fn exaggerate(state: &State, request: ExaggerationRequest) -> WorkerEvent {
    let ExaggerationRequest { id, exaggeration } = request;
    let Some(kept) = &state.last else {
        return WorkerEvent::SolveFailed {
            id,
            message: "nothing is fitted yet".into(),
        };
    };
    match view_objects(&state.space, state.parts.as_deref(), kept, exaggeration) {
        Ok((objects, markers_in_world)) => WorkerEvent::Solved(Box::new(SolvedMesh {
            id,
            fit_id: kept.request.id,
            fit: kept.fit.clone(),
            kind: kept.request.kind,
            objects,
            markers_in_world,
            exaggeration,
            solve_ms: 0.0,
            bake_ms: 0.0,
            stopped: kept.fit.stopped(),
            changed_at: Instant::now(),
        })),
        Err(message) => WorkerEvent::SolveFailed { id, message },
    }
}

/// Writes the final fit of `export`'s landmarks and settings, as
/// `caricature3d fit` does; fits them first unless the last final fit was
/// for them.
fn export_final(state: &mut State, export: &ExportRequest) -> Result<(), String> {
    let size = [export.image.width(), export.image.height()];
    let fit = match &state.last_final {
        Some(kept)
            if kept
                .request
                .same_fit(&export.landmarks, size, &export.settings) =>
        {
            kept.fit.clone()
        }
        _ => Arc::new(
            fit_for_export(
                &state.space,
                &state.pre,
                &export.landmarks,
                size,
                &export.settings,
                &|| false,
            )
            .map_err(|e| e.to_string())?,
        ),
    };
    crate::pipeline::write_result_with_expressions(
        &export.path,
        &state.space,
        state.parts.as_deref(),
        &fit,
        &export.image,
        export.exaggeration,
        state
            .expressions
            .as_deref()
            .map(|basis| crate::pipeline::ExpressionOptions {
                basis,
                transfer: Transfer::default(),
                names: ExpressionNames::default(),
                animation: export.animation.as_deref().filter(|_| {
                    !matches!(
                        crate::export::Format::from_path(&export.path),
                        Ok(crate::export::Format::Obj)
                    )
                }),
            }),
    )
    .map_err(|e| e.to_string())
}

/// The worker's stop check: newer landmarks stop a fit after its first
/// P'-step ([`StopToken`]); the test hook's panic fires at the first check.
struct SolveStop<'a> {
    token: StopToken<'a>,
    panic_next_fit: &'a AtomicBool,
}

impl StopCheck for SolveStop<'_> {
    fn should_stop(&self, phase: FitPhase) -> bool {
        if self.panic_next_fit.swap(false, Ordering::SeqCst) {
            panic!("a panic injected into the fit by the test hook");
        }
        self.token.should_stop(phase)
    }
}

/// Fits one request; every solve started yields a mesh that meets its
/// landmarks, even while they change at every frame.
fn solve(state: &mut State, request: SolveRequest, shared: &Shared<'_>) -> WorkerEvent {
    let start = Instant::now();
    let id = request.id;
    let newer = || shared.newest_id.load(Ordering::SeqCst) > id;
    let should_stop = SolveStop {
        token: StopToken::after_first_p_step(&newer),
        panic_next_fit: shared.panic_next_fit,
    };
    let result = match request.kind {
        SolveKind::Preview => fit(
            &state.space,
            &state.pre,
            &request.landmarks,
            request.image_size,
            &request.settings,
            state.warm_start.as_ref(),
            &should_stop,
        ),
        SolveKind::Final => fit_for_export(
            &state.space,
            &state.pre,
            &request.landmarks,
            request.image_size,
            &request.settings,
            &should_stop,
        ),
    };
    let solve_ms = start.elapsed().as_secs_f64() * 1e3;
    let fit = match result {
        Ok(fit) => Arc::new(fit),
        Err(e) => {
            return WorkerEvent::SolveFailed {
                id,
                message: e.to_string(),
            };
        }
    };
    state.warm_start = Some(fit.weights.clone());
    // Cut short by newer landmarks (a fit that finished its last iteration
    // as they came is whole).
    let stopped = fit.stopped();
    let bake_start = Instant::now();
    let textures = match (&request.image, request.kind, stopped) {
        (Some(image), SolveKind::Final, false) => {
            match bake_head_textures(&state.space, state.parts.as_deref(), &fit, image) {
                Ok(t) => Some(t),
                Err(e) => {
                    return WorkerEvent::SolveFailed {
                        id,
                        message: e.to_string(),
                    };
                }
            }
        }
        _ => None,
    };
    let bake_ms = bake_start.elapsed().as_secs_f64() * 1e3;
    let kept = Kept {
        fit: fit.clone(),
        request: SolveRequest {
            // A final fit cut short is kept as a preview.
            kind: if stopped {
                SolveKind::Preview
            } else {
                request.kind
            },
            ..request.clone()
        },
        textures,
    };
    let outcome = view_objects(
        &state.space,
        state.parts.as_deref(),
        &kept,
        request.exaggeration,
    );
    if kept.request.kind == SolveKind::Final {
        state.last_final = Some(kept.clone());
    }
    state.last = Some(kept);
    state.targets_owed = None;
    if outcome.is_ok() {
        expression_job::owe_targets(state, id, request.exaggeration);
    }
    match outcome {
        Ok((objects, markers_in_world)) => WorkerEvent::Solved(Box::new(SolvedMesh {
            id,
            fit_id: id,
            fit,
            kind: request.kind,
            objects,
            markers_in_world,
            exaggeration: request.exaggeration,
            solve_ms,
            bake_ms,
            stopped,
            changed_at: request.changed_at,
        })),
        Err(message) => WorkerEvent::SolveFailed { id, message },
    }
}

/// The objects the viewport shows for `kept` at exaggeration `k`: for a
/// final fit with textures, exactly the export's objects
/// ([`crate::pipeline::head_objects`]); otherwise the preview face.
fn view_objects(
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    kept: &Kept,
    k: f64,
) -> Result<(Vec<ViewObject>, Vec<[f32; 3]>), String> {
    let Some(textures) = &kept.textures else {
        let (mesh, markers) = viewport_mesh(space, &kept.fit, k)?;
        let object = ViewObject {
            name: FACE_OBJECT.to_string(),
            mesh,
            triangles: Arc::new(space.reference.triangles.clone()),
            texture: None,
        };
        return Ok((vec![object], markers));
    };
    let head = head_objects(space, parts, &kept.fit, textures, k).map_err(|e| e.to_string())?;
    let markers = markers_in_world(&kept.fit, &head[0].positions);
    let objects = head
        .into_iter()
        .map(|o| ViewObject {
            mesh: RenderMesh::from_positions(&o.positions, &o.triangles, Some(render_uv(&o.uv))),
            name: o.name,
            triangles: o.triangles,
            texture: Some(o.texture),
        })
        .collect();
    Ok((objects, markers))
}

/// Export texture coordinates (v up) as the renderer takes them (v down).
fn render_uv(uv: &[[f32; 2]]) -> Vec<[f32; 2]> {
    uv.iter().map(|[u, v]| [*u, 1.0 - *v]).collect()
}

fn markers_in_world(fit: &FitResult, positions: &[DVec3]) -> Vec<[f32; 3]> {
    fit.landmark_vertices
        .iter()
        .map(|&v| positions[v as usize].as_vec3().to_array())
        .collect()
}

/// The preview face for `fit` with exaggeration `k`: the export's positions
/// ([`crate::pipeline::head_positions`]), normals, and the export's texture
/// coordinates (the fixed unwrap of the reference), so that the last baked
/// texture stays on the face while it moves.
pub fn viewport_mesh(
    space: &DeformationSpace,
    fit: &FitResult,
    k: f64,
) -> Result<(RenderMesh, Vec<[f32; 3]>), String> {
    let positions = crate::pipeline::head_positions(space, fit, k).map_err(|e| e.to_string())?;
    let uv = render_uv(&crate::fitting::texture::cylindrical_uv(
        &space.reference.positions,
    ));
    let mesh = RenderMesh::from_positions(&positions, &space.reference.triangles, Some(uv));
    let markers = markers_in_world(fit, &positions);
    Ok((mesh, markers))
}
