//! The refine step of the fallback: dlib's regression trees run from a
//! placement of the mean template ([`crate::landmarks::template`]: from the
//! two eye centres the user clicks or a face box the user drags), on an
//! upright resampled chip of the face.

use image::GrayImage;

use crate::detect::shape_predictor::ShapePredictor;
use crate::detect::{DetectError, FaceBox};
use crate::landmarks::Landmarks;
use crate::landmarks::template::Similarity;

/// Side (pixels) of the face box in the upright working image of
/// [`refine`], before clamping: the face's own size in the image.
const CHIP_MIN_SIDE: f64 = 80.0;
const CHIP_MAX_SIDE: f64 = 600.0;

/// Runs dlib's cascade from a placement (68 points, image pixels), e.g. from
/// [`crate::landmarks::template::place_from_eyes`], and returns the refined 68 points (image pixels).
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
