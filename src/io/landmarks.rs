//! 68-point landmark files ([`Landmarks`], see [`crate::landmarks`] for the
//! pixel origin), chosen by extension:
//! - `.txt` (plain): 68 lines of `x y`;
//! - `.pts` (iBUG): `version: 1`, `n_points: 68`, `{`, 68 lines, `}`, with
//!   1-based coordinates (the top-left pixel's centre is (1, 1) there);
//! - `.json`: `{"image_size": [w, h] (optional), "points": [[x, y], ...]}`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::landmarks::{LANDMARK_COUNT, Landmarks};

/// Largest landmark file read (bytes): 68 points need a few kilobytes, so a
/// bigger file is refused before it is read whole.
pub const MAX_LANDMARK_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// At most 40 characters of `text`, for error messages (a line of a bad
/// file can be megabytes long).
fn shown(text: &str) -> String {
    const MAX_CHARS: usize = 40;
    if text.chars().count() <= MAX_CHARS {
        text.to_string()
    } else {
        text.chars().take(MAX_CHARS).collect::<String>() + "..."
    }
}

/// Reads at most `limit` bytes of the regular file `path`; a larger file is
/// refused (by its size before reading, and by what was read for a file that
/// grows) with `too_large(size)`. What every reader of user files uses.
pub(crate) fn read_limited<E>(
    path: &Path,
    limit: u64,
    io_error: impl Fn(std::io::Error) -> E,
    too_large: impl Fn(u64) -> E,
) -> Result<Vec<u8>, E> {
    use std::io::Read;
    // Not opened unless a regular file (opening a FIFO would wait for a
    // writer).
    if !std::fs::metadata(path).map_err(&io_error)?.is_file() {
        return Err(io_error(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        )));
    }
    let file = std::fs::File::open(path).map_err(&io_error)?;
    let size = file.metadata().map_err(&io_error)?.len();
    if size > limit {
        return Err(too_large(size));
    }
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(&io_error)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Errors of reading or writing landmark files.
#[derive(Debug, thiserror::Error)]
pub enum LandmarkError {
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
        "{path}: {size} bytes is too large for a landmark file (at most {MAX_LANDMARK_FILE_BYTES})"
    )]
    TooLarge { path: PathBuf, size: u64 },
    #[error("{path}: not UTF-8 text")]
    NotText { path: PathBuf },
    #[error("{path}: unsupported landmark file type (use .txt, .pts or .json)")]
    UnsupportedFormat { path: PathBuf },
    #[error("{path}:{line}: {what}")]
    Parse {
        path: PathBuf,
        line: usize,
        what: String,
    },
}

/// Landmark file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandmarkFormat {
    Plain,
    Pts,
    Json,
}

impl LandmarkFormat {
    pub fn from_path(path: &Path) -> Result<Self, LandmarkError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("txt") => Ok(Self::Plain),
            Some("pts") => Ok(Self::Pts),
            Some("json") => Ok(Self::Json),
            _ => Err(LandmarkError::UnsupportedFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}

#[derive(Serialize, Deserialize)]
struct JsonLandmarks {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    image_size: Option<[u32; 2]>,
    points: Vec<[f64; 2]>,
}

impl Landmarks {
    /// Reads a landmark file (format by extension). Only the count and the
    /// numbers are checked here; see [`Landmarks::validate`].
    /// Files over [`MAX_LANDMARK_FILE_BYTES`] are refused unread.
    pub fn read(path: &Path) -> Result<Self, LandmarkError> {
        let format = LandmarkFormat::from_path(path)?;
        let bytes = read_limited(
            path,
            MAX_LANDMARK_FILE_BYTES,
            |source| LandmarkError::Read {
                path: path.to_path_buf(),
                source,
            },
            |size| LandmarkError::TooLarge {
                path: path.to_path_buf(),
                size,
            },
        )?;
        Self::parse_bytes(&bytes, format, path)
    }

    /// Parses the bytes of a landmark file (UTF-8 text, at most
    /// [`MAX_LANDMARK_FILE_BYTES`]); `path` names the file in errors. The
    /// entry point of the landmark fuzz targets.
    pub fn parse_bytes(
        bytes: &[u8],
        format: LandmarkFormat,
        path: &Path,
    ) -> Result<Self, LandmarkError> {
        if bytes.len() as u64 > MAX_LANDMARK_FILE_BYTES {
            return Err(LandmarkError::TooLarge {
                path: path.to_path_buf(),
                size: bytes.len() as u64,
            });
        }
        let text = std::str::from_utf8(bytes).map_err(|_| LandmarkError::NotText {
            path: path.to_path_buf(),
        })?;
        Self::parse(text, format, path)
    }

