//! The solver thread's loop: load the space (reporting progress), then
//! take commands, keeping only the newest solve and new k of those waiting
//! and every export in order; a panic in any of them is caught and the fit
//! state restarted.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use super::messages::{
    ExaggerationRequest, ExportRequest, SolveRequest, SpaceInfo, SpaceSource, WorkerEvent,
};
use super::solve::{exaggerate, export_final, solve};
use super::{Command, expression_job};
use crate::deformation::cache::load_or_build;
use crate::deformation::{BasisSpec, DeformationSpace, Weights};
use crate::expressions::{ExpressionBasis, expression_basis};
use crate::face_model::FaceModel;
use crate::fitting::{FitPrecomputation, FitResult, FitStart};
use crate::parts::PartsModel;
use crate::pipeline::HeadTextures;
use crate::render::RenderMesh;

pub(super) struct Events {
    pub(super) sender: SyncSender<WorkerEvent>,
    pub(super) repaint: Box<dyn Fn() + Send>,
}

impl Events {
    /// False when the UI is gone.
    pub(super) fn send(&self, event: WorkerEvent) -> bool {
        let ok = self.sender.send(event).is_ok();
        (self.repaint)();
        ok
    }
}

/// What the worker loads: the space, and when the face model is at hand
/// the parts placed on the head and the expressions the export carries (a
/// loaded space comes without them: the head alone, no morph targets).
struct Loaded {
    space: Arc<DeformationSpace>,
    /// Where the space's cache lies (the Gram table is kept beside it).
    cache_dir: Option<std::path::PathBuf>,
    parts: Option<Arc<PartsModel>>,
    expressions: Option<Arc<ExpressionBasis>>,
}

fn load_space(source: SpaceSource, events: &Events) -> Result<Loaded, String> {
    match source {
        SpaceSource::Loaded(space) => Ok(Loaded {
            space,
            cache_dir: None,
            parts: None,
            expressions: None,
        }),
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
            Ok(Loaded {
                space: Arc::new(space),
                cache_dir: Some(cache_dir),
                parts: Some(Arc::new(parts)),
                expressions: Some(expressions),
            })
        }
    }
}

/// What the worker shares with the UI's handle.
pub(super) struct Shared<'a> {
    /// The newest solve id sent (a running fit stops for a newer one).
    pub(super) newest_id: &'a AtomicU64,
    pub(super) in_flight: &'a Mutex<Option<u64>>,
    pub(super) panic_next_fit: &'a AtomicBool,
    /// Warm starts made (each a blend and a reconstruction).
    pub(super) warm_starts_made: &'a AtomicUsize,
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
pub(super) struct Kept {
    pub(super) fit: Arc<FitResult>,
    pub(super) request: SolveRequest,
    /// The export's textures (final fits with an image).
    pub(super) textures: Option<HeadTextures>,
}

/// A shown mesh whose morph targets are owed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct OwedTargets {
    /// The mesh's id (the solve or the new k it answers).
    pub(super) mesh_id: u64,
    /// Its exaggeration k.
    pub(super) exaggeration: f64,
}

pub(super) struct State {
    pub(super) space: Arc<DeformationSpace>,
    /// The eyes and mouth parts (none: the head alone).
    pub(super) parts: Option<Arc<PartsModel>>,
    /// The expressions exports carry as morph targets, as `fit` writes them.
    pub(super) expressions: Option<Arc<ExpressionBasis>>,
    pub(super) pre: FitPrecomputation,
    /// The last fit of either kind (for a new k).
    pub(super) last: Option<Kept>,
    /// The last final fit that ran to its end (for exports).
    pub(super) last_final: Option<Kept>,
    /// Where the next drag's preview fit starts: the last fit's weights,
    /// prepared (blended and reconstructed, [`FitStart`]) once its mesh has
    /// been sent, while the worker waits for the next change.
    pub(super) warm_start: Option<WarmStart>,
    /// The shown mesh of `last` whose targets are still to compute.
    pub(super) targets_owed: Option<OwedTargets>,
}

pub(super) fn run(
    source: SpaceSource,
    commands: Receiver<Command>,
    events: &Events,
    shared: &Shared<'_>,
) {
    let loaded = catch_unwind(AssertUnwindSafe(|| load_space(source, events)))
        .unwrap_or_else(|panic| Err(format!("the loader panicked: {}", panic_message(&*panic))));
    let Loaded {
        space,
        cache_dir,
        parts,
        expressions,
    } = match loaded {
        Ok(loaded) => loaded,
        Err(e) => {
            events.send(WorkerEvent::LoadFailed(e));
            return;
        }
    };
    let pre = match &cache_dir {
        Some(dir) => FitPrecomputation::cached(&space, dir),
        None => FitPrecomputation::new(&space),
    };
    let info = SpaceInfo {
        reference_mesh: RenderMesh::from_positions(
            &space.reference().positions,
            &space.reference().triangles,
            None,
        ),
        template: space.landmark_template().clone(),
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
            // The mesh is out: prepare the next drag's start now rather than
            // on its request.
            if let Err(message) = guarded(&mut state, |state| prepare_warm_start(state, shared))
                && !events.send(WorkerEvent::SolveFailed { id, message })
            {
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

/// The next preview fit's start: the weights of the last fit, prepared or
/// still owed.
pub(super) enum WarmStart {
    Owed(Weights),
    Ready(FitStart),
}

/// Prepares an owed warm start (the blend and reconstruction a warm fit
/// begins with). A start that cannot be made is dropped: the next preview
/// then fits from `w = 0`.
pub(super) fn prepare_warm_start(state: &mut State, shared: &Shared<'_>) {
    if let Some(WarmStart::Owed(w)) = &state.warm_start {
        state.warm_start = FitStart::warm(&state.space, w).ok().map(WarmStart::Ready);
        shared.warm_starts_made.fetch_add(1, Ordering::SeqCst);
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
            state.pre = FitPrecomputation::new(&state.space);
            Err(format!(
                "the solver panicked ({what}); the solver was restarted, the last good mesh is kept"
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
