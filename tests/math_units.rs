//! Unit tests of the small math: polar decomposition, rotation log/exp,
//! cotangent weights, topology checks, LM.

use caricature3d::deformation::cotangent_weights::cotangent_weights;
use caricature3d::face_model::topology::{TopologyError, check_manifold_with_boundary};
use caricature3d::face_model::{parse_obj, triangulate};
use caricature3d::geometry::polar::polar_decomposition;
use caricature3d::geometry::rotation::{
    exp_rotation, log_rotation, right_jacobian, right_jacobian_transpose_apply, skew,
};
use glam::{DMat3, DVec3};

fn pseudo_random(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed.max(1);
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn max_abs(m: DMat3) -> f64 {
    m.to_cols_array().iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

#[test]
fn polar_gives_a_rotation_and_a_symmetric_stretch() {
    let mut rnd = pseudo_random(7);
    for case in 0..2000 {
        let mut t = DMat3::from_cols_array(&std::array::from_fn(|_| rnd()));
        if case % 3 == 0 {
            t += DMat3::IDENTITY * 2.0; // near-identity deformations too
        }
        if case % 5 == 0 {
            t.z_axis = -t.z_axis; // reflections
        }
        let p = polar_decomposition(t);
        let r = p.rotation;
        assert!(
            max_abs(r.transpose() * r - DMat3::IDENTITY) < 1e-10,
            "R^T R != I for {t:?}"
        );
        assert!(
            (r.determinant() - 1.0).abs() < 1e-10,
            "det R = {}",
            r.determinant()
        );
        assert!(max_abs(p.stretch - p.stretch.transpose()) < 1e-12);
        assert!(
            max_abs(r * p.stretch - t) < 1e-9 * max_abs(t).max(1.0),
            "RS != T for {t:?}"
        );
    }
    // A pure rotation decomposes into itself and the identity.
    let rot = exp_rotation(DVec3::new(0.3, -1.1, 0.5));
    let p = polar_decomposition(rot * 1.5);
    assert!(max_abs(p.rotation - rot) < 1e-12);
    assert!(max_abs(p.stretch - DMat3::IDENTITY * 1.5) < 1e-12);
}

#[test]
fn log_and_exp_are_inverse_also_near_zero_and_pi() {
    let mut rnd = pseudo_random(11);
    let pi = std::f64::consts::PI;
    for case in 0..3000 {
        let axis = DVec3::new(rnd(), rnd(), rnd()).normalize();
        let angle = match case % 4 {
            0 => 1e-9 * rnd().abs(),
            1 => pi - 1e-7 * rnd().abs(),
            2 => pi * rnd().abs(),
            _ => 1e-3 * rnd().abs(),
        };
        let phi = axis * angle;
        let r = exp_rotation(phi);
        assert!(max_abs(r.transpose() * r - DMat3::IDENTITY) < 1e-12);
        let back = log_rotation(r);
        assert!(
            max_abs(exp_rotation(back) - r) < 1e-9,
            "exp(log R) != R at angle {angle}"
        );
        if angle < pi - 1e-6 {
            assert!(
                (back - phi).length() < 1e-8 * angle.max(1e-9) + 1e-12,
                "log(exp phi) != phi at {angle}"
            );
        }
        // Matrix form of Eq. 2: log R = theta [omega]_x.
        assert!(
            (skew(back) - skew(axis * back.length()))
                .to_cols_array()
                .iter()
                .all(|x| x.abs() < 1e-12)
        );
    }
    assert_eq!(log_rotation(DMat3::IDENTITY), DVec3::ZERO);
    // Exactly pi about x.
    let r = DMat3::from_diagonal(DVec3::new(1.0, -1.0, -1.0));
    let w = log_rotation(r);
    assert!((w.length() - pi).abs() < 1e-12 && (w.normalize().x.abs() - 1.0).abs() < 1e-12);
}

#[test]
fn right_jacobian_matches_finite_differences() {
    let phi = DVec3::new(0.4, -0.7, 0.2);
    let d = DVec3::new(0.3, 0.1, -0.5);
    let h = 1e-6;
    let fd = (exp_rotation(phi + d * h) - exp_rotation(phi - d * h)) * (0.5 / h);
    let analytic = exp_rotation(phi) * skew(right_jacobian(phi) * d);
    assert!(max_abs(fd - analytic) < 1e-8);
}

/// The w-step's `J_r^T x` by cross products is the matrix's product, for
/// large angles and for those small enough for the series.
#[test]
fn right_jacobian_transpose_by_cross_products_is_the_matrix_product() {
    let x = DVec3::new(-0.8, 0.35, 1.2);
    for phi in [
        DVec3::new(0.4, -0.7, 0.2),
        DVec3::new(2.5, 0.3, -1.1),
        DVec3::new(1e-4, -2e-4, 5e-5),
        DVec3::ZERO,
    ] {
        let by_matrix = right_jacobian(phi).transpose() * x;
        let by_cross = right_jacobian_transpose_apply(phi, x);
        assert!((by_matrix - by_cross).length() < 1e-14, "{phi:?}");
    }
}

fn grid(n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64, j as f64);
            p.push(DVec3::new(
                x + 0.3 * (y * 1.7).sin(),
                y,
                0.2 * (x * 0.9).cos(),
            ));
        }
    }
    let mut t = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (j * n + i) as u32;
            t.push([a, a + 1, a + n as u32 + 1]);
            t.push([a, a + n as u32 + 1, a + n as u32]);
        }
    }
    (p, t)
}

