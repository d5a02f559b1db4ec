//! The editor driven through egui_kittest with its real wgpu renderer
//! (lavapipe where there is no GPU): dragging a landmark, the solve that
//! follows and the mesh the viewport shows, undo / redo, symmetry, group
//! moves, hover names, broken files, sessions and the unsaved-changes prompt.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use caricature3d::app::files::{DialogBackend, NO_DIALOG_BACKEND};
use caricature3d::app::solver_worker::SpaceSource;
use caricature3d::app::{EditorApp, EditorCommand, EditorOptions};
use caricature3d::landmarks::{Landmarks, mirror_partner};
use egui::{Key, Modifiers, Pos2, Vec2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

const SIZE: [f32; 2] = [1200.0, 720.0];

fn harness(
    image: &Path,
    landmarks: &Path,
    autosave: Option<PathBuf>,
) -> Harness<'static, EditorApp> {
    let options = EditorOptions {
        image: Some(image.to_path_buf()),
        landmarks: Some(landmarks.to_path_buf()),
        space: SpaceSource::Loaded(common::shared_space()),
        autosave_path: autosave,
    };
    Harness::builder()
        .with_size(Vec2::from(SIZE))
        .wgpu()
        .build_eframe(move |cc| EditorApp::new(cc, options))
}

fn dev_harness() -> Harness<'static, EditorApp> {
    let (image, landmarks) = common::dev_caricature(1);
    harness(&image, &landmarks, None)
}

/// [`dev_harness`] once the solver is idle with its first mesh, having
/// reported no error.
fn dev_harness_loaded() -> Harness<'static, EditorApp> {
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    assert!(
        harness.state().view().errors().is_empty(),
        "{:?}",
        harness.state().view().errors()
    );
    harness
}

