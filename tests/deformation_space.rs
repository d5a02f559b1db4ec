//! The deformation space built from ICT-FaceKit (Sec. 3 of the paper).
mod common;

use caricature3d::deformation::Weights;
use caricature3d::deformation::extract_weights::extract_weights;
use caricature3d::deformation::space::basis_shape;
use caricature3d::lm::LmSettings;
use caricature3d::mesh::{count_inverted_triangles, rms_distance, triangle_normal};
use glam::DVec3;

fn centred(p: &[DVec3]) -> Vec<DVec3> {
    let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
    p.iter().map(|v| *v - c).collect()
}

fn unit(m: usize, l: usize, k: f64) -> Weights {
    let mut w = Weights::zeros(m);
    w.rotation[l] = k;
    w.scale[l] = k;
    w
}

#[test]
fn zero_weights_reconstruct_the_reference() {
    let space = common::space();
    let p = space
        .reconstruct(&Weights::zeros(space.basis_len()))
        .unwrap();
    let worst = p
        .iter()
        .zip(&space.reference().positions)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-6 * space.face_width(),
        "worst vertex error {worst}"
    );
}

#[test]
fn unit_weights_reconstruct_every_basis_model() {
    // Eq. 8 fixes the mesh up to a translation (the anchor), so meshes are
    // compared with their centroids removed.
    let space = common::space();
    let model = common::face_model();
    let m = space.basis_len();
    assert_eq!(m, 98);
    for (l, name) in space.basis_names().iter().enumerate() {
        let truth = basis_shape(model, space.spec(), name).unwrap();
        let p = space.reconstruct(&unit(m, l, 1.0)).unwrap();
        let rms = rms_distance(&centred(&p), &centred(&truth));
        assert!(
            rms < 0.005 * space.face_width(),
            "{name}: RMS {:.3}% of the face width",
            100.0 * rms / space.face_width()
        );
    }
}

#[test]
fn extraction_recovers_unit_weights_of_each_model() {
    let space = common::space();
    let model = common::face_model();
    let m = space.basis_len();
    let settings = LmSettings::default();
    for (l, name) in space.basis_names().iter().enumerate() {
        let truth = basis_shape(model, space.spec(), name).unwrap();
        let (w, report) = extract_weights(space, &truth, space.weight_hessian(), &settings);
        let expected = unit(m, l, 1.0);
        let err = w
            .to_vec()
            .iter()
            .zip(expected.to_vec())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.05, "{name}: max weight error {err} ({report:?})");
    }
}

#[test]
fn extraction_recovers_a_random_blend() {
    let space = common::space();
    let m = space.basis_len();
    // A deterministic pseudo-random sparse blend: a few identities and
    // expressions, rotation and scale weights drawn apart in +-[0.3, 1].
    let mut next = common::xorshift_uniform(0x2545_f491_4f6c_dd1d);
    let mut w_true = Weights::zeros(m);
    for l in [2usize, 11, 30, 76, 80, 90] {
        let sign = if next() < 0.5 { -1.0 } else { 1.0 };
        w_true.rotation[l] = sign * (0.3 + 0.7 * next());
        w_true.scale[l] = sign * (0.3 + 0.7 * next());
    }
    let p = space.reconstruct(&w_true).unwrap();
    let (w, report) = extract_weights(space, &p, space.weight_hessian(), &LmSettings::default());
    let err = w
        .to_vec()
        .iter()
        .zip(w_true.to_vec())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let target = caricature3d::deformation::extract_weights::DeformationTarget::new(space, &p);
    let e_true = caricature3d::deformation::extract_weights::deformation_energy(
        space,
        &space.blend(&w_true).unwrap().gradients(),
        &target,
    );
    // A blended gradient field is not integrable, so the face rebuilt from
    // w_true has gradients a little off T(w_true): extraction must find
    // weights at least as good as w_true for it, close to w_true, that
    // rebuild the same face. (Measured: max weight error 0.20, rebuilt face
    // within 0.38% of the face width.)
    assert!(
        report.final_energy <= e_true * (1.0 + 1e-9),
        "extraction energy {} above E(w_true) = {e_true}",
        report.final_energy
    );
    assert!(
        err < 0.25,
        "max weight error {err} ({report:?}), E(w_true) = {e_true}"
    );
    let q = space.reconstruct(&w).unwrap();
    let rms = rms_distance(&p, &q);
    assert!(
        rms < 0.005 * space.face_width(),
        "rebuilt face off by {:.3}% of the face width",
        100.0 * rms / space.face_width()
    );
}