#[test]
fn cotangent_laplacian_is_symmetric_and_annihilates_constants() {
    let (p, t) = grid(9);
    let w = cotangent_weights(&p, &t);
    assert!(
        w.weights.iter().all(|&c| c > 0.0),
        "weights are clamped positive"
    );
    let ones = vec![3.5; p.len()];
    assert!(w.apply_laplacian(&ones).iter().all(|v| v.abs() < 1e-12));
    // Symmetric: x^T L y = y^T L x.
    let x: Vec<f64> = (0..p.len()).map(|k| (k as f64 * 0.37).sin()).collect();
    let y: Vec<f64> = (0..p.len()).map(|k| (k as f64 * 0.11).cos()).collect();
    let lx = w.apply_laplacian(&x);
    let ly = w.apply_laplacian(&y);
    let a: f64 = y.iter().zip(&lx).map(|(u, v)| u * v).sum();
    let b: f64 = x.iter().zip(&ly).map(|(u, v)| u * v).sum();
    assert!((a - b).abs() < 1e-10 * a.abs().max(1.0));
    // A flat, regular right-triangle grid has the classic weights: 1 on axis
    // edges shared by two triangles, 0 (floored) on diagonals.
    let flat: Vec<DVec3> = (0..9)
        .map(|k| DVec3::new((k % 3) as f64, (k / 3) as f64, 0.0))
        .collect();
    let (_, ft) = grid(3);
    let fw = cotangent_weights(&flat, &ft);
    let centre_edges: Vec<f64> = fw
        .edges
        .iter()
        .zip(&fw.weights)
        .filter(|(e, _)| e.contains(&4) && (e[0].abs_diff(e[1]) == 1 || e[0].abs_diff(e[1]) == 3))
        .map(|(_, &c)| c)
        .collect();
    assert_eq!(centre_edges.len(), 4);
    assert!(
        centre_edges.iter().all(|c| (c - 1.0).abs() < 1e-12),
        "{centre_edges:?}"
    );
}

const GOOD_OBJ: &str =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\n";

fn topology_of(obj: &str) -> Result<(), TopologyError> {
    let g = parse_obj(obj, "test.obj").expect("parses");
    let t = triangulate(&g.polygons, g.positions.len(), "test.obj").expect("triangulates");
    check_manifold_with_boundary(g.positions.len(), &t)
}

