//! Face-capture recordings: blendshape weights and head / eye angles over
//! time, read from a Live Link Face CSV or a plain CSV.
//!
//! - **Live Link Face** (Epic's iPhone app): columns `Timecode`
//!   (`HH:MM:SS:FF.fff`: hours, minutes, seconds, the frame `FF` at the
//!   take's frame rate and its fraction `.fff`, a sub-frame; the frame rate
//!   is not in the file, `fps` gives it, 30 as the app records by default),
//!   `BlendShapeCount` (ignored), the 52 ARKit names capitalised
//!   (`EyeBlinkLeft`, `JawOpen`, ...), `HeadYaw`, `HeadPitch`, `HeadRoll`
//!   and `LeftEyeYaw` ... `RightEyeRoll` (radians).
//! - **Plain CSV**: a `time` column in seconds and ARKit names in any case
//!   (`eyeBlinkLeft`), optionally the same angle columns.
//!
//! Column names match case-insensitively. Unknown columns are ignored with
//! a warning each ([`Recording::warnings`]); a file with no known column,
//! a field that is not a finite number, a time going backwards, or an
//! empty file is one error ([`RecordingError`]), nothing partial.
//!
//! Angles are kept as the file gives them; `expressions::animation` says how
//! they become glTF rotations (the axis conventions).

mod parse;
pub use parse::*;

use std::path::PathBuf;

use super::ARKIT_NAMES;

/// Files larger than this (16 MiB: about a quarter of an hour of Live Link
/// Face at 30 fps, ~600 bytes a row) are refused before reading.
pub const MAX_RECORDING_BYTES: u64 = 16 * 1024 * 1024;

/// A recording: per frame, a time, the blendshape weights and optionally
/// the head's and eyes' angles.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// ARKit target names of the weight columns kept, in file order (canonical ARKit spelling, e.g. "eyeBlinkLeft").
    pub target_names: Vec<String>,
    /// Frame times in seconds, first frame at 0, non-decreasing; one per row.
    pub times_s: Vec<f32>,
    /// Row-major weights, times_s.len() x target_names.len().
    pub weights: Vec<f32>,
    /// Head yaw, pitch, roll in radians per frame, when the file has them.
    pub head_ypr_rad: Option<Vec<[f32; 3]>>,
    /// Left / right eye yaw, pitch, roll in radians per frame, when present.
    pub eye_left_ypr_rad: Option<Vec<[f32; 3]>>,
    pub eye_right_ypr_rad: Option<Vec<[f32; 3]>>,
    /// One line per ignored unknown column.
    pub warnings: Vec<String>,
}

/// What is wrong with a recording's text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingProblem {
    #[error("the recording is empty")]
    Empty,
    #[error("the recording has a header but no frames")]
    NoFrames,
    #[error(
        "no known column (found only {found}); expected `Timecode` (Live Link Face) or `time` (seconds) and ARKit blendshape names such as EyeBlinkLeft or jawOpen"
    )]
    OnlyUnknownColumns { found: String },
    #[error(
        "no time column: expected `Timecode` (Live Link Face, HH:MM:SS:FF.fff) or `time` (seconds)"
    )]
    NoTime,
    #[error("column {column:?} appears twice")]
    DuplicateColumn { column: String },
    #[error("column {column}: {text:?} is not a number")]
    NotANumber { column: String, text: String },
    #[error("{text:?} is not a timecode HH:MM:SS:FF.fff")]
    BadTimecode { text: String },
    #[error("timecode {text:?}: frame {frame} is not below the frame rate {fps} (set --fps)")]
    FrameOutOfRange { text: String, frame: u32, fps: f32 },
    #[error("time goes backwards ({time_s} s after {previous_s} s)")]
    TimeBackwards { time_s: f64, previous_s: f64 },
    #[error("{found} fields, the header has {expected}")]
    RowLength { expected: usize, found: usize },
    #[error("not UTF-8 text")]
    NotText,
}

