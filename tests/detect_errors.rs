//! A missing model, an unreadable model and an image without a face each
//! give a clear error, and the eye-click / face-box fallback still works.

mod detect_support;

use std::path::PathBuf;

use caricature3d::detect::refine::refine;
use caricature3d::detect::{
    DetectError, DetectOptions, LandmarkDetector, ShapePredictor, detect_landmarks, to_dlib_gray,
};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::template::{eye_centres, place_from_eyes, place_in_box};
use image::{GrayImage, RgbaImage};

fn options(model: PathBuf) -> DetectOptions {
    DetectOptions {
        model_path: Some(model),
        ..DetectOptions::default()
    }
}

fn astronaut() -> RgbaImage {
    load_image(&detect_support::fixture_dir().join("astronaut_face.png")).unwrap()
}

#[test]
fn missing_model_names_the_path_and_the_package() {
    let path = PathBuf::from("/nonexistent/dir/shape_predictor_68_face_landmarks.dat");
    let e = detect_landmarks(&astronaut(), &options(path.clone())).unwrap_err();
    assert!(
        matches!(&e, DetectError::ModelMissing { tried } if tried == &vec![path]),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("/nonexistent/dir/shape_predictor_68_face_landmarks.dat"),
        "{msg}"
    );
    assert!(
        msg.contains("libdlib-data") && msg.contains("/usr/share/dlib"),
        "{msg}"
    );
    assert!(msg.contains("no commercial use"), "{msg}");
}

#[test]
fn unreadable_or_corrupt_models_are_told_apart_from_missing() {
    let dir = tempfile::tempdir().unwrap();
    // Not a dlib file at all.
    let junk = dir.path().join("junk.dat");
    std::fs::write(&junk, b"this is not a shape predictor\n").unwrap();
    // The real model cut short.
    let real = std::fs::read(detect_support::predictor().path()).unwrap();
    let truncated = dir.path().join("truncated.dat");
    std::fs::write(&truncated, &real[..3_000_000]).unwrap();
    // A wrong version number.
    let mut versioned = real[..1000].to_vec();
    versioned[1] = 7;
    let wrong_version = dir.path().join("version.dat");
    std::fs::write(&wrong_version, &versioned).unwrap();
    // A directory where the file should be.
    let as_dir = dir.path().join("model.dat");
    std::fs::create_dir(&as_dir).unwrap();
    let empty = dir.path().join("empty.dat");
    std::fs::write(&empty, b"").unwrap();
    for (path, expect) in [
        (&junk, "not a valid"),
        (&truncated, "ends early"),
        (&wrong_version, "version 7"),
        (&as_dir, "unreadable"),
        (&empty, "ends early"),
    ] {
        let e = LandmarkDetector::new(options(path.clone()))
            .err()
            .expect("must fail");
        assert!(
            matches!(e, DetectError::ModelUnreadable { .. }),
            "{path:?}: {e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&path.display().to_string()) && msg.contains(expect),
            "{msg}"
        );
        assert!(ShapePredictor::load(path).is_err());
    }
}

#[test]
fn image_without_a_face_is_no_face() {
    let detector = LandmarkDetector::with_predictor(
        detect_support::predictor().clone(),
        DetectOptions::default(),
    );
    let flat = RgbaImage::from_pixel(300, 240, image::Rgba([120, 130, 140, 255]));
    let e = detector.detect(&flat).unwrap_err();
    assert!(
        matches!(
            e,
            DetectError::NoFace {
                width: 300,
                height: 240
            }
        ),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "no face found in the 300x240 image");
    // Too small for the detector's window: also no face, not a panic.
    let tiny = RgbaImage::from_pixel(30, 20, image::Rgba([0, 0, 0, 255]));
    assert!(matches!(
        detector.detect(&tiny),
        Err(DetectError::NoFace { .. })
    ));
}

#[test]
fn fallback_places_the_template_without_a_detection() {
    let p = detect_support::predictor();
    let mean = p.mean_shape();
    // From the eye centres: the template's eye centres land on the clicks.
    let placed = place_from_eyes(&mean, [80.0, 120.0], [150.0, 100.0]);
    assert_eq!(placed.points.len(), 68);
    let (r, l) = eye_centres(&placed.points);
    assert!((r[0] - 80.0).abs() < 1e-9 && (r[1] - 120.0).abs() < 1e-9);
    assert!((l[0] - 150.0).abs() < 1e-9 && (l[1] - 100.0).abs() < 1e-9);
    // The mouth is below the eyes (y down) and between them.
    let mouth = placed.points[51];
    assert!(
        mouth[1] > 120.0 && mouth[0] > 80.0 && mouth[0] < 170.0,
        "{mouth:?}"
    );
    // From a box: the points' bounding box is the box.
    let boxed = place_in_box(&mean, [10.0, 20.0, 110.0, 150.0]);
    let b = boxed.bounding_box();
    for (got, want) in b.iter().zip([10.0, 20.0, 110.0, 150.0]) {
        assert!((got - want).abs() < 1e-9, "{b:?}");
    }
    // Refining on an image with no face still gives 68 finite points.
    let flat = GrayImage::from_pixel(300, 240, image::Luma([128]));
    let r = refine(p, &flat, &placed).unwrap();
    assert!(
        r.points.len() == 68
            && r.points
                .iter()
                .all(|q| q[0].is_finite() && q[1].is_finite())
    );
}

#[test]
fn refine_from_clicked_eyes_finds_the_astronauts_landmarks() {
    // dlib's own points in its detector's box are the reference; clicking
    // their eye centres and refining must land close to them.
    let p = detect_support::predictor();
    let gray = to_dlib_gray(&astronaut());
    let reference = p.predict(
        &gray,
        caricature3d::detect::FaceBox {
            left: 56.0,
            top: 66.0,
            right: 145.0,
            bottom: 156.0,
        },
    );
    let (r, l) = eye_centres(&reference.points);
    // Clicks a few pixels off.
    let placed = place_from_eyes(
        &p.mean_shape(),
        [r[0] + 2.0, r[1] - 1.5],
        [l[0] - 1.0, l[1] + 2.0],
    );
    let refined = refine(p, &gray, &placed).unwrap();
    let before = detect_support::normalised_error(&placed.points, &reference.points);
    let after = detect_support::normalised_error(&refined.points, &reference.points);
    eprintln!("astronaut: placed {before:.4}, refined {after:.4}");
    assert!(
        after < before,
        "refining made it worse: {before:.4} -> {after:.4}"
    );
    assert!(after < 0.05, "refined error {after:.4}");
}
