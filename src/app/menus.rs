//! The menu bar, the toolbar, the status line, the keyboard shortcuts and
//! the unsaved-changes prompt: each draws from an [`EditorView`] and
//! returns what the user asked ([`EditorCommand`]s, done by
//! [`super::EditorApp::apply`]), so that an action reached from two places
//! (Undo in the menu, the toolbar and Ctrl+Z) is written once.

use std::path::PathBuf;

use egui::{Color32, Key, KeyboardShortcut, Modifiers, RichText};

use super::EditorView;
use super::commands::EditorCommand;
use super::files::DialogPurpose;
use super::unsaved::UnsavedAnswer;
use crate::landmarks::landmark_name;

/// Undo (Ctrl+Z), redo (Ctrl+Shift+Z, Ctrl+Y), Escape (clears the
/// selection) and files dropped on the window.
pub fn shortcut_commands(ctx: &egui::Context) -> Vec<EditorCommand> {
    let mut commands = Vec::new();
    let redo = ctx.input_mut(|i| {
        i.consume_shortcut(&KeyboardShortcut::new(
            Modifiers::COMMAND | Modifiers::SHIFT,
            Key::Z,
        )) || i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Y))
    });
    let undo =
        ctx.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Z)));
    if redo {
        commands.push(EditorCommand::Redo);
    } else if undo {
        commands.push(EditorCommand::Undo);
    }
    if ctx.input(|i| i.key_pressed(Key::Escape)) {
        commands.push(EditorCommand::ClearSelection);
    }
    let dropped: Vec<PathBuf> = ctx.input(|i| {
        i.raw
            .dropped_files
            .iter()
            .map(|f| f.path().to_path_buf())
            .collect()
    });
    commands.extend(dropped.into_iter().map(EditorCommand::OpenPath));
    commands
}

/// A menu entry: its label, its shortcut's text (or ""), whether it is
/// enabled and what it asks for; None: a separator.
type MenuEntry = Option<(&'static str, &'static str, bool, EditorCommand)>;

/// Draws `entries`; the commands of those clicked.
fn entries_ui(ui: &mut egui::Ui, entries: Vec<MenuEntry>, commands: &mut Vec<EditorCommand>) {
    for entry in entries {
        let Some((label, shortcut, enabled, command)) = entry else {
            ui.separator();
            continue;
        };
        let mut button = egui::Button::new(label);
        if !shortcut.is_empty() {
            button = button.shortcut_text(shortcut);
        }
        if ui.add_enabled(enabled, button).clicked() {
            commands.push(command);
        }
    }
}

/// Adds a button; `command` if it was clicked.
fn button_ui(
    ui: &mut egui::Ui,
    enabled: bool,
    label: &str,
    command: EditorCommand,
    commands: &mut Vec<EditorCommand>,
) {
    if ui.add_enabled(enabled, egui::Button::new(label)).clicked() {
        commands.push(command);
    }
}

/// The File and Edit menus.
pub fn menu_ui(ui: &mut egui::Ui, view: &EditorView<'_>) -> Vec<EditorCommand> {
    let mut commands = Vec::new();
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            entries_ui(ui, file_entries(view), &mut commands)
        });
        ui.menu_button("Edit", |ui| {
            entries_ui(ui, edit_entries(view), &mut commands)
        });
    });
    commands
}

/// The File menu (made while it is open: it looks for the autosave file).
fn file_entries(view: &EditorView<'_>) -> Vec<MenuEntry> {
    use DialogPurpose as D;
    let fitted = view.last_mesh().is_some();
    let has_image = view.image_size().is_some();
    // Save writes to the session's file; without one it asks for a file.
    let save = if view.session_path().is_some() {
        "Save session"
    } else {
        "Save session…"
    };
    let open = EditorCommand::OpenDialog;
    let mut entries = vec![
        Some(("Open image…", "", true, open(D::OpenImage))),
        Some(("Open landmarks…", "", has_image, open(D::OpenLandmarks))),
        Some(("Save landmarks…", "", has_image, open(D::SaveLandmarks))),
        None,
        Some(("Export OBJ…", "", fitted, open(D::ExportObj))),
        Some(("Export GLB…", "", fitted, open(D::ExportGlb))),
        None,
        Some(("Open session…", "", true, open(D::OpenSession))),
        Some((save, "", has_image, EditorCommand::SaveSession)),
        Some(("Save session as…", "", has_image, open(D::SaveSession))),
        None,
        Some(("Open recording…", "", true, open(D::OpenRecording))),
    ];
    if view.has_autosave_file() {
        let restore = "Restore the autosaved session";
        entries.push(Some((restore, "", true, EditorCommand::RestoreAutosave)));
    }
    entries
}

