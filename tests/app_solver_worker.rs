//! The editor's solver thread on its own: the latest request wins, a running
//! fit stops at its next step when newer landmarks arrive, every result
//! comes with a repaint request, and the thread is named "solver".

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use caricature3d::app::solver_worker::{
    SolveRequest, SolvedMesh, SolverWorker, SpaceSource, WorkerEvent,
};
use caricature3d::fitting::FitSettings;
use caricature3d::io::landmarks::Landmarks;

fn request(worker: &mut SolverWorker, landmarks: &Landmarks, size: [u32; 2], cold: bool) -> u64 {
    let id = worker.next_request_id();
    worker.request_solve(SolveRequest {
        id,
        landmarks: landmarks.clone(),
        image_size: size,
        settings: FitSettings::default(),
        exaggeration: 1.0,
        cold_start: cold,
        changed_at: Instant::now(),
    });
    id
}

/// Meshes until one answers `id`.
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
    let (image, landmark_file) = common::dev_caricature(1);
    let size = {
        let i = image::open(&image).unwrap();
        [i.width(), i.height()]
    };
    let landmarks = Landmarks::read(&landmark_file).unwrap();
    let repaints = Arc::new(AtomicUsize::new(0));
    let counter = repaints.clone();
    let names = Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen = names.clone();
    let mut worker = SolverWorker::spawn(SpaceSource::Loaded(common::shared_space()), move || {
        counter.fetch_add(1, Ordering::SeqCst);
        let name = std::thread::current().name().map(str::to_string);
        seen.lock().unwrap().push(name);
    });

    let first = request(&mut worker, &landmarks, size, true);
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
        last = request(&mut worker, &moved, size, false);
    }
    let meshes = meshes_until(&mut worker, last);
    assert!(meshes.len() <= 3, "{} meshes for 10 requests", meshes.len());
    assert_eq!(meshes.last().unwrap().id, last);
    assert!(meshes.windows(2).all(|w| w[0].id < w[1].id));
    assert!(!meshes.last().unwrap().stopped);

    // A full fit interrupted by newer landmarks stops at its next step.
    moved.points[8][1] += 15.0;
    let interrupted = request(&mut worker, &moved, size, true);
    let start = Instant::now();
    while worker.solving() != Some(interrupted) {
        assert!(start.elapsed() < Duration::from_secs(30));
        std::thread::sleep(Duration::from_micros(200));
    }
    std::thread::sleep(Duration::from_millis(5));
    moved.points[8][1] -= 5.0;
    let newest = request(&mut worker, &moved, size, false);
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
