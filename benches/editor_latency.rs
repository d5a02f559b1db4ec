//! Latency from a landmark change to an updated mesh ready for the viewport
//! (fitted, normals and texture coordinates built, in the UI thread's
//! hands), while a point is dragged continuously at 60 changes per second,
//! through the editor's real solver thread (latest request wins, running
//! fits stop at the next step when newer landmarks arrive, warm starts).
//!
//! As in the editor, each change during the drag is a preview solve with
//! `DRAG_ITERATIONS` iterations of Algorithm 1 from the previous solution,
//! and the drag's end the final fit (`caricature3d fit`'s, from w = 0, with
//! the export's textures baked). For each change, the latency is the time
//! until the first mesh answering that change or a newer one arrives; the
//! drag's end also reports the time until the final mesh is on hand. Run:
//! `cargo bench --bench editor_latency` (target: median <= 50 ms on a
//! 2-core machine).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use caricature3d::app::DRAG_ITERATIONS;
use caricature3d::app::solver_worker::viewport_mesh;
use caricature3d::app::solver_worker::{
    SolveKind, SolveRequest, SolverWorker, SpaceSource, WorkerEvent,
};
use caricature3d::deformation::BasisSpec;
use caricature3d::deformation::cache::load_or_build;
use caricature3d::face_model::FaceModel;
use caricature3d::fitting::{FitPrecomputation, FitSettings, FitStart, fit, fit_from};
use caricature3d::landmarks::Landmarks;

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let model = FaceModel::open(None).expect("ICT-FaceKit");
    let (space, _) = load_or_build(
        &model,
        &BasisSpec::default(),
        &root.join("target/test-cache"),
        &mut |_, _, _| {},
    )
    .expect("deformation space");
    let dev = root.join("../shared/caricature-data/dev");
    let landmarks = Landmarks::read(&dev.join("1.txt")).expect("dev landmarks");
    let image = image::open(dev.join("1.jpg")).expect("dev image");
    let image_size = [image.width(), image.height()];
    let space = Arc::new(space);
    let space_for_fits = space.clone();

    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(space), || {});
    // Wait for the space and the first (cold) fit.
    let image = Arc::new(image.to_rgba8());
    let request = |worker: &mut SolverWorker, points: &Landmarks, dragging: bool| {
        let id = worker.next_request_id();
        let mut settings = FitSettings::default();
        let kind = if dragging {
            settings.iterations = DRAG_ITERATIONS;
            SolveKind::Preview
        } else {
            SolveKind::Final
        };
        worker.request_solve(SolveRequest {
            id,
            landmarks: points.clone(),
            image_size,
            settings,
            exaggeration: 1.0,
            kind,
            image: Some(image.clone()),
            changed_at: Instant::now(),
        });
        id
    };
    let first = request(&mut worker, &landmarks, false);
    let cold_ms;
    'wait: loop {
        for event in worker.poll() {
            match event {
                WorkerEvent::Solved(m) if m.id == first => {
                    cold_ms = m.solve_ms;
                    break 'wait;
                }
                WorkerEvent::SolveFailed { message, .. } | WorkerEvent::LoadFailed(message) => {
                    panic!("{message}")
                }
                _ => {}
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }

    for (label, k, step) in [
        ("chin (8)", 8usize, [0.4, 0.6]),
        ("mouth corner (48)", 48, [-0.5, 0.3]),
    ] {
        let mut points = landmarks.clone();
        let mut sent: Vec<(u64, Instant)> = Vec::new();
        let mut latencies_ms = Vec::new();
        let mut complete_ms = Vec::new();
        let mut solve_ms = Vec::new();
        let mut answered = 0usize;
        let mut final_mesh: Option<(f64, f64, f64)> = None;
        let changes = 180; // 3 s at 60 Hz
        let period = Duration::from_micros(16_667);
        let start = Instant::now();
        let mut next_change = start;
        let mut done_sending = false;
        let mut frame = 0;
        loop {
            let now = Instant::now();
            if !done_sending && now >= next_change {
                // Back and forth, as a hand would.
                let dir = if (frame / 45) % 2 == 0 { 1.0 } else { -1.0 };
                points.points[k][0] += dir * step[0];
                points.points[k][1] += dir * step[1];
                frame += 1;
                done_sending = frame >= changes;
                // The last change is the drag's end: the full solve.
                let id = request(&mut worker, &points, !done_sending);
                sent.push((id, Instant::now()));
                next_change += period;
            }
            for event in worker.poll() {
                if let WorkerEvent::Solved(m) = event {
                    let t = Instant::now();
                    while answered < sent.len() && sent[answered].0 <= m.id {
                        let ms = t.duration_since(sent[answered].1).as_secs_f64() * 1e3;
                        latencies_ms.push(ms);
                        if !m.stopped {
                            complete_ms.push(ms);
                        }
                        answered += 1;
                    }
                    if !m.stopped {
                        solve_ms.push(m.solve_ms);
                    }
                    if done_sending && m.is_final() && m.id == sent.last().map_or(0, |s| s.0) {
                        let ms = t.duration_since(sent[sent.len() - 1].1).as_secs_f64() * 1e3;
                        final_mesh = Some((ms, m.solve_ms, m.bake_ms));
                    }
                }
            }
            if done_sending && answered == sent.len() && final_mesh.is_some() {
                break;
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        latencies_ms.sort_by(f64::total_cmp);
        complete_ms.sort_by(f64::total_cmp);
        solve_ms.sort_by(f64::total_cmp);
        println!(
            "drag {label}: {} changes in {:.1} s; latency change -> mesh ready: median {:.1} ms, p90 {:.1} ms, max {:.1} ms; via meshes of fits not cut short: median {:.1} ms ({} of {} changes); fits not cut short: {} with median time {:.1} ms",
            sent.len(),
            start.elapsed().as_secs_f64(),
            percentile(&latencies_ms, 0.5),
            percentile(&latencies_ms, 0.9),
            percentile(&latencies_ms, 1.0),
            percentile(&complete_ms, 0.5),
            complete_ms.len(),
            latencies_ms.len(),
            solve_ms.len(),
            percentile(&solve_ms, 0.5),
        );
        if let Some((ms, fit_ms, bake_ms)) = final_mesh {
            println!(
                "drag {label} end -> final mesh (caricature3d fit's, textures baked): {ms:.1} ms (fit {fit_ms:.1} ms, bake {bake_ms:.1} ms)"
            );
        }
    }
    println!("cold first fit: {cold_ms:.1} ms");

    // One warm fit at a time, for the breakdown.
    let pre = FitPrecomputation::new(&space_for_fits);
    let cold = fit(
        &space_for_fits,
        &pre,
        &landmarks,
        image_size,
        &FitSettings::default(),
        None,
        &|| false,
    )
    .expect("fit");
    let time_ms = |f: &dyn Fn()| {
        let mut v: Vec<f64> = (0..5)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        v.sort_by(f64::total_cmp);
        percentile(&v, 0.5)
    };
    println!(
        "warm-start setup (FitStart::warm; the solver makes it while it waits): blend {:.1} ms, reconstruct {:.1} ms",
        time_ms(&|| {
            space_for_fits.blend(&cold.weights).expect("blend");
        }),
        time_ms(&|| {
            space_for_fits
                .reconstruct(&cold.weights)
                .expect("reconstruct");
        }),
    );
    let mut moved = landmarks.clone();
    moved.points[48][0] += 2.0;
    for iterations in [DRAG_ITERATIONS, FitSettings::default().iterations] {
        let settings = FitSettings {
            iterations,
            ..FitSettings::default()
        };
        let mut totals = Vec::new();
        let mut last = None;
        let start = FitStart::warm(&space_for_fits, &cold.weights).expect("warm start");
        for _ in 0..5 {
            let t = Instant::now();
            let r = fit_from(
                &space_for_fits,
                &pre,
                &moved,
                image_size,
                &settings,
                Some(&start),
                &|| false,
            )
            .expect("fit");
            let (mesh, _) = viewport_mesh(&space_for_fits, &r, 1.0).expect("mesh");
            assert_eq!(mesh.vertex_count(), space_for_fits.vertex_count());
            totals.push(t.elapsed().as_secs_f64() * 1e3);
            last = Some(r.timing_ms);
        }
        totals.sort_by(f64::total_cmp);
        let t = last.unwrap();
        println!(
            "warm fit from a prepared start, {iterations} iteration(s), + viewport mesh: median {:.1} ms (fit total {:.1}: camera {:.1}, P'-step {:.1}, w-step {:.1})",
            percentile(&totals, 0.5),
            t.total_ms,
            t.camera_ms,
            t.p_step_ms,
            t.w_step_ms
        );
    }
}
