//! The editor's Expressions panel through egui_kittest with the real wgpu
//! renderer (lavapipe where there is no GPU) and the real face model (its
//! parts and expressions): the jawOpen slider opens the preview's mouth
//! without a refit, "Reset" returns to the fitted mesh exactly, presets pose
//! it, the pose follows a new exaggeration k (with that k's own targets,
//! those the export writes), and Play follows a loaded recording.

mod common;

use std::time::{Duration, Instant};

use caricature3d::app::solver_worker::SpaceSource;
use caricature3d::app::{EditorApp, EditorOptions};
use caricature3d::expressions::{ExpressionNames, Transfer, expression_basis, expression_targets};
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::head_positions;
use egui::Vec2;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

const SIZE: [f32; 2] = [1200.0, 720.0];

fn harness() -> Harness<'static, EditorApp> {
    let (image, landmarks) = common::dev_caricature(1);
    let options = EditorOptions {
        image: Some(image),
        landmarks: Some(landmarks),
        space: SpaceSource::Open {
            face_model: Some(common::face_model_path()),
            cache_dir: common::test_cache_dir(),
        },
        autosave_path: None,
    };
    Harness::builder()
        .with_size(Vec2::from(SIZE))
        .wgpu()
        .build_eframe(move |cc| EditorApp::new(cc, options))
}

