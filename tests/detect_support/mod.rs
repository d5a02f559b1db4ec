//! Shared by the tests/detect_*.rs tests: the dlib model (loaded once per
//! test binary), fixture paths and the landmark error measure.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::OnceLock;

use caricature3d::detect::ShapePredictor;
use caricature3d::detect::shape_predictor::locate_model;

/// The fixtures made by tools/record_dlib_reference.py.
pub fn fixture_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/detect")
}

/// The ten dev caricatures (research use only: read in place, never copied).
pub fn dev_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/caricature-data/dev")
}

/// dlib's model, from the default places (CI installs Debian's libdlib-data).
pub fn predictor() -> &'static ShapePredictor {
    static P: OnceLock<ShapePredictor> = OnceLock::new();
    P.get_or_init(|| {
        let path =
            locate_model(None).unwrap_or_else(|e| panic!("these tests need dlib's model: {e}"));
        ShapePredictor::load(&path).unwrap_or_else(|e| panic!("{e}"))
    })
}

/// The dev image numbers (N.jpg with N.txt), sorted.
pub fn dev_images() -> Vec<u32> {
    let mut v: Vec<u32> = std::fs::read_dir(dev_dir())
        .expect("../shared/caricature-data/dev is readable")
        .filter_map(|e| {
            let p = e.ok()?.path();
            if p.extension()? == "jpg" {
                p.file_stem()?.to_str()?.parse().ok()
            } else {
                None
            }
        })
        .collect();
    v.sort();
    v
}

/// Outer-eye distance of annotated landmarks (points 36 and 45).
pub fn outer_eye_distance(points: &[[f64; 2]]) -> f64 {
    (points[36][0] - points[45][0]).hypot(points[36][1] - points[45][1])
}

/// Mean point-to-point distance over the 68 points, over the outer-eye
/// distance of `truth`.
pub fn normalised_error(found: &[[f64; 2]], truth: &[[f64; 2]]) -> f64 {
    assert_eq!(found.len(), 68);
    assert_eq!(truth.len(), 68);
    let mean = found
        .iter()
        .zip(truth)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .sum::<f64>()
        / 68.0;
    mean / outer_eye_distance(truth)
}
