//! The editor's files on disk, crash-safe: sessions and autosaves are
//! written to a temporary file in the same folder, synced, and renamed over
//! the old one ([`crate::util::write_atomically`]), so a kill at any moment
//! leaves either the old file or the new one, whole. Each autosave first
//! keeps the current one (if it reads back as a session) as
//! `<autosave>.prev` through a hard link renamed over it, the current one
//! staying in place until the new one replaces it, so a damaged autosave
//! still leaves the one before and no moment is without an autosave. On
//! start the editor removes temporaries a killed editor left behind and
//! offers the newest autosave that reads back whole.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use super::session::{Session, SessionError};

/// The autosave before the last one, beside it.
pub fn previous_autosave_path(autosave: &Path) -> PathBuf {
    let mut name = autosave
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".prev");
    autosave.with_file_name(name)
}

/// Writes `session` as the autosave at `path`, keeping the current one (if
/// whole) as [`previous_autosave_path`]. `path` never goes missing on the
/// way, whenever the editor is killed: the current file is first kept as
/// the previous one ([`keep_as_previous`]), then the new one, written and
/// synced beside it, is renamed over it.
pub fn write_autosave(path: &Path, session: &Session) -> Result<(), SessionError> {
    if Session::read(path).is_ok() {
        let previous = previous_autosave_path(path);
        keep_as_previous(path, &previous).map_err(|source| SessionError::Write {
            path: previous.clone(),
            source,
        })?;
    }
    session.write(path)
}

