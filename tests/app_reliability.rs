//! The editor's reliability: the fit's stop token
//! and termination reason, the solver protocol (a new k is never dropped
//! and its answer lets the editor report idle), a panic inside a fit that
//! the solver survives, dlib's model read once, damaged sessions and
//! autosaves that fall back to the last good autosave, and the in-window
//! file chooser where no system dialog can open.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use caricature3d::app::autosave::previous_autosave_path;
use caricature3d::app::files::DialogBackend;
use caricature3d::app::session::{EditorSettings, Session};
use caricature3d::app::solver_worker::{
    SolveKind, SolveRequest, SolvedMesh, SolverWorker, SpaceSource, WorkerEvent,
};
use caricature3d::app::{EditorApp, EditorOptions, EditorView};
use caricature3d::fitting::{
    FitPhase, FitPrecomputation, FitSettings, StopToken, Termination, fit,
};
use caricature3d::landmarks::Landmarks;
use egui::Vec2;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

fn dev_landmarks() -> (PathBuf, PathBuf, Landmarks, [u32; 2]) {
    let (image, landmark_file) = common::dev_caricature(1);
    let (landmarks, size) = common::dev_landmarks_and_size(1);
    (image, landmark_file, landmarks, size)
}

// ----- the fit's stop token -----

#[test]
fn the_stop_token_stops_only_after_the_first_p_step_and_the_fit_says_why_it_ended() {
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let (_, _, landmarks, size) = dev_landmarks();
    let settings = FitSettings::default();

    let whole = fit(space, &pre, &landmarks, size, &settings, None, &|| false).unwrap();
    assert!(matches!(
        whole.termination,
        Termination::Converged | Termination::MaxIterations
    ));
    assert!(!whole.stopped());

    // Asked to stop from the start: a plain closure stops before anything
    // ran; the token only once the first P'-step has run, whatever the
    // order of the checks inside fit.
    let at_once = fit(space, &pre, &landmarks, size, &settings, None, &|| true).unwrap();
    assert_eq!(
        at_once.termination,
        Termination::Stopped {
            phase: FitPhase::BeforeIteration { iteration: 0 }
        }
    );
    assert!(at_once.iterations.is_empty());
    let always = || true;
    let token = StopToken::after_first_p_step(&always);
    let stopped = fit(space, &pre, &landmarks, size, &settings, None, &token).unwrap();
    assert_eq!(
        stopped.termination,
        Termination::Stopped {
            phase: FitPhase::BeforeWStep { iteration: 0 }
        }
    );
    assert_eq!(stopped.iterations.len(), 1);
    // Its face is the first iteration's P'-step: a one-iteration fit's.
    let one = FitSettings {
        iterations: 1,
        ..settings.clone()
    };
    let first = fit(space, &pre, &landmarks, size, &one, None, &|| false).unwrap();
    assert_eq!(first.termination, Termination::MaxIterations);
    assert_eq!(stopped.positions, first.positions);
}

// ----- the solver protocol -----

fn solve_request(worker: &mut SolverWorker, landmarks: &Landmarks, size: [u32; 2]) -> u64 {
    let id = worker.next_request_id();
    worker.request_solve(SolveRequest {
        id,
        landmarks: landmarks.clone(),
        image_size: size,
        settings: FitSettings::default(),
        exaggeration: 1.0,
        kind: SolveKind::Final,
        image: None,
        changed_at: Instant::now(),
    });
    id
}

