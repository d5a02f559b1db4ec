//! What each fuzz target does with its input, shared by the libFuzzer
//! targets (`fuzz_targets/*.rs`, nightly) and the corpus replay test
//! (`tests/fuzz_corpus.rs`, stable), so both run the same code.
//!
//! Each driver hands the bytes to the library's own entry point (a `pub`
//! function that parses from bytes) and, where the input was accepted,
//! checks what a caller relies on: no panic, no hang, no unbounded memory,
//! and the properties asserted below.

use std::path::Path;

use caricature3d::deformation::{Weights, cache};
use caricature3d::detect::{FaceBox, ShapePredictor};
use caricature3d::expressions::recording::parse_recording;
use caricature3d::face_model::{
    FaceModel, FaceModelSource, parse_landmark_sets, parse_obj_bytes, part_geometry, triangulate,
};
use caricature3d::io::image_file::{MAX_DIMENSION, decode_image};
use caricature3d::io::landmarks::LandmarkFormat;
use caricature3d::landmarks::{LANDMARK_COUNT, Landmarks};

/// What a target does with one input.
pub type Driver = fn(&[u8]);

/// Every target: its name (the binary, `fuzz/corpus/<name>/`) and driver.
pub const TARGETS: &[(&str, Driver)] = &[
    ("landmarks_txt", landmarks_txt),
    ("landmarks_pts", landmarks_pts),
    ("landmarks_json", landmarks_json),
    ("session", session),
    ("obj", obj),
    ("ict_zip", ict_zip),
    ("deformation_cache", deformation_cache),
    ("dlib_model", dlib_model),
    ("image", image),
    ("recording", recording),
];

pub fn landmarks_txt(data: &[u8]) {
    landmarks(data, LandmarkFormat::Plain, "fuzz.txt");
}

pub fn landmarks_pts(data: &[u8]) {
    landmarks(data, LandmarkFormat::Pts, "fuzz.pts");
}

pub fn landmarks_json(data: &[u8]) {
    landmarks(data, LandmarkFormat::Json, "fuzz.json");
}

/// Accepted landmarks are 68 finite points, and what the library writes
/// for them reads back as the same points.
fn landmarks(data: &[u8], format: LandmarkFormat, name: &str) {
    let path = Path::new(name);
    let Ok(lm) = Landmarks::parse_bytes(data, format, path) else {
        return;
    };
    assert_eq!(lm.points.len(), LANDMARK_COUNT);
    assert!(lm.points.iter().flatten().all(|v| v.is_finite()));
    let text = lm.to_text(format, Some([640, 480]));
    let back = Landmarks::parse_bytes(text.as_bytes(), format, path)
        .expect("the library reads what it writes");
    for (a, b) in lm.points.iter().flatten().zip(back.points.iter().flatten()) {
        // .pts stores 1-based values: exact up to the rounding of +-1.
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
            "{a} read back as {b}"
        );
    }
    let _ = lm.validate(640, 480);
}

/// An accepted session holds 68 finite landmarks and usable settings.
#[cfg(feature = "editor")]
pub fn session(data: &[u8]) {
    use caricature3d::app::session::Session;
    let Ok(s) = Session::parse_bytes(data, Path::new("fuzz.session.json")) else {
        return;
    };
    assert_eq!(s.landmarks().points.len(), LANDMARK_COUNT);
    let settings = s.settings.fit_settings();
    assert!(settings.lambda > 0.0 && settings.iterations >= 1);
}

/// Sessions are the editor's files: a build without the `editor` feature
/// (the core's `cargo test --no-default-features`) has no session parser.
#[cfg(not(feature = "editor"))]
pub fn session(_data: &[u8]) {}

