//! Detection and prediction time for one image: SeetaFace on the 200x200
//! astronaut fixture and on a 800x800 enlargement, dlib's cascade in a box,
//! a refine pass, and the whole `LandmarkDetector::detect`. Needs dlib's
//! model (Debian's libdlib-data or $CARICATURE3D_DLIB_MODEL).

use std::hint::black_box;
use std::path::Path;

use caricature3d::detect::refine::refine;
use caricature3d::detect::{
    DetectOptions, DetectorSettings, FaceBox, FaceDetector, LandmarkDetector, ShapePredictor,
    locate_model, to_dlib_gray,
};
use caricature3d::io::image_file::load_image;
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/detect/astronaut_face.png");
    let rgba = load_image(&fixture).expect("fixture");
    let gray = to_dlib_gray(&rgba);
    let big_rgba = image::imageops::resize(&rgba, 800, 800, image::imageops::FilterType::Triangle);
    let big = to_dlib_gray(&big_rgba);
    let detector = FaceDetector::new(DetectorSettings::default());
    c.bench_function("seetaface 200x200", |b| {
        b.iter(|| black_box(detector.detect(&gray)))
    });
    c.bench_function("seetaface 800x800", |b| {
        b.iter(|| black_box(detector.detect(&big)))
    });

    let path = match locate_model(None) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("skipping the predictor benchmarks: {e}");
            return;
        }
    };
    let t = std::time::Instant::now();
    let predictor = ShapePredictor::load(&path).expect("model");
    eprintln!(
        "loading {}: {:.2} s",
        path.display(),
        t.elapsed().as_secs_f64()
    );
    let face_box = FaceBox {
        left: 56.0,
        top: 66.0,
        right: 145.0,
        bottom: 156.0,
    };
    c.bench_function("dlib cascade, one face", |b| {
        b.iter(|| black_box(predictor.predict(&gray, face_box)))
    });
    let first = predictor.predict(&gray, face_box);
    c.bench_function("refine pass, one face", |b| {
        b.iter(|| black_box(refine(&predictor, &gray, &first).unwrap()))
    });
    let full = LandmarkDetector::with_predictor(predictor, DetectOptions::default());
    c.bench_function("detect 200x200 (box + 68 points)", |b| {
        b.iter(|| black_box(full.detect(&rgba).expect("a face")))
    });
    c.bench_function("detect 800x800 (box + 68 points)", |b| {
        b.iter(|| black_box(full.detect(&big_rgba).expect("a face")))
    });
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotters backend panics where no font is installed.
    config = Criterion::default().sample_size(20).without_plots();
    targets = bench
}
criterion_main!(benches);