/// Polls until the worker is idle; every mesh and failure on the way.
fn until_idle(worker: &mut SolverWorker) -> (Vec<SolvedMesh>, Vec<(u64, String)>) {
    let start = Instant::now();
    let mut meshes = Vec::new();
    let mut failures = Vec::new();
    loop {
        for event in worker.poll() {
            match event {
                WorkerEvent::Solved(m) => meshes.push(*m),
                WorkerEvent::SolveFailed { id, message } => failures.push((id, message)),
                WorkerEvent::LoadFailed(e) => panic!("{e}"),
                _ => {}
            }
        }
        if !worker.is_busy() {
            return (meshes, failures);
        }
        assert!(start.elapsed() < Duration::from_secs(120), "never idle");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn a_new_k_is_never_dropped_and_its_answer_carries_its_id() {
    let (_, _, landmarks, size) = dev_landmarks();
    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(common::shared_space()), || {});
    let fitted = solve_request(&mut worker, &landmarks, size);
    let (meshes, failures) = until_idle(&mut worker);
    assert!(failures.is_empty(), "{failures:?}");
    assert_eq!(meshes.last().unwrap().id, fitted);

    // Far more new k than the channels hold, without polling: the worker
    // blocks on its full result channel, the request channel fills, and
    // the newest k must still be answered.
    let mut newest = (0, 0.0);
    for i in 1..=100 {
        let k = 1.0 + f64::from(i) / 100.0;
        newest = (worker.request_exaggeration(k), k);
    }
    let (meshes, failures) = until_idle(&mut worker);
    assert!(failures.is_empty(), "{failures:?}");
    let last = meshes.last().expect("meshes for the new k");
    assert_eq!((last.id, last.exaggeration), newest);
    assert_eq!(last.fit_id, fitted);
    assert!(last.is_final());
    assert!(meshes.windows(2).all(|w| w[0].id < w[1].id));
}

#[test]
fn a_panic_inside_a_fit_is_caught_and_the_next_request_is_served() {
    let (_, _, landmarks, size) = dev_landmarks();
    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(common::shared_space()), || {});
    let good = solve_request(&mut worker, &landmarks, size);
    until_idle(&mut worker);

    worker.inject_panic_in_next_fit();
    let mut moved = landmarks.clone();
    moved.points[8][1] += 10.0;
    let crashed = solve_request(&mut worker, &moved, size);
    let (meshes, failures) = until_idle(&mut worker);
    assert!(meshes.is_empty());
    assert_eq!(failures.len(), 1);
    assert_eq!(failures[0].0, crashed);
    assert!(failures[0].1.contains("panicked"), "{}", failures[0].1);

    // The worker still runs: a new k rebuilds the last good fit, and the
    // next solve is served.
    let k = worker.request_exaggeration(1.5);
    let (meshes, _) = until_idle(&mut worker);
    assert_eq!(meshes.last().unwrap().id, k);
    assert_eq!(meshes.last().unwrap().fit_id, good);
    let next = solve_request(&mut worker, &moved, size);
    let (meshes, failures) = until_idle(&mut worker);
    assert!(failures.is_empty(), "{failures:?}");
    assert_eq!(meshes.last().unwrap().id, next);
    assert!(meshes.last().unwrap().is_final());
}

// ----- the editor -----

const SIZE: [f32; 2] = [1200.0, 720.0];

fn harness(
    image: &Path,
    landmarks: Option<&Path>,
    autosave: Option<PathBuf>,
) -> Harness<'static, EditorApp> {
    let options = EditorOptions {
        image: Some(image.to_path_buf()),
        landmarks: landmarks.map(Path::to_path_buf),
        space: SpaceSource::Loaded(common::shared_space()),
        autosave_path: autosave,
    };
    Harness::builder()
        .with_size(Vec2::from(SIZE))
        .wgpu()
        .build_eframe(move |cc| EditorApp::new(cc, options))
}

