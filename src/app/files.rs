//! File dialogs (rfd, on a short-lived "file-dialog" thread so the UI never
//! freezes) and what a path is by its name. Where rfd has no backend (no
//! desktop portal on the session bus and no zenity: it would return nothing,
//! as if cancelled) the dialogs are the in-window chooser
//! ([`super::file_chooser`]) and the status line says what to install.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver};

use super::file_chooser::{ChooserOutcome, FileChooser};
use super::session::{SESSION_SUFFIX, is_session_path};

/// What a dialog is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogPurpose {
    OpenImage,
    OpenLandmarks,
    SaveLandmarks,
    ExportObj,
    ExportGlb,
    OpenSession,
    SaveSession,
    OpenRecording,
}

impl DialogPurpose {
    pub fn title(self) -> &'static str {
        match self {
            Self::OpenImage => "Open a caricature image",
            Self::OpenLandmarks => "Open landmarks",
            Self::SaveLandmarks => "Save landmarks (.txt, .pts or .json)",
            Self::ExportObj => "Export OBJ",
            Self::ExportGlb => "Export GLB",
            Self::OpenSession => "Open a session",
            Self::SaveSession => "Save the session",
            Self::OpenRecording => "Open a recording (Live Link Face or plain CSV)",
        }
    }

    /// The extensions the dialog lists (without the dot).
    pub fn extensions(self) -> &'static [&'static str] {
        const SESSION: [&str; 1] = ["json"];
        match self {
            Self::OpenImage => &IMAGE_EXTENSIONS,
            Self::OpenLandmarks | Self::SaveLandmarks => &LANDMARK_EXTENSIONS,
            Self::ExportObj => &["obj"],
            Self::ExportGlb => &["glb"],
            Self::OpenSession | Self::SaveSession => &SESSION,
            Self::OpenRecording => &["csv"],
        }
    }

    /// Whether it names a file to write.
    pub fn is_save(self) -> bool {
        matches!(
            self,
            Self::SaveLandmarks | Self::ExportObj | Self::ExportGlb | Self::SaveSession
        )
    }
}

/// Which file dialogs the editor shows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DialogBackend {
    /// rfd's: the desktop portal, or zenity.
    System,
    /// The in-window chooser; `reason` says why and what to install.
    InWindow { reason: String },
}

/// What the status line says when rfd has no backend.
pub const NO_DIALOG_BACKEND: &str = "no system file dialog (neither the desktop portal \
     org.freedesktop.portal.Desktop nor zenity was found): install zenity (e.g. `apt install \
     zenity`) or xdg-desktop-portal-gtk for one; the in-window file chooser is used";

/// Whether rfd can show a dialog here: on Linux and the BSDs it needs the
/// desktop portal on the session bus or zenity on `PATH` (rfd falls back
/// to zenity only; kdialog is not used). Elsewhere the system always has one.
pub fn detect_dialog_backend() -> DialogBackend {
    if cfg!(any(
        target_os = "linux",
        target_os = "freebsd",
        target_os = "dragonfly",
        target_os = "netbsd",
        target_os = "openbsd"
    )) {
        let path = std::env::var_os("PATH");
        dialog_backend_for(path.as_deref(), portal_on_session_bus)
    } else {
        DialogBackend::System
    }
}

/// [`detect_dialog_backend`] for a given `PATH` and portal probe (zenity is
/// looked for first; the probe runs only without it).
pub fn dialog_backend_for(
    path_var: Option<&OsStr>,
    portal: impl FnOnce() -> bool,
) -> DialogBackend {
    if path_var.is_some_and(|p| executable_on_path(p, "zenity")) || portal() {
        DialogBackend::System
    } else {
        DialogBackend::InWindow {
            reason: NO_DIALOG_BACKEND.to_string(),
        }
    }
}

/// Whether `PATH` has an executable file named `tool`.
pub fn executable_on_path(path_var: &OsStr, tool: &str) -> bool {
    std::env::split_paths(path_var).any(|dir| {
        let candidate = dir.join(tool);
        std::fs::metadata(&candidate).is_ok_and(|m| {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                m.is_file() && m.permissions().mode() & 0o111 != 0
            }
            #[cfg(not(unix))]
            {
                m.is_file()
            }
        })
    })
}

