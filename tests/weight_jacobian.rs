//! The w-step derivatives against finite differences.
mod common;

use caricature3d::deformation::Weights;
use caricature3d::deformation::blend::blend;
use caricature3d::deformation::extract_weights::*;

fn test_point(m: usize) -> Vec<f64> {
    (0..2 * m).map(|k| 0.3 * ((k as f64 * 0.7).sin())).collect()
}

#[test]
fn gradient_and_jacobian_match_finite_differences() {
    let space = common::space();
    let m = space.basis_len();
    // Target: a face from other weights, so the residuals are not zero.
    let target_w: Vec<f64> = (0..2 * m).map(|k| 0.4 * ((k as f64 * 1.3).cos())).collect();
    let target_mesh = space.reconstruct(&Weights::from_slice(&target_w)).unwrap();
    let target = DeformationTarget::new(space, &target_mesh);
    let theta = test_point(m);
    let b = blend(
        space.log_rotations(),
        space.stretches(),
        &Weights::from_slice(&theta),
    );
    let g = energy_gradient(space, &b, &target);
    let j = residual_jacobian(space, &b, &target);
    let (r0, offset) = residuals(space, &b, &target);
    // E = |r|^2 + offset must be the same energy.
    let e = deformation_energy(space, &b.gradients(), &target);
    let e_r: f64 = r0.iter().map(|x| x * x).sum::<f64>() + offset;
    assert!(
        (e - e_r).abs() < 1e-8 * e,
        "energy {e} vs residual form {e_r}"
    );
    let h = 1e-5;
    for k in [0usize, 5, 40, 77, 80, 97, m, m + 3, m + 60, m + 90] {
        let mut tp = theta.clone();
        tp[k] += h;
        let mut tm = theta.clone();
        tm[k] -= h;
        let bp = blend(
            space.log_rotations(),
            space.stretches(),
            &Weights::from_slice(&tp),
        );
        let bm = blend(
            space.log_rotations(),
            space.stretches(),
            &Weights::from_slice(&tm),
        );
        let ep = deformation_energy(space, &bp.gradients(), &target);
        let em = deformation_energy(space, &bm.gradients(), &target);
        let fd = (ep - em) / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 1e-5 * g[k].abs().max(1.0),
            "gradient {k}: analytic {} fd {fd}",
            g[k]
        );
        let (rp, _) = residuals(space, &bp, &target);
        let (rm, _) = residuals(space, &bm, &target);
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for row in 0..rp.len() {
            let fdj = (rp[row] - rm[row]) / (2.0 * h);
            worst = worst.max((fdj - j[(row, k)]).abs());
            scale = scale.max(fdj.abs());
        }
        assert!(
            worst < 1e-6 * scale.max(1.0),
            "Jacobian column {k}: worst error {worst} of {scale}"
        );
    }
}

/// The face of a fixed weight vector as the target, and another point.
fn target_and_point(
    space: &caricature3d::deformation::DeformationSpace,
) -> (DeformationTarget, Vec<f64>) {
    let m = space.basis_len();
    let target_w: Vec<f64> = (0..2 * m).map(|k| 0.4 * ((k as f64 * 1.3).cos())).collect();
    let target = DeformationTarget::new(
        space,
        &space.reconstruct(&Weights::from_slice(&target_w)).unwrap(),
    );
    (target, test_point(m))
}

#[test]
fn the_fast_f32_path_matches_the_f64_blend_and_gradient() {
    let space = common::space();
    let (target, theta) = target_and_point(space);
    let exact = blend(
        space.log_rotations(),
        space.stretches(),
        &Weights::from_slice(&theta),
    );
    let fast = space.compact().blend(&theta);
    let worst = exact
        .gradients()
        .iter()
        .zip(fast.gradients())
        .map(|(a, b)| {
            (*a - b)
                .to_cols_array()
                .iter()
                .fold(0.0f64, |x, y| x.max(y.abs()))
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-5, "blend differs by {worst}");
    let g = energy_gradient(space, &exact, &target);
    let (g_phi, g_s) = local_gradients(space, &exact, &target);
    let g_fast = space.compact().pull_back(&g_phi, &g_s);
    let scale = g.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let diff = g
        .iter()
        .zip(&g_fast)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(diff < 1e-4 * scale, "gradient differs by {diff} of {scale}");
}

/// The w-step's one-pass blend and pull-back (used at every trial point)
/// gives exactly what the two separate passes give, and the pull-back of a
/// blend already made exactly what the one pass gives: the fit's results do
/// not depend on which path computed a gradient. The energy summed in the
/// pass is Eq. 9's (`deformation_energy`, summed in another order).
#[test]
fn the_one_pass_blend_and_gradient_equal_the_two_passes_bit_for_bit() {
    let space = common::space();
    let (target, theta) = target_and_point(space);
    let separate = space.compact().blend(&theta);
    let (g_phi, g_s) = local_gradients(space, &separate, &target);
    let g_separate = space.compact().pull_back(&g_phi, &g_s);
    let local = |i: usize, v, r, s| local_energy_gradient(space, &target, i, v, r, s);
    let (fused, g_fused, e_fused) = space.compact().blend_and_pull_back(&theta, &local);
    assert_eq!(fused.gradients(), separate.gradients());
    assert_eq!(fused.rotation_vectors, separate.rotation_vectors);
    assert_eq!(g_fused, g_separate);
    assert!(g_fused.iter().any(|g| g.abs() > 0.0));
    let (g_kept, e_kept) = space.compact().pull_back_local(&separate, &local);
    assert_eq!((g_kept, e_kept), (g_fused.clone(), e_fused));
    let e_def = deformation_energy(space, &separate.gradients(), &target);
    let e_pass = (target.edge_energy + e_fused).max(0.0);
    assert!(
        (e_pass - e_def).abs() <= 1e-12 * e_def,
        "{e_pass} against {e_def}"
    );
    assert!(e_def > 0.0);

    // Through the problem: a trial energy leaves the gradient that the
    // next linearisation uses, equal to the one it would compute.
    let problem = |memo| WeightProblem {
        memo,
        ..WeightProblem::new(space, &target, WStepMethod::Bfgs)
    };
    use caricature3d::lm::LeastSquaresProblem;
    let mut after_trial = problem(BlendMemo::default());
    let e_trial = after_trial.energy(&theta);
    let (e1, g1, _) = after_trial.linearize(&theta);
    let mut cold = problem(BlendMemo::default());
    let (e2, g2, _) = cold.linearize(&theta);
    assert_eq!((e1, &g1), (e2, &g2));
    assert_eq!(e_trial, e1);
}
