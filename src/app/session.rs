//! The editor session as JSON: the image's path, the landmarks and the
//! settings. Also the autosave file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::fitting::FitSettings;
use crate::landmarks::{LANDMARK_COUNT, Landmarks};

/// Session files end with this (so that `.json` landmark files stay apart).
pub const SESSION_SUFFIX: &str = ".session.json";
pub const SESSION_VERSION: u32 = 1;
/// Largest session file read (bytes; a session is a few kilobytes).
pub const MAX_SESSION_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// The editor's settings that a session keeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EditorSettings {
    /// `lambda` of Eq. 14.
    pub lambda: f64,
    /// Maximum iterations of Algorithm 1.
    pub iterations: usize,
    /// The exaggeration factor k (the fitted weights times k).
    pub exaggeration: f64,
    /// The symmetry switch of the landmark editor.
    pub symmetry: bool,
    /// Hold back points the skin cannot follow (`FitSettings::reach_limit`;
    /// sessions from before it have it on).
    #[serde(default = "reach_limit_on")]
    pub reach_limit: bool,
}

fn reach_limit_on() -> bool {
    true
}

impl Default for EditorSettings {
    fn default() -> Self {
        let fit = FitSettings::default();
        Self {
            lambda: fit.lambda,
            iterations: fit.iterations,
            exaggeration: 1.0,
            symmetry: false,
            reach_limit: fit.reach_limit,
        }
    }
}

impl EditorSettings {
    /// The fit settings (defaults apart from lambda, the iterations and
    /// the reach limit).
    pub fn fit_settings(&self) -> FitSettings {
        FitSettings {
            lambda: self.lambda,
            iterations: self.iterations,
            reach_limit: self.reach_limit,
            ..FitSettings::default()
        }
    }

    fn check(&self) -> Result<(), String> {
        if !(self.lambda.is_finite() && self.lambda > 0.0) {
            return Err(format!("lambda must be positive, got {}", self.lambda));
        }
        if !(1..=100).contains(&self.iterations) {
            return Err(format!(
                "iterations must be 1 to 100, got {}",
                self.iterations
            ));
        }
        if !(self.exaggeration.is_finite() && (0.0..=10.0).contains(&self.exaggeration)) {
            return Err(format!(
                "the exaggeration must be 0 to 10, got {}",
                self.exaggeration
            ));
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub version: u32,
    /// The caricature image (absolute, or relative to the session file).
    pub image_path: Option<PathBuf>,
    /// Image pixels (x right, y down).
    pub landmarks: Vec<[f64; 2]>,
    pub settings: EditorSettings,
    /// The Expressions panel's pose: target name (as the panel shows it)
    /// to weight in [0, 1], non-zero weights only. Older sessions have none.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub expression_pose: BTreeMap<String, f32>,
}

/// Most expression weights a session keeps (ICT has 53 targets).
pub const MAX_POSE_ENTRIES: usize = 256;

#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("{path}: cannot read ({source})")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: cannot write ({source})")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "{path}: {size} bytes is too large for a session file (at most {MAX_SESSION_FILE_BYTES})"
    )]
    TooLarge { path: PathBuf, size: u64 },
    #[error("{path}: not a session file ({what})")]
    Invalid { path: PathBuf, what: String },
}

impl Session {
    pub fn new(
        image_path: Option<PathBuf>,
        landmarks: &Landmarks,
        settings: EditorSettings,
    ) -> Self {
        Self {
            version: SESSION_VERSION,
            image_path,
            landmarks: landmarks.points.clone(),
            settings,
            expression_pose: BTreeMap::new(),
        }
    }

    /// The session with the Expressions panel's pose (zero weights left
    /// out).
    pub fn with_pose(mut self, pose: &BTreeMap<String, f32>) -> Self {
        self.expression_pose = pose
            .iter()
            .filter(|(_, w)| **w != 0.0)
            .map(|(n, w)| (n.clone(), *w))
            .collect();
        self
    }

