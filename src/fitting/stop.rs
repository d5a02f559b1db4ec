//! Stopping a fit between its steps: where Algorithm 1 is when it asks
//! ([`FitPhase`]), who answers ([`StopCheck`], [`StopToken`]) and why a fit
//! ended ([`Termination`]).

use serde::Serialize;

/// Where in Algorithm 1 a fit is when it asks its [`StopCheck`] whether to
/// stop (`iteration` counts from 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "phase", rename_all = "snake_case")]
pub enum FitPhase {
    /// Before the iteration's camera update and P'-step.
    BeforeIteration { iteration: usize },
    /// After the iteration's P'-step, before its w-step.
    BeforeWStep { iteration: usize },
    /// Between the LM steps of the iteration's w-step.
    WStep { iteration: usize },
    /// After the iteration's w-step, before the next iteration.
    AfterIteration { iteration: usize },
}

impl FitPhase {
    /// P'-steps completed when the fit is in this phase (a fit stopped here
    /// has a P' that meets its landmarks when this is at least 1).
    pub fn p_steps_done(self) -> usize {
        match self {
            Self::BeforeIteration { iteration } => iteration,
            Self::BeforeWStep { iteration }
            | Self::WStep { iteration }
            | Self::AfterIteration { iteration } => iteration + 1,
        }
    }
}

/// What [`super::fit`] asks between its steps: stop now? Any `Fn() -> bool` is one
/// (it stops wherever it says so); [`StopToken`] stops only once a P'-step
/// has run.
pub trait StopCheck {
    fn should_stop(&self, phase: FitPhase) -> bool;
}

impl<F: Fn() -> bool> StopCheck for F {
    fn should_stop(&self, _phase: FitPhase) -> bool {
        self()
    }
}

/// A stop request that a fit honours only after its first P'-step, so that
/// a fit stopped early still returns a face that meets its landmarks (the
/// editor's solver: a continuous drag gets a mesh per solve). Whatever the
/// order in which `fit` asks, it never stops in
/// [`FitPhase::BeforeIteration`] of iteration 0.
pub struct StopToken<'a> {
    requested: &'a (dyn Fn() -> bool + 'a),
}

impl<'a> StopToken<'a> {
    /// Stops once `requested` returns true and a P'-step has run.
    pub fn after_first_p_step(requested: &'a (dyn Fn() -> bool + 'a)) -> Self {
        Self { requested }
    }
}

impl StopCheck for StopToken<'_> {
    fn should_stop(&self, phase: FitPhase) -> bool {
        phase.p_steps_done() >= 1 && (self.requested)()
    }
}

/// Why a fit ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Termination {
    /// `|Delta E_def| < epsilon`.
    Converged,
    /// All `iterations` ran.
    MaxIterations,
    /// Fitted again with the reach limit on every P'-step, a weights' face
    /// crossed its own triangles away from the lips: the last clean head
    /// (the previous iteration's) is the result.
    KeptClean,
    /// The [`StopCheck`] said stop, first in this phase (the result is the
    /// last completed step).
    Stopped { phase: FitPhase },
}