/// An accepted OBJ triangulates, and any vertex range of it cuts out.
pub fn obj(data: &[u8]) {
    let Ok(geometry) = parse_obj_bytes(data, "fuzz.obj") else {
        return;
    };
    let n = geometry.positions.len();
    let triangles = triangulate(&geometry.polygons, n, "fuzz.obj")
        .expect("the reader checks polygon sizes and indices");
    assert!(triangles.iter().flatten().all(|&v| (v as usize) < n));
    for range in [
        0..n as u32,
        0..(n as u32).div_ceil(2),
        (n as u32 / 2)..n as u32,
    ] {
        if let Ok(part) = part_geometry(&geometry, range.clone(), "fuzz.obj") {
            assert_eq!(part.positions.len(), range.len());
            assert_eq!(part.uv.len(), range.len());
        }
    }
}

/// ICT-FaceKit's zip: listing, reading entries, the README's landmark
/// lists and the whole import must only ever fail with an error.
pub fn ict_zip(data: &[u8]) {
    let path = Path::new("fuzz.zip");
    let Ok(source) = FaceModelSource::from_zip_bytes(data.to_vec(), path) else {
        return;
    };
    let _ = source.fingerprint();
    if let Ok(readme) = source.read_readme() {
        let _ = parse_landmark_sets(&readme);
    }
    if let Ok(names) = source.mesh_names() {
        for name in names.iter().take(4) {
            if let Ok(text) = source.read_model_file(&format!("{name}.obj")) {
                let _ = parse_obj_bytes(text.as_bytes(), name);
            }
        }
    }
    let _ = source.read_model_file("vertex_indices.json");
    if let Ok(model) = FaceModel::from_source(source) {
        for name in model.expression_names.iter().take(2) {
            let _ = model.load_positions(name);
        }
    }
}

/// The deformation-space cache's payload decoder (the checksummed header
/// would stop mutations before it), then the whole file's check. A space
/// that loads blends and reconstructs at zero weights or says why not.
pub fn deformation_cache(data: &[u8]) {
    if let Ok(space) = cache::space_from_payload(data) {
        let w = Weights::zeros(space.basis_len());
        let _ = space.blend(&w);
        let _ = space.reconstruct(&w);
    }
    let _ = cache::load_bytes(data, 0);
}

/// dlib's .dat reader; a model that reads runs on a small image.
pub fn dlib_model(data: &[u8]) {
    let Ok(predictor) = ShapePredictor::from_bytes(data, Path::new("fuzz.dat")) else {
        return;
    };
    let image = image::GrayImage::from_fn(32, 24, |x, y| image::Luma([(7 * x + 13 * y) as u8]));
    let face_box = FaceBox::from_xywh(4.0, 3.0, 24.0, 18.0);
    let lm = predictor.predict(&image, face_box);
    assert_eq!(lm.points.len(), predictor.num_parts());
}

/// The image loader: a decoded image is within the limits and not empty.
pub fn image(data: &[u8]) {
    if let Ok(img) = decode_image(data, Path::new("fuzz.img")) {
        assert!(img.width() >= 1 && img.height() >= 1);
        assert!(img.width() <= MAX_DIMENSION && img.height() <= MAX_DIMENSION);
    }
}

/// Face-capture recordings (Live Link Face or plain CSV, UTF-8 text, as
/// `read_recording` hands them over): an accepted one has one time per
/// frame, non-decreasing, a full weight table of finite values, and finite
/// samples anywhere.
pub fn recording(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(r) = parse_recording(text, 30.0) else {
        return;
    };
    assert_eq!(r.weights.len(), r.frame_count() * r.target_names.len());
    assert!(r.times_s.windows(2).all(|w| w[0] <= w[1]));
    assert!(r.weights.iter().chain(&r.times_s).all(|v| v.is_finite()));
    let names: Vec<String> = r
        .target_names
        .iter()
        .cloned()
        .chain(["eyeBlink_L".to_string(), "nothing".to_string()])
        .collect();
    let end = r.duration_s();
    for t_s in [-1.0, 0.0, 0.5 * end, end, end + 1.0] {
        let w = r.weights_at(t_s, &names);
        assert_eq!(w.len(), names.len());
        assert!(w.iter().all(|v| v.is_finite()));
    }
}
