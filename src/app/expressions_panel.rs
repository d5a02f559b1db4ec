//! The Expressions panel (beside the 3D view): a slider per morph target
//! (ARKit names), grouped as brows, eyes, cheeks, nose, mouth and jaw, a few
//! presets, "Reset", and the playback of a loaded recording; all posed on the
//! live preview of the current fit without refitting.
//!
//! The targets come from the solver thread once per finished fit (and once
//! per new exaggeration k; [`super::solver_worker::SolvedExpressions`]); a
//! slider change only sums their deltas ([`PoseTargets::pose`]) and
//! uploads the moved vertices, in the same frame, before the viewport
//! draws. [`ExpressionsPanel::expressions_panel_ui`] draws and returns what
//! the user did; [`ExpressionsPanel::apply`] does it.

use std::sync::Arc;

use egui::RichText;

use super::expression_pose::PoseTargets;
use super::solver_worker::{SolvedExpressions, SolvedMesh};
use super::viewport::Viewport;
use crate::fitting::FitResult;

/// The groups of the sliders: a target belongs to the first group one of
/// whose prefixes its name starts with (ARKit's and ICT's names alike).
pub const GROUPS: [(&str, &[&str]); 6] = [
    ("Brows", &["brow"]),
    ("Eyes", &["eye"]),
    ("Cheeks", &["cheek"]),
    ("Nose", &["nose"]),
    ("Mouth", &["mouth", "tongue"]),
    ("Jaw", &["jaw"]),
];

/// Targets in no group.
pub const OTHER_GROUP: &str = "Other";

/// The group of target `name`.
pub fn group_of(name: &str) -> &'static str {
    GROUPS
        .iter()
        .find(|(_, prefixes)| prefixes.iter().any(|p| name.starts_with(p)))
        .map_or(OTHER_GROUP, |(group, _)| group)
}

/// A preset: the weights of some ARKit targets (all others 0).
#[derive(Clone, Copy, Debug)]
pub struct Preset {
    pub name: &'static str,
    pub weights: &'static [(&'static str, f32)],
}

/// The presets: three emotions and the five vowels (the mouth shapes of
/// "ah", "eh", "ee", "oh", "oo").
pub const PRESETS: [Preset; 8] = [
    Preset {
        name: "Smile",
        weights: &[
            ("mouthSmileLeft", 0.8),
            ("mouthSmileRight", 0.8),
            ("cheekSquintLeft", 0.4),
            ("cheekSquintRight", 0.4),
            ("eyeSquintLeft", 0.2),
            ("eyeSquintRight", 0.2),
        ],
    },
    Preset {
        name: "Surprise",
        weights: &[
            ("browInnerUp", 0.8),
            ("browOuterUpLeft", 0.8),
            ("browOuterUpRight", 0.8),
            ("eyeWideLeft", 0.7),
            ("eyeWideRight", 0.7),
            ("jawOpen", 0.35),
        ],
    },
    Preset {
        name: "Anger",
        weights: &[
            ("browDownLeft", 0.9),
            ("browDownRight", 0.9),
            ("eyeSquintLeft", 0.4),
            ("eyeSquintRight", 0.4),
            ("noseSneerLeft", 0.5),
            ("noseSneerRight", 0.5),
            ("mouthFrownLeft", 0.5),
            ("mouthFrownRight", 0.5),
            ("mouthPressLeft", 0.4),
            ("mouthPressRight", 0.4),
        ],
    },
    Preset {
        name: "A",
        weights: &[
            ("jawOpen", 0.55),
            ("mouthLowerDownLeft", 0.3),
            ("mouthLowerDownRight", 0.3),
            ("mouthUpperUpLeft", 0.1),
            ("mouthUpperUpRight", 0.1),
        ],
    },
    Preset {
        name: "E",
        weights: &[
            ("jawOpen", 0.3),
            ("mouthStretchLeft", 0.5),
            ("mouthStretchRight", 0.5),
            ("mouthSmileLeft", 0.2),
            ("mouthSmileRight", 0.2),
        ],
    },
    Preset {
        name: "I",
        weights: &[
            ("jawOpen", 0.15),
            ("mouthStretchLeft", 0.6),
            ("mouthStretchRight", 0.6),
            ("mouthSmileLeft", 0.35),
            ("mouthSmileRight", 0.35),
        ],
    },
    Preset {
        name: "O",
        weights: &[("jawOpen", 0.4), ("mouthFunnel", 0.6), ("mouthPucker", 0.3)],
    },
    Preset {
        name: "U",
        weights: &[
            ("jawOpen", 0.15),
            ("mouthPucker", 0.8),
            ("mouthFunnel", 0.4),
        ],
    },
];

