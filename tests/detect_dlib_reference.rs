//! The Rust predictor reproduces dlib's own output: the 68 points dlib's
//! Python package (dlib-bin) gave on the fixture images and boxes recorded by
//! tools/record_dlib_reference.py, to 0.01 px. dlib's Python API rounds
//! every point to whole pixels (floor(v + 0.5)), so the points are compared
//! after the same rounding (and must be equal), and the unrounded points
//! must lie within half a pixel of dlib's.

mod detect_support;

use caricature3d::detect::shape_predictor::round_like_dlib;
use caricature3d::detect::{FaceBox, to_dlib_gray};
use caricature3d::io::image_file::load_image;
use serde_json::Value;

fn reference() -> Value {
    let path = detect_support::fixture_dir().join("dlib_reference.json");
    serde_json::from_str(&std::fs::read_to_string(&path).expect("fixture")).expect("valid JSON")
}

#[test]
fn model_is_the_one_the_fixtures_were_recorded_with() {
    let r = reference();
    let p = detect_support::predictor();
    let bytes = std::fs::metadata(p.path()).expect("model file").len();
    assert_eq!(
        bytes,
        r["model_bytes"].as_u64().unwrap(),
        "{} differs from the model the fixtures were recorded with",
        p.path().display()
    );
    assert_eq!(p.num_parts(), 68);
    assert_eq!(p.num_levels(), 15);
    assert_eq!(p.trees_per_level(), 500);
    // The mean shape is box-normalised: it lies within about the unit box.
    for q in p.mean_shape() {
        assert!(
            (-0.2..1.2).contains(&q[0]) && (-0.2..1.2).contains(&q[1]),
            "{q:?}"
        );
    }
}

#[test]
fn predictor_reproduces_dlib_points() {
    let r = reference();
    let p = detect_support::predictor();
    let mut compared = 0usize;
    let mut worst_unrounded = 0.0f64;
    for img in r["images"].as_array().unwrap() {
        let file = img["file"].as_str().unwrap();
        let rgba = load_image(&detect_support::fixture_dir().join(file)).expect("fixture image");
        assert_eq!(rgba.width() as u64, img["width"].as_u64().unwrap());
        let gray = to_dlib_gray(&rgba);
        for case in img["cases"].as_array().unwrap() {
            let b: Vec<f64> = case["box"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let face_box = FaceBox {
                left: b[0],
                top: b[1],
                right: b[2],
                bottom: b[3],
            };
            let expected: Vec<[f64; 2]> = case["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|q| [q[0].as_f64().unwrap(), q[1].as_f64().unwrap()])
                .collect();
            let found = p.predict(&gray, face_box);
            let rounded = round_like_dlib(&found);
            assert_eq!(found.points.len(), 68);
            for (k, (a, e)) in rounded.points.iter().zip(&expected).enumerate() {
                let d = (a[0] - e[0]).abs().max((a[1] - e[1]).abs());
                assert!(
                    d <= 0.01,
                    "{file} box {b:?} ({}) point {k}: ours {a:?} (unrounded {:?}), dlib {e:?}",
                    case["input"],
                    found.points[k]
                );
            }
            for (a, e) in found.points.iter().zip(&expected) {
                worst_unrounded = worst_unrounded.max((a[0] - e[0]).abs().max((a[1] - e[1]).abs()));
            }
            compared += 68;
        }
    }
    assert!(
        worst_unrounded <= 0.5 + 1e-9,
        "unrounded {worst_unrounded} px from dlib"
    );
    assert!(compared >= 68 * 19, "only {compared} points compared");
    eprintln!("{compared} points equal to dlib's; unrounded within {worst_unrounded:.3} px");
}

#[test]
fn the_cascade_moves_the_mean_shape_to_the_face() {
    // Guards against a predictor that ignores the image: on the photo the
    // points move away from the mean shape placed in the box, and on a flat
    // image they end elsewhere.
    let p = detect_support::predictor();
    let rgba = load_image(&detect_support::fixture_dir().join("astronaut_face.png")).unwrap();
    let gray = to_dlib_gray(&rgba);
    let face_box = FaceBox {
        left: 56.0,
        top: 66.0,
        right: 145.0,
        bottom: 156.0,
    };
    let a = p.predict(&gray, face_box);
    let start: Vec<[f64; 2]> = p
        .mean_shape()
        .iter()
        .map(|q| [56.0 + q[0] * 89.0, 66.0 + q[1] * 90.0])
        .collect();
    let moved = a
        .points
        .iter()
        .zip(&start)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .sum::<f64>()
        / 68.0;
    assert!(
        moved > 1.0,
        "the cascade moved the points by only {moved} px"
    );
    let flat = image::GrayImage::from_pixel(200, 200, image::Luma([128]));
    let c = p.predict(&flat, face_box);
    let apart = a
        .points
        .iter()
        .zip(&c.points)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .sum::<f64>()
        / 68.0;
    assert!(
        apart > 1.0,
        "the image content moved the points by only {apart} px"
    );
}
