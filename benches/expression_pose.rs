//! Slider-to-viewport latency of the editor's Expressions panel: from a new
//! weight to the posed objects ready for the GPU (the weighted sum of the
//! targets' deltas, vertex normals, markers) and, on a headless renderer
//! (lavapipe where there is no GPU), their vertex upload. The targets come
//! from the editor's real solver thread after the final fit of dev
//! caricature 1, as in the editor; the time it took to compute them is
//! printed too. Run: `cargo bench --bench expression_pose` (target: median
//! <= 16 ms, one frame at 60 Hz, on a 2-core machine).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use caricature3d::app::expression_pose::PoseTargets;
use caricature3d::app::solver_worker::{
    SolveKind, SolveRequest, SolvedExpressions, SolvedMesh, SolverWorker, SpaceSource, WorkerEvent,
};
use caricature3d::fitting::FitSettings;
use caricature3d::landmarks::Landmarks;
use caricature3d::render::{GpuContext, MeshRenderer};
use criterion::{Criterion, criterion_group, criterion_main};

/// The editor's final fit of dev caricature 1 and its targets.
fn fitted() -> (Box<SolvedMesh>, Box<SolvedExpressions>) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dev = root.join("../shared/caricature-data/dev");
    let landmarks = Landmarks::read(&dev.join("1.txt")).expect("dev landmarks");
    let image = Arc::new(
        image::open(dev.join("1.jpg"))
            .expect("dev image")
            .to_rgba8(),
    );
    let mut worker = SolverWorker::spawn(
        SpaceSource::Open {
            face_model: Some(root.join("../shared/ict-facekit")),
            cache_dir: root.join("target/test-cache"),
        },
        || {},
    );
    let id = worker.next_request_id();
    worker.request_solve(SolveRequest {
        id,
        landmarks,
        image_size: [image.width(), image.height()],
        settings: FitSettings::default(),
        exaggeration: 1.0,
        kind: SolveKind::Final,
        image: Some(image),
        changed_at: Instant::now(),
    });
    let mut mesh = None;
    let start = Instant::now();
    loop {
        for event in worker.poll() {
            match event {
                WorkerEvent::Solved(m) => mesh = Some(m),
                WorkerEvent::Expressions(e) => {
                    return (mesh.expect("the mesh comes first"), e);
                }
                WorkerEvent::SolveFailed { message, .. }
                | WorkerEvent::LoadFailed(message)
                | WorkerEvent::ExpressionsFailed { message, .. } => panic!("{message}"),
                _ => {}
            }
        }
        assert!(start.elapsed() < Duration::from_secs(600));
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn benches(c: &mut Criterion) {
    let (mesh, solved) = fitted();
    println!(
        "targets of the final fit on the solver thread: {} targets, {:.0} ms (fit {:.0} ms, bake {:.0} ms)",
        solved.targets.names.len(),
        solved.compute_ms,
        mesh.solve_ms,
        mesh.bake_ms
    );
    let start = Instant::now();
    let pose = PoseTargets::new(&solved.targets);
    println!(
        "targets to single precision (once per fit, solver thread): {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
    let jaw = pose
        .names
        .iter()
        .position(|n| n == "jawOpen")
        .expect("jawOpen");
    let lm = mesh.fit.landmark_vertices;
    let vertices: usize = mesh.objects.iter().map(|o| o.mesh.vertex_count()).sum();
    println!("{} objects, {vertices} vertices in all", mesh.objects.len());

    let mut group = c.benchmark_group("expression_pose");
    group.sample_size(50);
    // One slider moved (jawOpen), as a drag gives it a new value per frame.
    let mut weights = vec![0.0f32; pose.names.len()];
    let mut step = 0u32;
    group.bench_function("one_slider", |b| {
        b.iter(|| {
            step += 1;
            weights[jaw] = (step % 100) as f32 / 100.0 + 0.01;
            pose.pose(&mesh.objects, &weights, &lm)
        })
    });
    // Every target non-zero (a recording frame).
    let mut all = vec![0.0f32; pose.names.len()];
    group.bench_function("all_targets", |b| {
        b.iter(|| {
            step += 1;
            for (k, w) in all.iter_mut().enumerate() {
                *w = ((step as usize + k) % 10) as f32 / 20.0 + 0.01;
            }
            pose.pose(&mesh.objects, &all, &lm)
        })
    });
    // One slider, then the vertex upload of every object, as the viewport
    // does (packing and the queue write; the draw is the frame's).
    match GpuContext::headless() {
        Ok(gpu) => {
            let mut renderer = MeshRenderer::new(&gpu);
            for o in &mesh.objects {
                renderer.set_object_topology(&gpu, &o.name, &o.triangles);
            }
            group.bench_function("one_slider_and_upload", |b| {
                b.iter(|| {
                    step += 1;
                    weights[jaw] = (step % 100) as f32 / 100.0 + 0.01;
                    let (objects, markers) = pose.pose(&mesh.objects, &weights, &lm);
                    for o in &objects {
                        renderer
                            .set_object_vertices(&gpu, &o.name, &o.mesh)
                            .expect("upload");
                    }
                    renderer.set_markers(&gpu, &markers);
                    gpu.queue.submit(std::iter::empty());
                })
            });
        }
        Err(e) => println!("no headless GPU ({e}): upload not measured"),
    }
    group.finish();
}

criterion_group! {
    name = expression_pose;
    // No plots: criterion's plotters backend panics where no font is installed.
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(expression_pose);
