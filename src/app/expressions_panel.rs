//! The Expressions panel (beside the 3D view): a slider per morph target
//! (ARKit names), grouped as brows, eyes, cheeks, nose, mouth and jaw, a few
//! presets, "Reset", and the playback of a loaded recording (File > Open
//! recording…, a Live Link Face or plain CSV read by
//! [`crate::expressions::read_recording`]); all posed on the live preview of
//! the current fit without refitting.
//!
//! The targets come from the solver thread once per finished fit (and once
//! per new exaggeration k; [`super::solver_worker::SolvedExpressions`]); a
//! slider change only sums their deltas ([`PoseTargets::pose`]) and
//! uploads the moved vertices, in the same frame, before the viewport
//! draws. [`ExpressionsPanel::expressions_panel_ui`] draws and returns what
//! the user did; [`ExpressionsPanel::apply`] does it.

use std::collections::BTreeMap;
use std::sync::Arc;

use egui::RichText;

use super::expression_pose::{PoseTargets, Turns};
use super::expression_presets::{GROUPS, OTHER_GROUP, PRESETS, group_of};
use super::solver_worker::{SolvedExpressions, SolvedMesh};
use super::viewport::Viewport;
use crate::expressions::Recording;
use crate::expressions::animation::is_eye_look;
use crate::fitting::FitResult;

/// The frame rate of a Live Link Face recording's timecodes (the app's
/// default; `fit --fps` sets it on the command line).
pub const RECORDING_FPS: f32 = 30.0;

/// What the user did in the panel this frame.
#[derive(Clone, Debug, PartialEq)]
pub enum ExpressionAction {
    /// A slider moved.
    SetWeight {
        name: String,
        weight: f32,
    },
    /// A preset (index into [`PRESETS`]) replaces the pose.
    Preset(usize),
    /// All weights to 0: the fit as exported.
    Reset,
    /// Play the loaded recording from where it is.
    Play,
    Pause,
    /// Move the recording to this time (and pose its frame there).
    Seek {
        time_s: f32,
    },
    /// Start again at the end (otherwise stop there).
    Looping(bool),
    /// Ask for a recording file (the app opens the dialog).
    OpenRecording,
    /// Forget the recording (the pose stays).
    CloseRecording,
}

/// A loaded recording and where its playback is.
struct Playback {
    recording: Arc<Recording>,
    /// The file's name, for the panel.
    name: String,
    time_s: f32,
    looping: bool,
    /// While playing: the UI clock (s) and `time_s` when Play was pressed.
    clock: Option<(f64, f32)>,
}

/// The targets in use and what they were computed for.
struct CurrentTargets {
    pose: Arc<PoseTargets>,
    fit: Arc<FitResult>,
    exaggeration: f64,
    compute_ms: f64,
}

/// The panel's state: the targets, the pose (one weight per target).
#[derive(Default)]
pub struct ExpressionsPanel {
    /// Whether the panel is shown.
    pub open: bool,
    targets: Option<CurrentTargets>,
    /// One per target name, in the targets' order.
    weights: Vec<f32>,
    /// The pose changed since the viewport last got it.
    pose_dirty: bool,
    playback: Option<Playback>,
    /// A pose restored from a session before the targets it names arrived.
    pending_pose: Option<BTreeMap<String, f32>>,
    /// The pose is the recording's frame (Play, Seek, a loaded recording),
    /// so its head and eye angles turn the preview too; a slider, preset
    /// or reset takes the pose over.
    pose_from_recording: bool,
}

impl ExpressionsPanel {
    /// The target names (empty before the first targets arrive).
    pub fn names(&self) -> &[String] {
        self.targets.as_ref().map_or(&[], |t| &t.pose.names)
    }

    /// The pose: one weight per name.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// The weight of target `name` (None: no such target).
    pub fn weight(&self, name: &str) -> Option<f32> {
        let k = self.names().iter().position(|n| n == name)?;
        self.weights.get(k).copied()
    }

    /// Whether every weight is 0 (the viewport shows the fit as exported).
    pub fn is_neutral(&self) -> bool {
        self.weights.iter().all(|&w| w == 0.0)
    }

    /// Whether the targets in use were computed for `mesh`'s head.
    pub fn has_targets_for(&self, mesh: &SolvedMesh) -> bool {
        self.targets.as_ref().is_some_and(|t| {
            Arc::ptr_eq(&t.fit, &mesh.fit) && (t.exaggeration - mesh.exaggeration).abs() < 1e-12
        })
    }

    /// The loaded recording.
    pub fn recording(&self) -> Option<&Arc<Recording>> {
        self.playback.as_ref().map(|p| &p.recording)
    }