/// Errors of reading a recording; each displays as one line.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{path}: cannot read ({source})")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "{path}: the recording is {bytes} bytes, larger than the {} MiB a recording may be",
        MAX_RECORDING_BYTES / (1024 * 1024)
    )]
    TooLarge { path: PathBuf, bytes: u64 },
    #[error("the frame rate {0} is not a positive number")]
    BadFps(f32),
    /// `path` when read from a file, `line` (1-based) when one line is at fault.
    #[error("{}{problem}", location(.path, .line))]
    Invalid {
        path: Option<PathBuf>,
        line: Option<usize>,
        problem: RecordingProblem,
    },
}

impl RecordingError {
    /// The problem with the text, for [`RecordingError::Invalid`].
    pub fn problem(&self) -> Option<&RecordingProblem> {
        match self {
            Self::Invalid { problem, .. } => Some(problem),
            _ => None,
        }
    }
}

fn location(path: &Option<PathBuf>, line: &Option<usize>) -> String {
    match (path, line) {
        (Some(p), Some(l)) => format!("{}:{l}: ", p.display()),
        (Some(p), None) => format!("{}: ", p.display()),
        (None, Some(l)) => format!("line {l}: "),
        (None, None) => String::new(),
    }
}

fn invalid(line: Option<usize>, problem: RecordingProblem) -> RecordingError {
    RecordingError::Invalid {
        path: None,
        line,
        problem,
    }
}

impl Recording {
    /// The time of the last frame (s); 0 for a single frame.
    pub fn duration_s(&self) -> f32 {
        self.times_s.last().copied().unwrap_or(0.0)
    }

    /// The number of frames (rows).
    pub fn frame_count(&self) -> usize {
        self.times_s.len()
    }

    /// The weight column of target `name`: an ARKit name as is, or an ICT
    /// name (`eyeBlink_L` is `eyeBlinkLeft`; ICT's halves `browInnerUp_L`
    /// and `cheekPuff_R` each take ARKit's whole `browInnerUp` /
    /// `cheekPuff`, since ARKit's target is their sum).
    pub fn column_of(&self, name: &str) -> Option<usize> {
        let find = |n: &str| self.target_names.iter().position(|t| t == n);
        find(name).or_else(|| {
            let (base, side) = if let Some(b) = name.strip_suffix("_L") {
                (b, "Left")
            } else if let Some(b) = name.strip_suffix("_R") {
                (b, "Right")
            } else {
                return None;
            };
            find(&format!("{base}{side}")).or_else(|| find(base))
        })
    }

    /// Weights for `names` (e.g. the export's target names) at time t_s, linearly interpolated, clamped to [0, duration]; names absent from the recording get 0.
    pub fn weights_at(&self, t_s: f32, names: &[String]) -> Vec<f32> {
        let (i, j, f) = self.bracket(t_s);
        let width = self.target_names.len();
        names
            .iter()
            .map(|n| match self.column_of(n) {
                Some(c) => {
                    let a = self.weights[i * width + c];
                    let b = self.weights[j * width + c];
                    a * (1.0 - f) + b * f
                }
                None => 0.0,
            })
            .collect()
    }

