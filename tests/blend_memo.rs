//! The w-step's blend memo belongs to its problem, not to the thread: a
//! space replaced by another at the very same address must not get the old
//! space's blend back (the memo used to be thread-local and keyed by the
//! space's address).

mod common;

use caricature3d::deformation::cache::load_or_build;
use caricature3d::deformation::extract_weights::{
    DeformationTarget, WStepMethod, WeightProblem, deformation_energy,
};
use caricature3d::deformation::{BasisSpec, DeformationSpace};
use caricature3d::lm::LeastSquaresProblem;

fn energy_through_problem(space: &DeformationSpace, theta: &[f64]) -> (f64, f64) {
    let target = DeformationTarget::new(space, &space.reference().positions);
    let mut problem = WeightProblem::new(space, &target, WStepMethod::Bfgs);
    let through = problem.energy(theta);
    let direct = deformation_energy(space, &space.compact().blend(theta).gradients(), &target);
    (through, direct)
}

#[test]
fn a_space_replaced_in_place_gets_its_own_blend() {
    let model = common::face_model();
    let other_spec = BasisSpec {
        identity_amplitude: 1.5,
        ..BasisSpec::default()
    };
    let (b, _) = load_or_build(
        model,
        &other_spec,
        &common::test_cache_dir(),
        &mut |_, _, _| {},
    )
    .expect("second space");
    let (a, _) = load_or_build(
        model,
        &BasisSpec::default(),
        &common::test_cache_dir(),
        &mut |_, _, _| {},
    )
    .expect("space");
    let theta: Vec<f64> = (0..2 * a.basis_len())
        .map(|k| 0.05 * ((k % 7) as f64 - 3.0))
        .collect();
    let mut slot = Box::new(a);
    let (through_a, direct_a) = energy_through_problem(&slot, &theta);
    assert!((through_a - direct_a).abs() <= 1e-9 * direct_a.abs().max(1.0));
    // Same address, other data.
    *slot = b;
    let (through_b, direct_b) = energy_through_problem(&slot, &theta);
    assert!(
        (direct_a - direct_b).abs() > 1e-6 * direct_a.abs(),
        "the two spaces must differ for this test to mean anything"
    );
    assert!(
        (through_b - direct_b).abs() <= 1e-9 * direct_b.abs().max(1.0),
        "stale blend: {through_b} against {direct_b}"
    );
}