    /// Whether the recording is playing.
    pub fn is_playing(&self) -> bool {
        self.playback.as_ref().is_some_and(|p| p.clock.is_some())
    }

    /// Where the recording's playback is (s).
    pub fn playback_time_s(&self) -> Option<f32> {
        self.playback.as_ref().map(|p| p.time_s)
    }

    /// Loads `recording` (named `name`), paused at its first frame, which
    /// is posed.
    pub fn set_recording(&mut self, recording: Arc<Recording>, name: String) {
        self.playback = Some(Playback {
            recording,
            name,
            time_s: 0.0,
            looping: true,
            clock: None,
        });
        self.pose_recording();
    }

    /// The weights of the recording's frame at its playback time.
    fn pose_recording(&mut self) {
        let Some(p) = &self.playback else {
            return;
        };
        if self.targets.is_some() {
            self.weights = p.recording.weights_at(p.time_s, self.names());
            self.pose_from_recording = true;
            self.pose_dirty = true;
        }
    }

    /// The recording's head and eye turns at the playback time while the
    /// pose is its frame.
    pub fn turns(&self) -> Option<Turns> {
        let p = self
            .playback
            .as_ref()
            .filter(|_| self.pose_from_recording)?;
        Turns::at(&p.recording, p.time_s)
    }

    /// The pose by target name (non-zero weights only), as a session keeps
    /// it; a restored pose still waiting for its targets is kept as it is.
    pub fn pose_by_name(&self) -> BTreeMap<String, f32> {
        if let Some(pending) = &self.pending_pose {
            return pending.clone();
        }
        self.names()
            .iter()
            .zip(&self.weights)
            .filter(|(_, w)| **w != 0.0)
            .map(|(n, w)| (n.clone(), *w))
            .collect()
    }

    /// Poses the preview as a session saved it: each named weight (clamped
    /// to [0, 1]), every other target at 0; names this editor's targets
    /// lack are ignored. Before the first targets arrive the pose waits
    /// for them. Stops playback.
    pub fn restore_pose(&mut self, pose: BTreeMap<String, f32>) {
        if let Some(p) = &mut self.playback {
            p.clock = None;
        }
        if self.targets.is_none() {
            self.pending_pose = Some(pose);
            return;
        }
        let names = self.names().to_vec();
        self.weights = names
            .iter()
            .map(|n| pose.get(n).map_or(0.0, |w| w.clamp(0.0, 1.0)))
            .collect();
        self.pending_pose = None;
        self.pose_from_recording = false;
        self.pose_dirty = true;
    }

    /// New targets from the solver thread: the weights stay, by name.
    pub fn set_targets(&mut self, solved: &SolvedExpressions) {
        let pose = solved.pose.clone();
        let old_names = self.names().to_vec();
        let weights = pose
            .names
            .iter()
            .map(|n| {
                old_names
                    .iter()
                    .position(|o| o == n)
                    .and_then(|k| self.weights.get(k).copied())
                    .unwrap_or(0.0)
            })
            .collect();
        self.weights = weights;
        self.targets = Some(CurrentTargets {
            pose,
            fit: solved.fit.clone(),
            exaggeration: solved.exaggeration,
            compute_ms: solved.compute_ms,
        });
        if old_names.is_empty() {
            // A recording loaded before the first targets: its frame.
            self.pose_recording();
        }
        if let Some(pose) = self.pending_pose.take() {
            self.restore_pose(pose);
        }
        self.pose_dirty = true;
    }

    /// Does what the user did; `now_s` is the UI clock (egui's input time).
    pub fn apply(&mut self, action: ExpressionAction, now_s: f64) {
        if matches!(
            action,
            ExpressionAction::SetWeight { .. }
                | ExpressionAction::Preset(_)
                | ExpressionAction::Reset
        ) {
            // The user takes the pose over.
            self.apply(ExpressionAction::Pause, now_s);
            self.pose_from_recording = false;
        }
        match action {
            ExpressionAction::Play => {
                if let Some(p) = &mut self.playback {
                    if p.time_s >= p.recording.duration_s() {
                        p.time_s = 0.0;
                    }
                    p.clock = Some((now_s, p.time_s));
                }
                self.pose_recording();
                return;
            }
            ExpressionAction::Pause => {
                self.advance(now_s);
                if let Some(p) = &mut self.playback {
                    p.clock = None;
                }
                return;
            }
            ExpressionAction::Seek { time_s } => {
                if let Some(p) = &mut self.playback {
                    p.time_s = time_s.clamp(0.0, p.recording.duration_s());
                    if p.clock.is_some() {
                        p.clock = Some((now_s, p.time_s));
                    }
                }
                self.pose_recording();
                return;
            }
            ExpressionAction::Looping(looping) => {
                if let Some(p) = &mut self.playback {
                    p.looping = looping;
                }
                return;
            }
            ExpressionAction::CloseRecording => {
                self.playback = None;
                return;
            }
            // The app's to do.
            ExpressionAction::OpenRecording => return,
            _ => {}
        }
        match action {
            ExpressionAction::SetWeight { name, weight } => {
                if let Some(k) = self.names().iter().position(|n| *n == name) {
                    self.weights[k] = weight.clamp(0.0, 1.0);
                }
            }
            ExpressionAction::Preset(p) => {
                let Some(preset) = PRESETS.get(p) else {
                    return;
                };
                let weights = self
                    .names()
                    .iter()
                    .map(|n| {
                        preset
                            .weights
                            .iter()
                            .find(|(name, _)| name == n)
                            .map_or(0.0, |(_, w)| *w)
                    })
                    .collect();
                self.weights = weights;
            }
            ExpressionAction::Reset => self.weights.iter_mut().for_each(|w| *w = 0.0),
            _ => {}
        }
        self.pose_dirty = true;
    }

