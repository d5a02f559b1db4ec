//! dlib's 68-point shape predictor, run by our own code: an ensemble of
//! regression trees (Kazemi and Sullivan, "One Millisecond Face Alignment
//! with an Ensemble of Regression Trees", CVPR 2014), read from dlib's
//! serialised `shape_predictor_68_face_landmarks.dat`.
//!
//! # The model
//!
//! A shape is 68 points in *box-normalised* coordinates: the face box's
//! top-left corner is (0, 0) and its bottom-right corner (1, 1). The model
//! holds the mean shape and a cascade of levels; each level has a set of
//! feature pixels (an anchor landmark and an offset from it, in normalised
//! units of the mean shape) and an ensemble of regression trees. A tree's
//! split compares the intensities of two feature pixels against a threshold;
//! a leaf holds a correction of the whole shape (136 values).
//!
//! Running it: start from a shape (the mean shape), then for each level
//! (1) find the similarity transform (rotation and scale) from the mean shape
//! to the current shape, (2) move every feature pixel's offset by it, add its
//! anchor's current position, map into the image through the face box and
//! read the intensity at the nearest pixel (0 outside the image), (3) add the
//! leaf vector of every tree to the shape. The arithmetic follows dlib's
//! (single precision for shapes and feature positions, double precision for
//! the similarity transform and the box mapping), so the points agree with
//! dlib's own output; the tests check that on recorded fixtures.
//!
//! # The file format (dlib's serialize.h)
//!
//! - integers: a control byte (low 4 bits: the number of bytes that follow,
//!   1-8; top bit: negative) and the magnitude's bytes, little-endian;
//! - `float`: a mantissa (signed integer) and an exponent (signed integer),
//!   value = mantissa * 2^exponent (exponents 32000, 32001, 32002 stand for
//!   +inf, -inf, NaN);
//! - column vector (`matrix<float,0,1>`): rows and columns as integers
//!   (negative in the current format), then the values row by row;
//! - `std::vector<T>`: the length, then the elements;
//! - the predictor: version (1), mean shape (column vector, 2n values,
//!   x0 y0 x1 y1 ...), the forests (a vector per level of trees; a tree is a
//!   vector of splits (index 1, index 2, threshold) in breadth-first order
//!   and a vector of leaf column vectors), the anchor indices (a vector per
//!   level of integers), the offsets (a vector per level of (x, y) floats).

mod dlib_format;

use dlib_format::{Reader, parse};
use std::path::{Path, PathBuf};

use image::GrayImage;

use crate::detect::{DetectError, FaceBox};
use crate::landmarks::Landmarks;

/// The file name dlib distributes the 68-point model under.
pub const MODEL_FILE_NAME: &str = "shape_predictor_68_face_landmarks.dat";

/// Where Debian's `libdlib-data` package installs the model.
pub const DEBIAN_MODEL_PATH: &str = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";

/// Environment variable naming the model file.
pub const MODEL_ENV: &str = "CARICATURE3D_DLIB_MODEL";

/// How to get the model, for messages.
pub const MODEL_HINT: &str = "install Debian's libdlib-data package (apt-get install libdlib-data, \
     which puts it in /usr/share/dlib/) or give the file's path (--model PATH or \
     $CARICATURE3D_DLIB_MODEL); its training data (iBUG 300-W) allows no commercial use";

/// Errors of finding or reading the model file.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// No model file at any of the places tried.
    #[error("dlib's landmark model {MODEL_FILE_NAME} was not found (tried {}); {MODEL_HINT}", list_paths(.tried))]
    NotFound { tried: Vec<PathBuf> },
    /// The file exists but could not be read.
    #[error("{path}: cannot read dlib's landmark model ({source})")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file is not a valid dlib 68-point shape predictor.
    #[error(
        "{path}: not a usable dlib 68-point shape predictor (at byte {offset}: {what}); get a fresh copy: {MODEL_HINT}"
    )]
    Corrupt {
        path: PathBuf,
        offset: usize,
        what: String,
    },
}

