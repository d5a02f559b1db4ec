//! The mean 68-point template and placing it on an image: stretched onto a
//! face box, centred in an image, or moved by a similarity transform from
//! the two eye centres.
//!
//! Templates are 68 points (iBUG order) in any frame with x right and y down:
//! dlib's mean shape (box-normalised) or the face model's frontal template
//! ([`LandmarkTemplate`], unit box). Placed landmarks are image pixels (the
//! crate's pixel origin, [`crate::landmarks`]).
//!
//! "Right eye" is the subject's right eye, the one on the image's left
//! (iBUG points 36-41); "left eye" is points 42-47.

use glam::DVec3;

use super::{LANDMARK_COUNT, Landmarks, bounding_box};

/// The face model's mean template: the frontal projection `(x, -y)` of the
/// reference's 68 landmark vertices, normalised to the unit box (x right, y
/// down, the points' bounding box is [0, 1] x [0, 1]), and the height over
/// width of that box on the reference. Built once with the deformation space
/// and shared by the fit, detection and the editor.
#[derive(Clone, Debug, PartialEq)]
pub struct LandmarkTemplate {
    unit_box: Vec<[f64; 2]>,
    aspect: f64,
}

impl LandmarkTemplate {
    /// From the reference's vertex positions (shape n, cm) and its 68
    /// landmark vertex indices.
    pub fn from_reference(positions: &[DVec3], landmark_vertices: &[u32; LANDMARK_COUNT]) -> Self {
        let frontal: Vec<[f64; 2]> = landmark_vertices
            .iter()
            .map(|&v| {
                let p = positions[v as usize];
                [p.x, -p.y]
            })
            .collect();
        let [x0, y0, x1, y1] = bounding_box(&frontal);
        Self {
            unit_box: normalise_to_unit_box(&frontal),
            aspect: (y1 - y0) / (x1 - x0).max(1e-12),
        }
    }

    /// The 68 points in the unit box.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.unit_box
    }

    /// Height over width of the landmarks' box.
    pub fn aspect(&self) -> f64 {
        self.aspect
    }

    /// The template on a box centred in a `width x height` image, half the
    /// image's smaller side wide, with the template's aspect ratio (what a
    /// new image starts with before detection or correction).
    pub fn place_in_image_centre(&self, width: u32, height: u32) -> Landmarks {
        let side = 0.5 * width.min(height) as f64;
        let (w, h) = (side, side * self.aspect);
        let (cx, cy) = (0.5 * width as f64, 0.5 * height as f64);
        place_in_box(
            &self.unit_box,
            [cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h],
        )
    }
}

fn normalise_to_unit_box(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let [x0, y0, x1, y1] = bounding_box(pts);
    let (w, h) = ((x1 - x0).max(1e-12), (y1 - y0).max(1e-12));
    pts.iter()
        .map(|p| [(p[0] - x0) / w, (p[1] - y0) / h])
        .collect()
}

/// Any 2D template stretched so that its points' bounding box fills
/// `[x0, y0, x1, y1]` (image pixels; the box the user drags around the face:
/// jaw line sides, brow tops, chin). Same number of points as `template`.
pub fn place_in_box(template: &[[f64; 2]], face_box: [f64; 4]) -> Landmarks {
    let [x0, y0, x1, y1] = face_box;
    Landmarks {
        points: normalise_to_unit_box(template)
            .iter()
            .map(|p| [x0 + p[0] * (x1 - x0), y0 + p[1] * (y1 - y0)])
            .collect(),
    }
}

/// iBUG indices of the subject's right eye (image left).
pub const RIGHT_EYE: std::ops::RangeInclusive<usize> = 36..=41;
/// iBUG indices of the subject's left eye (image right).
pub const LEFT_EYE: std::ops::RangeInclusive<usize> = 42..=47;

/// The two eye centres (means of points 36-41 and 42-47): (right, left).
pub fn eye_centres(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mean = |r: std::ops::RangeInclusive<usize>| {
        let n = r.clone().count() as f64;
        let (sx, sy) = r.fold((0.0, 0.0), |(sx, sy), k| {
            (sx + points[k][0], sy + points[k][1])
        });
        [sx / n, sy / n]
    };
    (mean(RIGHT_EYE), mean(LEFT_EYE))
}

/// A 2D similarity transform `p -> [[a, -b], [b, a]] p + t` (rotation,
/// uniform scale `sqrt(a^2 + b^2)`, translation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    pub a: f64,
    pub b: f64,
    pub t: [f64; 2],
}

impl Similarity {
    /// The transform taking `p0` to `q0` and `p1` to `q1` exactly
    /// (`p0 != p1`).
    pub fn from_two_points(p0: [f64; 2], p1: [f64; 2], q0: [f64; 2], q1: [f64; 2]) -> Self {
        let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
        let (ex, ey) = (q1[0] - q0[0], q1[1] - q0[1]);
        let d2 = (dx * dx + dy * dy).max(f64::MIN_POSITIVE);
        // (ex + i ey) / (dx + i dy)
        let a = (ex * dx + ey * dy) / d2;
        let b = (ey * dx - ex * dy) / d2;
        let t = [
            q0[0] - (a * p0[0] - b * p0[1]),
            q0[1] - (b * p0[0] + a * p0[1]),
        ];
        Self { a, b, t }
    }

    /// The least-squares transform taking the points `from` to `to`
    /// (same length, at least two distinct points).
    pub fn fit(from: &[[f64; 2]], to: &[[f64; 2]]) -> Self {
        let n = from.len().min(to.len()).max(1) as f64;
        let mf = from
            .iter()
            .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
        let mt = to
            .iter()
            .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
        let (mut sxx, mut num_a, mut num_b) = (0.0, 0.0, 0.0);
        for (p, q) in from.iter().zip(to) {
            let (ax, ay) = (p[0] - mf[0], p[1] - mf[1]);
            let (bx, by) = (q[0] - mt[0], q[1] - mt[1]);
            sxx += ax * ax + ay * ay;
            num_a += ax * bx + ay * by;
            num_b += ax * by - ay * bx;
        }
        let sxx = sxx.max(f64::MIN_POSITIVE);
        let (a, b) = (num_a / sxx, num_b / sxx);
        let t = [
            mt[0] - (a * mf[0] - b * mf[1]),
            mt[1] - (b * mf[0] + a * mf[1]),
        ];
        Self { a, b, t }
    }

    /// Applies the transform.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.a * p[0] - self.b * p[1] + self.t[0],
            self.b * p[0] + self.a * p[1] + self.t[1],
        ]
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Self {
        let d = (self.a * self.a + self.b * self.b).max(f64::MIN_POSITIVE);
        let (a, b) = (self.a / d, -self.b / d);
        let t = [
            -(a * self.t[0] - b * self.t[1]),
            -(b * self.t[0] + a * self.t[1]),
        ];
        Self { a, b, t }
    }

    /// The uniform scale factor.
    pub fn scale(&self) -> f64 {
        self.a.hypot(self.b)
    }
}

/// The template placed so that its eye centres (means of 36-41 and 42-47)
/// land on the clicked eye centres (image pixels): `right_eye_px` is the
/// subject's right eye (on the image's left). 68 points in image pixels.
pub fn place_from_eyes(
    mean_shape: &[[f64; 2]],
    right_eye_px: [f64; 2],
    left_eye_px: [f64; 2],
) -> Landmarks {
    let (r, l) = eye_centres(mean_shape);
    let s = Similarity::from_two_points(r, l, right_eye_px, left_eye_px);
    Landmarks {
        points: mean_shape.iter().map(|&p| s.apply(p)).collect(),
    }
}
