//! Landmark accuracy on the ten dev caricatures (../shared/caricature-data/dev,
//! read in place): the mean point-to-point error over the 68 points,
//! normalised by the annotated outer-eye distance (points 36 and 45), of
//! (1) the automatic path (SeetaFace box, dlib's trees, one refine pass; the
//! largest face, as `caricature3d detect` takes by default), (2) the
//! fallback from the annotated eye centres (the mean template placed by a
//! similarity), (3) that placement refined by the trees, and (4) the same
//! fallback on the images turned by 30 degrees and (5) on crops in which the
//! face is larger than the image. Each test fails if its
//! figure gets worse than the one recorded here (and in docs/detection.md).

mod detect_support;

use caricature3d::detect::refine::refine;
use caricature3d::detect::{DetectError, DetectOptions, LandmarkDetector, to_dlib_gray};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::landmarks::template::{eye_centres, place_from_eyes};
use image::GrayImage;

use detect_support::{dev_dir, dev_images, normalised_error, predictor};

/// Recorded figures (mean normalised error over the images it applies to).
const AUTO_DETECTED_AT_LEAST: usize = 9;
const AUTO_ERROR_AT_MOST: f64 = 0.0883;
const EYES_ERROR_AT_MOST: f64 = 0.1681;
const EYES_REFINED_ERROR_AT_MOST: f64 = 0.0960;
const TILTED_REFINED_ERROR_AT_MOST: f64 = 0.0976;
const OVERSIZED_REFINED_ERROR_AT_MOST: f64 = 0.1168;

fn load(n: u32) -> (GrayImage, Landmarks) {
    let img = load_image(&dev_dir().join(format!("{n}.jpg"))).expect("dev image");
    let lm = Landmarks::read(&dev_dir().join(format!("{n}.txt"))).expect("dev landmarks");
    (to_dlib_gray(&img), lm)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[test]
fn automatic_landmarks_on_dev_caricatures() {
    let detector = LandmarkDetector::with_predictor(predictor().clone(), DetectOptions::default());
    let mut errors = Vec::new();
    let mut missed = Vec::new();
    for n in dev_images() {
        let (gray, truth) = load(n);
        match detector.detect_gray(&gray) {
            Ok(d) => {
                let e = normalised_error(&d.largest().landmarks.points, &truth.points);
                eprintln!("image {n}: {} face(s), error {e:.4}", d.faces.len());
                errors.push(e);
            }
            Err(DetectError::NoFace { .. }) => {
                eprintln!("image {n}: no face found");
                missed.push(n);
            }
            Err(e) => panic!("{e}"),
        }
    }
    let m = mean(&errors);
    eprintln!(
        "automatic: {} of {} detected (missed {missed:?}), mean normalised error {m:.4}",
        errors.len(),
        errors.len() + missed.len()
    );
    assert!(
        errors.len() >= AUTO_DETECTED_AT_LEAST,
        "fewer faces detected than recorded"
    );
    assert!(
        m <= AUTO_ERROR_AT_MOST,
        "automatic error {m:.4} > recorded {AUTO_ERROR_AT_MOST}"
    );
}

#[test]
fn fallback_from_eye_centres_on_dev_caricatures() {
    let p = predictor();
    let mean_shape = p.mean_shape();
    let (mut placed_err, mut refined_err) = (Vec::new(), Vec::new());
    for n in dev_images() {
        let (gray, truth) = load(n);
        let (right, left) = eye_centres(&truth.points);
        let placed = place_from_eyes(&mean_shape, right, left);
        let (r2, l2) = eye_centres(&placed.points);
        assert!((r2[0] - right[0]).hypot(r2[1] - right[1]) < 1e-9);
        assert!((l2[0] - left[0]).hypot(l2[1] - left[1]) < 1e-9);
        let refined = refine(p, &gray, &placed).unwrap();
        let (e0, e1) = (
            normalised_error(&placed.points, &truth.points),
            normalised_error(&refined.points, &truth.points),
        );
        eprintln!("image {n}: placed {e0:.4}, refined {e1:.4}");
        placed_err.push(e0);
        refined_err.push(e1);
    }
    let (m0, m1) = (mean(&placed_err), mean(&refined_err));
    eprintln!("fallback from eye centres: placed {m0:.4}, refined {m1:.4}");
    assert!(
        m0 <= EYES_ERROR_AT_MOST,
        "placed {m0:.4} > recorded {EYES_ERROR_AT_MOST}"
    );
    assert!(
        m1 <= EYES_REFINED_ERROR_AT_MOST,
        "refined {m1:.4} > recorded {EYES_REFINED_ERROR_AT_MOST}"
    );
}

/// The image turned by `angle` (radians, counter-clockwise on screen) about
/// its centre, bilinear, 0 outside; and the point map.
fn rotate(gray: &GrayImage, angle: f64) -> (GrayImage, impl Fn([f64; 2]) -> [f64; 2]) {
    let (w, h) = gray.dimensions();
    let (cx, cy) = (0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0));
    let (c, s) = (angle.cos(), angle.sin());
    // Forward (source -> rotated), y down: counter-clockwise on screen.
    let fwd = move |p: [f64; 2]| {
        let (x, y) = (p[0] - cx, p[1] - cy);
        [cx + c * x + s * y, cy - s * x + c * y]
    };
    let at = |x: i64, y: i64| -> f64 {
        if x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
            gray.get_pixel(x as u32, y as u32).0[0] as f64
        } else {
            0.0
        }
    };
    let out = GrayImage::from_fn(w, h, |u, v| {
        let (x, y) = (u as f64 - cx, v as f64 - cy);
        let (sx, sy) = (cx + c * x - s * y, cy + s * x + c * y);
        let (fx, fy) = (sx.floor(), sy.floor());
        let (tx, ty) = (sx - fx, sy - fy);
        let (ix, iy) = (fx as i64, fy as i64);
        let top = at(ix, iy) * (1.0 - tx) + at(ix + 1, iy) * tx;
        let bot = at(ix, iy + 1) * (1.0 - tx) + at(ix + 1, iy + 1) * tx;
        image::Luma([(top * (1.0 - ty) + bot * ty).round() as u8])
    });
    (out, fwd)
}