fn edit_entries(view: &EditorView<'_>) -> Vec<MenuEntry> {
    let (can_undo, can_redo) = view
        .landmark_editor()
        .map(|e| (e.can_undo(), e.can_redo()))
        .unwrap_or_default();
    vec![
        Some(("Undo", "Ctrl+Z", can_undo, EditorCommand::Undo)),
        Some((
            "Redo",
            "Ctrl+Shift+Z / Ctrl+Y",
            can_redo,
            EditorCommand::Redo,
        )),
        Some(("Reset landmarks", "", true, EditorCommand::ResetLandmarks)),
    ]
}

/// Undo, redo, symmetry, reset, detection, the face box and the fit's
/// settings.
pub fn toolbar_ui(ui: &mut egui::Ui, view: &EditorView<'_>) -> Vec<EditorCommand> {
    let mut commands = Vec::new();
    let editor = view.landmark_editor();
    let (can_undo, can_redo) = editor
        .map(|e| (e.can_undo(), e.can_redo()))
        .unwrap_or_default();
    let settings = view.settings();
    ui.horizontal_wrapped(|ui| {
        let c = &mut commands;
        button_ui(ui, can_undo, "Undo", EditorCommand::Undo, c);
        button_ui(ui, can_redo, "Redo", EditorCommand::Redo, c);
        if editor.is_some() {
            let mut symmetry = settings.symmetry;
            if ui.checkbox(&mut symmetry, "Symmetry").changed() {
                c.push(EditorCommand::SetSymmetry(symmetry));
            }
            button_ui(
                ui,
                true,
                "Reset landmarks",
                EditorCommand::ResetLandmarks,
                c,
            );
        }
        let detecting = view.is_detecting();
        let can_detect = view.image_size().is_some() && !detecting;
        let detect = if detecting {
            "Detecting…"
        } else {
            "Detect landmarks"
        };
        button_ui(ui, can_detect, detect, EditorCommand::DetectLandmarks, c);
        let mut face_box_mode = view.image_panel().face_box_mode;
        if ui
            .toggle_value(&mut face_box_mode, "Drag a face box")
            .changed()
        {
            c.push(EditorCommand::SetFaceBoxMode(face_box_mode));
        }
        button_ui(ui, true, "Fit image", EditorCommand::FitImage, c);
        // The fit's settings on a row of their own, each slider with its
        // label on a new row when it would not fit (a slider and its label
        // are one widget that the wrapping layout cannot break).
        ui.end_row();
        ui.label("Fit:");
        let mut lambda = settings.lambda;
        let slider = egui::Slider::new(&mut lambda, 1e-4..=1.0).logarithmic(true);
        if wrapped_slider_ui(ui, slider, "lambda").changed() {
            c.push(EditorCommand::SetLambda(lambda));
        }
        let mut iterations = settings.iterations;
        let slider = egui::Slider::new(&mut iterations, 1..=10);
        if wrapped_slider_ui(ui, slider, "iterations").changed() {
            c.push(EditorCommand::SetIterations(iterations));
        }
        let mut exaggeration = settings.exaggeration;
        let slider = egui::Slider::new(&mut exaggeration, 0.0..=3.0);
        if wrapped_slider_ui(ui, slider, "exaggeration k").changed() {
            c.push(EditorCommand::SetExaggeration(exaggeration));
        }
        let mut reach_limit = settings.reach_limit;
        if ui
            .checkbox(&mut reach_limit, "Clean head")
            .on_hover_text(
                "Hold back a point dragged farther than the skin can follow, so the \
                 head never crosses itself (orange: where the head stops). Off: every \
                 point is met, as the paper's fit meets it (caricature3d fit \
                 --no-reach-limit).",
            )
            .changed()
        {
            c.push(EditorCommand::SetReachLimit(reach_limit));
        }
    });
    commands
}