/// Steps until the solver is idle with a mesh for the current landmarks.
fn wait_idle(harness: &mut Harness<'_, EditorApp>) {
    let start = Instant::now();
    loop {
        harness.step();
        if harness.state().view().is_idle() {
            harness.step();
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the solver did not finish: errors {:?}",
            harness.state().view().errors()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn point_on_screen(harness: &Harness<'_, EditorApp>, k: usize) -> Pos2 {
    let app = harness.state().view();
    app.image_panel()
        .screen_from_image(app.landmarks().expect("landmarks").points[k])
}

/// A primary-button drag from `from` by `by` (screen points) in steps.
fn drag(harness: &mut Harness<'_, EditorApp>, from: Pos2, by: Vec2) {
    harness.hover_at(from);
    harness.step();
    harness.drag_at(from);
    harness.step();
    let steps = 8;
    for i in 1..=steps {
        harness.hover_at(from + by * (i as f32 / steps as f32));
        harness.step();
    }
    harness.drop_at(from + by);
    harness.step();
}

/// Drags landmark `k` by `by` (screen points).
fn drag_point(harness: &mut Harness<'_, EditorApp>, k: usize, by: Vec2) {
    let from = point_on_screen(harness, k);
    drag(harness, from, by);
}

fn shortcut(harness: &mut Harness<'_, EditorApp>, modifiers: Modifiers, key: Key) {
    harness.key_press_modifiers(modifiers, key);
    harness.step();
}

/// The viewport's pixels in the harness's own render.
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

fn max_vertex_change(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| glam::Vec3::from_array(*p).distance(glam::Vec3::from_array(*q)))
        .fold(0.0, f32::max)
}

fn ctrl() -> Modifiers {
    Modifiers::COMMAND | Modifiers::CTRL
}

#[test]
fn dragging_a_landmark_moves_it_refits_the_mesh_and_undo_puts_it_back() {
    let mut harness = dev_harness_loaded();
    let before: Landmarks = harness.state().view().landmarks().unwrap().clone();
    let mesh_before = harness
        .state()
        .view()
        .last_mesh()
        .unwrap()
        .face()
        .positions_in_world
        .clone();
    let pixels_before = viewport_pixels(&mut harness);
    pixels_before
        .save(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/app_viewport_before.png"))
        .unwrap();
    let uploads_before = harness
        .state()
        .view()
        .viewport()
        .unwrap()
        .vertex_upload_count();
    let meshes_before = harness.state().view().meshes_received();

    // Drag the chin (landmark 8) down by 30 screen points.
    let k = 8;
    let from = point_on_screen(&harness, k);
    let by = Vec2::new(6.0, 30.0);
    drag(&mut harness, from, by);
    let zoom = f64::from(harness.state().view().image_panel().zoom());
    let after = harness.state().view().landmarks().unwrap().clone();
    let moved = [
        after.points[k][0] - before.points[k][0],
        after.points[k][1] - before.points[k][1],
    ];
    let expected = [f64::from(by.x) / zoom, f64::from(by.y) / zoom];
    assert!(
        (moved[0] - expected[0]).abs() < 1e-3 && (moved[1] - expected[1]).abs() < 1e-3,
        "moved {moved:?}, dragged {expected:?} image pixels"
    );
    for j in (0..68).filter(|&j| j != k) {
        assert_eq!(after.points[j], before.points[j], "landmark {j} moved");
    }

    // A solve follows and the viewport shows a different mesh.
    wait_idle(&mut harness);
    assert!(harness.state().view().meshes_received() > meshes_before);
    assert!(
        harness
            .state()
            .view()
            .viewport()
            .unwrap()
            .vertex_upload_count()
            > uploads_before
    );
    let mesh_after = harness
        .state()
        .view()
        .last_mesh()
        .unwrap()
        .face()
        .positions_in_world
        .clone();
    let change = max_vertex_change(&mesh_before, &mesh_after);
    assert!(change > 0.1, "the mesh moved at most {change} cm");
    let pixels_after = viewport_pixels(&mut harness);
    pixels_after
        .save(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/app_viewport_after.png"))
        .unwrap();
    let differing = pixels_before
        .pixels()
        .zip(pixels_after.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0.iter()).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    assert!(differing > 200, "{differing} viewport pixels changed");
    assert!(harness.query_by_label_contains("landmark RMS").is_some());
    assert!(harness.query_by_label_contains("last solve").is_some());

    // Undo (Ctrl+Z) puts it back; redo (Ctrl+Shift+Z, Ctrl+Y) moves it again.
    shortcut(&mut harness, ctrl(), Key::Z);
    assert_eq!(harness.state().view().landmarks().unwrap(), &before);
    shortcut(&mut harness, ctrl() | Modifiers::SHIFT, Key::Z);
    assert_eq!(harness.state().view().landmarks().unwrap(), &after);
    shortcut(&mut harness, ctrl(), Key::Z);
    assert_eq!(harness.state().view().landmarks().unwrap(), &before);
    shortcut(&mut harness, ctrl(), Key::Y);
    assert_eq!(harness.state().view().landmarks().unwrap(), &after);
    shortcut(&mut harness, ctrl(), Key::Z);
    wait_idle(&mut harness);
    // Back at the first landmarks, the fit comes back close to the first mesh.
    let mesh_undone = harness
        .state()
        .view()
        .last_mesh()
        .unwrap()
        .face()
        .positions_in_world
        .clone();
    assert!(max_vertex_change(&mesh_before, &mesh_undone) < change);
}

#[test]
fn the_symmetry_switch_moves_the_mirror_partner() {
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    harness.get_by_label("Symmetry").click();
    harness.step();
    assert!(harness.state().settings.symmetry);
    let before = harness.state().view().landmarks().unwrap().clone();
    let k = 36; // the right eye's outer corner; its partner is 45
    let partner = mirror_partner(k).unwrap();
    assert_eq!(partner, 45);
    let expected_mirror = {
        let zoom = f64::from(harness.state().view().image_panel().zoom());
        harness
            .state()
            .view()
            .landmark_editor()
            .unwrap()
            .mirror_delta([-8.0 / zoom, 5.0 / zoom])
    };
    drag_point(&mut harness, k, Vec2::new(-8.0, 5.0));
    let after = harness.state().view().landmarks().unwrap().clone();
    let zoom = f64::from(harness.state().view().image_panel().zoom());
    let d = [
        after.points[k][0] - before.points[k][0],
        after.points[k][1] - before.points[k][1],
    ];
    assert!(
        (d[0] + 8.0 / zoom).abs() < 1e-3 && (d[1] - 5.0 / zoom).abs() < 1e-3,
        "{d:?}"
    );
    let dp = [
        after.points[partner][0] - before.points[partner][0],
        after.points[partner][1] - before.points[partner][1],
    ];
    assert!(
        (dp[0] - expected_mirror[0]).abs() < 1e-3 && (dp[1] - expected_mirror[1]).abs() < 1e-3,
        "partner moved {dp:?}, expected {expected_mirror:?}"
    );
    // Mirrored: opposite sideways, same way vertically (the face is upright).
    assert!(dp[0] > 0.0 && dp[1] > 0.0, "{dp:?}");
    // One undo restores both.
    shortcut(&mut harness, ctrl(), Key::Z);
    assert_eq!(harness.state().view().landmarks().unwrap(), &before);
}

#[test]
fn a_box_or_ctrl_click_selects_several_that_move_together_and_hover_names_a_point() {
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    let before = harness.state().view().landmarks().unwrap().clone();
    // Hover names the point.
    harness.hover_at(point_on_screen(&harness, 30));
    harness.step();
    harness.step();
    assert!(
        harness
            .query_by_label_contains("point 30: nose bridge 4")
            .is_some(),
        "no hover label"
    );
    // Zoom in at the eye with the wheel: the image point under the cursor
    // stays under it.
    let eye_centre = point_on_screen(&harness, 44) + Vec2::new(0.0, 8.0);
    let under_cursor = harness
        .state()
        .view()
        .image_panel()
        .image_from_screen(eye_centre);
    let zoom_before = harness.state().view().image_panel().zoom();
    harness.hover_at(eye_centre);
    harness.step();
    harness.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: Vec2::new(0.0, 300.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
        modifiers: Modifiers::NONE,
    });
    for _ in 0..30 {
        harness.step();
    }
    let zoom_after = harness.state().view().image_panel().zoom();
    assert!(
        zoom_after > zoom_before * 1.5,
        "zoom {zoom_before} -> {zoom_after}"
    );
    let still = harness
        .state()
        .view()
        .image_panel()
        .image_from_screen(eye_centre);
    assert!(
        (still[0] - under_cursor[0]).abs() < 0.05 && (still[1] - under_cursor[1]).abs() < 0.05,
        "{under_cursor:?} moved to {still:?}"
    );
    // Box around the left eye (42-47).
    let eye: Vec<Pos2> = (42..48).map(|k| point_on_screen(&harness, k)).collect();
    let lo = eye
        .iter()
        .fold(Pos2::new(f32::MAX, f32::MAX), |a, p| a.min(*p));
    let hi = eye
        .iter()
        .fold(Pos2::new(f32::MIN, f32::MIN), |a, p| a.max(*p));
    // A box whose corners are clear of every landmark (a press on a point
    // would drag it) and that holds the eye's six points only.
    let all: Vec<Pos2> = (0..68).map(|k| point_on_screen(&harness, k)).collect();
    let (from, to) = (2..30)
        .map(|m| (lo - Vec2::splat(m as f32), hi + Vec2::splat(m as f32)))
        .find(|(a, b)| {
            let r = egui::Rect::from_two_pos(*a, *b);
            all.iter()
                .all(|p| p.distance(*a) > 10.0 && p.distance(*b) > 10.0)
                && (0..68).all(|k| r.contains(all[k]) == (42..48).contains(&k))
        })
        .expect("a clear box around the left eye");
    drag(&mut harness, from, to - from);
    let selection = harness
        .state()
        .view()
        .landmark_editor()
        .unwrap()
        .selection
        .clone();
    assert_eq!(selection, (42..48).collect(), "box selected {selection:?}");
    // Ctrl-click adds the nose tip.
    let nose = point_on_screen(&harness, 30);
    harness.hover_at(nose);
    harness.step();
    harness.event_modifiers(
        egui::Event::PointerButton {
            pos: nose,
            button: egui::PointerButton::Primary,
            pressed: true,
            modifiers: ctrl(),
        },
        ctrl(),
    );
    harness.step();
    harness.event_modifiers(
        egui::Event::PointerButton {
            pos: nose,
            button: egui::PointerButton::Primary,
            pressed: false,
            modifiers: ctrl(),
        },
        ctrl(),
    );
    harness.step();
    let selection = harness
        .state()
        .view()
        .landmark_editor()
        .unwrap()
        .selection
        .clone();
    assert!(
        selection.contains(&30) && selection.len() == 7,
        "{selection:?}"
    );
    // Dragging one selected point moves all seven by the same amount.
    drag_point(&mut harness, 44, Vec2::new(10.0, -4.0));
    let after = harness.state().view().landmarks().unwrap().clone();
    let zoom = f64::from(harness.state().view().image_panel().zoom());
    for k in 0..68 {
        let d = [
            after.points[k][0] - before.points[k][0],
            after.points[k][1] - before.points[k][1],
        ];
        if selection.contains(&k) {
            assert!(
                (d[0] - 10.0 / zoom).abs() < 1e-3 && (d[1] + 4.0 / zoom).abs() < 1e-3,
                "{k}: {d:?}"
            );
        } else {
            assert_eq!(d, [0.0, 0.0], "{k} moved");
        }
    }
    // Reset returns to the landmarks the image came with.
    harness.get_by_label("Reset landmarks").click();
    harness.step();
    assert_eq!(harness.state().view().landmarks().unwrap(), &before);
}

#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

fn drop_file(harness: &mut Harness<'_, EditorApp>, path: &Path) {
    harness
        .input_mut()
        .dropped_files
        .push(Arc::new(Dropped(path.to_path_buf())));
    harness.step();
    harness.step();
}

#[test]
fn broken_files_show_an_error_and_keep_the_work() {
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    drag_point(&mut harness, 48, Vec2::new(5.0, 5.0));
    let work = harness.state().view().landmarks().unwrap().clone();
    let image_path = harness.state().view().image_path().unwrap().to_path_buf();
    let dir = tempfile::tempdir().unwrap();

    let broken_image = dir.path().join("broken.png");
    std::fs::write(&broken_image, b"this is not a png").unwrap();
    drop_file(&mut harness, &broken_image);
    assert!(
        harness
            .state()
            .view()
            .errors()
            .iter()
            .any(|e| e.contains("broken.png")),
        "{:?}",
        harness.state().view().errors()
    );
    assert!(harness.query_by_label_contains("Error:").is_some());
    assert_eq!(harness.state().view().landmarks().unwrap(), &work);
    assert_eq!(harness.state().view().image_path().unwrap(), image_path);

    let bad_landmarks = dir.path().join("bad.txt");
    std::fs::write(&bad_landmarks, "1 2\n3 4\nnot numbers\n").unwrap();
    drop_file(&mut harness, &bad_landmarks);
    assert!(
        harness
            .state()
            .view()
            .errors()
            .iter()
            .any(|e| e.contains("bad.txt"))
    );
    assert_eq!(harness.state().view().landmarks().unwrap(), &work);

    let bad_session = dir.path().join("bad.session.json");
    std::fs::write(&bad_session, "{\"version\": 1, \"landmarks\": []}").unwrap();
    drop_file(&mut harness, &bad_session);
    assert!(
        harness
            .state()
            .view()
            .errors()
            .iter()
            .any(|e| e.contains("bad.session.json"))
    );
    assert_eq!(harness.state().view().landmarks().unwrap(), &work);
    assert!(harness.state().view().has_unsaved_changes());

    // An export to a folder that does not exist fails visibly.
    harness
        .state_mut()
        .export(&dir.path().join("missing/folder/out.glb"));
    let start = Instant::now();
    while !harness
        .state()
        .view()
        .errors()
        .iter()
        .any(|e| e.contains("export failed"))
    {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{:?}",
            harness.state().view().errors()
        );
        harness.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(harness.state().view().landmarks().unwrap(), &work);
}

#[test]
fn sessions_round_trip_exports_work_and_unsaved_changes_prompt() {
    let dir = tempfile::tempdir().unwrap();
    let autosave = dir.path().join("autosave.session.json");
    let (image, landmarks) = common::dev_caricature(1);
    let mut harness = harness(&image, &landmarks, Some(autosave.clone()));
    wait_idle(&mut harness);
    drag_point(&mut harness, 57, Vec2::new(0.0, 12.0));
    let edited = harness.state().view().landmarks().unwrap().clone();
    assert!(harness.state().view().has_unsaved_changes());

    // Exports write what `caricature3d fit` writes.
    wait_idle(&mut harness);
    let glb = dir.path().join("out.glb");
    let obj = dir.path().join("out.obj");
    harness.state_mut().export(&glb);
    harness.state_mut().export(&obj);
    let start = Instant::now();
    while !(glb.is_file() && obj.is_file() && dir.path().join("out.mtl").is_file()) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{:?}",
            harness.state().view().errors()
        );
        harness.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(&std::fs::read(&glb).unwrap()[..4], b"glTF");

    // Save, load elsewhere: the same landmarks and settings come back.
    let session = dir.path().join("work.session.json");
    harness.state_mut().settings.exaggeration = 1.5;
    assert!(harness.state_mut().save_session(&session));
    assert!(!harness.state().view().has_unsaved_changes());
    let mut other = dev_harness();
    wait_idle(&mut other);
    other.state_mut().open_path(&session);
    other.step();
    other.step();
    let loaded = other.state().view().landmarks().unwrap().clone();
    for (a, b) in loaded.points.iter().zip(&edited.points) {
        assert!(
            (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
            "{a:?} vs {b:?}"
        );
    }
    assert_eq!(other.state().settings.exaggeration, 1.5);

    // Unsaved changes prompt before another image replaces them.
    drag_point(&mut harness, 57, Vec2::new(0.0, 6.0));
    let unsaved = harness.state().view().landmarks().unwrap().clone();
    // Unsaved work is autosaved.
    harness.state_mut().autosave_now();
    let autosaved = caricature3d::app::session::Session::read(&autosave).expect("an autosave");
    // serde_json reads floats back to within an ulp (no float_roundtrip).
    for (a, b) in autosaved.landmarks().points.iter().zip(&unsaved.points) {
        assert!(
            (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
            "{a:?} vs {b:?}"
        );
    }
    // Closing the window with unsaved changes asks first.
    harness
        .input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    harness.step();
    let cancelled = harness
        .output()
        .viewport_output
        .get(&egui::ViewportId::ROOT)
        .is_some_and(|v| v.commands.contains(&egui::ViewportCommand::CancelClose));
    assert!(cancelled, "closing was not held back");
    harness.step();
    assert!(harness.query_by_label_contains("Unsaved changes").is_some());
    harness.get_by_label("Cancel").click();
    harness.step();
    harness.step();
    assert!(harness.query_by_label_contains("Unsaved changes").is_none());
    let (image2, _) = common::dev_caricature(10);
    drop_file(&mut harness, &image2);
    assert!(harness.query_by_label_contains("Unsaved changes").is_some());
    assert_eq!(harness.state().view().landmarks().unwrap(), &unsaved);
    harness.get_by_label("Cancel").click();
    harness.step();
    assert_eq!(
        harness.state().view().image_path().unwrap(),
        image.as_path()
    );
    drop_file(&mut harness, &image2);
    harness.get_by_label("Discard changes").click();
    harness.step();
    harness.step();
    assert_eq!(
        harness.state().view().image_path().unwrap(),
        image2.as_path()
    );
    // The new image got the template at once, and it is fitted.
    let placed = harness.state().view().landmarks().unwrap().clone();
    assert_eq!(placed.points.len(), 68);
    let [w, h] = harness.state().view().image_size().unwrap();
    assert!(placed.validate(w, h).is_ok());
    wait_idle(&mut harness);
}

/// Asks the window to close; true if the editor held it back.
fn request_close(harness: &mut Harness<'_, EditorApp>) -> bool {
    harness
        .input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    harness.step();
    viewport_commands(harness).contains(&egui::ViewportCommand::CancelClose)
}

/// The commands the last frame sent to the window.
fn viewport_commands(harness: &Harness<'_, EditorApp>) -> Vec<egui::ViewportCommand> {
    harness
        .output()
        .viewport_output
        .get(&egui::ViewportId::ROOT)
        .map(|v| v.commands.clone())
        .unwrap_or_default()
}

/// The same points to within serde_json's round trip (an ulp).
fn same_points(a: &Landmarks, b: &Landmarks) -> bool {
    a.points.len() == b.points.len()
        && a.points
            .iter()
            .zip(&b.points)
            .all(|(p, q)| (p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9)
}

#[test]
fn save_in_the_unsaved_changes_prompt_saves_first_then_opens_or_closes() {
    let mut harness = dev_harness();
    harness
        .state_mut()
        .file_dialogs_mut()
        .set_backend(DialogBackend::InWindow {
            reason: NO_DIALOG_BACKEND.into(),
        });
    wait_idle(&mut harness);
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("work.session.json");
    assert!(harness.state_mut().save_session(&session));
    assert_eq!(
        harness.state().view().session_path(),
        Some(session.as_path())
    );

    // Opening another image over unsaved work: "Save session" writes the
    // work to the session's own file (no dialog), then the image opens.
    drag_point(&mut harness, 57, Vec2::new(0.0, 6.0));
    let edited = harness.state().view().landmarks().unwrap().clone();
    let (image2, _) = common::dev_caricature(10);
    drop_file(&mut harness, &image2);
    assert!(harness.query_by_label_contains("Unsaved changes").is_some());
    harness.get_by_label("Save session").click();
    harness.step();
    harness.step();
    let saved = caricature3d::app::session::Session::read(&session).unwrap();
    assert!(same_points(&saved.landmarks(), &edited));
    assert_eq!(harness.state().view().image_path(), Some(image2.as_path()));
    assert!(!harness.state().view().has_unsaved_changes());
    // The new image is not that session: Save asks for a file.
    assert!(harness.state().view().session_path().is_none());
    wait_idle(&mut harness);

    // Closing with unsaved work and no session file: Save asks for one;
    // cancelling that dialog asks again and nothing closes; Discard closes.
    drag_point(&mut harness, 8, Vec2::new(0.0, 5.0));
    let unsaved = harness.state().view().landmarks().unwrap().clone();
    assert!(request_close(&mut harness), "closing was not held back");
    harness.step();
    harness.get_by_label("Save session…").click();
    for _ in 0..4 {
        harness.step();
    }
    assert!(
        harness.query_by_label("File path:").is_some(),
        "no dialog: {:?} {:?}",
        harness.state().view().notice(),
        harness.state().view().errors()
    );
    assert!(harness.query_by_label_contains("Unsaved changes").is_none());
    harness.get_by_label("Cancel").click();
    harness.step();
    assert!(!viewport_commands(&harness).contains(&egui::ViewportCommand::Close));
    harness.step();
    assert!(harness.query_by_label_contains("Unsaved changes").is_some());
    assert_eq!(harness.state().view().landmarks(), Some(&unsaved));
    harness.get_by_label("Discard changes").click();
    harness.step();
    assert!(viewport_commands(&harness).contains(&egui::ViewportCommand::Close));

    // A session file known: Save writes it, then the window closes.
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    let session2 = dir.path().join("second.session.json");
    assert!(harness.state_mut().save_session(&session2));
    drag_point(&mut harness, 30, Vec2::new(4.0, 0.0));
    let edited = harness.state().view().landmarks().unwrap().clone();
    assert!(request_close(&mut harness), "closing was not held back");
    harness.step();
    harness.get_by_label("Save session").click();
    harness.step();
    assert!(viewport_commands(&harness).contains(&egui::ViewportCommand::Close));
    let saved = caricature3d::app::session::Session::read(&session2).unwrap();
    assert!(same_points(&saved.landmarks(), &edited));
}

#[test]
fn the_viewport_orbits_zooms_switches_views_and_modes_and_exaggeration_previews_at_once() {
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    let uploads = harness
        .state()
        .view()
        .viewport()
        .unwrap()
        .vertex_upload_count();
    let renders = harness.state().view().viewport().unwrap().render_count();
    let front = viewport_pixels(&mut harness);
    let camera = harness.state().view().viewport().unwrap().camera;

    // Orbit with a left drag inside the view.
    let centre = harness.state().view().viewport().unwrap().rect().center();
    drag(&mut harness, centre, Vec2::new(80.0, 0.0));
    let orbited = harness.state().view().viewport().unwrap().camera;
    assert!(
        (orbited.yaw_rad - camera.yaw_rad).abs() > 0.3,
        "{camera:?} -> {orbited:?}"
    );
    // Zoom with the wheel.
    harness.hover_at(centre);
    harness.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: Vec2::new(0.0, 200.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
        modifiers: Modifiers::NONE,
    });
    for _ in 0..20 {
        harness.step();
    }
    let zoomed = harness.state().view().viewport().unwrap().camera;
    assert!(
        zoomed.distance_cm < orbited.distance_cm * 0.9,
        "{orbited:?} -> {zoomed:?}"
    );

    // The side view button: a different picture.
    harness.get_by_label("Side").click();
    harness.step();
    let side = viewport_pixels(&mut harness);
    let changed = front
        .pixels()
        .zip(side.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0.iter()).any(|(x, y)| x.abs_diff(*y) > 16))
        .count();
    assert!(changed > 2000, "side view changed {changed} pixels");
    harness.get_by_label("Front").click();
    harness.step();

    // Textured: the caricature's colours appear on the face.
    harness.get_by_label("Textured").click();
    harness.step();
    let textured = viewport_pixels(&mut harness);
    textured
        .save(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/app_viewport_textured.png"))
        .unwrap();
    let changed = front
        .pixels()
        .zip(textured.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0.iter()).any(|(x, y)| x.abs_diff(*y) > 16))
        .count();
    assert!(changed > 2000, "textured changed {changed} pixels");
    harness.get_by_label("Wireframe").click();
    harness.step();
    // Camera moves and mode changes redraw without uploading vertices.
    let viewport = harness.state().view().viewport().unwrap();
    assert!(viewport.render_count() >= renders + 4);
    assert_eq!(viewport.vertex_upload_count(), uploads);

    // The exaggeration k rebuilds the mesh from k w without a refit.
    let fitted = harness
        .state()
        .view()
        .last_mesh()
        .unwrap()
        .face()
        .positions_in_world
        .clone();
    harness.state_mut().settings.exaggeration = 2.0;
    let start = Instant::now();
    loop {
        harness.step();
        if let Some(m) = harness.state().view().last_mesh()
            && (m.exaggeration - 2.0).abs() < 1e-12
        {
            assert_eq!(m.solve_ms, 0.0, "a refit ran");
            let change = max_vertex_change(&fitted, &m.face().positions_in_world);
            assert!(change > 0.2, "k = 2 moved vertices by at most {change} cm");
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(30));
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn with_no_image_the_bundled_example_opens_fitted() {
    let options = EditorOptions {
        image: None,
        landmarks: None,
        space: SpaceSource::Loaded(common::shared_space()),
        autosave_path: None,
    };
    let mut harness = Harness::builder()
        .with_size(Vec2::from(SIZE))
        .wgpu()
        .build_eframe(move |cc| EditorApp::new(cc, options));
    wait_idle(&mut harness);
    let app = harness.state().view();
    assert!(app.errors().is_empty(), "{:?}", app.errors());
    let path = app.image_path().expect("the example image");
    assert!(
        path.ends_with("assets/example/caricature.png"),
        "{}",
        path.display()
    );
    let expected = Landmarks::read(&path.with_file_name("caricature.txt")).unwrap();
    assert_eq!(app.landmarks().unwrap(), &expected);
    let rms = app.status().rms_px.expect("a fit");
    assert!(rms.inner < 5.0, "inner landmark RMS {:.2} px", rms.inner);
    assert!(!app.has_unsaved_changes());
}

/// A drag with `button` from `from` by `by`.
fn drag_with(
    harness: &mut Harness<'_, EditorApp>,
    button: egui::PointerButton,
    from: Pos2,
    by: Vec2,
) {
    harness.hover_at(from);
    harness.step();
    harness.event(egui::Event::PointerButton {
        pos: from,
        button,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    harness.step();
    for i in 1..=8 {
        harness.hover_at(from + by * (i as f32 / 8.0));
        harness.step();
    }
    harness.event(egui::Event::PointerButton {
        pos: from + by,
        button,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    harness.step();
}

#[test]
fn middle_drag_pans_a_face_box_places_the_template_and_landmark_files_load_and_save() {
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    // Middle drag pans: the image follows the pointer.
    let p = [100.0, 100.0];
    let before = harness.state().view().image_panel().screen_from_image(p);
    let from = harness.state().view().image_panel().rect().center();
    drag_with(
        &mut harness,
        egui::PointerButton::Middle,
        from,
        Vec2::new(-40.0, 25.0),
    );
    let after = harness.state().view().image_panel().screen_from_image(p);
    assert!(
        (after - before - Vec2::new(-40.0, 25.0)).length() < 0.01,
        "{before:?} -> {after:?}"
    );
    // So does a primary drag with Space held, even from a landmark.
    let on_point = point_on_screen(&harness, 30);
    let landmarks_before = harness.state().view().landmarks().unwrap().clone();
    let before = harness.state().view().image_panel().screen_from_image(p);
    harness.key_down(Key::Space);
    harness.step();
    drag(&mut harness, on_point, Vec2::new(30.0, -10.0));
    harness.key_up(Key::Space);
    harness.step();
    let after = harness.state().view().image_panel().screen_from_image(p);
    assert!(
        (after - before - Vec2::new(30.0, -10.0)).length() < 0.01,
        "{before:?} -> {after:?}"
    );
    assert_eq!(
        harness.state().view().landmarks().unwrap(),
        &landmarks_before
    );
    harness.get_by_label("Fit image").click();
    harness.step();
    harness.step();

    // The face box: the template is placed in the dragged box.
    harness.get_by_label("Drag a face box").click();
    harness.step();
    let panel = harness.state().view().image_panel();
    let (a, b) = (
        panel.screen_from_image([40.0, 60.0]),
        panel.screen_from_image([300.0, 380.0]),
    );
    // Start away from every landmark (a press on one would drag it).
    let near = |q: Pos2| (0..68).any(|k| point_on_screen(&harness, k).distance(q) < 12.0);
    assert!(!near(a), "the box corner is on a landmark");
    drag(&mut harness, a, b - a);
    let placed = harness.state().view().landmarks().unwrap().clone();
    let [x0, y0, x1, y1] = placed.bounding_box();
    let zoom = f64::from(harness.state().view().image_panel().zoom());
    for (got, want) in [(x0, 40.0), (y0, 60.0), (x1, 300.0), (y1, 380.0)] {
        assert!(
            (got - want).abs() < 1.0 / zoom + 1e-6,
            "box {:?}",
            [x0, y0, x1, y1]
        );
    }
    wait_idle(&mut harness);
    assert!(
        harness.state().view().errors().is_empty(),
        "{:?}",
        harness.state().view().errors()
    );
    // Reset now returns to the face-box placement; undo returns to the file's.
    shortcut(&mut harness, ctrl(), Key::Z);
    let (_, landmark_file) = common::dev_caricature(1);
    assert_eq!(
        harness.state().view().landmarks().unwrap(),
        &Landmarks::read(&landmark_file).unwrap()
    );

    // Save in every format, load back (dropping the file): the same points.
    let dir = tempfile::tempdir().unwrap();
    for name in ["a.txt", "a.pts", "a.json"] {
        let path = dir.path().join(name);
        assert!(
            harness.state_mut().save_landmarks(&path),
            "{:?}",
            harness.state().view().errors()
        );
        let saved = harness.state().view().landmarks().unwrap().clone();
        harness.state_mut().apply(EditorCommand::ResetLandmarks);
        assert_ne!(harness.state().view().landmarks().unwrap(), &saved);
        drop_file(&mut harness, &path);
        let loaded = harness.state().view().landmarks().unwrap().clone();
        for (x, y) in loaded.points.iter().zip(&saved.points) {
            assert!(
                (x[0] - y[0]).abs() < 1e-3 && (x[1] - y[1]).abs() < 1e-3,
                "{name}"
            );
        }
    }
    assert!(
        harness.state().view().errors().is_empty(),
        "{:?}",
        harness.state().view().errors()
    );
}

fn rms_to(a: &Landmarks, b: &Landmarks) -> f64 {
    (a.points
        .iter()
        .zip(&b.points)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum::<f64>()
        / 68.0)
        .sqrt()
}

fn wait_detection(harness: &mut Harness<'_, EditorApp>) {
    let start = Instant::now();
    while harness.state().view().is_detecting() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "detection hangs"
        );
        harness.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    harness.step();
}

#[test]
fn a_new_image_gets_the_template_at_once_then_detected_landmarks() {
    let (image, truth_file) = common::dev_caricature(1);
    let truth = Landmarks::read(&truth_file).unwrap();
    let options = EditorOptions {
        image: Some(image),
        landmarks: None,
        space: SpaceSource::Loaded(common::shared_space()),
        autosave_path: None,
    };
    let mut harness = Harness::builder()
        .with_size(Vec2::from(SIZE))
        .wgpu()
        .build_eframe(move |cc| EditorApp::new(cc, options));
    // The template as soon as the space is there.
    let start = Instant::now();
    while harness.state().view().landmarks().is_none() {
        assert!(start.elapsed() < Duration::from_secs(60));
        harness.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    let template = harness.state().view().landmarks().unwrap().clone();
    let [w, h] = harness.state().view().image_size().unwrap();
    assert!(template.validate(w, h).is_ok());
    assert!(harness.state().view().is_detecting());
    wait_detection(&mut harness);
    let detected = harness.state().view().landmarks().unwrap().clone();
    assert_eq!(harness.state().view().notice(), Some("landmarks detected"));
    assert!(
        harness.state().view().errors().is_empty(),
        "{:?}",
        harness.state().view().errors()
    );
    assert!(
        rms_to(&detected, &truth) < 0.5 * rms_to(&template, &truth),
        "detected {:.3} px, template {:.3} px from the annotation; moved by {:.3} px",
        rms_to(&detected, &truth),
        rms_to(&template, &truth),
        rms_to(&detected, &template)
    );
    assert!(!harness.state().view().has_unsaved_changes());
    wait_idle(&mut harness);
    // Reset returns to the detected placement.
    drag_point(&mut harness, 30, Vec2::new(5.0, 0.0));
    harness.get_by_label("Reset landmarks").click();
    harness.step();
    assert_eq!(harness.state().view().landmarks().unwrap(), &detected);
}

/// Unique edges of `triangles`.
fn mesh_edges(triangles: &[[u32; 3]]) -> Vec<[usize; 2]> {
    let mut edges: Vec<[usize; 2]> = triangles
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .map(|[a, b]| [a.min(b) as usize, a.max(b) as usize])
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// The largest edge stretch (edge length / the reference's edge length).
fn max_stretch(positions: &[[f32; 3]], reference: &[glam::DVec3], edges: &[[usize; 2]]) -> f64 {
    edges
        .iter()
        .map(|&[a, b]| {
            let shown =
                glam::Vec3::from_array(positions[a]).distance(glam::Vec3::from_array(positions[b]));
            f64::from(shown) / reference[a].distance(reference[b]).max(1e-12)
        })
        .fold(0.0, f64::max)
}

#[test]
fn after_a_chin_drag_the_viewport_shows_what_caricature3d_fit_writes() {
    use caricature3d::fitting::{FitPrecomputation, FitSettings};
    use caricature3d::pipeline::{bake_head_textures, fit_for_export, head_objects};

    let space = common::shared_space();
    let mut harness = dev_harness_loaded();
    // The editor fits with the settings `caricature3d fit` takes by default.
    assert_eq!(
        harness.state().settings.fit_settings(),
        FitSettings::default()
    );
    let edges = mesh_edges(&space.reference().triangles);
    let undragged = harness.state().view().last_mesh().unwrap();
    let undragged_stretch = max_stretch(
        &undragged.face().positions_in_world,
        &space.reference().positions,
        &edges,
    );

    // Drag the chin (8) down by 10% of the face width (jaw ends 0 to 16)
    // with the mouse, through the image panel.
    let before = harness.state().view().landmarks().unwrap().clone();
    let face_width_px = {
        let [a, b] = [before.points[0], before.points[16]];
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    };
    let zoom = harness.state().view().image_panel().zoom();
    let by = Vec2::new(0.0, (0.1 * face_width_px) as f32 * zoom);
    drag_point(&mut harness, 8, by);
    let after = harness.state().view().landmarks().unwrap().clone();
    let moved = after.points[8][1] - before.points[8][1];
    assert!(
        (moved - 0.1 * face_width_px).abs() < 1e-2 * face_width_px,
        "the chin moved {moved} px for {} px",
        0.1 * face_width_px
    );
    wait_idle(&mut harness);

    // What `caricature3d fit` writes for the landmarks now in the document.
    let image_size = harness.state().view().image_size().unwrap();
    let pre = FitPrecomputation::new(&space);
    let settings = FitSettings::default();
    let expected = fit_for_export(&space, &pre, &after, image_size, &settings, &|| false).unwrap();
    let image =
        caricature3d::io::image_file::load_image(harness.state().view().image_path().unwrap())
            .unwrap();
    let textures = bake_head_textures(&space, None, &expected, &image).unwrap();
    let objects = head_objects(&space, None, &expected, &textures, 1.0).unwrap();

    let app = harness.state().view();
    let last = app.last_mesh().unwrap();
    assert!(last.is_final());
    eprintln!(
        "final fit after the drag: fit {:.0} ms, texture bake {:.0} ms",
        last.solve_ms, last.bake_ms
    );
    let shown = app.viewport().unwrap().shown_objects();
    assert_eq!(
        shown.iter().map(|o| o.name.as_str()).collect::<Vec<_>>(),
        objects.iter().map(|o| o.name.as_str()).collect::<Vec<_>>()
    );
    // The renderer draws those objects and nothing else (the reference face
    // shown before the first fit is gone, not drawn through the head).
    let mut exported: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
    exported.sort();
    assert_eq!(app.viewport().unwrap().drawn_object_names(), exported);
    let tolerance = 1e-4 * space.face_width();
    for (object, shown) in objects.iter().zip(shown) {
        assert_eq!(shown.mesh.vertex_count(), object.positions.len());
        let worst =
            common::farthest_shown_vertex_cm(&object.positions, &shown.mesh.positions_in_world);
        assert!(
            worst <= tolerance,
            "{}: a shown vertex is {worst} cm from the export's (tolerance {tolerance} cm)",
            object.name
        );
        assert_eq!(*shown.triangles, *object.triangles, "{}", object.name);
        // The Textured view shows the texture the export carries.
        let texture = shown.texture.as_ref().expect("a texture");
        assert!(
            **texture == *object.texture,
            "{}: another texture",
            object.name
        );
    }

    // No spike: no edge stretched more than twice the undragged fit's most.
    let shown_stretch = max_stretch(
        &shown[0].mesh.positions_in_world,
        &space.reference().positions,
        &edges,
    );
    eprintln!(
        "largest edge stretch: undragged {undragged_stretch:.3}, after the chin drag {shown_stretch:.3}"
    );
    assert!(
        shown_stretch <= 2.0 * undragged_stretch,
        "an edge stretched {shown_stretch:.3} times (undragged at most {undragged_stretch:.3})"
    );
}

/// The fit settings' labels (the text, not only the slider it names) lie
/// inside a window `width` points wide.
fn toolbar_labels_fit(width: f32) {
    let (image, landmarks) = common::dev_caricature(1);
    let options = EditorOptions {
        image: Some(image),
        landmarks: Some(landmarks),
        space: SpaceSource::Loaded(common::shared_space()),
        autosave_path: None,
    };
    let height = 760.0;
    let mut harness = Harness::builder()
        .with_size(Vec2::new(width, height))
        .wgpu()
        .build_eframe(move |cc| EditorApp::new(cc, options));
    for _ in 0..4 {
        harness.step();
    }
    let window = egui::Rect::from_min_size(Pos2::ZERO, Vec2::new(width, height));
    for label in [
        "exaggeration k",
        "lambda",
        "iterations",
        "Fit image",
        "Clean head",
    ] {
        let nodes: Vec<_> = harness
            .get_all(
                egui_kittest::kittest::By::new()
                    .label(label)
                    .include_labels()
                    .predicate(|n| {
                        matches!(
                            n.role(),
                            egui::accesskit::Role::Label
                                | egui::accesskit::Role::Button
                                | egui::accesskit::Role::CheckBox
                        )
                    }),
            )
            .collect();
        assert!(!nodes.is_empty(), "no {label:?} label");
        for node in nodes {
            let rect = node.rect();
            assert!(
                window.contains_rect(rect),
                "{label:?} at {rect:?} is not inside the {width}-point window"
            );
        }
    }
}

#[test]
fn the_toolbar_fits_a_1280_pixel_window() {
    toolbar_labels_fit(1280.0);
    // Narrower, the sliders wrap onto further rows.
    toolbar_labels_fit(900.0);
}

/// A brow point dragged onto its neighbour (dev 1's 19, 10% of the face
/// width toward 20): after the drag the fit holds it back to keep the head
/// clean (the reach limit), the status line names the held points, the
/// image panel draws an orange line from the point to where the head
/// reaches, and the viewport shows what `caricature3d fit` writes.
#[test]
fn a_point_dragged_farther_than_the_skin_can_follow_is_shown_held_back() {
    use caricature3d::fitting::{FitPrecomputation, FitSettings};
    use caricature3d::pipeline::fit_for_export;

    let space = common::shared_space();
    let mut harness = dev_harness();
    wait_idle(&mut harness);
    assert!(
        harness
            .state()
            .view()
            .image_panel()
            .held_back_in_image
            .is_empty()
    );
    let before = harness.state().view().landmarks().unwrap().clone();
    let [x0, _, x1, _] = before.bounding_box();
    let zoom = harness.state().view().image_panel().zoom();
    drag_point(
        &mut harness,
        19,
        Vec2::new((0.1 * (x1 - x0)) as f32 * zoom, 0.0),
    );
    wait_idle(&mut harness);
    let after = harness.state().view().landmarks().unwrap().clone();
    let image_size = harness.state().view().image_size().unwrap();
    let pre = FitPrecomputation::new(&space);
    let settings = FitSettings::default();
    let expected = fit_for_export(&space, &pre, &after, image_size, &settings, &|| false).unwrap();
    let reach = expected
        .reach_limit
        .as_ref()
        .expect("the fit holds points back");
    assert!(reach.held.contains(&19), "held {:?}", reach.held);

    let shown = harness.state().view().last_mesh().unwrap();
    assert!(shown.is_final());
    assert_eq!(shown.fit.reach_limit, expected.reach_limit);
    let worst =
        common::farthest_shown_vertex_cm(&expected.positions, &shown.face().positions_in_world);
    assert!(
        worst <= 1e-4 * space.face_width(),
        "{worst} cm off the export"
    );
    assert!(
        harness
            .query_by_label_contains("held back to keep the head clean")
            .is_some()
    );
    let held: Vec<usize> = harness
        .state()
        .view()
        .image_panel()
        .held_back_in_image
        .iter()
        .map(|(k, _)| *k)
        .collect();
    assert_eq!(held, reach.held);

    // The orange line: pixels of its colour between the point and where
    // the head reaches.
    let (_, reached) = harness.state().view().image_panel().held_back_in_image
        [held.iter().position(|&k| k == 19).unwrap()];
    let panel = harness.state().view().image_panel();
    let (from, to) = (
        panel.screen_from_image(after.points[19]),
        panel.screen_from_image(reached),
    );
    eprintln!(
        "19 at {:?} px, the head reaches {reached:?} px; {} points on screen",
        after.points[19],
        from.distance(to)
    );
    assert!(
        from.distance(to) > 2.0,
        "19 stops {} points short",
        from.distance(to)
    );
    let full = harness.render().expect("kittest render");
    full.save(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/app_held_back.png"))
        .expect("save the render");
    let ppp = full.width() as f32 / SIZE[0];
    let orange = |p: Pos2| {
        let (x, y) = ((p.x * ppp) as i64, (p.y * ppp) as i64);
        (-2..=2).any(|dy| {
            (-2..=2).any(|dx| {
                let (px, py) = (x + dx, y + dy);
                if px < 0 || py < 0 || px >= full.width() as i64 || py >= full.height() as i64 {
                    return false;
                }
                let c = full.get_pixel(px as u32, py as u32).0;
                c[0] > 200 && (110..190).contains(&c[1]) && c[2] < 90
            })
        })
    };
    let middle = from + (to - from) * 0.5;
    assert!(orange(middle), "no orange line between {from:?} and {to:?}");

    // "Clean head" off: the refit meets every point, as `fit
    // --no-reach-limit`, and nothing is held back.
    harness.get_by_label("Clean head").click();
    harness.step();
    wait_idle(&mut harness);
    assert!(!harness.state().settings.reach_limit);
    let shown = harness.state().view().last_mesh().unwrap();
    assert!(shown.fit.reach_limit.is_none());
    let p = shown.fit.projected_px[19];
    let off = (p[0] - after.points[19][0]).hypot(p[1] - after.points[19][1]);
    assert!(
        off <= 0.5,
        "19 is {off} px from its point with the limit off"
    );
    assert!(
        harness
            .state()
            .view()
            .image_panel()
            .held_back_in_image
            .is_empty()
    );
}