/// What the user did in the panel this frame.
#[derive(Clone, Debug, PartialEq)]
pub enum ExpressionAction {
    /// A slider moved.
    SetWeight { name: String, weight: f32 },
    /// A preset (index into [`PRESETS`]) replaces the pose.
    Preset(usize),
    /// All weights to 0: the fit as exported.
    Reset,
}

/// The targets in use and what they were computed for.
struct CurrentTargets {
    pose: PoseTargets,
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
    /// Poses uploaded to the viewport (neutral ones included).
    poses_shown: u64,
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

    /// Whether targets have arrived (for any fit).
    pub fn has_targets(&self) -> bool {
        self.targets.is_some()
    }

    /// Whether the targets in use were computed for `mesh`'s head.
    pub fn has_targets_for(&self, mesh: &SolvedMesh) -> bool {
        self.targets.as_ref().is_some_and(|t| {
            Arc::ptr_eq(&t.fit, &mesh.fit) && (t.exaggeration - mesh.exaggeration).abs() < 1e-12
        })
    }

    /// How long the solver thread took to compute the targets in use.
    pub fn targets_compute_ms(&self) -> Option<f64> {
        self.targets.as_ref().map(|t| t.compute_ms)
    }

    /// How many poses were uploaded to the viewport.
    pub fn poses_shown(&self) -> u64 {
        self.poses_shown
    }

    /// New targets from the solver thread: the weights stay, by name.
    pub fn set_targets(&mut self, solved: &SolvedExpressions) {
        let pose = PoseTargets::new(&solved.targets);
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
        self.pose_dirty = true;
    }

    /// Does what the user did.
    pub fn apply(&mut self, action: ExpressionAction) {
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
        }
        self.pose_dirty = true;
    }

    /// Shows `mesh` in `viewport` with the current pose: the mesh itself
    /// when the pose is neutral (or no targets have come yet), otherwise
    /// its objects moved by the weighted sum of the targets' deltas.
    pub fn show_on(&mut self, viewport: &mut Viewport, mesh: &SolvedMesh) -> Result<(), String> {
        self.pose_dirty = false;
        self.poses_shown += 1;
        match &self.targets {
            Some(t) if !self.is_neutral() => {
                let (objects, markers) =
                    t.pose
                        .pose(&mesh.objects, &self.weights, &mesh.fit.landmark_vertices);
                viewport.set_objects(&objects, &markers)
            }
            _ => viewport.set_objects(&mesh.objects, &mesh.markers_in_world),
        }
    }

    /// Uploads the pose if it changed (call before the viewport draws).
    pub fn update(
        &mut self,
        viewport: &mut Viewport,
        mesh: Option<&SolvedMesh>,
    ) -> Result<(), String> {
        match mesh {
            Some(mesh) if self.pose_dirty => self.show_on(viewport, mesh),
            _ => Ok(()),
        }
    }

    /// In the viewport's column, before the 3D view draws: the
    /// "Expressions" switch, the panel on the right when it is open, what
    /// the user did there applied, and the pose uploaded if it changed (so a
    /// slider change is drawn in the same frame).
    pub fn expressions_side_ui(
        &mut self,
        ui: &mut egui::Ui,
        viewport: &mut Viewport,
        mesh: Option<&SolvedMesh>,
    ) -> Result<(), String> {
        self.toggle_ui(ui);
        if self.open {
            let actions = egui::Panel::right("expressions")
                .resizable(true)
                .default_size(290.0)
                .min_size(200.0)
                .show(ui, |ui| self.expressions_panel_ui(ui, mesh))
                .inner;
            for action in actions {
                self.apply(action);
            }
        }
        self.update(viewport, mesh)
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
        if self.targets.is_none() {
            return actions;
        }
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
        let names = self.names();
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
                                if ui.add(slider).changed() {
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

impl super::EditorApp {
    /// The Expressions panel (its pose and targets).
    pub fn expressions(&self) -> &ExpressionsPanel {
        &self.expressions
    }

    pub fn expressions_mut(&mut self) -> &mut ExpressionsPanel {
        &mut self.expressions
    }

    /// The id of the newest solve sent to the solver (None before the
    /// first): unchanged while only the pose changes.
    pub fn last_request_id(&self) -> Option<u64> {
        self.last_request_id
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expressions::ARKIT_NAMES;

    #[test]
    fn every_arkit_name_has_a_group_and_every_preset_names_arkit_targets() {
        for name in ARKIT_NAMES {
            assert_ne!(group_of(name), OTHER_GROUP, "{name}");
        }
        assert_eq!(group_of("jawOpen"), "Jaw");
        assert_eq!(group_of("eyeBlinkLeft"), "Eyes");
        assert_eq!(group_of("mouthSmile_L"), "Mouth");
        for preset in PRESETS {
            for (name, w) in preset.weights {
                assert!(ARKIT_NAMES.contains(name), "{}: {name}", preset.name);
                assert!((0.0..=1.0).contains(w));
            }
        }
    }
}
