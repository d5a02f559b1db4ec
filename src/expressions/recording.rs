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

use std::io::Read;
use std::path::{Path, PathBuf};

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

/// What a column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Column {
    Timecode,
    TimeSeconds,
    Ignored,
    /// Index into the kept weight columns.
    Weight(usize),
    /// (0 head / 1 left eye / 2 right eye, 0 yaw / 1 pitch / 2 roll).
    Angle(usize, usize),
    Unknown,
}

fn classify(name_lower: &str) -> Option<Column> {
    let angle = |prefix: &str, which: usize| -> Option<Column> {
        let rest = name_lower.strip_prefix(prefix)?;
        let axis = ["yaw", "pitch", "roll"].iter().position(|a| *a == rest)?;
        Some(Column::Angle(which, axis))
    };
    match name_lower {
        "timecode" => Some(Column::Timecode),
        "time" => Some(Column::TimeSeconds),
        "blendshapecount" => Some(Column::Ignored),
        _ => angle("head", 0)
            .or_else(|| angle("lefteye", 1))
            .or_else(|| angle("righteye", 2)),
    }
}

/// Seconds of a Live Link Face timecode `HH:MM:SS:FF.fff` at `fps`.
fn timecode_s(text: &str, fps: f32) -> Result<f64, RecordingProblem> {
    let bad = || RecordingProblem::BadTimecode {
        text: text.to_string(),
    };
    let fields: Vec<&str> = text.split([':', ';']).collect();
    if fields.len() != 4 {
        return Err(bad());
    }
    let int = |s: &str| -> Result<u32, RecordingProblem> {
        if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        s.parse().map_err(|_| bad())
    };
    let (h, m, s) = (int(fields[0])?, int(fields[1])?, int(fields[2])?);
    if m >= 60 || s >= 60 {
        return Err(bad());
    }
    let (frame_text, fraction_text) = match fields[3].split_once('.') {
        Some((f, r)) => (f, Some(r)),
        None => (fields[3], None),
    };
    let frame = int(frame_text)?;
    let fraction = match fraction_text {
        Some(r) => {
            int(r)?;
            format!("0.{r}").parse::<f64>().map_err(|_| bad())?
        }
        None => 0.0,
    };
    if frame as f32 >= fps.ceil() {
        return Err(RecordingProblem::FrameOutOfRange {
            text: text.to_string(),
            frame,
            fps,
        });
    }
    Ok(h as f64 * 3600.0 + m as f64 * 60.0 + s as f64 + (frame as f64 + fraction) / fps as f64)
}