    /// While playing: the playback time from the UI clock `now_s` (looping
    /// or stopping at the end) and its frame's weights.
    fn advance(&mut self, now_s: f64) {
        let Some(p) = &mut self.playback else {
            return;
        };
        let Some((start_s, from_s)) = p.clock else {
            return;
        };
        let duration_s = p.recording.duration_s();
        let mut t = from_s + (now_s - start_s) as f32;
        if t >= duration_s {
            if p.looping && duration_s > 0.0 {
                t %= duration_s;
                p.clock = Some((now_s, t));
            } else {
                t = duration_s;
                p.clock = None;
            }
        }
        p.time_s = t;
        self.pose_recording();
    }

    /// Shows `mesh` in `viewport` with the current pose: the mesh itself
    /// when the pose is neutral (or no targets have come yet), otherwise
    /// its objects moved by the weighted sum of the targets' deltas.
    pub fn show_on(&mut self, viewport: &mut Viewport, mesh: &SolvedMesh) -> Result<(), String> {
        self.pose_dirty = false;
        let turns = self.turns();
        match &self.targets {
            Some(t) if !self.is_neutral() || turns.is_some() => {
                // Where the eyes' angles turn the eyeballs, their eyeLook
                // targets stay 0 on them (the export keys them so).
                let eyeball_weights: Option<Vec<f32>> = turns.filter(Turns::turns_eyes).map(|_| {
                    self.names()
                        .iter()
                        .zip(&self.weights)
                        .map(|(n, &w)| if is_eye_look(n) { 0.0 } else { w })
                        .collect()
                });
                let (mut objects, mut markers) = t.pose.pose_with_eyeballs(
                    &mesh.objects,
                    &self.weights,
                    eyeball_weights.as_deref(),
                    &mesh.fit.landmark_vertices,
                );
                if let Some(turns) = turns {
                    turns.apply(&mut objects, &mesh.objects, &mut markers);
                }
                viewport.set_objects(&objects, &markers)
            }
            _ => viewport.set_objects(&mesh.objects, &mesh.markers_in_world),
        }
    }

    /// Advances a playing recording to `now_s` (the UI clock) and uploads
    /// the pose if it changed (call before the viewport draws).
    pub fn update(
        &mut self,
        now_s: f64,
        viewport: &mut Viewport,
        mesh: Option<&SolvedMesh>,
    ) -> Result<(), String> {
        self.advance(now_s);
        match mesh {
            Some(mesh) if self.pose_dirty => self.show_on(viewport, mesh),
            _ => Ok(()),
        }
    }

    /// In the viewport's column, before the 3D view draws: the
    /// "Expressions" switch, the panel on the right when it is open, what
    /// the user did there applied, and the pose uploaded if it changed (so a
    /// slider change is drawn in the same frame). True when the user asked
    /// to open a recording (the app's dialog).
    pub fn expressions_side_ui(
        &mut self,
        ui: &mut egui::Ui,
        viewport: &mut Viewport,
        mesh: Option<&SolvedMesh>,
    ) -> Result<bool, String> {
        let now_s = ui.input(|i| i.time);
        self.toggle_ui(ui);
        let mut open_recording = false;
        if self.open {
            let actions = egui::Panel::right("expressions")
                .resizable(true)
                .default_size(290.0)
                .min_size(200.0)
                .show(ui, |ui| self.expressions_panel_ui(ui, mesh))
                .inner;
            for action in actions {
                open_recording |= action == ExpressionAction::OpenRecording;
                self.apply(action, now_s);
            }
        }
        self.update(now_s, viewport, mesh)?;
        if self.is_playing() {
            ui.ctx().request_repaint();
        }
        Ok(open_recording)
    }

