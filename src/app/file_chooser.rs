//! The in-window file chooser: the fallback when no system file dialog can
//! open (no desktop portal on the session bus and no zenity, so rfd has no
//! backend and would return nothing, as if cancelled). A path field with
//! completion: the folder's entries that start with what is typed, folders
//! and files with the expected extensions, drawn with egui.

use std::path::{Path, PathBuf};

use super::files::DialogPurpose;

/// Entries listed at most (a huge folder stays responsive).
const MAX_COMPLETIONS: usize = 200;

/// One open in-window chooser.
pub struct FileChooser {
    pub purpose: DialogPurpose,
    /// What the user typed (a path, absolute or relative to the working
    /// folder).
    pub path_text: String,
    /// Why the last choice was refused (a missing file, a missing folder).
    pub problem: Option<String>,
    /// The path text the completions were listed for, and the list.
    listed: Option<(String, Vec<Completion>)>,
    focus_pending: bool,
}

/// A folder entry that completes the typed path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Completion {
    pub path: PathBuf,
    pub is_dir: bool,
}

/// The chooser's outcome on this frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ChooserOutcome {
    Chosen(PathBuf),
    Cancelled,
}

impl FileChooser {
    /// Starts in `start_dir` (the working folder if none), with
    /// `suggested_name` typed for a save.
    pub fn new(
        purpose: DialogPurpose,
        start_dir: Option<PathBuf>,
        suggested_name: Option<String>,
    ) -> Self {
        let dir = start_dir
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."));
        let mut path_text = dir.to_string_lossy().into_owned();
        if !path_text.ends_with(std::path::MAIN_SEPARATOR) {
            path_text.push(std::path::MAIN_SEPARATOR);
        }
        if let Some(name) = suggested_name {
            path_text.push_str(&name);
        }
        Self {
            purpose,
            path_text,
            problem: None,
            listed: None,
            focus_pending: true,
        }
    }

    /// The folder entries that complete the typed path: those in its folder
    /// whose names start with its last part, folders first, files only with
    /// the purpose's extensions; hidden entries only when a dot is typed.
    pub fn completions(&mut self) -> &[Completion] {
        let stale = self
            .listed
            .as_ref()
            .is_none_or(|(text, _)| *text != self.path_text);
        if stale {
            let list = completions_of(&self.path_text, self.purpose.extensions());
            self.listed = Some((self.path_text.clone(), list));
        }
        self.listed
            .as_ref()
            .map(|(_, l)| l.as_slice())
            .unwrap_or(&[])
    }

    /// Completes the typed path as far as every completion agrees (Tab).
    pub fn complete(&mut self) {
        let names: Vec<String> = self.completions().iter().map(display_path).collect();
        if let Some(common) = common_prefix(&names)
            && common.len() > self.path_text.len()
        {
            self.path_text = common;
        }
    }

    /// The path to use if the user chooses now, or why not.
    pub fn check(&self) -> Result<PathBuf, String> {
        let text = self.path_text.trim();
        if text.is_empty() {
            return Err("type a path".into());
        }
        let path = PathBuf::from(text);
        if path.is_dir() {
            return Err(format!("{}: is a folder, name a file", path.display()));
        }
        if self.purpose.is_save() {
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            if !dir.is_dir() {
                return Err(format!("{}: no such folder", dir.display()));
            }
        } else if !path.is_file() {
            return Err(format!("{}: no such file", path.display()));
        }
        Ok(path)
    }