fn list_paths(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The places searched for the model, in order, when no path is given:
/// `$CARICATURE3D_DLIB_MODEL`, Debian's `/usr/share/dlib/`, then
/// `$XDG_DATA_HOME/caricature3d/` (or `~/.local/share/caricature3d/`).
pub fn default_model_paths() -> Vec<PathBuf> {
    let mut paths = Vec::new();
    if let Some(p) = std::env::var_os(MODEL_ENV).filter(|p| !p.is_empty()) {
        paths.push(PathBuf::from(p));
    }
    paths.push(PathBuf::from(DEBIAN_MODEL_PATH));
    let data_home = std::env::var_os("XDG_DATA_HOME")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")));
    if let Some(d) = data_home {
        paths.push(d.join("caricature3d").join(MODEL_FILE_NAME));
    }
    paths
}

/// Finds the model: `explicit` if given (and only it), else the first of
/// [`default_model_paths`] that exists.
pub fn locate_model(explicit: Option<&Path>) -> Result<PathBuf, ModelError> {
    if let Some(p) = explicit {
        // A path the user gave is used if anything is there, so that a
        // directory or an unreadable file is reported as such.
        return if p.exists() {
            Ok(p.to_path_buf())
        } else {
            Err(ModelError::NotFound {
                tried: vec![p.to_path_buf()],
            })
        };
    }
    let tried = default_model_paths();
    match tried.iter().find(|p| p.is_file()) {
        Some(p) => Ok(p.clone()),
        None => Err(ModelError::NotFound { tried }),
    }
}

/// One split node: goes to the left child when
/// `feature[idx1] - feature[idx2] > thresh` (intensities, 0-255).
#[derive(Clone, Copy, Debug)]
struct Split {
    idx1: u32,
    idx2: u32,
    thresh: f32,
}

/// A complete binary tree: `splits` in breadth-first order (children of node
/// i at 2i+1, 2i+2), `splits.len() + 1` leaves stored from `leaf_start` (in
/// shape-vector units) in its level's leaf table.
#[derive(Clone, Debug)]
struct Tree {
    splits: Vec<Split>,
    leaf_start: usize,
}

/// One cascade level.
#[derive(Clone, Debug)]
struct Level {
    /// Per feature pixel: the index of its anchor landmark.
    anchors: Vec<u32>,
    /// Per feature pixel: its offset from the anchor in the mean shape
    /// (box-normalised units).
    deltas: Vec<[f32; 2]>,
    trees: Vec<Tree>,
    /// Leaf vectors, each `2 * parts` values (x0 y0 x1 y1 ...), concatenated.
    leaves: Vec<f32>,
}

/// dlib's shape predictor (68 points), loaded from its `.dat` file.
#[derive(Clone, Debug)]
pub struct ShapePredictor {
    /// The mean shape, box-normalised, `2 * 68` values x0 y0 x1 y1 ....
    mean: Vec<f32>,
    levels: Vec<Level>,
    path: PathBuf,
}

impl ShapePredictor {
    /// Reads a model file (dlib's serialisation; about 100 MB, read into
    /// memory once).
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(ModelError::NotFound {
                    tried: vec![path.to_path_buf()],
                });
            }
            Err(e) => {
                return Err(ModelError::Read {
                    path: path.to_path_buf(),
                    source: e,
                });
            }
        };
        Self::from_bytes(&bytes, path)
    }

    /// [`locate_model`] then [`ShapePredictor::load`].
    pub fn locate_and_load(explicit: Option<&Path>) -> Result<Self, ModelError> {
        Self::load(&locate_model(explicit)?)
    }

    /// Parses a serialised model; `path` names it in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, ModelError> {
        let mut r = Reader { bytes, pos: 0 };
        let parsed = parse(&mut r);
        parsed
            .map_err(|what| ModelError::Corrupt {
                path: path.to_path_buf(),
                offset: r.pos,
                what,
            })
            .map(|(mean, levels)| Self {
                mean,
                levels,
                path: path.to_path_buf(),
            })
    }

    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of landmarks (68).
    pub fn num_parts(&self) -> usize {
        self.mean.len() / 2
    }

    /// Number of cascade levels (15 in dlib's 68-point model).
    pub fn num_levels(&self) -> usize {
        self.levels.len()
    }

    /// Number of trees per level (500 in dlib's model).
    pub fn trees_per_level(&self) -> usize {
        self.levels.first().map_or(0, |l| l.trees.len())
    }

    /// The mean shape, 68 points in box-normalised coordinates (the face
    /// box's top-left corner (0, 0), bottom-right corner (1, 1); x right,
    /// y down).
    pub fn mean_shape(&self) -> Vec<[f64; 2]> {
        self.mean
            .chunks_exact(2)
            .map(|p| [p[0] as f64, p[1] as f64])
            .collect()
    }

    /// The 68 landmarks for the face in `face_box`, in image pixels (x right,
    /// y down, origin at the top-left pixel's centre), not rounded. dlib's
    /// `shape_predictor` returns these rounded to the nearest integer
    /// (`floor(v + 0.5)`); see [`round_like_dlib`].
    pub fn predict(&self, image: &GrayImage, face_box: FaceBox) -> Landmarks {
        let shape = self.run(image, face_box, self.mean.clone());
        to_image(&shape, face_box)
    }

    /// Runs the cascade from `start` (68 points in image pixels) instead of
    /// the mean shape, in `face_box`'s normalised frame; returns 68 points in
    /// image pixels, not rounded. A `start` with another number of points
    /// than the model's is an error.
    pub fn predict_from(
        &self,
        image: &GrayImage,
        face_box: FaceBox,
        start: &Landmarks,
    ) -> Result<Landmarks, DetectError> {
        if start.points.len() != self.num_parts() {
            return Err(DetectError::PointCount {
                expected: self.num_parts(),
                found: start.points.len(),
            });
        }
        let w = face_box.right - face_box.left;
        let h = face_box.bottom - face_box.top;
        let shape: Vec<f32> = start
            .points
            .iter()
            .flat_map(|p| {
                [
                    ((p[0] - face_box.left) / w) as f32,
                    ((p[1] - face_box.top) / h) as f32,
                ]
            })
            .collect();
        let shape = self.run(image, face_box, shape);
        Ok(to_image(&shape, face_box))
    }

    /// The cascade on a box-normalised shape (2n values).
    fn run(&self, image: &GrayImage, face_box: FaceBox, mut shape: Vec<f32>) -> Vec<f32> {
        let dim = shape.len();
        let (width, height) = (image.width() as i64, image.height() as i64);
        let pixels = image.as_raw();
        let sx = face_box.right - face_box.left;
        let sy = face_box.bottom - face_box.top;
        let mut features: Vec<f32> = Vec::new();
        for level in &self.levels {
            let m = similarity_matrix(&self.mean, &shape);
            let m = [m[0] as f32, m[1] as f32, m[2] as f32, m[3] as f32];
            features.clear();
            features.extend(level.anchors.iter().zip(&level.deltas).map(|(&a, d)| {
                let a = a as usize;
                let x = (m[0] * d[0] + m[1] * d[1]) + shape[2 * a];
                let y = (m[2] * d[0] + m[3] * d[1]) + shape[2 * a + 1];
                let px = (sx * x as f64 + face_box.left + 0.5).floor() as i64;
                let py = (sy * y as f64 + face_box.top + 0.5).floor() as i64;
                if px >= 0 && py >= 0 && px < width && py < height {
                    pixels[(py * width + px) as usize] as f32
                } else {
                    0.0
                }
            }));
            for tree in &level.trees {
                let mut i = 0usize;
                while i < tree.splits.len() {
                    let s = tree.splits[i];
                    i = if features[s.idx1 as usize] - features[s.idx2 as usize] > s.thresh {
                        2 * i + 1
                    } else {
                        2 * i + 2
                    };
                }
                let start = tree.leaf_start + (i - tree.splits.len()) * dim;
                for (v, d) in shape.iter_mut().zip(&level.leaves[start..start + dim]) {
                    *v += *d;
                }
            }
        }
        shape
    }
}

