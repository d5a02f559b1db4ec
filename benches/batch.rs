//! `batch`'s throughput: four dev caricatures fitted and written (the
//! textured .glb with parts and expression morph targets, and the report),
//! one after another with two threads per fit (`batch --jobs 1`) against
//! the pool of two workers with one thread per fit (`batch --jobs 2`). The
//! written files are the same (tests/determinism.rs); the ratio of the two
//! is printed from one timed pass of each in the same run.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use caricature3d::deformation::BasisSpec;
use caricature3d::deformation::cache::load_or_build;
use caricature3d::expressions::{ExpressionNames, Transfer, expression_basis};
use caricature3d::face_model::FaceModel;
use caricature3d::fitting::{FitPrecomputation, FitSettings};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::batch::{
    limit_linear_algebra_for_workers, run_in_order, settings_for_workers,
};
use caricature3d::pipeline::{
    ExpressionOptions, fit_for_export, fit_report, write_result_with_expressions,
};
use criterion::{Criterion, criterion_group, criterion_main};

fn benches(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let model = FaceModel::open_at(&root.join("../shared/ict-facekit")).expect("ICT-FaceKit");
    let cache = root.join("target/test-cache");
    let (space, _) =
        load_or_build(&model, &BasisSpec::default(), &cache, &mut |_, _, _| {}).expect("space");
    let pre = FitPrecomputation::new(&space);
    let parts = PartsModel::new(&model).expect("parts");
    let basis = expression_basis(&space, &model, false).expect("expressions");
    let dev = root.join("../shared/caricature-data/dev");
    let images: Vec<(String, PathBuf, PathBuf)> = ["1", "3", "6", "10"]
        .iter()
        .map(|id| {
            (
                id.to_string(),
                dev.join(format!("{id}.jpg")),
                dev.join(format!("{id}.txt")),
            )
        })
        .collect();
    let out = tempfile::tempdir().expect("a temporary folder");

    // What `batch` does per image: read, fit, write the mesh and the report.
    let batch = |workers: usize, out: &Path| {
        let settings = settings_for_workers(&FitSettings::default(), workers);
        if workers > 1 {
            limit_linear_algebra_for_workers(workers);
        } else {
            faer::set_global_parallelism(faer::Par::rayon(0));
        }
        let mut written = 0;
        run_in_order(
            &images,
            workers,
            |(stem, image_path, landmarks_path)| {
                let image = load_image(image_path).expect("image");
                let landmarks = Landmarks::read(landmarks_path).expect("landmarks");
                let size = [image.width(), image.height()];
                let result = fit_for_export(&space, &pre, &landmarks, size, &settings, &|| false)
                    .expect("fit");
                let options = ExpressionOptions {
                    basis: &basis,
                    transfer: Transfer::Composed,
                    names: ExpressionNames::Arkit,
                    animation: None,
                };
                write_result_with_expressions(
                    &out.join(format!("{stem}.glb")),
                    &space,
                    Some(&parts),
                    &result,
                    &image,
                    1.0,
                    Some(options),
                )
                .expect("write");
                let report = fit_report(&space, &result, &landmarks.points, &settings);
                let json = serde_json::to_vec_pretty(&report).expect("report");
                std::fs::write(out.join(format!("{stem}.report.json")), json).expect("write");
            },
            |_, ()| written += 1,
        );
        assert_eq!(written, images.len());
    };

    let timed = |workers: usize| {
        let t = Instant::now();
        batch(workers, out.path());
        t.elapsed().as_secs_f64()
    };
    batch(1, out.path());
    let (sequential_s, parallel_s) = (timed(1), timed(2));
    eprintln!(
        "batch of {}: one after another {:.2} images/s, two workers {:.2} images/s; ratio {:.2}x",
        images.len(),
        images.len() as f64 / sequential_s,
        images.len() as f64 / parallel_s,
        sequential_s / parallel_s
    );

    let mut group = c.benchmark_group("batch");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    group.bench_function("four_images_sequential", |b| {
        b.iter(|| batch(1, out.path()))
    });
    group.bench_function("four_images_two_workers", |b| {
        b.iter(|| batch(2, out.path()))
    });
    group.finish();
    faer::set_global_parallelism(faer::Par::rayon(0));
}

criterion_group! {
    name = all;
    // No plots: criterion's plotters backend panics where no font is installed.
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(all);