    /// The frames around `t_s` and the fraction between them (rows sharing
    /// a time resolve to the last of them, as [`Keyframes`](super::animation::Keyframes)
    /// collapses them).
    pub(crate) fn bracket(&self, t_s: f32) -> (usize, usize, f32) {
        let n = self.times_s.len();
        if n == 0 {
            return (0, 0, 0.0);
        }
        let t = if t_s.is_nan() {
            0.0
        } else {
            t_s.clamp(0.0, self.duration_s())
        };
        // First frame later than t.
        let j = self.times_s.partition_point(|&x| x <= t);
        if j == 0 {
            return (0, 0, 0.0);
        }
        if j >= n {
            return (n - 1, n - 1, 0.0);
        }
        let i = j - 1;
        let span = self.times_s[j] - self.times_s[i];
        let f = if span > 0.0 {
            (t - self.times_s[i]) / span
        } else {
            0.0
        };
        (i, j, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LLF_HEADER: &str = "Timecode,BlendShapeCount,EyeBlinkLeft,JawOpen,MouthSmileRight,BrowInnerUp,HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll";

    fn problem(e: RecordingError) -> RecordingProblem {
        e.problem().cloned().unwrap_or_else(|| panic!("{e}"))
    }

    #[test]
    fn live_link_face_timecodes_weights_and_angles() {
        let text = format!(
            "{LLF_HEADER}\n\
             12:00:01:29.500,61,0.1,0.2,0.3,0.4,0.01,0.02,0.03,0.1,0.2,0.3,-0.1,-0.2,-0.3\n\
             12:00:02:00.000,61,0.5,0.6,0.7,0.8,0.04,0.05,0.06,0.4,0.5,0.6,-0.4,-0.5,-0.6\r\n\
             12:00:02:15.000,61,1,0,0,0,0,0,0,0,0,0,0,0,0\n\n"
        );
        let r = parse_recording(&text, 30.0).unwrap();
        assert_eq!(
            r.target_names,
            ["eyeBlinkLeft", "jawOpen", "mouthSmileRight", "browInnerUp"]
        );
        assert_eq!(r.times_s.len(), 3);
        // 1 s + 29.5 frames, 2 s, 2.5 s: from the first at 0.
        assert_eq!(r.times_s[0], 0.0);
        assert!((r.times_s[1] - 0.5 / 30.0).abs() < 1e-6, "{:?}", r.times_s);
        assert!((r.times_s[2] - (0.5 + 0.5 / 30.0)).abs() < 1e-6);
        assert!((r.duration_s() - r.times_s[2]).abs() < 1e-9);
        assert_eq!(&r.weights[4..8], &[0.5, 0.6, 0.7, 0.8]);
        assert_eq!(r.head_ypr_rad.as_ref().unwrap()[1], [0.04, 0.05, 0.06]);
        assert_eq!(r.eye_left_ypr_rad.as_ref().unwrap()[0], [0.1, 0.2, 0.3]);
        assert_eq!(r.eye_right_ypr_rad.as_ref().unwrap()[1], [-0.4, -0.5, -0.6]);
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        // The same file at 60 fps: frame 29.5 is half as long.
        let r60 = parse_recording(&text, 60.0).unwrap();
        assert!((r60.times_s[1] - 30.5 / 60.0).abs() < 1e-6);
    }

    #[test]
    fn plain_csv_with_seconds_and_unknown_columns_warned() {
        let text = "time,eyeBlinkRight,mood,jawopen\n0.5,0,3,0\n1.5,1,4,0.5\n";
        let r = parse_recording(text, 30.0).unwrap();
        assert_eq!(r.target_names, ["eyeBlinkRight", "jawOpen"]);
        assert_eq!(r.times_s, [0.0, 1.0]);
        assert_eq!(r.duration_s(), 1.0);
        assert!(r.head_ypr_rad.is_none() && r.eye_left_ypr_rad.is_none());
        assert_eq!(r.warnings.len(), 1);
        assert!(r.warnings[0].contains("\"mood\""), "{}", r.warnings[0]);
        let names: Vec<String> = ["jawOpen", "eyeBlinkRight", "eyeBlinkLeft", "eyeBlink_R"]
            .map(String::from)
            .to_vec();
        assert_eq!(r.weights_at(0.5, &names), [0.25, 0.5, 0.0, 0.5]);
        assert_eq!(r.weights_at(-3.0, &names), [0.0, 0.0, 0.0, 0.0]);
        assert_eq!(r.weights_at(9.0, &names), [0.5, 1.0, 0.0, 1.0]);
    }

    #[test]
    fn ict_halves_take_the_arkit_whole() {
        let r = parse_recording("time,browInnerUp,cheekPuff\n0,0.3,0.7\n", 30.0).unwrap();
        let names: Vec<String> = [
            "browInnerUp_L",
            "browInnerUp_R",
            "cheekPuff_L",
            "cheekRaiser_L",
        ]
        .map(String::from)
        .to_vec();
        assert_eq!(r.weights_at(0.0, &names), [0.3, 0.3, 0.7, 0.0]);
    }

    #[test]
    fn bad_recordings_are_one_clear_error() {
        assert_eq!(
            problem(parse_recording("", 30.0).unwrap_err()),
            RecordingProblem::Empty
        );
        assert_eq!(
            problem(parse_recording(" \n\n", 30.0).unwrap_err()),
            RecordingProblem::Empty
        );
        assert_eq!(
            problem(parse_recording("time,jawOpen\n", 30.0).unwrap_err()),
            RecordingProblem::NoFrames
        );
        let e = parse_recording("time,foo,bar\n0,1,2\n", 30.0).unwrap_err();
        assert!(matches!(
            problem(e),
            RecordingProblem::OnlyUnknownColumns { found } if found == "foo, bar"
        ));
        let e = parse_recording("time,jawOpen\n0,0.1\n0.1,abc\n", 30.0).unwrap_err();
        let line = e.to_string();
        assert_eq!(line, "line 3: column jawOpen: \"abc\" is not a number");
        assert!(!line.contains('\n'));
        let e = parse_recording("time,jawOpen\n0,NaN\n", 30.0).unwrap_err();
        assert!(matches!(problem(e), RecordingProblem::NotANumber { .. }));
        let e = parse_recording("time,jawOpen\n0,1e300\n", 30.0).unwrap_err();
        assert!(matches!(problem(e), RecordingProblem::NotANumber { .. }));
        let e = parse_recording("time,jawOpen\n0,0\n1,0\n0.5,0\n", 30.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 4: time goes backwards (0.5 s after 1 s)"
        );
        let e = parse_recording(
            &format!("{LLF_HEADER}\n00:00:01:45.000,61,0,0,0,0,0,0,0,0,0,0,0,0,0\n"),
            30.0,
        )
        .unwrap_err();
        assert!(matches!(
            problem(e),
            RecordingProblem::FrameOutOfRange { frame: 45, .. }
        ));
        let e = parse_recording("Timecode,JawOpen\n00:00:1.5,0\n", 30.0).unwrap_err();
        assert!(matches!(problem(e), RecordingProblem::BadTimecode { .. }));
        let e = parse_recording("jawOpen,eyeBlinkLeft\n0,0\n", 30.0).unwrap_err();
        assert_eq!(problem(e), RecordingProblem::NoTime);
        let e = parse_recording("time,jawOpen\n0,0,1\n", 30.0).unwrap_err();
        assert!(matches!(
            problem(e),
            RecordingProblem::RowLength {
                expected: 2,
                found: 3
            }
        ));
        let e = parse_recording("time,jawOpen,JawOpen\n0,0,1\n", 30.0).unwrap_err();
        assert!(matches!(
            problem(e),
            RecordingProblem::DuplicateColumn { .. }
        ));
        assert!(matches!(
            parse_recording("time,jawOpen\n0,0\n", 0.0),
            Err(RecordingError::BadFps(_))
        ));
    }

    #[test]
    fn files_name_themselves_and_large_ones_are_refused_unread() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("take.csv");
        std::fs::write(&path, "time,jawOpen\n0,x\n").unwrap();
        let e = read_recording(&path, 30.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}:2: column jawOpen: \"x\" is not a number",
                path.display()
            )
        );
        let big = dir.path().join("big.csv");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(MAX_RECORDING_BYTES + 1).unwrap();
        assert!(matches!(
            read_recording(&big, 30.0),
            Err(RecordingError::TooLarge { .. })
        ));
        let missing = dir.path().join("missing.csv");
        assert!(matches!(
            read_recording(&missing, 30.0),
            Err(RecordingError::Read { .. })
        ));
        std::fs::write(&path, "time,jawOpen\n0,0.25\n0.5,0.75\n").unwrap();
        let r = read_recording(&path, 30.0).unwrap();
        assert_eq!(r.weights, [0.25, 0.75]);
    }
}
