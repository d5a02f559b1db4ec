//! The expressions after a fit: the time to compute all 51 ARKit
//! targets of dev caricature 1 with its parts (the expressions' fields are
//! computed once per process, before), the time to write the .glb, and the
//! .glb's size without targets, with them, and with them plus a 10 s
//! 30 fps recording as its animation (printed).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use caricature3d::deformation::BasisSpec;
use caricature3d::deformation::cache::load_or_build;
use caricature3d::expressions::{
    ARKIT_NAMES, ExpressionNames, Transfer, expression_basis, expression_targets, parse_recording,
};
use caricature3d::face_model::FaceModel;
use caricature3d::fitting::{FitPrecomputation, FitSettings};
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::{ExpressionOptions, fit_for_export, write_result_with_expressions};
use criterion::{Criterion, criterion_group, criterion_main};

/// A Live Link Face take of `seconds` at 30 fps: all 52 ARKit weights and
/// the head's and eyes' angles moving.
fn take(seconds: usize) -> String {
    let mut header = vec!["Timecode".to_string(), "BlendShapeCount".to_string()];
    for n in ARKIT_NAMES {
        let mut c = n.chars();
        header.push(c.next().unwrap().to_ascii_uppercase().to_string() + c.as_str());
    }
    for p in ["Head", "LeftEye", "RightEye"] {
        for a in ["Yaw", "Pitch", "Roll"] {
            header.push(format!("{p}{a}"));
        }
    }
    let mut text = header.join(",") + "\n";
    for i in 0..=30 * seconds {
        let t = i as f32 / 30.0;
        let mut row = vec![
            format!("00:00:{:02}:{:02}.000", i / 30, i % 30),
            "61".into(),
        ];
        row.extend((0..52).map(|k| format!("{:.4}", 0.5 + 0.5 * (t + k as f32).sin())));
        row.extend((0..9).map(|k| format!("{:.4}", 0.2 * (2.0 * t + k as f32).sin())));
        text += &(row.join(",") + "\n");
    }
    text
}

fn benches(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let model = FaceModel::open_at(&root.join("../shared/ict-facekit")).expect("ICT-FaceKit");
    let (space, _) = load_or_build(
        &model,
        &BasisSpec::default(),
        &root.join("target/test-cache"),
        &mut |_, _, _| {},
    )
    .expect("space");
    let pre = FitPrecomputation::new(&space);
    let dev = root.join("../shared/caricature-data/dev");
    let landmarks = Landmarks::read(&dev.join("1.txt")).expect("landmarks");
    let image = image::open(dev.join("1.jpg")).expect("image").to_rgba8();
    let size = [image.width(), image.height()];
    let result = fit_for_export(
        &space,
        &pre,
        &landmarks,
        size,
        &FitSettings::default(),
        &|| false,
    )
    .expect("fit");
    let parts = PartsModel::new(&model).expect("parts");
    let t = Instant::now();
    let basis = expression_basis(&space, &model, false).expect("basis");
    eprintln!(
        "expression fields (once per process): {:.0} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    let head = caricature3d::pipeline::head_positions(&space, &result, 1.0).expect("head");

    let mut g = c.benchmark_group("expressions");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("all_targets_after_fit", |b| {
        b.iter(|| {
            expression_targets(
                &space,
                Some(&parts),
                &result,
                &head,
                1.0,
                &basis,
                Transfer::Composed,
                ExpressionNames::Arkit,
            )
            .expect("targets")
        })
    });

    let dir = tempfile::tempdir().expect("temp dir");
    let recording = parse_recording(&take(10), 30.0).expect("take");
    let options = |animation| ExpressionOptions {
        basis: &basis,
        transfer: Transfer::Composed,
        names: ExpressionNames::Arkit,
        animation,
    };
    let write = |name: &str, e: Option<ExpressionOptions>| {
        let path = dir.path().join(name);
        write_result_with_expressions(&path, &space, Some(&parts), &result, &image, 1.0, e)
            .expect("write");
        std::fs::metadata(&path).expect("written").len()
    };
    let plain = write("plain.glb", None);
    let targets = write("targets.glb", Some(options(None)));
    let animated = write("animated.glb", Some(options(Some(&recording))));
    eprintln!(
        "dev 1 .glb with parts: {:.2} MB without targets, {:.2} MB with 51 targets, {:.2} MB with a 10 s 30 fps animation ({} keyframes)",
        plain as f64 / 1e6,
        targets as f64 / 1e6,
        animated as f64 / 1e6,
        recording.frame_count()
    );
    g.bench_function("assemble_targets_and_write_glb", |b| {
        b.iter(|| write("bench.glb", Some(options(None))))
    });
    g.finish();
}

criterion_group! {
    name = group;
    // No plots: criterion's plotters backend finds no font where none is installed.
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(group);