#[test]
fn fallback_on_tilted_dev_caricatures() {
    let p = predictor();
    let mean_shape = p.mean_shape();
    let detector = LandmarkDetector::with_predictor(p.clone(), DetectOptions::default());
    let mut errs = Vec::new();
    let mut detected = 0;
    for n in dev_images() {
        let (gray, truth) = load(n);
        let (turned, map) = rotate(&gray, 30f64.to_radians());
        let truth_t: Vec<[f64; 2]> = truth.points.iter().map(|&q| map(q)).collect();
        let (right, left) = eye_centres(&truth_t);
        let refined = refine(p, &turned, &place_from_eyes(&mean_shape, right, left)).unwrap();
        let e = normalised_error(&refined.points, &truth_t);
        if detector.detect_gray(&turned).is_ok() {
            detected += 1;
        }
        eprintln!("image {n} turned 30 deg: refined from eyes {e:.4}");
        errs.push(e);
    }
    let m = mean(&errs);
    eprintln!(
        "turned 30 degrees: detector found {detected} of {}; fallback refined {m:.4}",
        errs.len()
    );
    assert!(
        m <= TILTED_REFINED_ERROR_AT_MOST,
        "tilted refined {m:.4} > recorded {TILTED_REFINED_ERROR_AT_MOST}"
    );
}

#[test]
fn fallback_on_oversized_dev_caricatures() {
    // Crop each image to the middle of its landmarks' box (10% cut off each
    // side): the face overfills the image, the jaw line lies outside it.
    let p = predictor();
    let mean_shape = p.mean_shape();
    let detector = LandmarkDetector::with_predictor(p.clone(), DetectOptions::default());
    let mut errs = Vec::new();
    let mut detected = 0;
    for n in dev_images() {
        let (gray, truth) = load(n);
        let [x0, y0, x1, y1] = truth.bounding_box();
        let (mx, my) = (0.1 * (x1 - x0), 0.1 * (y1 - y0));
        let (cx0, cy0) = ((x0 + mx).max(0.0) as u32, (y0 + my).max(0.0) as u32);
        let (cw, ch) = ((x1 - x0 - 2.0 * mx) as u32, (y1 - y0 - 2.0 * my) as u32);
        let crop = image::imageops::crop_imm(&gray, cx0, cy0, cw, ch).to_image();
        let truth_c: Vec<[f64; 2]> = truth
            .points
            .iter()
            .map(|q| [q[0] - cx0 as f64, q[1] - cy0 as f64])
            .collect();
        let (right, left) = eye_centres(&truth_c);
        let refined = refine(p, &crop, &place_from_eyes(&mean_shape, right, left)).unwrap();
        let e = normalised_error(&refined.points, &truth_c);
        if detector.detect_gray(&crop).is_ok() {
            detected += 1;
        }
        eprintln!("image {n} cropped to {cw}x{ch}: refined from eyes {e:.4}");
        errs.push(e);
    }
    let m = mean(&errs);
    eprintln!(
        "oversized: detector found {detected} of {}; fallback refined {m:.4}",
        errs.len()
    );
    assert!(
        m <= OVERSIZED_REFINED_ERROR_AT_MOST,
        "oversized refined {m:.4} > recorded {OVERSIZED_REFINED_ERROR_AT_MOST}"
    );
}