/// dlib's conversion of a point to integer pixels: `floor(v + 0.5)` per
/// coordinate.
pub fn round_like_dlib(landmarks: &Landmarks) -> Landmarks {
    Landmarks {
        points: landmarks
            .points
            .iter()
            .map(|p| [(p[0] + 0.5).floor(), (p[1] + 0.5).floor()])
            .collect(),
    }
}

/// Box-normalised shape to image pixels.
fn to_image(shape: &[f32], b: FaceBox) -> Landmarks {
    let sx = b.right - b.left;
    let sy = b.bottom - b.top;
    Landmarks {
        points: shape
            .chunks_exact(2)
            .map(|p| [sx * p[0] as f64 + b.left, sy * p[1] as f64 + b.top])
            .collect(),
    }
}

/// The 2x2 part `[m00, m01, m10, m11]` (row-major) of the least-squares
/// similarity transform (Umeyama 1991) taking shape `from` to shape `to`
/// (each 2n values x0 y0 ...), computed in double precision. In 2D the
/// optimal rotation times scale has the closed form
/// `[[p, -q], [q, p]]`, `p = (C00 + C11) / var_from`,
/// `q = (C10 - C01) / var_from`, with `C` the cross-covariance of the
/// centred points (`to` times `from` transposed).
pub(crate) fn similarity_matrix(from: &[f32], to: &[f32]) -> [f64; 4] {
    let n = from.len() / 2;
    let (mut fx, mut fy, mut tx, mut ty) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        fx += from[2 * i] as f64;
        fy += from[2 * i + 1] as f64;
        tx += to[2 * i] as f64;
        ty += to[2 * i + 1] as f64;
    }
    let nf = n as f64;
    let (fx, fy, tx, ty) = (fx / nf, fy / nf, tx / nf, ty / nf);
    let mut var_from = 0.0f64;
    let mut c = [0.0f64; 4];
    for i in 0..n {
        let ax = from[2 * i] as f64 - fx;
        let ay = from[2 * i + 1] as f64 - fy;
        let bx = to[2 * i] as f64 - tx;
        let by = to[2 * i + 1] as f64 - ty;
        var_from += ax * ax + ay * ay;
        c[0] += bx * ax;
        c[1] += bx * ay;
        c[2] += by * ax;
        c[3] += by * ay;
    }
    var_from /= nf;
    for v in &mut c {
        *v /= nf;
    }
    if var_from == 0.0 {
        return [1.0, 0.0, 0.0, 1.0];
    }
    let p = (c[0] + c[3]) / var_from;
    let q = (c[2] - c[1]) / var_from;
    [p, -q, q, p]
}
