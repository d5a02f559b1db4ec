//! The Expressions panel's morph targets, on the solver thread: the targets
//! `fit` writes into the export ([`expression_targets_until`], the default
//! transfer and ARKit names) for the head on show, once per final fit that
//! ran to its end and once per new k on it. They are computed only while no
//! command waits, polled between expressions: a command that arrives stops
//! them (about 20 ms at most) and is handled first; they stay owed and start
//! again when the worker is idle, unless a newer mesh replaced the one they
//! were for.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::Instant;

use super::Command;
use super::messages::{SolveKind, SolvedExpressions, WorkerEvent};
use super::worker_loop::{Events, OwedTargets, State};
use crate::app::expression_pose::PoseTargets;
use crate::expressions::{ExpressionNames, ExpressionTargets, Transfer, expression_targets_until};
use crate::pipeline::head_positions;

/// After the mesh `id` of `state.last` at exaggeration `k` is sent: its
/// targets are owed when the last fit is a final one that ran to its end and
/// the face model's expressions are at hand (otherwise none are).
pub(super) fn owe_targets(state: &mut State, id: u64, k: f64) {
    let final_fit = state
        .last
        .as_ref()
        .is_some_and(|kept| kept.request.kind == SolveKind::Final);
    state.targets_owed = (final_fit && state.expressions.is_some()).then_some(OwedTargets {
        mesh_id: id,
        exaggeration: k,
    });
}

/// The next command. While targets are owed and no command waits, computes
/// and sends them first. None: the UI is gone.
pub(super) fn next_command(
    state: &mut State,
    commands: &Receiver<Command>,
    events: &Events,
) -> Option<Command> {
    loop {
        let Some(OwedTargets {
            mesh_id: id,
            exaggeration: k,
        }) = state.targets_owed
        else {
            return commands.recv().ok();
        };
        match commands.try_recv() {
            Ok(c) => return Some(c),
            Err(TryRecvError::Disconnected) => return None,
            Err(TryRecvError::Empty) => {}
        }
        // Some(None): the channel closed meanwhile.
        let arrived: RefCell<Option<Option<Command>>> = RefCell::new(None);
        let should_stop = || {
            if arrived.borrow().is_some() {
                return true;
            }
            let next = match commands.try_recv() {
                Ok(c) => Some(c),
                Err(TryRecvError::Disconnected) => None,
                Err(TryRecvError::Empty) => return false,
            };
            *arrived.borrow_mut() = Some(next);
            true
        };
        let start = Instant::now();
        match compute(state, k, &should_stop) {
            Ok(Some((fit, targets))) => {
                state.targets_owed = None;
                let solved = SolvedExpressions {
                    id,
                    fit,
                    exaggeration: k,
                    pose: Arc::new(PoseTargets::new(&targets)),
                    targets: Arc::new(targets),
                    compute_ms: start.elapsed().as_secs_f64() * 1e3,
                };
                if !events.send(WorkerEvent::Expressions(Box::new(solved))) {
                    return None;
                }
            }
            // Stopped: still owed.
            Ok(None) => {}
            Err(message) => {
                state.targets_owed = None;
                if !events.send(WorkerEvent::ExpressionsFailed { id, message }) {
                    return None;
                }
            }
        }
        if let Some(arrived) = arrived.into_inner() {
            return arrived;
        }
    }
}

/// The targets of `state.last`'s head at `k`; None if stopped.
fn compute(
    state: &State,
    k: f64,
    should_stop: &dyn Fn() -> bool,
) -> Result<Option<(Arc<crate::fitting::FitResult>, ExpressionTargets)>, String> {
    let (Some(kept), Some(basis)) = (&state.last, &state.expressions) else {
        return Err("no fit or no expressions to compute targets for".into());
    };
    let head = head_positions(&state.space, &kept.fit, k).map_err(|e| e.to_string())?;
    let targets = expression_targets_until(
        &state.space,
        state.parts.as_deref(),
        &kept.fit,
        &head,
        k,
        basis,
        Transfer::default(),
        ExpressionNames::default(),
        should_stop,
    )
    .map_err(|e| e.to_string())?;
    Ok(targets.map(|t| (kept.fit.clone(), t)))
}