/// Reference triangles that have an orientation: ICT's neutral mesh has a few
/// zero-area triangles at the lip corners, whose normal is undefined.
fn oriented_triangles(space: &caricature3d::deformation::DeformationSpace) -> Vec<[u32; 3]> {
    let r = &space.reference().positions;
    let mean = space
        .reference()
        .triangles
        .iter()
        .map(|t| triangle_normal(r, t).length())
        .sum::<f64>()
        / space.reference().triangles.len() as f64;
    space
        .reference()
        .triangles
        .iter()
        .copied()
        .filter(|t| triangle_normal(r, t).length() > 1e-3 * mean)
        .collect()
}

#[test]
fn doubled_identity_weights_invert_no_triangle() {
    let space = common::space();
    let m = space.basis_len();
    let r = &space.reference().positions;
    let tris = oriented_triangles(space);
    assert!(tris.len() + 10 > space.reference().triangles.len());
    for (l, name) in space.basis_names().iter().enumerate() {
        if !name.starts_with("identity") {
            continue;
        }
        let p = space.reconstruct(&unit(m, l, 2.0)).unwrap();
        let inverted = count_inverted_triangles(r, &p, &tris);
        assert_eq!(
            inverted, 0,
            "{name} at w = 2: {inverted} inverted triangles"
        );
    }
}

/// For expressions, Eq. 5 blends the scale/shear part linearly, so where an
/// expression compresses the skin to less than half (under the chin for
/// jawOpen), `I + 2 S'` has a negative determinant and the doubled gradient
/// itself is inverted: no solver can keep such a triangle. The check is that
/// the reconstruction inverts no triangle farther than one ring from a vertex
/// with an improper blended gradient (det T_i <= 0), and the lips are left out: ICT's own expression
/// meshes are already inverted there against the neutral face (jawOpen 32
/// triangles, mouthClose 416).
#[test]
fn doubled_expression_weights_invert_no_triangle_with_proper_gradients() {
    let space = common::space();
    let m = space.basis_len();
    let r = &space.reference().positions;
    let lm = space.landmark_sets().landmarks;
    let centre = (48..68).map(|k| r[lm[k] as usize]).sum::<DVec3>() / 20.0;
    let width = r[lm[48] as usize].distance(r[lm[54] as usize]);
    let away_from_lips: Vec<[u32; 3]> = oriented_triangles(space)
        .into_iter()
        .filter(|t| {
            let c = (r[t[0] as usize] + r[t[1] as usize] + r[t[2] as usize]) / 3.0;
            c.distance(centre) > 0.75 * width
        })
        .collect();
    let mut failures = Vec::new();
    for (l, name) in space.basis_names().iter().enumerate() {
        if name.starts_with("identity") {
            continue;
        }
        let w = unit(m, l, 2.0);
        let t = space.blend(&w).unwrap().gradients();
        // Vertices with improper gradients, grown by one ring.
        let mut improper: Vec<bool> = t.iter().map(|ti| ti.determinant() <= 0.0).collect();
        let seeds = improper.clone();
        for tri in &space.reference().triangles {
            if tri.iter().any(|&v| seeds[v as usize]) {
                for &v in tri {
                    improper[v as usize] = true;
                }
            }
        }
        let p = space.reconstruct(&w).unwrap();
        let inverted = away_from_lips
            .iter()
            .filter(|tri| tri.iter().all(|&v| !improper[v as usize]))
            .filter(|tri| triangle_normal(r, tri).dot(triangle_normal(&p, tri)) <= 0.0)
            .count();
        if inverted > 0 {
            failures.push(format!("{name}: {inverted}"));
        }
    }
    assert!(
        failures.is_empty(),
        "inverted triangles at w = 2: {failures:?}"
    );
}

/// The cache keeps Eq. 8's factor: a loaded space's factor is, array for
/// array and bit for bit, the one factoring its matrix again gives (that
/// its solve meets Eq. 8: `zero_weights_reconstruct_the_reference` and the
/// factor's unit tests).
#[test]
fn the_cached_factor_is_the_matrix_factored_again() {
    use caricature3d::deformation::reconstruct::ReconstructionPrecomputation;
    let space = common::space();
    let fresh = ReconstructionPrecomputation::new(
        space.vertex_count(),
        space.edge_weights(),
        space.anchor(),
    )
    .unwrap();
    let (a, b) = (
        space.precomputation().factor().parts(),
        fresh.factor().parts(),
    );
    assert!(
        a.0 == b.0 && a.1 == b.1 && a.2 == b.2,
        "the structure differs"
    );
    assert!(a.3.iter().zip(b.3).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.2.len() > space.vertex_count(), "a factor with fill-in");
}