/// Makes `previous` a copy of `path` while `path` stays where it is: a hard
/// link to it (or, where the file system refuses links, a synced copy) is
/// made under a temporary name and renamed over `previous`.
pub fn keep_as_previous(path: &Path, previous: &Path) -> std::io::Result<()> {
    let tmp = crate::util::temporary_sibling(previous)?;
    let _ = std::fs::remove_file(&tmp);
    let result = (|| {
        if std::fs::hard_link(path, &tmp).is_err() {
            std::fs::copy(path, &tmp)?;
            std::fs::File::open(&tmp)?.sync_all()?;
        }
        std::fs::rename(&tmp, previous)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Removes the temporary files ([`crate::util::temporary_sibling`]) that an
/// editor killed while writing `path` left beside it; those of a process
/// still running are kept. Returns the files removed.
pub fn remove_stale_temporaries(path: &Path) -> Vec<PathBuf> {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else {
        return Vec::new();
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let prefix = format!(".{}.tmp", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for entry in entries.filter_map(Result::ok) {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = file_name.strip_prefix(&prefix) else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() || process_is_running(pid) {
            continue;
        }
        if std::fs::remove_file(entry.path()).is_ok() {
            removed.push(entry.path());
        }
    }
    removed
}

fn process_is_running(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        // Unknown: keep the file.
        true
    }
}

/// An autosave the editor can restore.
#[derive(Clone, Debug)]
pub struct AutosaveOffer {
    pub path: PathBuf,
    pub session: Session,
    /// When it was written.
    pub modified: Option<SystemTime>,
    /// The newer autosave was damaged (why), so this is the previous one.
    pub newer_damaged: Option<String>,
}

impl AutosaveOffer {
    /// "the autosave of 12 minutes ago" and the like, for the status line.
    pub fn describe(&self) -> String {
        let which = if self.newer_damaged.is_some() {
            "the previous autosave"
        } else {
            "an autosaved session"
        };
        match self
            .modified
            .and_then(|m| SystemTime::now().duration_since(m).ok())
        {
            Some(age) => format!("{which} from {} ago", describe_age(age)),
            None => which.to_string(),
        }
    }
}

fn describe_age(age: Duration) -> String {
    let s = age.as_secs();
    if s < 120 {
        format!("{s} s")
    } else if s < 2 * 3600 {
        format!("{} min", s / 60)
    } else if s < 2 * 86400 {
        format!("{} h", s / 3600)
    } else {
        format!("{} days", s / 86400)
    }
}

/// The newest autosave at `path` that reads back whole: the autosave
/// itself, else the previous one. The second value says why the autosave
/// itself could not be used, when it exists and is damaged (one line).
pub fn last_good_autosave(path: &Path) -> (Option<AutosaveOffer>, Option<String>) {
    let offer = |path: &Path, session: Session, newer_damaged: Option<String>| AutosaveOffer {
        path: path.to_path_buf(),
        session,
        modified: std::fs::metadata(path).and_then(|m| m.modified()).ok(),
        newer_damaged,
    };
    let damaged = match Session::read(path) {
        Ok(session) => return (Some(offer(path, session, None)), None),
        Err(SessionError::Read { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            None
        }
        Err(e) => Some(e.to_string()),
    };
    let previous = previous_autosave_path(path);
    match Session::read(&previous) {
        Ok(session) => (Some(offer(&previous, session, damaged.clone())), damaged),
        Err(_) => (None, damaged),
    }
}

/// Test knob: `CARICATURE3D_TEST_EDIT_EVERY_MS=N` makes the editor move
/// the left mouth corner (landmark 48) by 0.05 px every N
/// milliseconds, as an edit, so that a test can watch autosaves of a real
/// editor window it then kills.
#[doc(hidden)]
pub const TEST_EDIT_ENV: &str = "CARICATURE3D_TEST_EDIT_EVERY_MS";

#[doc(hidden)]
pub struct TestEdits {
    pub every: Duration,
    last: Instant,
    count: u64,
}

impl TestEdits {
    pub fn from_env() -> Option<Self> {
        let ms: u64 = std::env::var(TEST_EDIT_ENV).ok()?.parse().ok()?;
        Some(Self {
            every: Duration::from_millis(ms.max(1)),
            last: Instant::now(),
            count: 0,
        })
    }

    /// The move to make now, if one is due: right by 0.05 px for the first
    /// 400 moves, then back and forth (20 px from the start at most).
    pub fn due(&mut self) -> Option<[f64; 2]> {
        if self.last.elapsed() < self.every {
            return None;
        }
        self.last = Instant::now();
        self.count += 1;
        let dx = if self.count <= 400 || self.count % 2 == 1 {
            0.05
        } else {
            -0.05
        };
        Some([dx, 0.0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::session::EditorSettings;
    use crate::landmarks::Landmarks;

    fn session(x: f64) -> Session {
        let landmarks = Landmarks {
            points: (0..68).map(|k| [x + k as f64, 10.0]).collect(),
        };
        Session::new(None, &landmarks, EditorSettings::default())
    }

    #[test]
    fn keeping_the_previous_autosave_leaves_the_current_one_in_place() {
        // A kill right after this step (before the new autosave is renamed
        // in) still finds the current autosave where it was.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.session.json");
        let previous = previous_autosave_path(&path);
        std::fs::write(&path, b"current").unwrap();
        std::fs::write(&previous, b"older").unwrap();
        keep_as_previous(&path, &previous).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"current");
        assert_eq!(std::fs::read(&previous).unwrap(), b"current");
        // Replacing the current one afterwards leaves the kept one as it was.
        crate::util::write_bytes_atomically(&path, b"newer").unwrap();
        assert_eq!(std::fs::read(&previous).unwrap(), b"current");
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert_eq!(names.len(), 2, "no temporary is left: {names:?}");
    }

    #[test]
    fn autosaves_keep_the_previous_one_and_a_damaged_one_falls_back_to_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.session.json");
        write_autosave(&path, &session(1.0)).unwrap();
        assert!(!previous_autosave_path(&path).exists());
        write_autosave(&path, &session(2.0)).unwrap();
        let (offer, damaged) = last_good_autosave(&path);
        assert_eq!(offer.unwrap().session, session(2.0));
        assert!(damaged.is_none());
        assert_eq!(
            Session::read(&previous_autosave_path(&path)).unwrap(),
            session(1.0)
        );

        // Truncated on disk: a one-line reason and the previous autosave.
        let text = std::fs::read(&path).unwrap();
        std::fs::write(&path, &text[..text.len() / 2]).unwrap();
        let (offer, damaged) = last_good_autosave(&path);
        let damaged = damaged.unwrap();
        assert!(damaged.contains("truncated"), "{damaged}");
        assert!(!damaged.contains('\n'));
        let offer = offer.unwrap();
        assert_eq!(offer.session, session(1.0));
        assert!(offer.describe().starts_with("the previous autosave"));
        // The damaged one does not replace the good previous one.
        write_autosave(&path, &session(3.0)).unwrap();
        assert_eq!(
            Session::read(&previous_autosave_path(&path)).unwrap(),
            session(1.0)
        );
        assert_eq!(Session::read(&path).unwrap(), session(3.0));
        // No temporaries are left beside them.
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }

    #[test]
    fn stale_temporaries_of_dead_editors_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.session.json");
        // No process has this id (above Linux's pid_max).
        let stale = dir.path().join(".a.session.json.tmp4294967295");
        let own = crate::util::temporary_sibling(&path).unwrap();
        let other = dir.path().join(".b.session.json.tmp4294967295");
        for p in [&stale, &own, &other] {
            std::fs::write(p, b"{").unwrap();
        }
        assert_eq!(remove_stale_temporaries(&path), vec![stale.clone()]);
        assert!(!stale.exists() && own.exists() && other.exists());
    }
}
