//! ARAP on its own: handles moved rigidly move the whole mesh rigidly.
mod common;

use caricature3d::baselines::arap::{ArapConstraints, ArapPrecomputation};
use caricature3d::fitting::camera::rotation_from_euler;
use glam::DVec3;

#[test]
fn a_rigid_motion_of_the_handles_moves_the_mesh_rigidly() {
    let space = common::space();
    let rest = &space.reference().positions;
    let size = space.face_width();
    let r = rotation_from_euler(0.3, -0.5, 0.2);
    let t = DVec3::new(3.0, -1.0, 2.0);
    let moved: Vec<DVec3> = rest.iter().map(|p| r * *p + t).collect();
    // Handles spread over the head: every 500th vertex.
    let handles: Vec<(u32, DVec3)> = (0..rest.len())
        .step_by(500)
        .map(|v| (v as u32, moved[v]))
        .collect();
    let c = ArapConstraints {
        handles: &handles,
        landmarks: &[],
        camera: None,
        handle_weight: 1e10,
        landmark_weight: 0.0,
    };
    let pre = ArapPrecomputation::new(rest, &space.reference().triangles, &c).unwrap();
    // From the handles' best rigid fit, the rigid pose is kept exactly.
    let out = pre.solve(&pre.initial_guess(&handles), 5);
    let worst = out
        .iter()
        .zip(&moved)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-6 * size,
        "worst vertex error {worst} cm ({:e} of the size)",
        worst / size
    );
    // From the rest pose, local/global iterations lower the error steadily.
    let err = |p: &[DVec3]| {
        p.iter()
            .zip(&moved)
            .map(|(a, b)| a.distance_squared(*b))
            .sum::<f64>()
    };
    let e5 = err(&pre.solve(rest, 5));
    let e20 = err(&pre.solve(rest, 20));
    assert!(e20 < e5, "ARAP did not converge: {e5} -> {e20}");
}

#[test]
fn handles_pull_the_mesh_smoothly() {
    // A non-rigid pull: one handle moves; the mesh follows without flipping.
    let space = common::space();
    let rest = &space.reference().positions;
    let nose = space.landmark_sets().landmarks[30];
    let back = space.anchor() as u32;
    let handles = [
        (nose, rest[nose as usize] + DVec3::new(0.0, 0.0, 2.0)),
        (back, rest[back as usize]),
    ];
    let c = ArapConstraints {
        handles: &handles,
        landmarks: &[],
        camera: None,
        handle_weight: 1e6,
        landmark_weight: 0.0,
    };
    let pre = ArapPrecomputation::new(rest, &space.reference().triangles, &c).unwrap();
    let out = pre.solve(rest, 10);
    assert!((out[nose as usize] - rest[nose as usize] - DVec3::new(0.0, 0.0, 2.0)).length() < 0.01);
    let inverted =
        caricature3d::mesh::count_inverted_triangles(rest, &out, &space.reference().triangles);
    assert_eq!(inverted, 0);
}