/// Parses a recording's text (Live Link Face CSV or plain CSV with `time`
/// in seconds); `fps` is the frame rate of Live Link Face timecodes.
pub fn parse_recording(text: &str, fps: f32) -> Result<Recording, RecordingError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(RecordingError::BadFps(fps));
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let Some((header_line, header)) = lines.next() else {
        return Err(invalid(None, RecordingProblem::Empty));
    };
    let unquote = |s: &str| -> String {
        let s = s.trim();
        s.strip_prefix('"')
            .and_then(|s| s.strip_suffix('"'))
            .unwrap_or(s)
            .trim()
            .to_string()
    };
    let header: Vec<String> = header.split(',').map(unquote).collect();
    let arkit_lower: Vec<String> = ARKIT_NAMES.iter().map(|n| n.to_ascii_lowercase()).collect();
    let mut columns = Vec::with_capacity(header.len());
    let mut target_names: Vec<String> = Vec::new();
    let mut unknown: Vec<String> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for name in &header {
        let lower = name.to_ascii_lowercase();
        if !lower.is_empty() && !seen.insert(lower.clone()) {
            return Err(invalid(
                Some(header_line),
                RecordingProblem::DuplicateColumn {
                    column: name.clone(),
                },
            ));
        }
        let column = if let Some(c) = classify(&lower) {
            c
        } else if let Some(k) = arkit_lower.iter().position(|n| *n == lower) {
            target_names.push(ARKIT_NAMES[k].to_string());
            Column::Weight(target_names.len() - 1)
        } else {
            if !name.is_empty() {
                unknown.push(name.clone());
            }
            Column::Unknown
        };
        columns.push(column);
    }
    let has_angles = |which: usize| {
        columns
            .iter()
            .any(|c| matches!(c, Column::Angle(w, _) if *w == which))
    };
    let angles_present = [has_angles(0), has_angles(1), has_angles(2)];
    if target_names.is_empty() && !angles_present.iter().any(|&p| p) {
        return Err(invalid(
            Some(header_line),
            RecordingProblem::OnlyUnknownColumns {
                found: if unknown.is_empty() {
                    "time columns".to_string()
                } else {
                    unknown.join(", ")
                },
            },
        ));
    }
    // `time` (seconds) wins over `Timecode` when both are present.
    let time_column = columns
        .iter()
        .position(|c| *c == Column::TimeSeconds)
        .or_else(|| columns.iter().position(|c| *c == Column::Timecode))
        .ok_or_else(|| invalid(Some(header_line), RecordingProblem::NoTime))?;
    let warnings = unknown
        .iter()
        .map(|n| format!("recording column {n:?} is not an ARKit blendshape or angle; ignored"))
        .collect();

    let mut times_s: Vec<f32> = Vec::new();
    let mut weights: Vec<f32> = Vec::new();
    let mut angles: [Vec<[f32; 3]>; 3] = Default::default();
    let (mut first_s, mut previous_s) = (None::<f64>, f64::NEG_INFINITY);
    let mut row_weights = vec![0f32; target_names.len()];
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').collect();
        if fields.len() != columns.len() {
            return Err(invalid(
                Some(line),
                RecordingProblem::RowLength {
                    expected: columns.len(),
                    found: fields.len(),
                },
            ));
        }
        let mut row_angles = [[0f32; 3]; 3];
        let mut time_s = 0.0;
        for (k, (column, raw)) in columns.iter().zip(&fields).enumerate() {
            let field = unquote(raw);
            let number = || -> Result<f64, RecordingError> {
                field
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        invalid(
                            Some(line),
                            RecordingProblem::NotANumber {
                                column: header[k].clone(),
                                text: field.clone(),
                            },
                        )
                    })
            };
            match *column {
                Column::Timecode if k == time_column => {
                    time_s = timecode_s(&field, fps).map_err(|p| invalid(Some(line), p))?;
                }
                Column::TimeSeconds => time_s = number()?,
                Column::Weight(j) => row_weights[j] = number()? as f32,
                Column::Angle(which, axis) => row_angles[which][axis] = number()? as f32,
                Column::Timecode | Column::Ignored | Column::Unknown => {}
            }
        }
        if time_s < previous_s {
            let first = first_s.unwrap_or(0.0);
            return Err(invalid(
                Some(line),
                RecordingProblem::TimeBackwards {
                    time_s: time_s - first,
                    previous_s: previous_s - first,
                },
            ));
        }
        previous_s = time_s;
        let first = *first_s.get_or_insert(time_s);
        times_s.push((time_s - first) as f32);
        weights.extend_from_slice(&row_weights);
        for (which, a) in row_angles.iter().enumerate() {
            angles[which].push(*a);
        }
    }
    if times_s.is_empty() {
        return Err(invalid(None, RecordingProblem::NoFrames));
    }
    let [head, left, right] = angles;
    let keep = |present: bool, v: Vec<[f32; 3]>| present.then_some(v);
    Ok(Recording {
        target_names,
        times_s,
        weights,
        head_ypr_rad: keep(angles_present[0], head),
        eye_left_ypr_rad: keep(angles_present[1], left),
        eye_right_ypr_rad: keep(angles_present[2], right),
        warnings,
    })
}

/// Reads and parses the recording at `path` (refusing files over
/// [`MAX_RECORDING_BYTES`] before reading them); errors name the file.
pub fn read_recording(path: &Path, fps: f32) -> Result<Recording, RecordingError> {
    let read_err = |e| RecordingError::Read {
        path: path.to_path_buf(),
        source: e,
    };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let bytes = file.metadata().map_err(read_err)?.len();
    if bytes > MAX_RECORDING_BYTES {
        return Err(RecordingError::TooLarge {
            path: path.to_path_buf(),
            bytes,
        });
    }
    let mut data = Vec::with_capacity(bytes as usize);
    file.take(MAX_RECORDING_BYTES + 1)
        .read_to_end(&mut data)
        .map_err(read_err)?;
    if data.len() as u64 > MAX_RECORDING_BYTES {
        return Err(RecordingError::TooLarge {
            path: path.to_path_buf(),
            bytes: data.len() as u64,
        });
    }
    let with_path = |e: RecordingError| match e {
        RecordingError::Invalid { line, problem, .. } => RecordingError::Invalid {
            path: Some(path.to_path_buf()),
            line,
            problem,
        },
        other => other,
    };
    let text =
        String::from_utf8(data).map_err(|_| with_path(invalid(None, RecordingProblem::NotText)))?;
    parse_recording(&text, fps).map_err(with_path)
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
                    a + (b - a) * f
                }
                None => 0.0,
            })
            .collect()
    }

    /// The frames around `t_s` and the fraction between them.
    fn bracket(&self, t_s: f32) -> (usize, usize, f32) {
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