    pub fn landmarks(&self) -> Landmarks {
        Landmarks {
            points: self.landmarks.clone(),
        }
    }

    /// Reads and checks a session; a relative image path is resolved
    /// against the session file's folder. Files over
    /// [`MAX_SESSION_FILE_BYTES`] are refused unread.
    pub fn read(path: &Path) -> Result<Self, SessionError> {
        let bytes = crate::io::landmarks::read_limited(
            path,
            MAX_SESSION_FILE_BYTES,
            |source| SessionError::Read {
                path: path.to_path_buf(),
                source,
            },
            |size| SessionError::TooLarge {
                path: path.to_path_buf(),
                size,
            },
        )?;
        Self::parse_bytes(&bytes, path)
    }

    /// Parses and checks the bytes of a session file; `path` names it in
    /// errors and resolves a relative image path. The entry point of the
    /// session fuzz target.
    pub fn parse_bytes(bytes: &[u8], path: &Path) -> Result<Self, SessionError> {
        if bytes.len() as u64 > MAX_SESSION_FILE_BYTES {
            return Err(SessionError::TooLarge {
                path: path.to_path_buf(),
                size: bytes.len() as u64,
            });
        }
        let invalid = |what: String| SessionError::Invalid {
            path: path.to_path_buf(),
            what,
        };
        let mut session: Session = serde_json::from_slice(bytes).map_err(|e| {
            invalid(if e.is_eof() {
                format!("the file ends early, it was truncated: {e}")
            } else {
                e.to_string()
            })
        })?;
        if session.version != SESSION_VERSION {
            return Err(invalid(format!("version {}", session.version)));
        }
        if session.landmarks.len() != LANDMARK_COUNT {
            return Err(invalid(format!(
                "{} landmarks, expected {LANDMARK_COUNT}",
                session.landmarks.len()
            )));
        }
        if session.landmarks.iter().flatten().any(|v| !v.is_finite()) {
            return Err(invalid("a landmark is not a finite number".into()));
        }
        session.settings.check().map_err(invalid)?;
        if session.expression_pose.len() > MAX_POSE_ENTRIES {
            return Err(invalid(format!(
                "{} expression weights, at most {MAX_POSE_ENTRIES}",
                session.expression_pose.len()
            )));
        }
        if let Some((name, w)) = session
            .expression_pose
            .iter()
            .find(|(_, w)| !(w.is_finite() && (0.0..=1.0).contains(*w)))
        {
            let name: String = name.chars().take(40).collect();
            return Err(invalid(format!(
                "the expression weight of {name:?} must be 0 to 1, got {w}"
            )));
        }
        if let Some(image) = &session.image_path
            && image.is_relative()
            && let Some(dir) = path.parent()
        {
            session.image_path = Some(dir.join(image));
        }
        Ok(session)
    }

    /// Writes atomically: a temporary file in the same folder, synced, then
    /// renamed over `path` (an older file stays whole if writing fails or
    /// the editor is killed meanwhile).
    pub fn write(&self, path: &Path) -> Result<(), SessionError> {
        let text = serde_json::to_string_pretty(self).expect("a session serialises");
        if let Some(dir) = path.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir).map_err(|source| SessionError::Write {
                path: path.to_path_buf(),
                source,
            })?;
        }
        crate::util::write_bytes_atomically(path, text.as_bytes()).map_err(|source| {
            SessionError::Write {
                path: path.to_path_buf(),
                source,
            }
        })
    }
}

/// Whether `path` names a session file.
pub fn is_session_path(path: &Path) -> bool {
    path.file_name()
        .map(|n| n.to_string_lossy().to_lowercase().ends_with(SESSION_SUFFIX))
        .unwrap_or(false)
}

