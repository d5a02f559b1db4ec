//! 68-point landmark files (iBUG / Multi-PIE order) in image pixels, x right,
//! y down.
//!
//! # Pixel origin (the one convention of the whole crate)
//!
//! Landmark coordinates put the *centre* of the top-left pixel at (0, 0):
//! pixel (i, j) covers [i - 1/2, i + 1/2] x [j - 1/2, j + 1/2] and its centre
//! is ([`pixel_centre`]) (i, j); the image's top-left corner is
//! (-1/2, -1/2). This is dlib's convention, so detection
//! ([`crate::detect`]) uses it as is; the texture bake samples the image
//! through [`crate::io::image_file::sample_bilinear`], and the editor's
//! preview draws a point at `zoom * (p + 1/2)` from the image's corner
//! ([`CORNER_OFFSET_PX`]).
//!
//! Formats, chosen by extension:
//! - `.txt` (plain): 68 lines of `x y`;
//! - `.pts` (iBUG): `version: 1`, `n_points: 68`, `{`, 68 lines, `}`, with
//!   1-based coordinates (the top-left pixel's centre is (1, 1) there);
//! - `.json`: `{"image_size": [w, h] (optional), "points": [[x, y], ...]}`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Number of landmarks.
pub const LANDMARK_COUNT: usize = 68;

/// Largest landmark file read (bytes): 68 points need a few kilobytes, so a
/// bigger file is refused before it is read whole.
pub const MAX_LANDMARK_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// From a landmark coordinate to the same point measured from the image's
/// top-left corner (pixels): the top-left pixel's centre is half a pixel in.
pub const CORNER_OFFSET_PX: f64 = 0.5;

/// The centre of pixel `(i, j)` in landmark coordinates.
pub fn pixel_centre(i: u32, j: u32) -> [f64; 2] {
    [f64::from(i), f64::from(j)]
}

/// The pixel whose square holds the landmark point `p` (may lie outside the
/// image).
pub fn pixel_containing(p: [f64; 2]) -> [i64; 2] {
    [
        (p[0] + CORNER_OFFSET_PX).floor() as i64,
        (p[1] + CORNER_OFFSET_PX).floor() as i64,
    ]
}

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

/// Names of the 68 iBUG landmarks, for display.
pub fn landmark_name(k: usize) -> String {
    match k {
        0..=16 => format!("jaw {}", k + 1),
        17..=21 => format!("right brow {}", k - 16),
        22..=26 => format!("left brow {}", k - 21),
        27..=30 => format!("nose bridge {}", k - 26),
        31..=35 => format!("nose base {}", k - 30),
        36..=41 => format!("right eye {}", k - 35),
        42..=47 => format!("left eye {}", k - 41),
        48..=59 => format!("outer lip {}", k - 47),
        60..=67 => format!("inner lip {}", k - 59),
        _ => format!("point {k}"),
    }
}

/// The mirror partner of landmark `k` under left-right symmetry (iBUG
/// order); `None` for `k >= 68`.
pub fn mirror_partner(k: usize) -> Option<usize> {
    const MIRROR: [usize; LANDMARK_COUNT] = [
        16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, // jaw
        26, 25, 24, 23, 22, 21, 20, 19, 18, 17, // brows
        27, 28, 29, 30, // nose bridge
        35, 34, 33, 32, 31, // nose base
        45, 44, 43, 42, 47, 46, // right eye -> left eye
        39, 38, 37, 36, 41, 40, // left eye -> right eye
        54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55, // outer lip
        64, 63, 62, 61, 60, 67, 66, 65, // inner lip
    ];
    MIRROR.get(k).copied()
}

/// Polylines that join the landmarks for drawing: (first, last, closed).
pub const LANDMARK_CONTOURS: [(usize, usize, bool); 9] = [
    (0, 16, false),
    (17, 21, false),
    (22, 26, false),
    (27, 30, false),
    (31, 35, false),
    (36, 41, true),
    (42, 47, true),
    (48, 59, true),
    (60, 67, true),
];

/// 68 points in image pixels (x right, y down, the top-left pixel's centre at
/// the origin: see the module's "Pixel origin").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Landmarks {
    pub points: Vec<[f64; 2]>,
}

/// Errors of reading, writing or validating landmarks.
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
    #[error("{0}")]
    Invalid(String),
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

    /// Checks the landmarks against an image of `width x height` pixels: 68
    /// finite points, none farther outside the image than half its size, and
    /// not all (nearly) coincident (their spread at least 1% of the image).
    pub fn validate(&self, width: u32, height: u32) -> Result<(), LandmarkError> {
        if self.points.len() != LANDMARK_COUNT {
            return Err(LandmarkError::Invalid(format!(
                "expected {LANDMARK_COUNT} landmarks, found {}",
                self.points.len()
            )));
        }
        for (k, p) in self.points.iter().enumerate() {
            if !p[0].is_finite() || !p[1].is_finite() {
                return Err(LandmarkError::Invalid(format!(
                    "landmark {k} is not a finite number"
                )));
            }
        }
        let (w, h) = (width as f64, height as f64);
        for (k, p) in self.points.iter().enumerate() {
            if p[0] < -0.5 * w || p[0] > 1.5 * w || p[1] < -0.5 * h || p[1] > 1.5 * h {
                return Err(LandmarkError::Invalid(format!(
                    "landmark {k} ({:.1}, {:.1}) lies far outside the {width}x{height} image",
                    p[0], p[1]
                )));
            }
        }
        let n = self.points.len() as f64;
        let cx = self.points.iter().map(|p| p[0]).sum::<f64>() / n;
        let cy = self.points.iter().map(|p| p[1]).sum::<f64>() / n;
        let spread = (self
            .points
            .iter()
            .map(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        if spread < 0.01 * w.max(h).max(1.0) {
            return Err(LandmarkError::Invalid(format!(
                "the landmarks (nearly) coincide: spread {spread:.2} px"
            )));
        }
        Ok(())
    }

    /// Axis-aligned bounding box `[x0, y0, x1, y1]` (pixels).
    pub fn bounding_box(&self) -> [f64; 4] {
        bounding_box(&self.points)
    }
}

/// Axis-aligned bounding box `[x0, y0, x1, y1]` of 2D points.
pub fn bounding_box(points: &[[f64; 2]]) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in points {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    }
    b
}