/// Whether the session bus has (or can start) the desktop portal: asked
/// with `dbus-send` (no session bus, or no `dbus-send`: no portal).
fn portal_on_session_bus() -> bool {
    let bus = std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some_and(|a| !a.is_empty())
        || std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).join("bus").exists());
    if !bus {
        return false;
    }
    let ask = |method: &str, arg: Option<&str>| -> Option<String> {
        let mut command = std::process::Command::new("dbus-send");
        command.args([
            "--session",
            "--print-reply",
            "--reply-timeout=1000",
            "--dest=org.freedesktop.DBus",
            "/org/freedesktop/DBus",
            method,
        ]);
        if let Some(arg) = arg {
            command.arg(arg);
        }
        let output = command
            .stdin(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .output()
            .ok()?;
        output
            .status
            .success()
            .then(|| String::from_utf8_lossy(&output.stdout).into_owned())
    };
    let portal = "org.freedesktop.portal.Desktop";
    ask(
        "org.freedesktop.DBus.NameHasOwner",
        Some(&format!("string:{portal}")),
    )
    .is_some_and(|reply| reply.contains("boolean true"))
        || ask("org.freedesktop.DBus.ListActivatableNames", None)
            .is_some_and(|reply| reply.contains(portal))
}

/// The kinds of file the editor opens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Image,
    Landmarks,
    Session,
    /// A face-capture recording (Live Link Face or plain CSV).
    Recording,
}

pub const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "webp", "bmp", "gif"];
pub const LANDMARK_EXTENSIONS: [&str; 3] = ["txt", "pts", "json"];

/// A file's kind by its name (`*.session.json` is a session, other `.json`
/// landmarks).
pub fn file_kind(path: &Path) -> Option<FileKind> {
    if is_session_path(path) {
        return Some(FileKind::Session);
    }
    let ext = path.extension()?.to_string_lossy().to_lowercase();
    if IMAGE_EXTENSIONS.contains(&ext.as_str()) {
        Some(FileKind::Image)
    } else if LANDMARK_EXTENSIONS.contains(&ext.as_str()) {
        Some(FileKind::Landmarks)
    } else if ext == "csv" {
        Some(FileKind::Recording)
    } else {
        None
    }
}

/// At most one dialog open at a time: rfd's on a thread, or the in-window
/// chooser.
#[derive(Default)]
pub struct FileDialogs {
    pending: Option<(DialogPurpose, Receiver<Option<PathBuf>>)>,
    /// The in-window chooser, while open.
    chooser: Option<FileChooser>,
    /// The in-window chooser's outcome, until polled.
    chosen: Option<(DialogPurpose, Option<PathBuf>)>,
    /// Found on the first dialog (None: not yet looked for).
    backend: Option<DialogBackend>,
    /// Why the in-window chooser is used, until the UI has shown it.
    notice: Option<String>,
}

impl FileDialogs {
    /// Sets the dialogs to use instead of looking for a backend.
    pub fn set_backend(&mut self, backend: DialogBackend) {
        self.backend = Some(backend);
    }

    /// The dialogs in use (looked for on the first call).
    pub fn backend(&mut self) -> &DialogBackend {
        self.backend.get_or_insert_with(detect_dialog_backend)
    }

    /// Why the in-window chooser opened instead of a system dialog (once).
    pub fn take_notice(&mut self) -> Option<String> {
        self.notice.take()
    }

    /// Draws the in-window chooser if it is open.
    pub fn dialogs_ui(&mut self, ctx: &egui::Context) {
        let Some(chooser) = &mut self.chooser else {
            return;
        };
        if let Some(outcome) = chooser.chooser_ui(ctx) {
            let purpose = chooser.purpose;
            self.chooser = None;
            self.chosen = Some((
                purpose,
                match outcome {
                    ChooserOutcome::Chosen(path) => Some(path),
                    ChooserOutcome::Cancelled => None,
                },
            ));
        }
    }