#[test]
fn topology_checks_accept_a_strip_and_reject_broken_meshes() {
    assert_eq!(topology_of(GOOD_OBJ), Ok(()));
    // Second quad flipped.
    let flipped = GOOD_OBJ.replace("f 2 5 6 3", "f 3 6 5 2");
    assert!(matches!(
        topology_of(&flipped),
        Err(TopologyError::InconsistentOrientation(..))
    ));
    // Two separate pieces.
    let apart = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 1 2 3\nf 4 5 6\n";
    assert!(matches!(
        topology_of(apart),
        Err(TopologyError::Disconnected(2))
    ));
    // Three triangles on one edge.
    let fin = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n";
    assert!(matches!(
        topology_of(fin),
        Err(TopologyError::NonManifoldEdge(..))
    ));
    // Two fans touching at one vertex (a bow tie).
    let bowtie = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv -1 0 0\nv -1 -1 0\nf 1 2 3\nf 1 4 5\n";
    assert!(matches!(
        topology_of(bowtie),
        Err(TopologyError::NonManifoldVertex(0))
    ));
    // A vertex no face uses.
    let unused = format!("{GOOD_OBJ}v 9 9 9\n");
    assert!(matches!(
        topology_of(&unused),
        Err(TopologyError::UnusedVertex(6))
    ));
    // A closed surface (tetrahedron) has no boundary.
    let tet = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
    assert!(matches!(topology_of(tet), Err(TopologyError::NoBoundary)));
    // Parse errors name the line.
    let err = parse_obj("v 0 0 0\nv 1 x 0\n", "bad.obj")
        .unwrap_err()
        .to_string();
    assert!(err.contains("bad.obj:2"), "{err}");
    let err = parse_obj("v 0 0 0\nf 1 2 3\n", "bad.obj")
        .unwrap_err()
        .to_string();
    assert!(err.contains("past the vertices"), "{err}");
}

#[test]
fn levenberg_marquardt_solves_rosenbrock_and_reports_why_it_stopped() {
    use caricature3d::lm::*;
    struct Rosenbrock;
    impl LeastSquaresProblem for Rosenbrock {
        fn dim(&self) -> usize {
            2
        }
        fn energy(&mut self, t: &[f64]) -> f64 {
            let r = [10.0 * (t[1] - t[0] * t[0]), 1.0 - t[0]];
            r[0] * r[0] + r[1] * r[1]
        }
        fn linearize(&mut self, t: &[f64]) -> (f64, Vec<f64>, faer::Mat<f64>) {
            let r = [10.0 * (t[1] - t[0] * t[0]), 1.0 - t[0]];
            let j = [[-20.0 * t[0], 10.0], [-1.0, 0.0]];
            let g = (0..2)
                .map(|c| 2.0 * (j[0][c] * r[0] + j[1][c] * r[1]))
                .collect();
            let h = faer::Mat::from_fn(2, 2, |a, b| 2.0 * (j[0][a] * j[0][b] + j[1][a] * j[1][b]));
            (r[0] * r[0] + r[1] * r[1], g, h)
        }
    }
    let mut theta = vec![-1.2, 1.0];
    let report = levenberg_marquardt(&mut Rosenbrock, &mut theta, &LmSettings::default());
    assert!(
        (theta[0] - 1.0).abs() < 1e-6 && (theta[1] - 1.0).abs() < 1e-6,
        "{theta:?} {report:?}"
    );
    assert!(report.final_energy < 1e-12 && report.initial_energy > 1.0);
    assert_ne!(report.termination, Termination::MaxIterations);
    let mut theta = vec![-1.2, 1.0];
    let capped = levenberg_marquardt(
        &mut Rosenbrock,
        &mut theta,
        &LmSettings {
            max_iterations: 2,
            ..Default::default()
        },
    );
    assert_eq!(capped.termination, Termination::MaxIterations);
    assert_eq!(capped.iterations, 2);
}