fn wait_until(
    harness: &mut Harness<'_, EditorApp>,
    what: &str,
    done: impl Fn(&EditorView<'_>) -> bool,
) {
    let start = Instant::now();
    loop {
        harness.step();
        if done(&harness.state().view()) {
            harness.step();
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "{what}: errors {:?}",
            harness.state().view().errors()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A few frames, so that the layout settles (a panel that grew, a popup's
/// sizing pass) before clicking at a widget's place.
fn settle(harness: &mut Harness<'_, EditorApp>) {
    for _ in 0..4 {
        harness.step();
    }
}

fn wait_idle(harness: &mut Harness<'_, EditorApp>) {
    wait_until(harness, "the solver did not finish", |app| app.is_idle());
}

#[test]
fn after_a_new_k_the_editor_reports_idle_and_a_panicking_fit_keeps_the_work() {
    let (image, landmark_file, _, _) = dev_landmarks();
    let mut harness = harness(&image, Some(&landmark_file), None);
    wait_idle(&mut harness);

    // A new k: answered by its own mesh, so the editor is idle again.
    harness.state_mut().settings.exaggeration = 1.4;
    wait_idle(&mut harness);
    assert_eq!(
        harness.state().view().last_mesh().unwrap().exaggeration,
        1.4
    );
    assert!(harness.query_by_label("idle").is_some());

    // A panic inside the next fit: the error shows in the status line, the
    // landmarks and the last good mesh stay, the next request is served.
    let good = harness.state().view().last_mesh().unwrap().id;
    let landmarks = harness.state().view().landmarks().unwrap().clone();
    harness
        .state()
        .view()
        .solver_worker()
        .inject_panic_in_next_fit();
    harness.state_mut().settings.lambda = 0.02;
    wait_until(&mut harness, "no error shown", |app| {
        app.errors().iter().any(|e| e.contains("panicked"))
    });
    assert!(
        harness
            .query_by_label_contains("the solver panicked")
            .is_some()
    );
    assert_eq!(harness.state().view().landmarks(), Some(&landmarks));
    assert_eq!(harness.state().view().last_mesh().unwrap().id, good);
    harness.state_mut().settings.lambda = 0.015;
    wait_idle(&mut harness);
    assert!(harness.state().view().last_mesh().unwrap().id > good);
}

#[test]
fn detections_share_one_load_of_dlibs_model() {
    let (image, landmark_file, _, _) = dev_landmarks();
    let mut harness = harness(&image, Some(&landmark_file), None);
    wait_idle(&mut harness);
    for _ in 0..2 {
        harness.get_by_label("Detect landmarks").click();
        harness.step();
        assert!(harness.state().view().is_detecting());
        wait_until(&mut harness, "detection hangs", |app| !app.is_detecting());
        assert_eq!(harness.state().view().notice(), Some("landmarks detected"));
    }
    assert_eq!(harness.state().view().detector().loads(), 1);
}

fn session_of(image: &Path, landmarks: &Landmarks) -> Session {
    Session::new(
        Some(image.to_path_buf()),
        landmarks,
        EditorSettings::default(),
    )
}

#[test]
fn a_damaged_session_or_autosave_offers_the_last_good_autosave() {
    let (image, landmark_file, landmarks, _) = dev_landmarks();
    let dir = tempfile::tempdir().unwrap();
    let autosave = dir.path().join("autosave.session.json");
    let mut older = landmarks.clone();
    older.points[30][0] += 7.0;
    session_of(&image, &older)
        .write(&previous_autosave_path(&autosave))
        .unwrap();
    let mut newer = landmarks.clone();
    newer.points[30][0] += 9.0;
    let text = serde_json::to_string_pretty(&session_of(&image, &newer)).unwrap();
    // The last autosave was cut short on disk.
    std::fs::write(&autosave, &text[..text.len() / 3]).unwrap();

    let mut harness = harness(&image, Some(&landmark_file), Some(autosave.clone()));
    harness.step();
    let errors = harness.state().view().errors().to_vec();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("autosave is damaged") && e.contains("truncated")),
        "{errors:?}"
    );
    assert!(errors.iter().all(|e| !e.contains('\n')));
    let offer = harness.state().view().autosave_offer().expect("an offer");
    assert_eq!(offer.path, previous_autosave_path(&autosave));
    assert!(
        harness
            .query_by_label_contains("the previous autosave from")
            .is_some()
    );
    settle(&mut harness);
    harness.get_by_label("Ignore").click();
    harness.step();
    assert!(harness.state().view().autosave_offer().is_none());

    // Opening a damaged session: a one-line error, the work is kept, and
    // the last good autosave is offered; Restore brings it back.
    let session = dir.path().join("broken.session.json");
    std::fs::write(&session, &text[..text.len() - 20]).unwrap();
    harness.state_mut().open_path(&session);
    harness.step();
    let last = harness.state().view().errors().last().unwrap().clone();
    assert!(
        last.contains("broken.session.json") && last.contains("truncated"),
        "{last}"
    );
    assert!(
        last.contains("the last good autosave can be restored"),
        "{last}"
    );
    assert_eq!(harness.state().view().landmarks(), Some(&landmarks));
    settle(&mut harness);
    harness.get_by_label("Restore").click();
    wait_until(&mut harness, "not restored", |app| {
        app.landmarks().is_some_and(|l| close(l, &older))
    });
}

/// The same points to within serde_json's round trip (an ulp).
fn close(a: &Landmarks, b: &Landmarks) -> bool {
    a.points.len() == b.points.len()
        && a.points
            .iter()
            .zip(&b.points)
            .all(|(p, q)| (p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9)
}

#[test]
fn without_a_dialog_backend_the_in_window_chooser_opens_and_exports() {
    let (image, landmark_file, _, _) = dev_landmarks();
    let mut harness = harness(&image, Some(&landmark_file), None);
    harness
        .state_mut()
        .file_dialogs_mut()
        .set_backend(DialogBackend::InWindow {
            reason: caricature3d::app::files::NO_DIALOG_BACKEND.into(),
        });
    wait_idle(&mut harness);
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("exports")).unwrap();

    harness.get_by_label("File").click();
    settle(&mut harness);
    harness.get_by_label("Export GLB…").click();
    settle(&mut harness);
    // The status line says what to install.
    assert!(harness.query_by_label_contains("install zenity").is_some());
    let field = harness.get_by_role_and_label(Role::TextInput, "File path:");
    assert!(field.is_focused(), "the path field has the focus");
    // Type the folder and a start of its name: the completion lists it.
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.step();
    harness
        .get_by_role_and_label(Role::TextInput, "File path:")
        .type_text(&format!("{}/exp", dir.path().display()));
    harness.step();
    settle(&mut harness);
    harness.get_by_label("exports/").click();
    settle(&mut harness);
    let folder = format!("{}/exports/", dir.path().display());
    assert_eq!(
        harness
            .get_by_role_and_label(Role::TextInput, "File path:")
            .value()
            .as_deref(),
        Some(folder.as_str())
    );
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.step();
    harness
        .get_by_role_and_label(Role::TextInput, "File path:")
        .type_text(&format!("{folder}head.glb"));
    settle(&mut harness);
    harness.get_by_label("Save").click();
    harness.step();
    let glb = dir.path().join("exports/head.glb");
    wait_until(&mut harness, "no export", |app| {
        app.notice().is_some_and(|n| n.starts_with("exported"))
    });
    let bytes = std::fs::read(&glb).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    assert!(harness.query_by_label("File path:").is_none(), "closed");

    // Open with a missing file: refused in the chooser, which stays open;
    // Cancel closes it and nothing changes.
    harness.get_by_label("File").click();
    settle(&mut harness);
    harness.get_by_label("Open landmarks…").click();
    settle(&mut harness);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.step();
    harness
        .get_by_role_and_label(Role::TextInput, "File path:")
        .type_text(&format!("{}/none.txt", dir.path().display()));
    settle(&mut harness);
    harness.get_by_label("Open").click();
    settle(&mut harness);
    assert!(harness.query_by_label_contains("no such file").is_some());
    harness.get_by_label("Cancel").click();
    settle(&mut harness);
    assert!(harness.query_by_label("File path:").is_none());
}

// ----- a real editor window, killed -----

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn editor(
    display: &str,
    runtime: &Path,
    args: &[std::ffi::OsString],
    edit_every_ms: Option<u64>,
) -> Killed {
    let mut command = Command::new(env!("CARGO_BIN_EXE_caricature3d"));
    command
        .arg("--cache-dir")
        .arg(common::test_cache_dir())
        .args(args)
        .env("DISPLAY", display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", runtime)
        .env("WINIT_UNIX_BACKEND", "x11")
        .env_remove(caricature3d::app::autosave::TEST_EDIT_ENV)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(runtime.join("editor.err")).unwrap());
    if let Some(ms) = edit_every_ms {
        command.env(caricature3d::app::autosave::TEST_EDIT_ENV, ms.to_string());
    }
    Killed(command.spawn().expect("the editor starts"))
}

fn wait_for(
    what: &str,
    limit: Duration,
    child: &mut Killed,
    runtime: &Path,
    done: impl Fn() -> bool,
) {
    let start = Instant::now();
    while !done() {
        if let Ok(Some(status)) = child.0.try_wait() {
            let err = std::fs::read_to_string(runtime.join("editor.err")).unwrap_or_default();
            panic!("the editor exited ({status}) before {what}: {err}");
        }
        assert!(
            start.elapsed() < limit,
            "{what}: timed out; stderr: {}",
            std::fs::read_to_string(runtime.join("editor.err")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_killed_editor_leaves_whole_files_and_its_last_autosave_is_restored() {
    if !common::xvfb::have("Xvfb") {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have Xvfb (see .ci/run)"
        );
        eprintln!("skipped: Xvfb is not installed");
        return;
    }
    let xvfb = common::xvfb::Xvfb::start();
    let display = xvfb.display.clone();
    let runtime = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    let (image, landmark_file, landmarks, _) = dev_landmarks();
    let session = work.path().join("work.session.json");
    session_of(&image, &landmarks).write(&session).unwrap();
    let autosave = work.path().join("autosave.session.json");
    let previous = previous_autosave_path(&autosave);
    let args: Vec<std::ffi::OsString> = vec![
        "edit".into(),
        session.clone().into(),
        "--autosave".into(),
        autosave.clone().into(),
        "--autosave-every".into(),
        "0.3".into(),
    ];

    // Edits (0.05 px right) every 50 ms, autosaves every 0.3 s; killed (SIGKILL) in the
    // middle of it, after a few autosaves.
    let mut child = editor(&display, runtime.path(), &args, Some(50));
    wait_for(
        "two autosaves",
        Duration::from_secs(120),
        &mut child,
        runtime.path(),
        || previous.is_file(),
    );
    std::thread::sleep(Duration::from_millis(1500));
    child.0.kill().unwrap();
    child.0.wait().unwrap();

    // Both autosaves are whole sessions, and they hold edits.
    let last = Session::read(&autosave).expect("the last autosave is whole");
    let before = Session::read(&previous).expect("the previous autosave is whole");
    for saved in [&last, &before] {
        let mut unedited = saved.landmarks();
        assert!(unedited.points[48][0] > landmarks.points[48][0]);
        unedited.points[48] = landmarks.points[48];
        assert!(close(&unedited, &landmarks));
    }
    // At most a temporary of the killed editor is left beside them (if it
    // died while writing one); plant one to be sure the restart removes it.
    let stale = work.path().join(".autosave.session.json.tmp4294967295");
    std::fs::write(&stale, b"{\"version\": 1, \"image_pa").unwrap();

    // Restart, restoring the autosaved session: the temporaries go, the
    // autosaves stay as they were (nothing is edited).
    let mut restore_args = args.clone();
    restore_args.push("--restore-autosave".into());
    let mut child = editor(&display, runtime.path(), &restore_args, None);
    wait_for(
        "the stale temporary removed",
        Duration::from_secs(60),
        &mut child,
        runtime.path(),
        || files_in(work.path()).iter().all(|n| !n.contains(".tmp")),
    );
    std::thread::sleep(Duration::from_secs(3));
    assert!(child.0.try_wait().unwrap().is_none(), "the editor exited");
    drop(child);
    assert_eq!(
        files_in(work.path()),
        [
            "autosave.session.json",
            "autosave.session.json.prev",
            "work.session.json"
        ]
    );
    assert_eq!(Session::read(&autosave).unwrap(), last);

    // The restore brings back the landmarks as of the last autosave (the
    // same restore as `--restore-autosave`, in a harness that can look).
    let mut harness = harness(&image, Some(&landmark_file), Some(autosave.clone()));
    assert!(harness.state_mut().restore_autosave());
    wait_until(&mut harness, "not restored", |app| {
        app.landmarks().is_some_and(|l| close(l, &last.landmarks()))
    });
    assert_eq!(harness.state().view().image_path(), Some(image.as_path()));
}
