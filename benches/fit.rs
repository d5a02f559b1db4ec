//! A full fit (Algorithm 1, the paper's settings) of the 11,248-vertex head to
//! a dev caricature, and its parts. The faithful plain path (dense-Jacobian
//! LM, refactoring every iteration) runs once in the same run for the ratio
//! and both final energies. Then the texture steps on that fit: the head's
//! bake (seen, mirrored, the unseen skin's fill) and the whole assembly
//! (the bake, the parts placed, the teeth fitted to a drawn grin on dev 13,
//! the eyes' and mouth's bakes), and the drawn head's segmentation
//! (GrabCut seeded by the landmarks, the split into hair, skin, clothes).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use caricature3d::deformation::cache::load_or_build;
use caricature3d::deformation::reconstruct::deformation_rhs;
use caricature3d::deformation::{BasisSpec, Weights};
use caricature3d::face_model::FaceModel;
use caricature3d::fitting::p_step::{LandmarkTerm, p_step_refactor, p_step_woodbury};
use caricature3d::fitting::texture::bake_texture;
use caricature3d::fitting::{FitPrecomputation, FitSettings, estimate_camera, fit};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::assemble_head;
use caricature3d::segmentation::segment_drawn_head;
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec2;

fn benches(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let model = FaceModel::open_at(&root.join("../shared/ict-facekit")).expect("ICT-FaceKit");
    let cache = root.join("target/test-cache");
    let (space, _) =
        load_or_build(&model, &BasisSpec::default(), &cache, &mut |_, _, _| {}).expect("space");
    // As `fit` prepares it: the space correction's Gram table read from the
    // cache folder, so the first fast fit below is a fresh process's.
    let pre = FitPrecomputation::cached(&space, &cache);
    let dev = root.join("../shared/caricature-data/dev");
    let landmarks = Landmarks::read(&dev.join("1.txt")).expect("landmarks");
    let (w, h) = image::image_dimensions(dev.join("1.jpg")).expect("image");
    let size = [w, h];

    // The plain path, once, for the comparison.
    let fast = fit(
        &space,
        &pre,
        &landmarks,
        size,
        &FitSettings::default(),
        None,
        &|| false,
    )
    .expect("fit");
    let t = Instant::now();
    let plain = fit(
        &space,
        &pre,
        &landmarks,
        size,
        &FitSettings::plain(),
        None,
        &|| false,
    )
    .expect("plain fit");
    let plain_ms = t.elapsed().as_secs_f64() * 1e3;
    let last = |r: &caricature3d::fitting::FitResult| {
        r.iterations.last().map(|i| i.e_def).unwrap_or(f64::NAN)
    };
    eprintln!(
        "plain path: {plain_ms:.0} ms (camera {:.1}, P'-step {:.1}, w-step {:.1}), final E_def {:.5}, RMS {:.4} px",
        plain.timing_ms.camera_ms,
        plain.timing_ms.p_step_ms,
        plain.timing_ms.w_step_ms,
        last(&plain),
        plain.rms_px.all
    );
    eprintln!(
        "fast path:  {:.0} ms (camera {:.1}, P'-step {:.1}, w-step {:.1}), final E_def {:.5}, RMS {:.4} px; ratio {:.1}x",
        fast.timing_ms.total_ms,
        fast.timing_ms.camera_ms,
        fast.timing_ms.p_step_ms,
        fast.timing_ms.w_step_ms,
        last(&fast),
        fast.rms_px.all,
        plain_ms / fast.timing_ms.total_ms
    );

    let mut group = c.benchmark_group("fit");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    group.bench_function("full_fit_dev1", |b| {
        b.iter(|| {
            fit(
                &space,
                &pre,
                &landmarks,
                size,
                &FitSettings::default(),
                None,
                &|| false,
            )
            .expect("fit")
        })
    });
    // The same fit without the reach limit's check (one crossing-pair pass
    // over the head; dev 1's head has none, so nothing is held back).
    let unlimited = FitSettings {
        reach_limit: false,
        ..FitSettings::default()
    };
    group.bench_function("full_fit_dev1_without_reach_limit", |b| {
        b.iter(|| fit(&space, &pre, &landmarks, size, &unlimited, None, &|| false).expect("fit"))
    });
    let targets: Vec<DVec2> = landmarks
        .points
        .iter()
        .map(|p| DVec2::new(p[0], -p[1]))
        .collect();
    let points: Vec<_> = space
        .landmark_sets()
        .landmarks
        .iter()
        .map(|&v| space.reference().positions[v as usize])
        .collect();
    group.bench_function("camera", |b| {
        b.iter(|| estimate_camera(&points, &targets, h as f64))
    });
    let camera = estimate_camera(&points, &targets, h as f64);
    let t = space
        .blend(&Weights::zeros(space.basis_len()))
        .expect("blend")
        .gradients();
    let term = LandmarkTerm {
        camera: &camera,
        vertices: &space.landmark_sets().landmarks,
        targets_up: &targets,
        weight: 100.0,
    };
    let anchor = space.reference().positions[space.anchor()];
    group.bench_function("p_step_woodbury", |b| {
        b.iter(|| {
            let rhs = deformation_rhs(&space.reference().positions, space.edge_weights(), &t);
            p_step_woodbury(&space, &pre.green, rhs, anchor, &term)
        })
    });
    group.bench_function("p_step_refactor", |b| {
        b.iter(|| {
            let rhs = deformation_rhs(&space.reference().positions, space.edge_weights(), &t);
            p_step_refactor(&space, &rhs, anchor, &term).expect("solve")
        })
    });
    group.finish();

    let mut group = c.benchmark_group("texture");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    let parts = PartsModel::new(&model).expect("parts");
    for n in [1, 13] {
        let image = load_image(&dev.join(format!("{n}.jpg"))).expect("image");
        let landmarks = Landmarks::read(&dev.join(format!("{n}.txt"))).expect("landmarks");
        let size = [image.width(), image.height()];
        let result = fit(
            &space,
            &pre,
            &landmarks,
            size,
            &FitSettings::default(),
            None,
            &|| false,
        )
        .expect("fit");
        let reference = space.reference();
        group.bench_function(format!("bake_head_texture_dev{n}"), |b| {
            b.iter(|| bake_texture(&reference.positions, &reference.triangles, &result, &image))
        });
        group.bench_function(format!("assemble_head_dev{n}"), |b| {
            b.iter(|| assemble_head(&space, Some(&parts), &result, &image, 1.0).expect("assemble"))
        });
        group.bench_function(format!("segment_drawn_head_dev{n}"), |b| {
            b.iter(|| segment_drawn_head(&image, &landmarks.points).expect("segment"))
        });
    }
    group.finish();
}

criterion_group! {
    name = all;
    // No plots: criterion's plotters backend panics where no font is installed.
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(all);
