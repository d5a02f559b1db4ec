//! The fallback that always works: the mean 68-point template placed by a
//! similarity transform from the two eye centres the user clicks, or
//! stretched onto a face box the user drags, and the optional refine step
//! that runs dlib's regression trees from such a placement.
//!
//! Templates are 68 points (iBUG order) in any frame with x right and y down:
//! dlib's mean shape ([`ShapePredictor::mean_shape`], box-normalised) or the
//! face model's frontal template (`fitting::template::mean_template`, unit
//! box). Placed landmarks are image pixels (x right, y down, origin at the
//! top-left pixel's centre).
//!
//! "Right eye" is the subject's right eye, the one on the image's left
//! (iBUG points 36-41); "left eye" is points 42-47.

use image::GrayImage;

use crate::detect::shape_predictor::ShapePredictor;
use crate::detect::{DetectError, FaceBox};
use crate::io::landmarks::Landmarks;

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

/// The template stretched so that its points' bounding box fills
/// `[x0, y0, x1, y1]` (image pixels; the box the user drags around the face:
/// jaw line sides, brow tops, chin). 68 points in image pixels.
pub fn place_in_box(mean_shape: &[[f64; 2]], face_box: [f64; 4]) -> Landmarks {
    crate::fitting::template::place_in_box(mean_shape, face_box)
}

/// Side (pixels) of the face box in the upright working image of
/// [`refine`], before clamping: the face's own size in the image.
const CHIP_MIN_SIDE: f64 = 80.0;
const CHIP_MAX_SIDE: f64 = 600.0;

/// Runs dlib's cascade from a placement (68 points, image pixels), e.g. from
/// [`place_from_eyes`], and returns the refined 68 points (image pixels).
///
/// The face is first made upright: the similarity transform from the model's
/// mean shape (box-normalised) to `initial` gives the face's rotation, scale
/// and position; the image is resampled (bilinear, 0 outside) into an
/// upright working image in which that face box is square and between 80
/// and 600 pixels wide with half a box of margin on each side; the cascade
/// starts from `initial` mapped there, and the result is mapped back. So
/// tilted faces and faces larger or smaller than the detector handles still
/// get points. An `initial` with another number of points than the model's
/// is an error.
pub fn refine(
    predictor: &ShapePredictor,
    image: &GrayImage,
    initial: &Landmarks,
) -> Result<Landmarks, DetectError> {
    if initial.points.len() != predictor.num_parts() {
        return Err(DetectError::PointCount {
            expected: predictor.num_parts(),
            found: initial.points.len(),
        });
    }
    let mean = predictor.mean_shape();
    // Normalised (mean-shape) frame -> image.
    let to_image = Similarity::fit(&mean, &initial.points);
    let side = to_image.scale().clamp(CHIP_MIN_SIDE, CHIP_MAX_SIDE);
    let margin = 0.5 * side;
    let chip_size = (2.0 * side).ceil() as u32;
    // Chip -> normalised: q = (c - margin) / side; chip -> image.
    let chip_to_image = Similarity {
        a: to_image.a / side,
        b: to_image.b / side,
        t: to_image.apply([-margin / side, -margin / side]),
    };
    let chip = resample(image, &chip_to_image, chip_size);
    let chip_box = FaceBox {
        left: margin,
        top: margin,
        right: margin + side,
        bottom: margin + side,
    };
    let image_to_chip = chip_to_image.inverse();
    let start = Landmarks {
        points: initial
            .points
            .iter()
            .map(|&p| image_to_chip.apply(p))
            .collect(),
    };
    let refined = predictor.predict_from(&chip, chip_box, &start)?;
    Ok(Landmarks {
        points: refined
            .points
            .iter()
            .map(|&p| chip_to_image.apply(p))
            .collect(),
    })
}

/// A `size x size` image whose pixel (u, v) is the bilinear sample of
/// `image` at `chip_to_image(u, v)` (pixel centres at integer coordinates;
/// 0 outside the image).
fn resample(image: &GrayImage, chip_to_image: &Similarity, size: u32) -> GrayImage {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let raw = image.as_raw();
    let at = |x: i64, y: i64| -> f64 {
        if x >= 0 && y >= 0 && x < w && y < h {
            raw[(y * w + x) as usize] as f64
        } else {
            0.0
        }
    };
    GrayImage::from_fn(size, size, |u, v| {
        let p = chip_to_image.apply([u as f64, v as f64]);
        let (fx, fy) = (p[0].floor(), p[1].floor());
        let (tx, ty) = (p[0] - fx, p[1] - fy);
        let (x, y) = (fx as i64, fy as i64);
        let top = at(x, y) * (1.0 - tx) + at(x + 1, y) * tx;
        let bottom = at(x, y + 1) * (1.0 - tx) + at(x + 1, y + 1) * tx;
        let value = top * (1.0 - ty) + bottom * ty;
        image::Luma([value.round().clamp(0.0, 255.0) as u8])
    })
}
