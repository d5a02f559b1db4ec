//! Reading a recording: Live Link Face's CSV (timecodes, its 61 columns)
//! or a plain CSV with a time column in seconds; column names matched to
//! ARKit's or ICT's blendshape names.

use super::{MAX_RECORDING_BYTES, Recording, RecordingError, RecordingProblem, invalid};
use std::io::Read;
use std::path::Path;

use super::ARKIT_NAMES;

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
                    // Finite in single precision too: weights, angles and
                    // times are kept as f32 (1e300 would become infinite).
                    .filter(|v| v.is_finite() && (*v as f32).is_finite())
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