/// Steps until the solver is idle with the final fit on show and the
/// Expressions panel holds that mesh's own targets.
fn wait_targets(harness: &mut Harness<'_, EditorApp>) {
    let start = Instant::now();
    loop {
        harness.step();
        let app = harness.state().view();
        if app.is_idle()
            && app
                .last_mesh()
                .is_some_and(|m| app.expressions().has_targets_for(m))
        {
            harness.step();
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no targets: errors {:?}",
            app.errors()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn viewport_pixels(harness: &mut Harness<'_, EditorApp>) -> image::RgbaImage {
    let rect = harness
        .state()
        .view()
        .viewport()
        .expect("a viewport")
        .rect();
    let full = harness.render().expect("kittest render");
    let ppp = full.width() as f32 / SIZE[0];
    image::imageops::crop_imm(
        &full,
        (rect.min.x * ppp) as u32,
        (rect.min.y * ppp) as u32,
        (rect.width() * ppp) as u32,
        (rect.height() * ppp) as u32,
    )
    .to_image()
}

/// The box (pixels of `viewport_pixels`, padded by `pad`) around the
/// shown landmark vertices `range`.
fn landmark_box(
    harness: &Harness<'_, EditorApp>,
    image: &image::RgbaImage,
    range: std::ops::Range<usize>,
    pad: f32,
) -> [u32; 4] {
    let app = harness.state().view();
    let viewport = app.viewport().unwrap();
    let (w, h) = (image.width() as f32, image.height() as f32);
    let clip = viewport.camera.clip_from_world(w / h);
    let markers = &app.last_mesh().unwrap().markers_in_world;
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for m in &markers[range] {
        let p = clip.project_point3(glam::Vec3::from_array(*m));
        let (x, y) = ((p.x + 1.0) * 0.5 * w, (1.0 - p.y) * 0.5 * h);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    let clamp = |v: f32, m: f32| v.clamp(0.0, m - 1.0) as u32;
    [
        clamp(x0 - pad, w),
        clamp(y0 - pad, h),
        clamp(x1 + pad, w),
        clamp(y1 + pad, h),
    ]
}

fn changed_in(a: &image::RgbaImage, b: &image::RgbaImage, [x0, y0, x1, y1]: [u32; 4]) -> usize {
    let mut n = 0;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (p, q) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
            if p.iter().zip(q.iter()).any(|(u, v)| u.abs_diff(*v) > 16) {
                n += 1;
            }
        }
    }
    n
}

/// The shown objects' positions, by name.
fn shown_positions(harness: &Harness<'_, EditorApp>) -> Vec<(String, Vec<[f32; 3]>)> {
    harness
        .state()
        .view()
        .viewport()
        .unwrap()
        .shown_objects()
        .iter()
        .map(|o| (o.name.clone(), o.mesh.positions_in_world.clone()))
        .collect()
}

fn fitted_positions(harness: &Harness<'_, EditorApp>) -> Vec<(String, Vec<[f32; 3]>)> {
    harness
        .state()
        .view()
        .last_mesh()
        .unwrap()
        .objects
        .iter()
        .map(|o| (o.name.clone(), o.mesh.positions_in_world.clone()))
        .collect()
}

/// Drags slider `name` (its group opened first) to its right end.
fn drag_slider_to_one(harness: &mut Harness<'_, EditorApp>, group: &str, name: &str) {
    if harness
        .query_by_role_and_label(Role::Slider, name)
        .is_none()
    {
        harness.get_by_label(group).click();
        harness.step();
    }
    let rect = harness.get_by_role_and_label(Role::Slider, name).rect();
    let from = rect.left_center();
    let to = rect.right_center() + Vec2::new(20.0, 0.0);
    harness.hover_at(from);
    harness.step();
    harness.drag_at(from);
    harness.step();
    for i in 1..=4 {
        harness.hover_at(from + (to - from) * (i as f32 / 4.0));
        harness.step();
    }
    harness.drop_at(to);
    harness.step();
}

#[test]
fn the_jaw_open_slider_opens_the_preview_mouth_without_a_refit_and_reset_returns_exactly() {
    let mut harness = harness();
    wait_targets(&mut harness);
    let app = harness.state().view();
    assert!(app.errors().is_empty(), "{:?}", app.errors());
    assert_eq!(app.expressions().names().len(), 51, "the ARKit targets");
    let names = app.expressions().names().to_vec();
    assert!(names.iter().any(|n| n == "jawOpen"));
    harness.get_by_label("Expressions").click();
    harness.step();
    // No pointer drawn over the pictures compared.
    harness.remove_cursor();
    for _ in 0..3 {
        harness.step();
    }
    let neutral = fitted_positions(&harness);
    assert_eq!(shown_positions(&harness), neutral);
    let before = viewport_pixels(&mut harness);
    before
        .save(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("target/app_expressions_neutral.png"),
        )
        .unwrap();
    let rect = harness.state().view().viewport().unwrap().rect();
    let meshes = harness.state().view().meshes_received();
    let request = harness.state().view().last_request_id();
    let uploads = harness
        .state()
        .view()
        .viewport()
        .unwrap()
        .vertex_upload_count();

    drag_slider_to_one(&mut harness, "Jaw", "jawOpen");
    let app = harness.state().view();
    assert_eq!(app.expressions().weight("jawOpen"), Some(1.0));
    // No refit: no new request, no new mesh from the solver; the pose was
    // uploaded (and drawn, as the pixels below are the last frame's).
    assert_eq!(app.last_request_id(), request, "a solve was requested");
    assert_eq!(app.meshes_received(), meshes, "the solver sent a mesh");
    assert!(!app.status().stopped);
    assert!(app.viewport().unwrap().vertex_upload_count() > uploads);
    let shown = shown_positions(&harness);
    let lm = &app.last_mesh().unwrap().fit.landmark_vertices;
    let face = &shown[0].1;
    let gap = |p: &[[f32; 3]]| {
        glam::Vec3::from_array(p[lm[62] as usize])
            .distance(glam::Vec3::from_array(p[lm[66] as usize]))
    };
    let eye_distance = glam::Vec3::from_array(neutral[0].1[lm[36] as usize])
        .distance(glam::Vec3::from_array(neutral[0].1[lm[45] as usize]));
    assert!(
        gap(face) - gap(&neutral[0].1) > 0.25 * eye_distance,
        "the inner lips part by {} cm (outer-eye distance {eye_distance} cm)",
        gap(face) - gap(&neutral[0].1)
    );
    // The lower teeth come along.
    let teeth = shown.iter().position(|(n, _)| n == "teeth").expect("teeth");
    assert_ne!(shown[teeth].1, neutral[teeth].1, "the teeth did not move");

    assert_eq!(app.viewport().unwrap().rect(), rect, "the 3D view moved");
    let after = viewport_pixels(&mut harness);
    after
        .save(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("target/app_expressions_jaw_open.png"),
        )
        .unwrap();
    let mouth = landmark_box(&harness, &before, 48..68, 6.0);
    // The forehead: from the brows up by half the mouth box's height (no
    // markers, no silhouette there), only sub-pixel moves of the global
    // reconstruction.
    let brows = landmark_box(&harness, &before, 17..27, 0.0);
    let lift = (mouth[3] - mouth[1]) / 2;
    let forehead = [
        brows[0],
        brows[1].saturating_sub(lift + 8),
        brows[2],
        brows[1] - 8,
    ];
    let area = |[x0, y0, x1, y1]: [u32; 4]| ((x1 - x0 + 1) * (y1 - y0 + 1)) as usize;
    let at_mouth = changed_in(&before, &after, mouth);
    let at_forehead = changed_in(&before, &after, forehead);
    assert!(
        at_mouth * 5 > area(mouth),
        "{at_mouth} of {} pixels changed at the mouth {mouth:?}",
        area(mouth)
    );
    assert!(
        at_forehead * 50 < area(forehead),
        "{at_forehead} of {} pixels changed on the forehead {forehead:?}",
        area(forehead)
    );

    // Reset: exactly the fitted mesh and the same picture again.
    harness.get_by_label("Reset").click();
    harness.step();
    assert!(harness.state().view().expressions().is_neutral());
    assert_eq!(shown_positions(&harness), neutral);
    harness.remove_cursor();
    harness.step();
    let reset = viewport_pixels(&mut harness);
    reset
        .save(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("target/app_expressions_reset.png"),
        )
        .unwrap();
    assert_eq!(
        changed_in(
            &before,
            &reset,
            [0, 0, before.width() - 1, before.height() - 1]
        ),
        0
    );
    assert_eq!(harness.state().view().last_request_id(), request);
}

#[test]
fn presets_pose_the_preview_and_a_new_exaggeration_gets_its_own_targets() {
    let mut harness = harness();
    wait_targets(&mut harness);
    harness.get_by_label("Expressions").click();
    harness.step();
    harness.step();
    let neutral = fitted_positions(&harness);
    harness.get_by_label("Smile").click();
    harness.step();
    let app = harness.state().view();
    assert_eq!(app.expressions().weight("mouthSmileLeft"), Some(0.8));
    assert_eq!(app.expressions().weight("jawOpen"), Some(0.0));
    let lm = app.last_mesh().unwrap().fit.landmark_vertices;
    let smiling = shown_positions(&harness);
    // Both mouth corners (48, 54) go up (+y).
    for corner in [48, 54] {
        let v = lm[corner] as usize;
        let lift = smiling[0].1[v][1] - neutral[0].1[v][1];
        assert!(lift > 0.05, "corner {corner} rose {lift} cm");
    }
    // "O" replaces the pose: the smile is gone.
    harness.get_by_label("O").click();
    harness.step();
    let app = harness.state().view();
    assert_eq!(app.expressions().weight("mouthSmileLeft"), Some(0.0));
    assert_eq!(app.expressions().weight("mouthFunnel"), Some(0.6));

    // k = 1.5: the mesh rebuilt without a refit, the pose on it at once,
    // then that head's own targets: the preview is then the exported head
    // at k plus the export's targets at k with these weights.
    let request = app.last_request_id();
    harness.state_mut().settings.exaggeration = 1.5;
    let start = Instant::now();
    loop {
        harness.step();
        let app = harness.state().view();
        if let Some(m) = app.last_mesh()
            && (m.exaggeration - 1.5).abs() < 1e-12
            && app.expressions().has_targets_for(m)
        {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "{:?}",
            app.errors()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    harness.step();
    let app = harness.state().view();
    let mesh = app.last_mesh().unwrap();
    assert_eq!(mesh.solve_ms, 0.0, "a refit ran");
    assert!(app.last_request_id() >= request);
    let model = common::face_model();
    let space = common::space();
    let parts = PartsModel::new(model).unwrap();
    let basis = expression_basis(space, model, false).unwrap();
    let head = head_positions(space, &mesh.fit, 1.5).unwrap();
    // The export's head: with its lips and lids moved as the fit found.
    let (image_path, _) = common::dev_caricature(1);
    let image = caricature3d::io::image_file::load_image(&image_path).unwrap();
    let moves = caricature3d::pipeline::bake_head_textures(space, Some(&parts), &mesh.fit, &image)
        .unwrap()
        .head_moves;
    let mut exported = head.clone();
    moves.apply(&mut exported);
    let targets = expression_targets(
        space,
        Some(&parts),
        &mesh.fit,
        &head,
        1.5,
        &basis,
        Transfer::default(),
        ExpressionNames::default(),
    )
    .unwrap();
    let weights = app.expressions().weights();
    assert_eq!(targets.names, app.expressions().names());
    let shown = shown_positions(&harness);
    let mut worst = 0.0f64;
    for (i, p) in exported.iter().enumerate() {
        let mut q = *p;
        for (k, w) in weights.iter().enumerate() {
            q += f64::from(*w) * targets.head[k][i];
        }
        worst = worst.max(q.distance(glam::Vec3::from_array(shown[0].1[i]).as_dvec3()));
    }
    assert!(
        worst < 1e-3,
        "the preview is {worst} cm from the export's pose"
    );
}

/// The solver thread alone: a final fit's mesh comes first, then its
/// targets, exactly those the export writes; a newer request while they are
/// computed stops them (its mesh comes before any targets), and a preview's
/// mesh owes none.
#[test]
fn the_solver_thread_sends_each_final_fits_targets_after_its_mesh_and_a_newer_request_stops_them() {
    use caricature3d::app::solver_worker::{SolveKind, SolveRequest, SolverWorker, WorkerEvent};
    use caricature3d::fitting::FitSettings;
    use caricature3d::landmarks::Landmarks;
    use std::sync::Arc;

    let (image_path, landmark_file) = common::dev_caricature(1);
    let image = Arc::new(caricature3d::io::image_file::load_image(&image_path).unwrap());
    let landmarks = Landmarks::read(&landmark_file).unwrap();
    let mut worker = SolverWorker::spawn(
        SpaceSource::Open {
            face_model: Some(common::face_model_path()),
            cache_dir: common::test_cache_dir(),
        },
        || {},
    );
    let request = |worker: &mut SolverWorker, kind: SolveKind, dx: f64| {
        let id = worker.next_request_id();
        let mut points = landmarks.clone();
        points.points[8][0] += dx;
        let mut settings = FitSettings::default();
        if kind == SolveKind::Preview {
            settings.iterations = 1;
        }
        worker.request_solve(SolveRequest {
            id,
            landmarks: points,
            image_size: [image.width(), image.height()],
            settings,
            exaggeration: 1.0,
            kind,
            image: Some(image.clone()),
            changed_at: Instant::now(),
        });
        id
    };
    let mut events = Vec::new();
    let mut next = |worker: &mut SolverWorker| -> WorkerEvent {
        let start = Instant::now();
        loop {
            events.extend(worker.poll());
            if let Some(i) = events.iter().position(|e| {
                matches!(e, WorkerEvent::Solved(_) | WorkerEvent::Expressions(_))
                    || matches!(
                        e,
                        WorkerEvent::SolveFailed { .. } | WorkerEvent::LoadFailed(_)
                    )
                    || matches!(e, WorkerEvent::ExpressionsFailed { .. })
            }) {
                return events.remove(i);
            }
            assert!(start.elapsed() < Duration::from_secs(300), "no event");
            std::thread::sleep(Duration::from_millis(1));
        }
    };
    // A final fit, then at once (while its targets are computed) a preview.
    let first = request(&mut worker, SolveKind::Final, 0.0);
    let WorkerEvent::Solved(mesh) = next(&mut worker) else {
        panic!("the mesh comes first")
    };
    assert_eq!(mesh.id, first);
    let preview = request(&mut worker, SolveKind::Preview, 3.0);
    let WorkerEvent::Solved(m) = next(&mut worker) else {
        panic!("the preview's mesh comes before any targets")
    };
    assert_eq!(m.id, preview);
    // The next final fit: its mesh, then its targets (none for the others).
    let last = request(&mut worker, SolveKind::Final, 0.0);
    let WorkerEvent::Solved(mesh) = next(&mut worker) else {
        panic!("a mesh")
    };
    assert_eq!(mesh.id, last);
    let WorkerEvent::Expressions(solved) = next(&mut worker) else {
        panic!("the targets follow the final mesh")
    };
    assert_eq!(solved.id, last);
    assert!(Arc::ptr_eq(&solved.fit, &mesh.fit));
    let space = common::space();
    let parts = PartsModel::new(common::face_model()).unwrap();
    let basis = expression_basis(space, common::face_model(), false).unwrap();
    let head = head_positions(space, &mesh.fit, 1.0).unwrap();
    let expected = expression_targets(
        space,
        Some(&parts),
        &mesh.fit,
        &head,
        1.0,
        &basis,
        Transfer::default(),
        ExpressionNames::default(),
    )
    .unwrap();
    assert!(*solved.targets == expected, "not the export's targets");
    // The head of those targets is the head on show, its lips and lids
    // moved as the fit found.
    let mut head = head;
    caricature3d::pipeline::bake_head_textures(space, Some(&parts), &mesh.fit, &image)
        .unwrap()
        .head_moves
        .apply(&mut head);
    let face = &mesh.objects[0].mesh.positions_in_world;
    assert!(
        head.iter()
            .zip(face)
            .all(|(p, q)| p.as_vec3().to_array() == *q)
    );
}

/// A plain CSV recording of two seconds: the jaw opens and closes, the left
/// eye blinks, the smile grows.
const TAKE: &str = "time,jawOpen,eyeBlinkLeft,mouthSmileLeft,UnknownColumn
0.0,0.0,0.0,0.0,7
0.5,0.8,0.0,0.2,7
1.0,0.2,1.0,0.4,7
1.5,0.6,0.0,0.6,7
2.0,0.0,0.0,0.8,7
";

#[test]
fn play_follows_a_loaded_recording_over_frames_and_a_bad_recording_is_one_error() {
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("take.csv");
    std::fs::write(&take, TAKE).unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time,jawOpen\n0,0\n0.5,wide\n").unwrap();
    let mut harness = harness();
    wait_targets(&mut harness);
    let request = harness.state().view().last_request_id();
    let meshes = harness.state().view().meshes_received();

    // A malformed recording: one error, nothing loaded.
    harness.state_mut().open_recording(&bad);
    harness.step();
    let app = harness.state().view();
    assert!(app.expressions().recording().is_none());
    assert_eq!(app.errors().len(), 1, "{:?}", app.errors());
    assert!(
        app.errors()[0].contains("not a number"),
        "{:?}",
        app.errors()
    );

    // The recording: loaded paused at its first frame, the panel open.
    harness.state_mut().open_recording(&take);
    harness.step();
    harness.step();
    let app = harness.state().view();
    let recording = app.expressions().recording().expect("loaded").clone();
    assert_eq!(recording.frame_count(), 5);
    assert!(app.expressions().open);
    assert!(app.notice().unwrap().contains("1 unknown columns ignored"));
    let names = app.expressions().names().to_vec();
    assert_eq!(
        app.expressions().weights(),
        recording.weights_at(0.0, &names)
    );
    assert!(!app.expressions().is_playing());

    // Play: each frame (kittest's 0.25 s steps) poses the recording's
    // weights at the playback time, and the preview follows.
    harness.get_by_label("Play").click();
    harness.step();
    let mut frames = Vec::new();
    for _ in 0..4 {
        harness.step();
        let app = harness.state().view();
        let t = app.expressions().playback_time_s().unwrap();
        let weights = app.expressions().weights().to_vec();
        assert_eq!(weights, recording.weights_at(t, &names), "at {t} s");
        frames.push((t, weights, shown_positions(&harness)[0].1.clone()));
    }
    for pair in frames.windows(2) {
        let ((t0, w0, face0), (t1, w1, face1)) = (&pair[0], &pair[1]);
        assert!(
            (t1 - t0 - 0.25).abs() < 1e-4,
            "the playback went from {t0} to {t1} s in one 0.25 s frame"
        );
        assert_ne!(w0, w1, "the pose did not change from {t0} to {t1} s");
        assert_ne!(
            face0, face1,
            "the preview did not change from {t0} to {t1} s"
        );
    }
    let jaw = names.iter().position(|n| n == "jawOpen").unwrap();
    assert!(
        frames.iter().any(|(_, w, _)| w[jaw] > 0.3),
        "the jaw never opened"
    );
    // Pause holds the frame; still no refit.
    harness.get_by_label("Pause").click();
    harness.step();
    let held = harness
        .state()
        .view()
        .expressions()
        .playback_time_s()
        .unwrap();
    harness.step();
    harness.step();
    let app = harness.state().view();
    assert!(!app.expressions().is_playing());
    assert_eq!(app.expressions().playback_time_s(), Some(held));
    assert_eq!(app.last_request_id(), request, "a solve was requested");
    assert_eq!(app.meshes_received(), meshes, "the solver sent a mesh");

    // The exports carry the recording: the GLB as one animation over its
    // two seconds; an OBJ (no morph targets) is written without it.
    let glb = dir.path().join("head.glb");
    let obj = dir.path().join("head.obj");
    for path in [&glb, &obj] {
        harness.state_mut().export(path);
        let start = Instant::now();
        while !harness
            .state()
            .view()
            .notice()
            .is_some_and(|n| n.starts_with("exported"))
        {
            harness.step();
            let app = harness.state().view();
            // Only the bad recording's.
            assert_eq!(app.errors().len(), 1, "{:?}", app.errors());
            assert!(start.elapsed() < Duration::from_secs(120), "no export");
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(path.is_file());
    }
    let bytes = std::fs::read(&glb).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let animations = json["animations"].as_array().expect("an animation");
    assert_eq!(animations.len(), 1);
    let input = animations[0]["samplers"][0]["input"].as_u64().unwrap() as usize;
    let times = &json["accessors"][input];
    assert_eq!(times["count"].as_u64(), Some(5), "one keyframe per row");
    let end = times["max"][0].as_f64().unwrap();
    assert!((end - 2.0).abs() < 1e-6, "the animation ends at {end} s");
}

/// The pose is part of the session: Save session writes the panel's
/// non-zero weights, and the reopened session poses the preview again once
/// the refit's targets arrive, the same mesh as before saving.
#[test]
fn a_saved_session_keeps_the_expression_pose_and_reopening_it_poses_the_preview() {
    let mut harness = harness();
    wait_targets(&mut harness);
    harness.get_by_label("Expressions").click();
    harness.step();
    drag_slider_to_one(&mut harness, "Jaw", "jawOpen");
    harness.step();
    let posed = shown_positions(&harness);
    assert_ne!(
        posed,
        fitted_positions(&harness),
        "the slider posed nothing"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("posed.session.json");
    assert!(harness.state_mut().save_session(&path));
    let saved = caricature3d::app::session::Session::read(&path).unwrap();
    assert_eq!(
        saved.expression_pose,
        std::collections::BTreeMap::from([("jawOpen".to_string(), 1.0f32)])
    );
    drop(harness);

    let options = EditorOptions {
        image: Some(path),
        landmarks: None,
        space: SpaceSource::Open {
            face_model: Some(common::face_model_path()),
            cache_dir: common::test_cache_dir(),
        },
        autosave_path: None,
    };
    let mut harness = Harness::builder()
        .with_size(Vec2::from(SIZE))
        .wgpu()
        .build_eframe(move |cc| EditorApp::new(cc, options));
    wait_targets(&mut harness);
    for _ in 0..3 {
        harness.step();
    }
    let app = harness.state().view();
    assert!(app.errors().is_empty(), "{:?}", app.errors());
    assert_eq!(app.expressions().weight("jawOpen"), Some(1.0));
    assert_eq!(
        app.expressions()
            .weights()
            .iter()
            .filter(|&&w| w != 0.0)
            .count(),
        1
    );
    assert_eq!(shown_positions(&harness), posed);
}

/// A take with the head turned and the left eye looking aside (constant
/// angles, no blendshape weight).
const TURN_TAKE: &str =
    "time,jawOpen,HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll
0.0,0.0,0.4,0.1,0.05,0.3,-0.1,0.0
5.0,0.0,0.4,0.1,0.05,0.3,-0.1,0.0
";

/// A recording's head and eye angles turn the preview as the exported
/// animation turns its nodes: the whole head about the centre of its
/// bounding box, the left eyeball about its own centre first; a slider
/// takes the pose over and the turns go.
#[test]
fn a_recordings_head_and_eye_angles_turn_the_preview_as_the_export_does() {
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("turn.csv");
    std::fs::write(&take, TURN_TAKE).unwrap();
    let mut harness = harness();
    wait_targets(&mut harness);
    let neutral = fitted_positions(&harness);
    harness.state_mut().open_recording(&take);
    harness.step();
    harness.step();
    assert!(harness.state().view().expressions().is_neutral());
    let shown = shown_positions(&harness);

    use glam::{EulerRot, Quat, Vec3};
    let head_q = Quat::from_euler(EulerRot::YXZ, 0.4, 0.1, 0.05);
    let eye_q = Quat::from_euler(EulerRot::YXZ, 0.3, -0.1, 0.0);
    let face = &neutral[0].1;
    let (lo, hi) = face.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(Vec3::from(*p)), hi.max(Vec3::from(*p))),
    );
    let pivot = 0.5 * (lo + hi);
    let turned = |p: [f32; 3], centre: Option<(Quat, Vec3)>| {
        let mut v = Vec3::from(p);
        if let Some((q, c)) = centre {
            v = c + q * (v - c);
        }
        pivot + head_q * (v - pivot)
    };
    let worst = |a: &[[f32; 3]], b: &[[f32; 3]]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| Vec3::from(*x).distance(Vec3::from(*y)))
            .fold(0.0f32, f32::max)
    };
    for ((name, shown), (neutral_name, neutral)) in shown.iter().zip(&neutral) {
        assert_eq!(name, neutral_name);
        let eye = (name == "eye_left").then(|| {
            let parts = caricature3d::parts::PartsModel::new(common::face_model()).unwrap();
            let centre = caricature3d::parts::eyeball_centre(
                &neutral
                    .iter()
                    .map(|p| Vec3::from(*p).as_dvec3())
                    .collect::<Vec<_>>(),
                &parts
                    .part(caricature3d::parts::PartKind::EyeLeft)
                    .unwrap()
                    .geometry
                    .triangles,
            );
            (eye_q, centre.as_vec3())
        });
        let expected: Vec<[f32; 3]> = neutral.iter().map(|&p| turned(p, eye).to_array()).collect();
        let error = worst(shown, &expected);
        assert!(error < 1e-3, "{name}: {error} cm from the turned object");
    }
    // Positive yaw turns the face towards +x (the subject's left).
    let lm = &harness
        .state()
        .view()
        .last_mesh()
        .unwrap()
        .fit
        .landmark_vertices;
    let nose = lm[30] as usize;
    assert!(shown[0].1[nose][0] > neutral[0].1[nose][0] + 1.0);
    // The left eyeball turned within the head: its points moved relative to
    // the face's, the right one's did not.
    let relative = |objects: &[(String, Vec<[f32; 3]>)], name: &str| {
        let o = &objects.iter().find(|(n, _)| n == name).unwrap().1;
        Vec3::from(o[0]).distance(Vec3::from(objects[0].1[nose]))
    };
    assert!((relative(&shown, "eye_left") - relative(&neutral, "eye_left")).abs() > 0.05);
    assert!((relative(&shown, "eye_right") - relative(&neutral, "eye_right")).abs() < 1e-3);

    // A slider takes the pose over (the panel opened with the recording):
    // no turns.
    assert!(harness.state().view().expressions().open);
    drag_slider_to_one(&mut harness, "Jaw", "jawOpen");
    harness.step();
    assert_eq!(
        harness.state().view().expressions().weight("jawOpen"),
        Some(1.0)
    );
    let posed = shown_positions(&harness);
    // (jawOpen itself moves the nose tip by about 2 mm; the turn moved it
    // by centimetres.)
    assert!(
        (posed[0].1[nose][0] - neutral[0].1[nose][0]).abs() < 0.5,
        "the head is still turned"
    );
}