    /// Opens a dialog; `repaint` wakes the UI when it closes. Returns false
    /// if one is already open.
    pub fn open(
        &mut self,
        purpose: DialogPurpose,
        start_dir: Option<PathBuf>,
        suggested_name: Option<String>,
        repaint: impl Fn() + Send + 'static,
    ) -> bool {
        if self.pending.is_some() || self.chooser.is_some() {
            return false;
        }
        if let DialogBackend::InWindow { reason } = self.backend().clone() {
            self.notice = Some(reason);
            self.chooser = Some(FileChooser::new(purpose, start_dir, suggested_name));
            return true;
        }
        let (sender, receiver) = mpsc::sync_channel(1);
        let spawned = std::thread::Builder::new()
            .name("file-dialog".into())
            .spawn(move || {
                let mut dialog = rfd::FileDialog::new();
                if let Some(dir) = start_dir {
                    dialog = dialog.set_directory(dir);
                }
                if let Some(name) = suggested_name {
                    dialog = dialog.set_file_name(name);
                }
                let session_ext = SESSION_SUFFIX.trim_start_matches('.');
                let dialog = dialog.set_title(purpose.title());
                let picked = match purpose {
                    DialogPurpose::OpenImage => {
                        dialog.add_filter("images", &IMAGE_EXTENSIONS).pick_file()
                    }
                    DialogPurpose::OpenLandmarks => dialog
                        .add_filter("landmarks", &LANDMARK_EXTENSIONS)
                        .pick_file(),
                    DialogPurpose::SaveLandmarks => dialog
                        .add_filter("landmarks", &LANDMARK_EXTENSIONS)
                        .save_file(),
                    DialogPurpose::ExportObj => {
                        dialog.add_filter("Wavefront OBJ", &["obj"]).save_file()
                    }
                    DialogPurpose::ExportGlb => {
                        dialog.add_filter("glTF binary", &["glb"]).save_file()
                    }
                    DialogPurpose::OpenSession => dialog
                        .add_filter("session", &[session_ext, "json"])
                        .pick_file(),
                    DialogPurpose::SaveSession => dialog
                        .add_filter("session", &[session_ext, "json"])
                        .save_file(),
                    DialogPurpose::OpenRecording => {
                        dialog.add_filter("recording", &["csv"]).pick_file()
                    }
                };
                let _ = sender.send(picked);
                repaint();
            });
        if spawned.is_err() {
            return false;
        }
        self.pending = Some((purpose, receiver));
        true
    }

    /// A closed dialog's purpose and choice (None: cancelled).
    pub fn poll(&mut self) -> Option<(DialogPurpose, Option<PathBuf>)> {
        if let Some(chosen) = self.chosen.take() {
            return Some(chosen);
        }
        let (purpose, receiver) = self.pending.as_ref()?;
        let purpose = *purpose;
        match receiver.try_recv() {
            Ok(picked) => {
                self.pending = None;
                Some((purpose, picked))
            }
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => {
                self.pending = None;
                Some((purpose, None))
            }
        }
    }
}

/// `path` with `extension` if it has none (dialogs may return bare names).
pub fn with_default_extension(path: PathBuf, extension: &str) -> PathBuf {
    if path.extension().is_some() {
        path
    } else {
        path.with_extension(extension)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_by_name() {
        assert_eq!(file_kind(Path::new("a/b.PNG")), Some(FileKind::Image));
        assert_eq!(file_kind(Path::new("b.pts")), Some(FileKind::Landmarks));
        assert_eq!(file_kind(Path::new("b.json")), Some(FileKind::Landmarks));
        assert_eq!(
            file_kind(Path::new("b.session.json")),
            Some(FileKind::Session)
        );
        assert_eq!(file_kind(Path::new("b.obj")), None);
        assert_eq!(file_kind(Path::new("take.CSV")), Some(FileKind::Recording));
        assert_eq!(
            with_default_extension("x".into(), "glb"),
            PathBuf::from("x.glb")
        );
    }

    #[test]
    fn without_portal_or_zenity_the_in_window_chooser_says_what_to_install() {
        let empty = tempfile::tempdir().unwrap();
        let backend = dialog_backend_for(Some(empty.path().as_os_str()), || false);
        let DialogBackend::InWindow { reason } = backend else {
            panic!("{backend:?}");
        };
        assert!(reason.contains("install zenity"), "{reason}");
        assert_eq!(dialog_backend_for(None, || true), DialogBackend::System);

        // zenity on PATH (executable): rfd's fallback works, the portal is
        // not asked.
        let zenity = empty.path().join("zenity");
        std::fs::write(&zenity, "#!/bin/sh\n").unwrap();
        let not_executable = dialog_backend_for(Some(empty.path().as_os_str()), || false);
        assert!(matches!(not_executable, DialogBackend::InWindow { .. }));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&zenity, std::fs::Permissions::from_mode(0o755)).unwrap();
            let path =
                std::env::join_paths(["/nonexistent".into(), empty.path().to_path_buf()]).unwrap();
            assert_eq!(
                dialog_backend_for(Some(&path), || panic!("the portal was asked")),
                DialogBackend::System
            );
        }
    }
}