#[test]
fn crossing_triangle_pairs_are_counted() {
    use caricature3d::mesh::count_crossing_triangle_pairs;
    // Two triangles piercing each other, one far away, and one that
    // pierces the first but shares a vertex with it (not counted).
    let p = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(2.0, 0.0, 0.0),
        DVec3::new(0.0, 2.0, 0.0),
        DVec3::new(0.5, 0.5, -1.0),
        DVec3::new(0.5, 0.5, 1.0),
        DVec3::new(1.5, 1.5, 1.0),
        DVec3::new(10.0, 10.0, 10.0),
        DVec3::new(11.0, 10.0, 10.0),
        DVec3::new(10.0, 11.0, 10.0),
    ];
    let t = vec![[0, 1, 2], [3, 4, 5], [6, 7, 8], [0, 3, 4]];
    assert_eq!(count_crossing_triangle_pairs(&p, &t, &|_| false), 1);
    assert_eq!(count_crossing_triangle_pairs(&p, &t, &|k| k == 1), 0);
    // A flat grid crosses nothing.
    let (gp, gt) = grid(6);
    assert_eq!(count_crossing_triangle_pairs(&gp, &gt, &|_| false), 0);
}

/// Two sheets facing each other across a 0.5 gap pair each vertex with the
/// one across; one sheet alone, or two sheets that face the same way (one
/// above the other's back), pair nothing.
#[test]
fn facing_vertex_pairs_find_the_two_sides_of_a_gap() {
    use caricature3d::mesh::facing_vertex_pairs;
    let n = 6;
    let (a, ta) = grid(n);
    assert!(facing_vertex_pairs(&a, &ta, 1.0, 0.5).is_empty());
    let k = a.len() as u32;
    let mut p = a.clone();
    p.extend(a.iter().map(|v| *v + DVec3::new(0.0, 0.0, 0.5)));
    let mut facing = ta.clone();
    facing.extend(ta.iter().map(|t| [t[0] + k, t[2] + k, t[1] + k]));
    let pairs = facing_vertex_pairs(&p, &facing, 1.0, 0.5);
    let expected: Vec<(u32, u32)> = (0..k).map(|i| (i, i + k)).collect();
    assert_eq!(pairs, expected);
    let mut same_way = ta.clone();
    same_way.extend(ta.iter().map(|t| [t[0] + k, t[1] + k, t[2] + k]));
    assert!(facing_vertex_pairs(&p, &same_way, 1.0, 0.5).is_empty());
    // Beyond the radius, nothing.
    assert!(facing_vertex_pairs(&p, &facing, 0.4, 0.5).is_empty());
}

/// Bad input to public functions is an error, never a panic: a polygon
/// with fewer than three vertices (an empty `f` line's polygon underflowed
/// `len() - 1`), and landmark RMS of fewer than 68 points (an index panic).
#[test]
fn short_polygons_and_short_landmark_lists_are_errors() {
    for poly in [vec![], vec![0u32], vec![0, 1]] {
        let err = triangulate(std::slice::from_ref(&poly), 3, "x.obj")
            .unwrap_err()
            .to_string();
        assert!(err.contains("at least 3 vertices"), "{poly:?}: {err}");
    }
    assert_eq!(
        triangulate(&[vec![0, 1, 2]], 3, "x.obj").unwrap(),
        vec![[0, 1, 2]]
    );
    use caricature3d::fitting::landmark_rms;
    let full = vec![[1.0, 2.0]; 68];
    assert_eq!(landmark_rms(&full, &full).unwrap().all, 0.0);
    let short = vec![[1.0, 2.0]; 67];
    let err = landmark_rms(&short, &full).unwrap_err().to_string();
    assert!(err.contains("68 projected points, got 67"), "{err}");
    assert!(landmark_rms(&full, &[]).is_err());
}