    /// Draws the chooser in its own window; the outcome once the user has
    /// chosen or cancelled.
    pub fn chooser_ui(&mut self, ctx: &egui::Context) -> Option<ChooserOutcome> {
        let mut outcome = None;
        let mut open = true;
        egui::Window::new(self.purpose.title())
            .id(egui::Id::unique("in-window file chooser"))
            .collapsible(false)
            .resizable(true)
            .default_width(520.0)
            .open(&mut open)
            .show(ctx, |ui| {
                ui.label("No system file dialog is available here: type a path (Tab completes).");
                let edit_id = egui::Id::unique("in-window file chooser path");
                // Tab completes (taken before the field sees it; the field
                // keeps the focus).
                if ui.memory(|m| m.has_focus(edit_id))
                    && ui.input_mut(|i| i.consume_key(egui::Modifiers::NONE, egui::Key::Tab))
                {
                    self.complete();
                    cursor_to_end(ui.ctx(), edit_id, &self.path_text);
                }
                let response = ui
                    .horizontal(|ui| {
                        let label = ui.label("File path:");
                        ui.add(
                            egui::TextEdit::singleline(&mut self.path_text)
                                .id(edit_id)
                                .desired_width(f32::INFINITY)
                                .lock_focus(true),
                        )
                        .labelled_by(label.id)
                    })
                    .inner;
                if self.focus_pending {
                    response.request_focus();
                    self.focus_pending = false;
                }
                let entered =
                    response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                let extensions = self.purpose.extensions();
                ui.label(format!(
                    "{} ({})",
                    if self.purpose.is_save() {
                        "Save as"
                    } else {
                        "Open"
                    },
                    extensions
                        .iter()
                        .map(|e| format!(".{e}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                ));
                let mut picked = None;
                egui::ScrollArea::vertical()
                    .max_height(220.0)
                    .auto_shrink([false, true])
                    .show(ui, |ui| {
                        for completion in self.completions() {
                            let name = completion
                                .path
                                .file_name()
                                .map(|n| n.to_string_lossy().into_owned())
                                .unwrap_or_default();
                            let label = if completion.is_dir {
                                format!("{name}/")
                            } else {
                                name
                            };
                            if ui.selectable_label(false, label).clicked() {
                                picked = Some(completion.clone());
                            }
                        }
                    });
                if let Some(completion) = picked {
                    self.path_text = display_path(&completion);
                    cursor_to_end(ui.ctx(), edit_id, &self.path_text);
                    self.focus_pending = true;
                }
                if let Some(problem) = &self.problem {
                    ui.colored_label(egui::Color32::from_rgb(255, 110, 100), problem);
                }
                ui.horizontal(|ui| {
                    let verb = if self.purpose.is_save() {
                        "Save"
                    } else {
                        "Open"
                    };
                    if ui.button(verb).clicked() || entered {
                        match self.check() {
                            Ok(path) => outcome = Some(ChooserOutcome::Chosen(path)),
                            Err(problem) => self.problem = Some(problem),
                        }
                    }
                    if ui.button("Cancel").clicked() {
                        outcome = Some(ChooserOutcome::Cancelled);
                    }
                });
            });
        if !open {
            outcome = Some(ChooserOutcome::Cancelled);
        }
        outcome
    }
}

/// Puts the text field's cursor after its last character (after the
/// program changed its text).
fn cursor_to_end(ctx: &egui::Context, id: egui::Id, text: &str) {
    let mut state = egui::TextEdit::load_state(ctx, id).unwrap_or_default();
    let end = egui::text::CCursor::new(text.chars().count());
    state
        .cursor
        .set_char_range(Some(egui::text::CCursorRange::one(end)));
    state.store(ctx, id);
}

/// How a completion is typed: its path, with a separator after a folder.
fn display_path(completion: &Completion) -> String {
    let mut text = completion.path.to_string_lossy().into_owned();
    if completion.is_dir && !text.ends_with(std::path::MAIN_SEPARATOR) {
        text.push(std::path::MAIN_SEPARATOR);
    }
    text
}

/// The longest string every name starts with (None for no names).
fn common_prefix(names: &[String]) -> Option<String> {
    let first = names.first()?;
    let mut end = first.len();
    for name in &names[1..] {
        end = end.min(
            first
                .char_indices()
                .zip(name.chars())
                .find(|((_, a), b)| a != b)
                .map(|((i, _), _)| i)
                .unwrap_or(first.len().min(name.len())),
        );
    }
    Some(first[..end].to_string())
}

/// The folder of `typed` and the start of a name in it.
fn split_typed(typed: &str) -> (PathBuf, String) {
    if typed.is_empty() {
        return (PathBuf::from("."), String::new());
    }
    if typed.ends_with(std::path::MAIN_SEPARATOR) || typed.ends_with('/') {
        return (PathBuf::from(typed), String::new());
    }
    let path = Path::new(typed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    (dir, name)
}

/// The entries of `typed`'s folder that complete it (see
/// [`FileChooser::completions`]); an unreadable folder has none.
pub fn completions_of(typed: &str, extensions: &[&str]) -> Vec<Completion> {
    let (dir, start) = split_typed(typed);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let relative_to_cwd = Path::new(typed).is_relative() && !typed.starts_with('.');
    let mut list: Vec<Completion> = entries
        .filter_map(Result::ok)
        .filter_map(|entry| {
            let name = entry.file_name().to_string_lossy().into_owned();
            if !name.starts_with(&start) || (name.starts_with('.') && !start.starts_with('.')) {
                return None;
            }
            let is_dir = entry.path().is_dir();
            let wanted = is_dir
                || Path::new(&name)
                    .extension()
                    .map(|e| e.to_string_lossy().to_lowercase())
                    .is_some_and(|e| extensions.contains(&e.as_str()));
            if !wanted {
                return None;
            }
            let path = if relative_to_cwd && dir == Path::new(".") {
                PathBuf::from(&name)
            } else {
                dir.join(&name)
            };
            Some(Completion { path, is_dir })
        })
        .collect();
    list.sort_by(|a, b| b.is_dir.cmp(&a.is_dir).then_with(|| a.path.cmp(&b.path)));
    list.truncate(MAX_COMPLETIONS);
    list
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn completions_list_folders_and_wanted_files_and_tab_completes() {
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "face.png",
            "face.txt",
            "fable.jpg",
            ".hidden.png",
            "notes.md",
        ] {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join("faces")).unwrap();
        let typed = format!("{}/fa", dir.path().display());
        let names: Vec<String> = completions_of(&typed, &["png", "jpg"])
            .iter()
            .map(display_path)
            .collect();
        let root = dir.path().display();
        assert_eq!(
            names,
            [
                format!("{root}/faces/"),
                format!("{root}/fable.jpg"),
                format!("{root}/face.png"),
            ]
        );
        let mut chooser = FileChooser::new(DialogPurpose::OpenImage, None, None);
        chooser.path_text = format!("{root}/fac");
        chooser.complete();
        assert_eq!(chooser.path_text, format!("{root}/face"));
        assert!(chooser.check().is_err(), "no file named face");
        chooser.path_text = format!("{root}/face.png");
        assert_eq!(chooser.check().unwrap(), dir.path().join("face.png"));
        let save = FileChooser::new(
            DialogPurpose::ExportGlb,
            Some(dir.path().join("missing")),
            Some("a.glb".into()),
        );
        assert!(save.check().unwrap_err().contains("no such folder"));
    }
}