/// The autosave file in `cache_dir` (where `caricature3d edit` autosaves
/// by default).
pub fn autosave_path_in(cache_dir: &Path) -> PathBuf {
    cache_dir.join(format!("editor-autosave{SESSION_SUFFIX}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_session_round_trips_and_bad_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(format!("a{SESSION_SUFFIX}"));
        let landmarks = Landmarks {
            points: (0..68).map(|k| [k as f64, 2.0 * k as f64]).collect(),
        };
        let session = Session::new(
            Some("face.png".into()),
            &landmarks,
            EditorSettings::default(),
        );
        session.write(&path).unwrap();
        let back = Session::read(&path).unwrap();
        assert_eq!(back.landmarks, session.landmarks);
        assert_eq!(back.image_path, Some(dir.path().join("face.png")));
        assert!(is_session_path(&path));

        std::fs::write(&path, "{\"version\": 1}").unwrap();
        assert!(matches!(
            Session::read(&path),
            Err(SessionError::Invalid { .. })
        ));
        let mut short = session.clone();
        short.landmarks.pop();
        short.write(&path).unwrap();
        assert!(Session::read(&path).is_err());
    }

    /// The clean-head switch (the reach limit) is kept by a session and
    /// reaches the fit; a session written before it existed reads as on.
    #[test]
    fn the_clean_head_switch_round_trips_and_older_sessions_have_it_on() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(format!("a{SESSION_SUFFIX}"));
        let landmarks = Landmarks {
            points: (0..68).map(|k| [k as f64, 2.0 * k as f64]).collect(),
        };
        let off = EditorSettings {
            reach_limit: false,
            ..EditorSettings::default()
        };
        assert!(!off.fit_settings().reach_limit);
        Session::new(None, &landmarks, off.clone())
            .write(&path)
            .unwrap();
        assert_eq!(Session::read(&path).unwrap().settings, off);
        let text = std::fs::read_to_string(&path).unwrap();
        let older = text
            .replace("\"reach_limit\": false,", "")
            .replace(",\n    \"reach_limit\": false", "");
        assert!(!older.contains("reach_limit"), "{older}");
        std::fs::write(&path, older).unwrap();
        let back = Session::read(&path).unwrap().settings;
        assert!(back.reach_limit);
        assert!(back.fit_settings().reach_limit);
    }

    #[test]
    fn the_expression_pose_round_trips_and_bad_weights_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(format!("a{SESSION_SUFFIX}"));
        let landmarks = Landmarks {
            points: (0..68).map(|k| [k as f64, 2.0 * k as f64]).collect(),
        };
        let plain = Session::new(None, &landmarks, EditorSettings::default());
        // A session without a pose writes no pose (older editors read it).
        plain.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(!text.contains("expression_pose"), "{text}");
        assert!(Session::read(&path).unwrap().expression_pose.is_empty());

        let pose = BTreeMap::from([
            ("jawOpen".to_string(), 1.0f32),
            ("mouthSmileLeft".to_string(), 0.25),
            ("eyeBlinkLeft".to_string(), 0.0),
        ]);
        let posed = plain.clone().with_pose(&pose);
        posed.write(&path).unwrap();
        let back = Session::read(&path).unwrap();
        assert_eq!(
            back.expression_pose,
            BTreeMap::from([
                ("jawOpen".to_string(), 1.0f32),
                ("mouthSmileLeft".to_string(), 0.25),
            ]),
            "zero weights are left out"
        );

        for (weight, what) in [("1.5", "must be 0 to 1"), ("-0.1", "must be 0 to 1")] {
            let text = serde_json::to_string(&posed)
                .unwrap()
                .replace("\"jawOpen\":1.0", &format!("\"jawOpen\":{weight}"));
            std::fs::write(&path, text).unwrap();
            let e = Session::read(&path).unwrap_err().to_string();
            assert!(e.contains(what) && e.contains("jawOpen"), "{e}");
        }
        let mut crowded = plain.clone();
        crowded.expression_pose = (0..=MAX_POSE_ENTRIES)
            .map(|k| (format!("t{k}"), 0.5))
            .collect();
        crowded.write(&path).unwrap();
        let e = Session::read(&path).unwrap_err().to_string();
        assert!(e.contains("expression weights"), "{e}");
    }
}
