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
//! - Each solve starts from the previous solution's weights (unless asked to
//!   start cold, for a new image). A fit is never stopped before its first
//!   P'-step, so a continuous drag still gets a mesh per solve.
//! - Results come back through a bounded channel with a repaint request.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use glam::DVec3;

use crate::deformation::cache::load_or_build;
use crate::deformation::{BasisSpec, DeformationSpace, Weights};
use crate::face_model::FaceModel;
use crate::fitting::{FitPrecomputation, FitResult, FitSettings, fit};
use crate::io::landmarks::Landmarks;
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

/// Fit these landmarks.
#[derive(Clone, Debug)]
pub struct SolveRequest {
    pub id: u64,
    pub landmarks: Landmarks,
    pub image_size: [u32; 2],
    pub settings: FitSettings,
    /// k: the shown mesh is rebuilt from the fitted weights times k.
    pub exaggeration: f64,
    /// Start from w = 0 rather than the previous solution (a new image).
    pub cold_start: bool,
    /// When the landmarks changed (for the latency figures).
    pub changed_at: Instant,
}

enum Command {
    Solve(SolveRequest),
    /// Rebuild the last fit's mesh with another k.
    Exaggerate {
        id: u64,
        exaggeration: f64,
    },
    /// Write the last fit, textured from the image, as `caricature3d fit`
    /// does.
    Export {
        path: PathBuf,
        image: Arc<image::RgbaImage>,
        exaggeration: f64,
    },
}

/// What the space looks like, for the viewport before the first fit.
pub struct SpaceInfo {
    pub space: Arc<DeformationSpace>,
    pub reference_mesh: RenderMesh,
    /// The mean template (unit box) and its height / width.
    pub template: Vec<[f64; 2]>,
    pub template_aspect: f64,
}

/// A mesh ready for the viewport.
pub struct SolvedMesh {
    /// The newest request this mesh answers.
    pub id: u64,
    pub fit: Arc<FitResult>,
    pub mesh: RenderMesh,
    /// The landmark vertices in the shown mesh.
    pub markers_in_world: Vec<[f32; 3]>,
    pub exaggeration: f64,
    /// The fit alone (0 for a new k only).
    pub solve_ms: f64,
    /// The fit was cut short by newer landmarks before its last iteration.
    pub stopped: bool,
    pub changed_at: Instant,
}

pub enum WorkerEvent {
    Loading(String),
    Ready(Arc<SpaceInfo>),
    LoadFailed(String),
    Solved(Box<SolvedMesh>),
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
    events: Receiver<WorkerEvent>,
    newest_id: Arc<AtomicU64>,
    next_id: u64,
    /// The newest id sent, and the newest answered.
    newest_sent: u64,
    newest_answered: u64,
    in_flight: Arc<Mutex<Option<u64>>>,
    thread: Option<JoinHandle<()>>,
}