    /// Parses landmark text; `path` names the file in errors.
    pub fn parse(text: &str, format: LandmarkFormat, path: &Path) -> Result<Self, LandmarkError> {
        let perr = |line: usize, what: String| LandmarkError::Parse {
            path: path.to_path_buf(),
            line,
            what,
        };
        let number = |tok: &str, line: usize| -> Result<f64, LandmarkError> {
            let v: f64 = tok
                .parse()
                .map_err(|_| perr(line, format!("{:?} is not a number", shown(tok))))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(perr(line, format!("{} is not a finite number", shown(tok))))
            }
        };
        let points = match format {
            LandmarkFormat::Plain => {
                let mut pts = Vec::new();
                for (i, line) in text.lines().enumerate() {
                    let t = line.trim();
                    if t.is_empty() || t.starts_with('#') {
                        continue;
                    }
                    let toks: Vec<&str> = t
                        .split(|c: char| c.is_whitespace() || c == ',')
                        .filter(|s| !s.is_empty())
                        .collect();
                    if toks.len() != 2 {
                        return Err(perr(
                            i + 1,
                            format!("expected \"x y\", found {:?}", shown(t)),
                        ));
                    }
                    pts.push([number(toks[0], i + 1)?, number(toks[1], i + 1)?]);
                }
                pts
            }
            LandmarkFormat::Pts => {
                let mut pts = Vec::new();
                let mut inside = false;
                let mut declared = None;
                for (i, line) in text.lines().enumerate() {
                    let t = line.trim();
                    if t.is_empty() {
                        continue;
                    }
                    if !inside {
                        if let Some(n) = t.strip_prefix("n_points:") {
                            declared = Some(n.trim().parse::<usize>().map_err(|_| {
                                perr(i + 1, format!("bad n_points {:?}", shown(n.trim())))
                            })?);
                        } else if t == "{" {
                            inside = true;
                        } else if !t.starts_with("version") {
                            return Err(perr(
                                i + 1,
                                format!("unexpected {:?} before '{{'", shown(t)),
                            ));
                        }
                        continue;
                    }
                    if t == "}" {
                        inside = false;
                        continue;
                    }
                    let toks: Vec<&str> = t.split_whitespace().collect();
                    if toks.len() != 2 {
                        return Err(perr(
                            i + 1,
                            format!("expected \"x y\", found {:?}", shown(t)),
                        ));
                    }
                    // 1-based to 0-based.
                    pts.push([number(toks[0], i + 1)? - 1.0, number(toks[1], i + 1)? - 1.0]);
                }
                if let Some(n) = declared
                    && n != pts.len()
                {
                    return Err(perr(
                        0,
                        format!("n_points says {n}, the file has {}", pts.len()),
                    ));
                }
                pts
            }
            LandmarkFormat::Json => {
                let parsed: JsonLandmarks =
                    serde_json::from_str(text).map_err(|e| perr(e.line(), e.to_string()))?;
                for (k, p) in parsed.points.iter().enumerate() {
                    if !p[0].is_finite() || !p[1].is_finite() {
                        return Err(perr(0, format!("point {k} is not finite")));
                    }
                }
                parsed.points
            }
        };
        if points.len() != LANDMARK_COUNT {
            return Err(perr(
                0,
                format!(
                    "expected {LANDMARK_COUNT} landmarks, found {}",
                    points.len()
                ),
            ));
        }
        Ok(Self { points })
    }

    /// The file text in `format`.
    pub fn to_text(&self, format: LandmarkFormat, image_size: Option<[u32; 2]>) -> String {
        match format {
            LandmarkFormat::Plain => self
                .points
                .iter()
                .map(|p| format!("{} {}\n", p[0], p[1]))
                .collect(),
            LandmarkFormat::Pts => {
                let mut s = format!("version: 1\nn_points: {}\n{{\n", self.points.len());
                for p in &self.points {
                    s.push_str(&format!("{} {}\n", p[0] + 1.0, p[1] + 1.0));
                }
                s.push_str("}\n");
                s
            }
            LandmarkFormat::Json => {
                let j = JsonLandmarks {
                    image_size,
                    points: self.points.clone(),
                };
                serde_json::to_string_pretty(&j).expect("serialisable") + "\n"
            }
        }
    }

    /// Writes the landmarks (format by extension), atomically.
    pub fn write(&self, path: &Path, image_size: Option<[u32; 2]>) -> Result<(), LandmarkError> {
        let format = LandmarkFormat::from_path(path)?;
        crate::util::write_bytes_atomically(path, self.to_text(format, image_size).as_bytes())
            .map_err(|e| LandmarkError::Write {
                path: path.to_path_buf(),
                source: e,
            })
    }
}
