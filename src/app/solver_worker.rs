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
//! - A preview's start (the blend and reconstruction of the last fit's
//!   weights) is made while the worker waits, after a fit that moved the
//!   weights; a drag's previews keep the weights, so they share one start.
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
//!   that and it starts again once the worker is idle (`expression_job`).
//!
//! Files: `messages` (what goes to the thread and comes back), the
//! thread's loop (`worker_loop`: loading, draining, panics caught), the
//! work it does (`solve`: fits, a new k, exports, the viewport's objects),
//! and `expression_job` (the morph targets while idle).

mod expression_job;
mod messages;
mod solve;
mod worker_loop;

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

pub use messages::{
    ExaggerationRequest, ExportRequest, SolveKind, SolveRequest, SolvedExpressions, SolvedMesh,
    SpaceInfo, SpaceSource, ViewObject, WorkerEvent,
};
pub use solve::viewport_mesh;
use worker_loop::{Events, Shared, run};

/// Requests the UI may queue before it keeps the newest itself.
const REQUEST_CAPACITY: usize = 16;
/// Results waiting for the UI.
const RESULT_CAPACITY: usize = 8;

enum Command {
    Solve(SolveRequest),
    Exaggerate(ExaggerationRequest),
    Export(ExportRequest),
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
    warm_starts_made: Arc<AtomicUsize>,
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
        let warm_starts_made = Arc::new(AtomicUsize::new(0));
        let thread = {
            let newest_id = newest_id.clone();
            let in_flight = in_flight.clone();
            let panic_next_fit = panic_next_fit.clone();
            let warm_starts_made = warm_starts_made.clone();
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
                            warm_starts_made: &warm_starts_made,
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
            warm_starts_made,
            thread: Some(thread),
        }
    }

    /// How many warm starts the worker has made so far (each a blend and a
    /// reconstruction, about 15 ms): one after a fit that moved the
    /// weights; a drag's previews, which keep them, reuse it.
    pub fn warm_starts_made(&self) -> usize {
        self.warm_starts_made.load(Ordering::SeqCst)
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