impl SolverWorker {
    /// Starts the "solver" thread; `repaint` is called after every event.
    pub fn spawn(source: SpaceSource, repaint: impl Fn() + Send + 'static) -> Self {
        let (command_tx, command_rx) = mpsc::sync_channel(REQUEST_CAPACITY);
        let (event_tx, event_rx) = mpsc::sync_channel(RESULT_CAPACITY);
        let newest_id = Arc::new(AtomicU64::new(0));
        let in_flight = Arc::new(Mutex::new(None));
        let thread = {
            let newest_id = newest_id.clone();
            let in_flight = in_flight.clone();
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
                        &newest_id,
                        &in_flight,
                    )
                })
                .expect("spawning the solver thread")
        };
        Self {
            commands: Some(command_tx),
            deferred: None,
            events: event_rx,
            newest_id,
            next_id: 1,
            newest_sent: 0,
            newest_answered: 0,
            in_flight,
            thread: Some(thread),
        }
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

    /// Asks for the last fit's mesh with another k.
    pub fn request_exaggeration(&mut self, exaggeration: f64) {
        let id = self.next_request_id();
        if let Some(commands) = &self.commands
            && commands
                .try_send(Command::Exaggerate { id, exaggeration })
                .is_ok()
        {
            self.newest_sent = self.newest_sent.max(id);
        }
    }

    /// Asks for an export of the last fit; the outcome comes back as
    /// [`WorkerEvent::Exported`]. False if the request could not be queued.
    pub fn request_export(
        &mut self,
        path: PathBuf,
        image: Arc<image::RgbaImage>,
        exaggeration: f64,
    ) -> bool {
        match &self.commands {
            Some(commands) => commands
                .try_send(Command::Export {
                    path,
                    image,
                    exaggeration,
                })
                .is_ok(),
            None => false,
        }
    }

    /// Events so far (never blocks); retries a deferred request.
    pub fn poll(&mut self) -> Vec<WorkerEvent> {
        if let Some(request) = self.deferred.take() {
            self.send_solve(request);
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

fn load_space(source: SpaceSource, events: &Events) -> Result<Arc<DeformationSpace>, String> {
    match source {
        SpaceSource::Loaded(space) => Ok(space),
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
            Ok(Arc::new(space))
        }
    }
}

/// The newest solve, other commands in order.
struct Drained {
    solve: Option<SolveRequest>,
    exaggerate: Option<(u64, f64)>,
    exports: Vec<Command>,
}

fn fold(drained: &mut Drained, command: Command) {
    match command {
        Command::Solve(r) => {
            drained.solve = Some(r);
            drained.exaggerate = None;
        }
        Command::Exaggerate { id, exaggeration } => drained.exaggerate = Some((id, exaggeration)),
        export @ Command::Export { .. } => drained.exports.push(export),
    }
}

struct State {
    space: Arc<DeformationSpace>,
    pre: FitPrecomputation,
    last: Option<(Arc<FitResult>, SolveRequest)>,
    warm_start: Option<Weights>,
}

fn run(
    source: SpaceSource,
    commands: Receiver<Command>,
    events: &Events,
    newest_id: &AtomicU64,
    in_flight: &Mutex<Option<u64>>,
) {
    let space = match load_space(source, events) {
        Ok(space) => space,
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
        pre,
        last: None,
        warm_start: None,
    };
    loop {
        let first = match commands.recv() {
            Ok(c) => c,
            Err(_) => return,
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
            if let Command::Export {
                path,
                image,
                exaggeration,
            } = export
            {
                let result = match &state.last {
                    Some((fit, _)) => crate::pipeline::write_result(
                        &path,
                        &state.space,
                        None,
                        fit,
                        &image,
                        exaggeration,
                    )
                    .map_err(|e| e.to_string()),
                    None => Err("nothing is fitted yet".to_string()),
                };
                if !events.send(WorkerEvent::Exported { path, result }) {
                    return;
                }
            }
        }
        if let Some(request) = drained.solve {
            *in_flight.lock().unwrap_or_else(|e| e.into_inner()) = Some(request.id);
            let event = solve(&mut state, request, newest_id);
            *in_flight.lock().unwrap_or_else(|e| e.into_inner()) = None;
            if let Some(event) = event
                && !events.send(event)
            {
                return;
            }
        }
        if let Some((id, k)) = drained.exaggerate {
            let event = match &state.last {
                Some((fit, request)) => match viewport_mesh(&state.space, fit, k) {
                    Ok((mesh, markers_in_world)) => WorkerEvent::Solved(Box::new(SolvedMesh {
                        id: request.id.max(id),
                        fit: fit.clone(),
                        mesh,
                        markers_in_world,
                        exaggeration: k,
                        solve_ms: 0.0,
                        stopped: false,
                        changed_at: Instant::now(),
                    })),
                    Err(message) => WorkerEvent::SolveFailed { id, message },
                },
                None => WorkerEvent::SolveFailed {
                    id,
                    message: "nothing is fitted yet".into(),
                },
            };
            if !events.send(event) {
                return;
            }
        }
    }
}

/// Fits one request. None when newer landmarks stopped it before its first
/// P'-step (its mesh would not reflect these landmarks).
fn solve(state: &mut State, request: SolveRequest, newest_id: &AtomicU64) -> Option<WorkerEvent> {
    let start = Instant::now();
    let warm_start = if request.cold_start {
        None
    } else {
        state.warm_start.as_ref()
    };
    let id = request.id;
    // Never stop before the first P'-step (the fit polls first at the start
    // of its first iteration), so that every solve started yields a mesh
    // that meets its landmarks even while they change at every frame.
    let polls = std::cell::Cell::new(0u32);
    let should_stop = || {
        polls.set(polls.get() + 1);
        polls.get() > 1 && newest_id.load(Ordering::SeqCst) > id
    };
    let result = fit(
        &state.space,
        &state.pre,
        &request.landmarks,
        request.image_size,
        &request.settings,
        warm_start,
        &should_stop,
    );
    let solve_ms = start.elapsed().as_secs_f64() * 1e3;
    Some(match result {
        Ok(fit) if fit.stopped && fit.iterations.is_empty() => return None,
        Ok(fit) => {
            state.warm_start = Some(fit.weights.clone());
            let fit = Arc::new(fit);
            let outcome = viewport_mesh(&state.space, &fit, request.exaggeration);
            // Cut short: stopped before all its iterations ran (a fit that
            // finished its last iteration as newer landmarks came is whole).
            let stopped = fit.stopped && fit.iterations.len() < request.settings.iterations;
            state.last = Some((fit.clone(), request.clone()));
            match outcome {
                Ok((mesh, markers_in_world)) => WorkerEvent::Solved(Box::new(SolvedMesh {
                    id,
                    fit,
                    mesh,
                    markers_in_world,
                    exaggeration: request.exaggeration,
                    solve_ms,
                    stopped,
                    changed_at: request.changed_at,
                })),
                Err(message) => WorkerEvent::SolveFailed { id, message },
            }
        }
        Err(e) => WorkerEvent::SolveFailed {
            id,
            message: e.to_string(),
        },
    })
}

/// The mesh the viewport shows for `fit` with exaggeration `k`: positions
/// (rebuilt from k w and kept in the camera frame when k != 1), normals,
/// and texture coordinates projecting the caricature (the fitted mesh seen
/// by the fitted camera; vertices facing away get none).
pub fn viewport_mesh(
    space: &DeformationSpace,
    fit: &FitResult,
    k: f64,
) -> Result<(RenderMesh, Vec<[f32; 3]>), String> {
    let positions: Vec<DVec3> = if (k - 1.0).abs() > 1e-12 {
        crate::pipeline::exaggerated_positions(space, fit, k).map_err(|e| e.to_string())?
    } else {
        fit.positions.clone()
    };
    let [width, height] = fit.image_size;
    let towards_viewer = fit.camera.towards_viewer();
    let fitted_normals = crate::mesh::vertex_normals(&fit.positions, &space.reference.triangles);
    let uv = fit
        .positions
        .iter()
        .zip(&fitted_normals)
        .map(|(p, n)| {
            if n.dot(towards_viewer) <= 0.0 {
                return [-1.0, -1.0];
            }
            let [x, y] = fit.camera.project(*p);
            let u = (x + 0.5) / f64::from(width.max(1));
            let v = (y + 0.5) / f64::from(height.max(1));
            if (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v) {
                [u as f32, v as f32]
            } else {
                [-1.0, -1.0]
            }
        })
        .collect();
    let mesh = RenderMesh::from_positions(&positions, &space.reference.triangles, Some(uv));
    let markers_in_world = fit
        .landmark_vertices
        .iter()
        .map(|&v| positions[v as usize].as_vec3().to_array())
        .collect();
    Ok((mesh, markers_in_world))
}
