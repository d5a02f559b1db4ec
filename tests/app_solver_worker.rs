//! The editor's solver thread on its own: the latest request wins, a running
//! fit stops at its next step when newer landmarks arrive, every result
//! comes with a repaint request, and the thread is named "solver".

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use caricature3d::app::solver_worker::{
    SolveKind, SolveRequest, SolvedMesh, SolverWorker, SpaceSource, WorkerEvent,
};
use caricature3d::fitting::FitSettings;
use caricature3d::landmarks::Landmarks;

fn request(
    worker: &mut SolverWorker,
    landmarks: &Landmarks,
    size: [u32; 2],
    kind: SolveKind,
) -> u64 {
    request_with(worker, landmarks, size, kind, FitSettings::default())
}

fn request_with(
    worker: &mut SolverWorker,
    landmarks: &Landmarks,
    size: [u32; 2],
    kind: SolveKind,
    settings: FitSettings,
) -> u64 {
    let id = worker.next_request_id();
    worker.request_solve(SolveRequest {
        id,
        landmarks: landmarks.clone(),
        image_size: size,
        settings,
        exaggeration: 1.0,
        kind,
        image: None,
        changed_at: Instant::now(),
    });
    id
}

/// Meshes until one answers `id`.
/// Waits (at most `limit`) for the worker's export and unwraps it.
fn wait_for_export(worker: &mut SolverWorker, limit: Duration) {
    let start = Instant::now();
    loop {
        let done = worker.poll().into_iter().find_map(|e| match e {
            WorkerEvent::Exported { result, .. } => Some(result),
            _ => None,
        });
        if let Some(result) = done {
            result.unwrap();
            return;
        }
        assert!(start.elapsed() < limit, "no export");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn meshes_until(worker: &mut SolverWorker, id: u64) -> Vec<SolvedMesh> {
    let start = Instant::now();
    let mut meshes = Vec::new();
    loop {
        for event in worker.poll() {
            match event {
                WorkerEvent::Solved(m) => meshes.push(*m),
                WorkerEvent::SolveFailed { message, .. } | WorkerEvent::LoadFailed(message) => {
                    panic!("{message}")
                }
                _ => {}
            }
        }
        if meshes.last().is_some_and(|m| m.id >= id) {
            return meshes;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no answer to {id}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn the_latest_request_wins_and_a_running_fit_stops_for_newer_landmarks() {
    let (landmarks, size) = common::dev_landmarks_and_size(1);
    let repaints = Arc::new(AtomicUsize::new(0));
    let counter = repaints.clone();
    let names = Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen = names.clone();
    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(common::shared_space()), move || {
        counter.fetch_add(1, Ordering::SeqCst);
        let name = std::thread::current().name().map(str::to_string);
        seen.lock().unwrap().push(name);
    });

    let first = request(&mut worker, &landmarks, size, SolveKind::Final);
    let meshes = meshes_until(&mut worker, first);
    assert_eq!(meshes.len(), 1);
    assert!(!meshes[0].stopped);
    assert!(
        repaints.load(Ordering::SeqCst) >= 2,
        "ready and solved each ask for a repaint"
    );
    assert!(
        names
            .lock()
            .unwrap()
            .iter()
            .all(|n| n.as_deref() == Some("solver"))
    );

    // Ten changes at once: far fewer fits than requests, and the last mesh
    // answers the newest.
    let mut moved = landmarks.clone();
    let mut last = 0;
    for _ in 0..10 {
        moved.points[48][0] += 1.0;
        last = request(&mut worker, &moved, size, SolveKind::Preview);
    }
    let meshes = meshes_until(&mut worker, last);
    assert!(meshes.len() <= 3, "{} meshes for 10 requests", meshes.len());
    assert_eq!(meshes.last().unwrap().id, last);
    assert!(meshes.windows(2).all(|w| w[0].id < w[1].id));
    assert!(!meshes.last().unwrap().stopped);

    // A full fit interrupted by newer landmarks stops at its next step.
    moved.points[8][1] += 15.0;
    let interrupted = request(&mut worker, &moved, size, SolveKind::Final);
    let start = Instant::now();
    while worker.solving() != Some(interrupted) {
        assert!(start.elapsed() < Duration::from_secs(30));
        std::thread::sleep(Duration::from_micros(200));
    }
    std::thread::sleep(Duration::from_millis(5));
    moved.points[8][1] -= 5.0;
    let newest = request(&mut worker, &moved, size, SolveKind::Final);
    let meshes = meshes_until(&mut worker, newest);
    // The older fit's mesh came back (it had done its first P'-step) and was
    // cut short before its last iteration.
    let older = meshes
        .iter()
        .find(|m| m.id == interrupted)
        .expect("the interrupted fit's mesh");
    assert!(older.stopped, "the older fit ran to the end");
    assert!(older.fit.iterations.len() < FitSettings::default().iterations);
    let final_mesh = meshes.last().unwrap();
    assert_eq!(final_mesh.id, newest);
    assert!(
        final_mesh.fit.rms_px.inner < 5.0,
        "{:?}",
        final_mesh.fit.rms_px
    );
}

#[test]
fn final_fits_and_exports_are_what_caricature3d_fit_writes_after_previews() {
    use caricature3d::app::solver_worker::ExportRequest;
    use caricature3d::fitting::FitPrecomputation;
    use caricature3d::pipeline::{fit_for_export, write_result};

    let (image_path, landmark_file) = common::dev_caricature(3);
    let image = Arc::new(caricature3d::io::image_file::load_image(&image_path).unwrap());
    let size = [image.width(), image.height()];
    let landmarks = Landmarks::read(&landmark_file).unwrap();
    let space = common::shared_space();
    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(space.clone()), || {});
    let first = request(&mut worker, &landmarks, size, SolveKind::Final);
    meshes_until(&mut worker, first);
    // A drag's previews, then its end.
    let mut moved = landmarks.clone();
    let mut last = 0;
    for _ in 0..5 {
        moved.points[8][1] += 3.0;
        last = request(&mut worker, &moved, size, SolveKind::Preview);
        std::thread::sleep(Duration::from_millis(20));
    }
    let previews = meshes_until(&mut worker, last);
    assert!(previews.iter().all(|m| !m.is_final()));
    let end = request(&mut worker, &moved, size, SolveKind::Final);
    let shown = meshes_until(&mut worker, end).pop().unwrap();
    assert!(shown.is_final());

    let pre = FitPrecomputation::new(&space);
    let expected = fit_for_export(&space, &pre, &moved, size, &FitSettings::default(), &|| {
        false
    })
    .unwrap();
    let worst =
        common::farthest_shown_vertex_cm(&expected.positions, &shown.face().positions_in_world);
    assert!(worst <= 1e-4 * space.face_width(), "{worst} cm off");

    // The editor's export is byte for byte what the CLI's pipeline writes.
    let dir = tempfile::tempdir().unwrap();
    let ours = dir.path().join("editor.obj");
    assert!(worker.request_export(ExportRequest {
        path: ours.clone(),
        image: image.clone(),
        landmarks: moved.clone(),
        settings: FitSettings::default(),
        exaggeration: 1.0,
        animation: None,
    }));
    wait_for_export(&mut worker, Duration::from_secs(60));
    let cli = dir.path().join("cli.obj");
    write_result(&cli, &space, None, &expected, &image, 1.0).unwrap();
    let text = |p: &std::path::Path| std::fs::read_to_string(p).unwrap().replace("cli", "editor");
    assert!(text(&ours) == text(&cli), "the OBJ files differ");
    assert_eq!(
        std::fs::read(dir.path().join("editor.png")).unwrap(),
        std::fs::read(dir.path().join("cli.png")).unwrap()
    );
}

/// With the face model at hand (as the editor opens it) the editor's GLB
/// export is byte for byte what `caricature3d fit` writes: the head, its
/// parts, and the expressions as ARKit-named morph targets.
#[test]
fn the_editors_glb_export_carries_parts_and_expressions_as_fit_writes_them() {
    use caricature3d::app::solver_worker::ExportRequest;
    use caricature3d::expressions::{ExpressionNames, Transfer, expression_basis};
    use caricature3d::fitting::FitPrecomputation;
    use caricature3d::parts::PartsModel;
    use caricature3d::pipeline::{
        ExpressionOptions, fit_for_export, write_result_with_expressions,
    };

    let (image_path, landmark_file) = common::dev_caricature(1);
    let image = Arc::new(caricature3d::io::image_file::load_image(&image_path).unwrap());
    let size = [image.width(), image.height()];
    let landmarks = Landmarks::read(&landmark_file).unwrap();
    let mut worker = SolverWorker::spawn(
        SpaceSource::Open {
            face_model: Some(common::face_model_path()),
            cache_dir: common::test_cache_dir(),
        },
        || {},
    );
    let start = Instant::now();
    loop {
        let events = worker.poll();
        if events.iter().any(|e| matches!(e, WorkerEvent::Ready(_))) {
            break;
        }
        if let Some(WorkerEvent::LoadFailed(why)) = events
            .iter()
            .find(|e| matches!(e, WorkerEvent::LoadFailed(_)))
        {
            panic!("{why}");
        }
        assert!(start.elapsed() < Duration::from_secs(120), "never ready");
        std::thread::sleep(Duration::from_millis(10));
    }
    let dir_editor = tempfile::tempdir().unwrap();
    let ours = dir_editor.path().join("head.glb");
    assert!(worker.request_export(ExportRequest {
        path: ours.clone(),
        image: image.clone(),
        landmarks: landmarks.clone(),
        settings: FitSettings::default(),
        exaggeration: 1.0,
        animation: None,
    }));
    wait_for_export(&mut worker, Duration::from_secs(120));
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let expected = fit_for_export(
        space,
        &pre,
        &landmarks,
        size,
        &FitSettings::default(),
        &|| false,
    )
    .unwrap();
    let parts = PartsModel::new(common::face_model()).unwrap();
    let basis = expression_basis(space, common::face_model(), false).unwrap();
    let dir_cli = tempfile::tempdir().unwrap();
    let cli = dir_cli.path().join("head.glb");
    write_result_with_expressions(
        &cli,
        space,
        Some(&parts),
        &expected,
        &image,
        1.0,
        Some(ExpressionOptions {
            basis: &basis,
            transfer: Transfer::default(),
            names: ExpressionNames::default(),
            animation: None,
        }),
    )
    .unwrap();
    let ours = std::fs::read(&ours).unwrap();
    assert!(ours == std::fs::read(&cli).unwrap(), "the GLB files differ");
    let text = String::from_utf8_lossy(&ours);
    for needle in [
        "targetNames",
        "jawOpen",
        "eyeBlinkLeft",
        "eye_left",
        "teeth",
    ] {
        assert!(text.contains(needle), "no {needle} in the editor's GLB");
    }
}

/// A drag's previews (one iteration, no w-step) end at the weights they
/// started from, so the worker makes the warm start once, after the fit
/// that moved the weights, and every preview starts from it: each preview
/// is exactly the fit from that start, and no blend and reconstruction
/// (about 15 ms) runs between the drag's changes.
#[test]
fn a_drags_previews_share_one_warm_start() {
    use caricature3d::app::solve_sync::DRAG_ITERATIONS;
    use caricature3d::fitting::{FitPrecomputation, FitStart, fit_from};

    let (landmarks, size) = common::dev_landmarks_and_size(1);
    let space = common::shared_space();
    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(space.clone()), || {});
    let first = request(&mut worker, &landmarks, size, SolveKind::Final);
    let fitted = meshes_until(&mut worker, first).pop().unwrap();
    wait_for_warm_starts(&worker, 1);
    let settings = FitSettings {
        iterations: DRAG_ITERATIONS,
        ..FitSettings::default()
    };
    let mut moved = landmarks.clone();
    let mut previews = Vec::new();
    for _ in 0..4 {
        moved.points[48][0] += 2.0;
        let id = request_with(
            &mut worker,
            &moved,
            size,
            SolveKind::Preview,
            settings.clone(),
        );
        let mesh = meshes_until(&mut worker, id).pop().unwrap();
        assert_eq!(mesh.id, id);
        previews.push((moved.clone(), mesh));
    }
    assert_eq!(worker.warm_starts_made(), 1, "a preview remade the start");
    let warm = FitStart::warm(&space, &fitted.fit.weights).unwrap();
    let pre = FitPrecomputation::new(&space);
    for (marks, mesh) in &previews {
        assert!(mesh.fit.weights.same_bits(&fitted.fit.weights));
        let expected =
            fit_from(&space, &pre, marks, size, &settings, Some(&warm), &|| false).unwrap();
        assert!(
            expected.positions == mesh.fit.positions,
            "a preview differs"
        );
    }
    // A final fit moves the weights: the next drag gets a new start.
    let end = request(&mut worker, &moved, size, SolveKind::Final);
    meshes_until(&mut worker, end);
    wait_for_warm_starts(&worker, 2);
}

/// Waits (at most 30 s) until the worker has made `count` warm starts.
fn wait_for_warm_starts(worker: &SolverWorker, count: usize) {
    let start = Instant::now();
    while worker.warm_starts_made() < count {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "{} warm starts made, waiting for {count}",
            worker.warm_starts_made()
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The viewport draws the textured head as the export writes it: with the
/// texture's seam split (the 58 copies after ICT's 11,248 vertices, at
/// the same places and with the same normals as their originals), so no
/// triangle's texture coordinates jump across the texture and no streak
/// runs down the back of the head in the editor.
#[test]
fn the_viewport_draws_the_head_with_its_seam_split() {
    let (image_path, landmark_file) = common::dev_caricature(1);
    let image = Arc::new(caricature3d::io::image_file::load_image(&image_path).unwrap());
    let size = [image.width(), image.height()];
    let landmarks = Landmarks::read(&landmark_file).unwrap();
    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(common::shared_space()), || {});
    let id = worker.next_request_id();
    worker.request_solve(SolveRequest {
        id,
        landmarks,
        image_size: size,
        settings: FitSettings::default(),
        exaggeration: 1.0,
        kind: SolveKind::Final,
        image: Some(image),
        changed_at: Instant::now(),
    });
    let shown = meshes_until(&mut worker, id).pop().unwrap();
    let head = &shown.objects[0];
    assert!(
        head.texture.is_some(),
        "a final fit with its image is textured"
    );
    let n = head.mesh.vertex_count();
    let (drawn, triangles) = head.drawn();
    assert_eq!(drawn.vertex_count(), n + 58);
    let seams = head.seams.as_ref().unwrap();
    for (j, &k) in seams.copy_of.iter().enumerate() {
        assert_eq!(
            drawn.positions_in_world[n + j],
            drawn.positions_in_world[k as usize]
        );
        assert_eq!(
            drawn.normals_in_world[n + j],
            drawn.normals_in_world[k as usize]
        );
    }
    let widest = triangles
        .iter()
        .map(|t| {
            let u = t.map(|k| drawn.uv[k as usize][0]);
            u.iter().copied().fold(f32::MIN, f32::max) - u.iter().copied().fold(f32::MAX, f32::min)
        })
        .fold(0.0, f32::max);
    assert!(
        widest < 0.25,
        "a drawn triangle spans {widest} of the texture"
    );
    // Without the seam the same head has triangles across the whole texture.
    let plain = head
        .triangles
        .iter()
        .filter(|t| {
            let u = t.map(|k| head.mesh.uv[k as usize][0]);
            u.iter().copied().fold(f32::MIN, f32::max) - u.iter().copied().fold(f32::MAX, f32::min)
                > 0.25
        })
        .count();
    assert!(plain > 0);
}
