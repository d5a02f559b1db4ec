//! The 68 landmarks (iBUG / Multi-PIE order) and their geometry: the type,
//! names, mirroring, the drawing contours, validation against an image, the
//! mean template ([`template`]) and the pixel convention. The file formats
//! are in [`crate::io::landmarks`].
//!
//! # Pixel origin (the one convention of the whole crate)
//!
//! Landmark coordinates are image pixels, x right, y down, with the *centre*
//! of the top-left pixel at (0, 0): pixel (i, j) covers
//! [i - 1/2, i + 1/2] x [j - 1/2, j + 1/2] and its centre is
//! ([`pixel_centre`]) (i, j); the image's top-left corner is (-1/2, -1/2).
//! This is dlib's convention, so detection ([`crate::detect`]) uses it as
//! is; the texture bake samples the image through
//! [`crate::io::image_file::sample_bilinear`], and the editor's preview draws
//! a point at `zoom * (p + 1/2)` from the image's corner
//! ([`CORNER_OFFSET_PX`]).

pub mod template;

use serde::{Deserialize, Serialize};

/// Number of landmarks.
pub const LANDMARK_COUNT: usize = 68;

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
        floor_to_i64(p[0] + CORNER_OFFSET_PX),
        floor_to_i64(p[1] + CORNER_OFFSET_PX),
    ]
}

/// `v.floor() as i64` (saturating, NaN to 0) without `floor`, a library
/// call in the baseline x86-64 build (the texture bake asks it twice per
/// texel): the truncation, one less where that lies above `v`.
#[inline]
pub fn floor_to_i64(v: f64) -> i64 {
    let t = v as i64;
    t.saturating_sub(i64::from(t as f64 > v))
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

/// Landmarks that cannot be used with an image (wrong count, not finite,
/// far outside it, all coincident).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidLandmarks(pub String);

impl Landmarks {
    /// Checks the landmarks against an image of `width x height` pixels: 68
    /// finite points, none farther outside the image than half its size, and
    /// not all (nearly) coincident (their spread at least 1% of the image).
    pub fn validate(&self, width: u32, height: u32) -> Result<(), InvalidLandmarks> {
        if self.points.len() != LANDMARK_COUNT {
            return Err(InvalidLandmarks(format!(
                "expected {LANDMARK_COUNT} landmarks, found {}",
                self.points.len()
            )));
        }
        for (k, p) in self.points.iter().enumerate() {
            if !p[0].is_finite() || !p[1].is_finite() {
                return Err(InvalidLandmarks(format!(
                    "landmark {k} is not a finite number"
                )));
            }
        }
        let (w, h) = (width as f64, height as f64);
        for (k, p) in self.points.iter().enumerate() {
            if p[0] < -0.5 * w || p[0] > 1.5 * w || p[1] < -0.5 * h || p[1] > 1.5 * h {
                return Err(InvalidLandmarks(format!(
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
            return Err(InvalidLandmarks(format!(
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

#[cfg(test)]
mod tests {
    use super::floor_to_i64;

    #[test]
    fn floor_to_i64_is_floor_then_the_cast() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1.5,
            1e-300,
            -1e-300,
            4503599627370495.5,
            -4503599627370495.5,
            9.3e18,
            -9.3e18,
            -9223372036854775808.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for k in -2000..2000 {
            let v = k as f64 * 0.25;
            values.extend([v, v.next_up(), v.next_down()]);
        }
        for v in values {
            assert_eq!(floor_to_i64(v), v.floor() as i64, "{v:e}");
        }
    }
}