    /// The "Expressions" switch above the 3D view, with a word on the pose.
    pub fn toggle_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.toggle_value(&mut self.open, "Expressions");
            let active = self.weights.iter().filter(|&&w| w != 0.0).count();
            if active > 0 {
                ui.label(format!("{active} active"));
            }
        });
    }

    /// Draws the panel; returns what the user did. `mesh` is the mesh on
    /// show (for the state of its targets).
    pub fn expressions_panel_ui(
        &self,
        ui: &mut egui::Ui,
        mesh: Option<&SolvedMesh>,
    ) -> Vec<ExpressionAction> {
        let mut actions = Vec::new();
        ui.heading("Expressions");
        let current = mesh.is_some_and(|m| self.has_targets_for(m));
        match (&self.targets, mesh) {
            (None, Some(m)) if m.is_final() => {
                ui.label("computing the expressions…");
            }
            (None, _) => {
                ui.label(
                    "The expressions come with the first full fit (they need the face model).",
                );
            }
            (Some(_), Some(m)) if !current && m.is_final() => {
                ui.label(RichText::new("updating the expressions for this fit…").weak());
            }
            (Some(_), _) => {}
        }
        let Some(targets) = &self.targets else {
            return actions;
        };
        ui.label(
            RichText::new(format!(
                "{} targets, computed in {:.1} s on the solver thread",
                targets.pose.names.len(),
                targets.compute_ms / 1e3
            ))
            .weak(),
        );
        ui.horizontal_wrapped(|ui| {
            ui.label("Presets:");
            for (p, preset) in PRESETS.iter().enumerate() {
                if ui.button(preset.name).clicked() {
                    actions.push(ExpressionAction::Preset(p));
                }
            }
            if ui
                .add_enabled(!self.is_neutral(), egui::Button::new("Reset"))
                .clicked()
            {
                actions.push(ExpressionAction::Reset);
            }
        });
        ui.separator();
        self.playback_ui(ui, &mut actions);
        ui.separator();
        let names = self.names();
        let playing = self.is_playing();
        egui::ScrollArea::vertical()
            .id_salt("expression sliders")
            .show(ui, |ui| {
                ui.spacing_mut().slider_width = 90.0;
                let groups = GROUPS.iter().map(|(g, _)| *g).chain([OTHER_GROUP]);
                for group in groups {
                    let members: Vec<usize> = (0..names.len())
                        .filter(|&k| group_of(&names[k]) == group)
                        .collect();
                    if members.is_empty() {
                        continue;
                    }
                    let active = members.iter().filter(|&&k| self.weights[k] != 0.0).count();
                    let title = if active > 0 {
                        format!("{group} ({active})")
                    } else {
                        group.to_string()
                    };
                    egui::CollapsingHeader::new(title)
                        .id_salt(("expression group", group))
                        .show(ui, |ui| {
                            for &k in &members {
                                let mut w = self.weights[k];
                                let slider = egui::Slider::new(&mut w, 0.0..=1.0)
                                    .fixed_decimals(2)
                                    .text(names[k].as_str());
                                if ui.add_enabled(!playing, slider).changed() {
                                    actions.push(ExpressionAction::SetWeight {
                                        name: names[k].clone(),
                                        weight: w,
                                    });
                                }
                            }
                        });
                }
            });
        actions
    }
}

impl ExpressionsPanel {
    /// The recording's row: open, or play / pause, loop, the time, close.
    fn playback_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<ExpressionAction>) {
        let Some(p) = &self.playback else {
            if ui.button("Open recording…").clicked() {
                actions.push(ExpressionAction::OpenRecording);
            }
            return;
        };
        let duration_s = p.recording.duration_s();
        ui.label(format!(
            "Recording {}: {} frames, {duration_s:.2} s",
            p.name,
            p.recording.frame_count()
        ));
        ui.horizontal_wrapped(|ui| {
            if p.clock.is_some() {
                if ui.button("Pause").clicked() {
                    actions.push(ExpressionAction::Pause);
                }
            } else if ui.button("Play").clicked() {
                actions.push(ExpressionAction::Play);
            }
            let mut looping = p.looping;
            if ui.checkbox(&mut looping, "Loop").changed() {
                actions.push(ExpressionAction::Looping(looping));
            }
            if ui.button("Close recording").clicked() {
                actions.push(ExpressionAction::CloseRecording);
            }
        });
        let mut t = p.time_s;
        let slider = egui::Slider::new(&mut t, 0.0..=duration_s.max(1e-3))
            .fixed_decimals(2)
            .suffix(" s")
            .text("time");
        if ui.add(slider).changed() {
            actions.push(ExpressionAction::Seek { time_s: t });
        }
    }
}