/// The solver's state and figures, the hovered point, the selection, the
/// unsaved state, the notice; the autosave offered; the errors.
pub fn status_ui(ui: &mut egui::Ui, view: &EditorView<'_>) -> Vec<EditorCommand> {
    let mut commands = Vec::new();
    ui.horizontal_wrapped(|ui| {
        let state = if let Some(what) = view.loading() {
            format!("loading: {what}")
        } else if view.is_solving() {
            "solving…".to_string()
        } else {
            "idle".to_string()
        };
        ui.label(state);
        ui.separator();
        if view.last_mesh().is_some() {
            let status = view.status();
            ui.label(format!("last solve {:.0} ms", status.solve_ms));
            if let Some(rms) = status.rms_px {
                ui.separator();
                ui.label(format!(
                    "landmark RMS {:.2} px (inner {:.2}, jaw {:.2})",
                    rms.all, rms.inner, rms.jaw
                ));
            }
            if let Some(reach) = view.last_mesh().and_then(|m| m.fit.reach_limit.as_ref())
                && !reach.held.is_empty()
            {
                ui.separator();
                let points: Vec<String> = reach.held.iter().map(|k| k.to_string()).collect();
                ui.label(format!(
                    "points {} held back to keep the head clean (orange)",
                    points.join(", ")
                ))
                .on_hover_text(
                    "Where a point is dragged farther than the skin can follow, the fit \
                     stops it short (orange line: from the point to where the head reaches).",
                );
            }
        }
        if let (Some(k), Some(editor)) = (view.image_panel().hovered, view.landmark_editor()) {
            ui.separator();
            let p = editor.point(k);
            ui.label(format!(
                "point {k}: {} ({:.1}, {:.1})",
                landmark_name(k),
                p[0],
                p[1]
            ));
        }
        if let Some(editor) = view.landmark_editor()
            && !editor.selection.is_empty()
        {
            ui.separator();
            ui.label(format!("{} selected", editor.selection.len()));
        }
        if view.has_unsaved_changes() {
            ui.separator();
            ui.label("unsaved changes");
        }
        if let Some(notice) = view.notice() {
            ui.separator();
            ui.label(notice);
        }
    });
    if let Some(offer) = view.autosave_offer() {
        ui.horizontal(|ui| {
            ui.label(format!("{} is there", offer.describe()));
            if ui.small_button("Restore").clicked() {
                commands.push(EditorCommand::RestoreAutosave);
            }
            if ui.small_button("Ignore").clicked() {
                commands.push(EditorCommand::IgnoreAutosave);
            }
        });
    }
    for (i, e) in view.errors().iter().enumerate() {
        ui.horizontal(|ui| {
            ui.label(RichText::new(format!("Error: {e}")).color(Color32::from_rgb(255, 110, 100)));
            if ui.small_button("Dismiss").clicked() {
                commands.push(EditorCommand::DismissError(i));
            }
        });
    }
    commands
}

/// "Unsaved changes" while an action waits on it; the answer, if given.
pub fn unsaved_prompt_ui(ctx: &egui::Context, view: &EditorView<'_>) -> Option<UnsavedAnswer> {
    if !view.is_asking_about_unsaved_changes() {
        return None;
    }
    let mut answer = None;
    egui::Modal::new(egui::Id::unique("unsaved changes")).show(ctx, |ui| {
        ui.heading("Unsaved changes");
        ui.label("The landmarks have changed since they were last saved.");
        ui.horizontal(|ui| {
            // Saved to the session's file; without one a dialog asks.
            let save = if view.session_path().is_some() {
                "Save session"
            } else {
                "Save session…"
            };
            for (label, choice) in [
                (save, UnsavedAnswer::Save),
                ("Discard changes", UnsavedAnswer::Discard),
                ("Cancel", UnsavedAnswer::Cancel),
            ] {
                if ui.button(label).clicked() {
                    answer = Some(choice);
                }
            }
        });
    });
    answer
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
