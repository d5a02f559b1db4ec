//! The fitted head is clean (no crossing triangles, folds or spikes): on
//! every dev caricature, no triangles cross away from the lips, the
//! landmarks are met, and folds stay near the reference's; single landmarks
//! dragged by 10% of the face width keep it so, with no edge stretched more
//! than twice the undragged fit's largest stretch.

mod common;

use caricature3d::fitting::{FitPrecomputation, FitResult, FitSettings, fit};
use caricature3d::landmarks::Landmarks;
use caricature3d::mesh::{
    count_crossing_triangle_pairs, count_folds, lip_triangles, max_edge_stretch,
};

const DEV: [u32; 10] = common::DEV_IDS;

struct Quality {
    crossing: usize,
    folds: usize,
    /// Folds between triangles away from the lips (the reference has none).
    folds_away: usize,
    stretch: f64,
}

/// Crossing pairs away from the lips (farther than a quarter of the mouth
/// width from every lip landmark vertex, on the fitted and on the reference
/// head), folds (normals more than 120 degrees apart) on the whole head and
/// away from the lips, the largest edge stretch.
fn quality(r: &FitResult) -> Quality {
    let space = common::space();
    let tris = &space.reference().triangles;
    let lm = space.landmark_sets().landmarks;
    let lips: Vec<u32> = lm[48..68].to_vec();
    let near_fit = lip_triangles(&r.positions, tris, &lips, [lm[48], lm[54]], 0.25);
    let near_ref = lip_triangles(
        &space.reference().positions,
        tris,
        &lips,
        [lm[48], lm[54]],
        0.25,
    );
    let away: Vec<[u32; 3]> = (0..tris.len())
        .filter(|&t| !(near_fit[t] || near_ref[t]))
        .map(|t| tris[t])
        .collect();
    Quality {
        crossing: count_crossing_triangle_pairs(&r.positions, tris, &|t| {
            near_fit[t] || near_ref[t]
        }),
        folds: count_folds(&r.positions, tris, 120.0),
        folds_away: count_folds(&r.positions, &away, 120.0),
        stretch: max_edge_stretch(&space.reference().positions, &r.positions, tris),
    }
}

fn fit_dev(n: u32, landmarks: &Landmarks) -> FitResult {
    fit_dev_with(n, landmarks, &FitSettings::default())
}

fn fit_dev_with(n: u32, landmarks: &Landmarks, settings: &FitSettings) -> FitResult {
    let space = common::space();
    static PRE: std::sync::OnceLock<FitPrecomputation> = std::sync::OnceLock::new();
    let pre = PRE.get_or_init(|| FitPrecomputation::new(space));
    let (image, _) = common::dev_caricature(n);
    let (w, h) = image::image_dimensions(image).expect("image size");
    fit(space, pre, landmarks, [w, h], settings, None, &|| false).expect("fit")
}

#[test]
fn reference_head_has_eight_folds_and_no_crossings() {
    let space = common::space();
    let tris = &space.reference().triangles;
    let lm = space.landmark_sets().landmarks;
    let lips: Vec<u32> = lm[48..68].to_vec();
    let near = lip_triangles(
        &space.reference().positions,
        tris,
        &lips,
        [lm[48], lm[54]],
        0.25,
    );
    assert_eq!(count_folds(&space.reference().positions, tris, 120.0), 8);
    // All eight at the lips.
    let away: Vec<[u32; 3]> = (0..tris.len())
        .filter(|&t| !near[t])
        .map(|t| tris[t])
        .collect();
    assert_eq!(count_folds(&space.reference().positions, &away, 120.0), 0);
    assert_eq!(
        count_crossing_triangle_pairs(&space.reference().positions, tris, &|t| near[t]),
        0
    );
    // Without the lip mask the closed lips cross (the measure sees them).
    assert!(count_crossing_triangle_pairs(&space.reference().positions, tris, &|_| false) > 50);
}

/// The texture's seam runs down the back of the head and neck: every
/// triangle whose texture coordinates wrap around the texture (spanning
/// more than half its width, so that it shows a squeezed copy of the whole
/// texture) lies in the back half of the head; the face keeps more than half
/// the texture's width between the jaw's ends. With the unwrap's axis
/// through the head's centroid, 62 triangles down the front of the throat
/// wrapped: lines from the chin down and across the neck in every render.
#[test]
fn the_texture_seam_runs_down_the_back() {
    let space = common::space();
    let p = &space.reference().positions;
    let uv = caricature3d::fitting::texture::cylindrical_uv(p);
    let (z0, z1) = p
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), q| (a.min(q.z), b.max(q.z)));
    let middle = 0.5 * (z0 + z1);
    let mut wrapping = 0;
    for t in &space.reference().triangles {
        let u = t.map(|v| uv[v as usize][0]);
        let span =
            u.iter().copied().fold(f32::MIN, f32::max) - u.iter().copied().fold(f32::MAX, f32::min);
        if span > 0.5 {
            wrapping += 1;
            let z = t.iter().map(|&v| p[v as usize].z).sum::<f64>() / 3.0;
            assert!(
                z < middle,
                "a triangle at z = {z:.2} cm (middle {middle:.2}) wraps the texture"
            );
        }
    }
    // The seam itself is there, at the back.
    assert!(wrapping > 0);
    let lm = space.landmark_sets().landmarks;
    let jaw = uv[lm[16] as usize][0] - uv[lm[0] as usize][0];
    assert!(jaw > 0.5, "the face spans {jaw} of the texture's width");
}

#[test]
fn dev_caricatures_fit_clean_heads() {
    let mut inner = Vec::new();
    let mut folds = Vec::new();
    let mut folds_away = Vec::new();
    for n in DEV {
        let (_, txt) = common::dev_caricature(n);
        let landmarks = Landmarks::read(&txt).expect("landmarks");
        let r = fit_dev(n, &landmarks);
        let q = quality(&r);
        eprintln!(
            "dev {n}: crossing {} folds {} ({} away from the lips) stretch {:.2} rms inner {:.4} all {:.4}",
            q.crossing, q.folds, q.folds_away, q.stretch, r.rms_px.inner, r.rms_px.all
        );
        assert_eq!(
            q.crossing, 0,
            "dev {n}: crossing triangle pairs away from the lips"
        );
        assert!(
            r.rms_px.all <= 0.5,
            "dev {n}: RMS of all 68 {}",
            r.rms_px.all
        );
        inner.push(r.rms_px.inner);
        folds.push(q.folds);
        folds_away.push(q.folds_away);
    }
    let mean_inner = inner.iter().sum::<f64>() / inner.len() as f64;
    assert!(mean_inner <= 0.05, "mean inner RMS {mean_inner}");
    // The paper's P'-step and w-step give 25-245 folds (mean 67); the
    // reference head has 8. docs/fitting.md, "The clean head", has the figures.
    let mean_folds = folds.iter().sum::<usize>() as f64 / folds.len() as f64;
    assert!(mean_folds <= 30.0, "mean folds {mean_folds}: {folds:?}");
    // Away from the lips (where the reference has none of its 8): 0-7, mean
    // 2.4 with the defaults (3.2 with the kernels' tips not rounded, at the
    // eye corners' landmark vertices; docs/fitting.md, "Where the folds are").
    let mean_away = folds_away.iter().sum::<usize>() as f64 / folds_away.len() as f64;
    assert!(
        mean_away <= 3.0,
        "mean folds away from the lips {mean_away}: {folds_away:?}"
    );
}

/// Fits dev caricature `n` with landmark `k` moved by `(dx, dy) x step`
/// pixels and asserts the drag keeps the head clean: no crossing pairs away
/// from the lips, no edge stretched over twice `undragged`'s largest
/// stretch, landmarks met.
fn assert_drag_clean(
    n: u32,
    landmarks: &Landmarks,
    undragged: &Quality,
    k: usize,
    (dx, dy): (f64, f64),
    step: f64,
) {
    let mut moved = landmarks.clone();
    moved.points[k][0] += dx * step;
    moved.points[k][1] += dy * step;
    let r = fit_dev(n, &moved);
    let q = quality(&r);
    let what = format!("dev {n}, landmark {k} moved ({dx}, {dy}) x {step:.0} px");
    assert_eq!(q.crossing, 0, "{what}: crossing pairs");
    assert!(
        q.stretch <= 2.0 * undragged.stretch,
        "{what}: stretch {} against {}",
        q.stretch,
        undragged.stretch
    );
    assert!(
        r.rms_px.inner <= 0.05,
        "{what}: inner RMS {}",
        r.rms_px.inner
    );
    assert!(r.rms_px.all <= 0.5, "{what}: RMS {}", r.rms_px.all);
}

/// Jaw and chin dragged by 10% of the face width
/// (the landmarks' bounding-box width) in five directions: no crossing
/// triangles away from the lips, landmarks met, and no spike (no edge
/// stretched more than twice the undragged fit's largest stretch). Eye
/// corners and brows are held back where they would cross (the next
/// tests); mouth corners and the nose base can still stretch past the
/// bound (docs/fitting.md, "The reach limit").
#[test]
fn dragged_landmarks_keep_the_head_clean() {
    for n in [1u32, 6, 30] {
        let (_, txt) = common::dev_caricature(n);
        let landmarks = Landmarks::read(&txt).expect("landmarks");
        let undragged = quality(&fit_dev(n, &landmarks));
        let [x0, _, x1, _] = landmarks.bounding_box();
        let step = 0.1 * (x1 - x0);
        for k in [2usize, 5, 8, 11, 14] {
            for direction in [(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (0.7, 0.7)] {
                assert_drag_clean(n, &landmarks, &undragged, k, direction, step);
            }
        }
    }
}

/// Eye corners, the nose base and the brows dragged by 10% of the face
/// width in directions where the correction applied at once folds space
/// (each of the first eight crossed 6-50 pairs before the P'-step carried
/// the rest of the way as a flow: docs/fitting.md, "Drags"; the last two
/// crossed 6 pairs each while the flow moved the reference's positions
/// instead of the head being corrected). Not every direction of every
/// landmark is clean yet (same section: known limits).
#[test]
fn far_drags_that_fold_space_are_carried_by_the_flow() {
    let cases: [(u32, usize, (f64, f64)); 10] = [
        (1, 36, (-1.0, 0.0)),
        (1, 33, (0.0, -1.0)),
        (1, 42, (0.0, -1.0)),
        (1, 19, (0.0, 1.0)),
        (1, 24, (0.0, 1.0)),
        (6, 36, (0.0, -1.0)),
        (6, 39, (0.0, -1.0)),
        (6, 45, (1.0, 0.0)),
        (30, 30, (0.0, -1.0)),
        (36, 39, (0.0, -1.0)),
    ];
    for n in [1u32, 6, 30, 36] {
        let (_, txt) = common::dev_caricature(n);
        let landmarks = Landmarks::read(&txt).expect("landmarks");
        let undragged = quality(&fit_dev(n, &landmarks));
        let [x0, _, x1, _] = landmarks.bounding_box();
        let step = 0.1 * (x1 - x0);
        for &(_, k, direction) in cases.iter().filter(|c| c.0 == n) {
            assert_drag_clean(n, &landmarks, &undragged, k, direction, step);
        }
    }
}

/// Dev caricature `n`'s landmarks with landmark `k` moved by `(dx, dy)`
/// times `fraction` of the face width (the landmarks' bounding-box width):
/// the landmarks, that step (pixels) and a description for messages.
fn dev_landmarks_moved(
    n: u32,
    k: usize,
    (dx, dy): (f64, f64),
    fraction: f64,
) -> (Landmarks, f64, String) {
    let (_, txt) = common::dev_caricature(n);
    let mut moved = Landmarks::read(&txt).expect("landmarks");
    let [x0, _, x1, _] = moved.bounding_box();
    let step = fraction * (x1 - x0);
    moved.points[k][0] += dx * step;
    moved.points[k][1] += dy * step;
    let what = format!("dev {n}, landmark {k} moved ({dx}, {dy}) x {step:.0} px");
    (moved, step, what)
}

/// Drags that ask for skin squeezed thinner than the mesh can follow (an eye
/// corner into its eye, a brow point onto its neighbour, each by 10% of the
/// face width): with the reach limit off, Eq. 15 meets the moved landmark
/// and the head crosses itself away from the lips; with it on (the
/// default), the head is clean, the landmarks away from the crossing are
/// met as before, and the moved landmark follows at least half of its drag
/// (docs/fitting.md, "The reach limit").
#[test]
fn drags_the_skin_cannot_follow_are_held_back_to_a_clean_head() {
    let cases: [(u32, usize, (f64, f64)); 5] = [
        (1, 19, (1.0, 0.0)),
        (1, 42, (0.7, 0.7)),
        (6, 39, (-1.0, 0.0)),
        (6, 42, (1.0, 0.0)),
        (3, 36, (1.0, 0.0)),
    ];
    let unlimited = FitSettings {
        reach_limit: false,
        ..FitSettings::default()
    };
    for (n, k, (dx, dy)) in cases {
        let (moved, step, what) = dev_landmarks_moved(n, k, (dx, dy), 0.1);
        let met = fit_dev_with(n, &moved, &unlimited);
        assert!(met.reach_limit.is_none(), "{what}: limit off");
        let crossing_met = quality(&met).crossing;
        assert!(crossing_met > 0, "{what}: the drag no longer crosses");
        let r = fit_dev(n, &moved);
        assert_eq!(quality(&r).crossing, 0, "{what}: crossing pairs");
        let reach = r.reach_limit.as_ref().expect("the reach limit acted");
        assert_eq!(reach.crossing_before, crossing_met, "{what}");
        assert_eq!(reach.crossing_after, 0, "{what}");
        assert!(reach.held.contains(&k), "{what}: held {:?}", reach.held);
        let off = |k: usize| {
            let (p, q) = (r.projected_px[k], moved.points[k]);
            (p[0] - q[0]).hypot(p[1] - q[1])
        };
        for j in (0..68).filter(|j| !reach.held.contains(j)) {
            assert!(off(j) <= 0.5, "{what}: landmark {j} off by {} px", off(j));
        }
        assert!(
            off(k) <= 0.5 * step,
            "{what}: the moved landmark stopped {} px short",
            off(k)
        );
    }
}

/// Drags of 25% of the face width after which even the weights' face
/// crosses (the w-steps fitted heads that crossed), so holding landmarks
/// back on the final P'-step alone cannot clear the head: the fit runs
/// again holding back on every P'-step (docs/fitting.md, "The reach
/// limit", step 3). Limit off, each crosses; on, none does, and the
/// landmarks not held are met.
#[test]
fn drags_whose_weights_face_crosses_are_fitted_again_holding_back_every_step() {
    let unlimited = FitSettings {
        reach_limit: false,
        ..FitSettings::default()
    };
    for (n, k, (dx, dy)) in [(30u32, 36usize, (-1.0, 0.0)), (13, 42, (1.0, 0.0))] {
        let (moved, _, what) = dev_landmarks_moved(n, k, (dx, dy), 0.25);
        let crossing_met = quality(&fit_dev_with(n, &moved, &unlimited)).crossing;
        assert!(crossing_met > 0, "{what}: the drag no longer crosses");
        let r = fit_dev(n, &moved);
        assert_eq!(quality(&r).crossing, 0, "{what}: crossing pairs");
        let held = r.reach_limit.as_ref().map_or(&[][..], |l| &l.held[..]);
        for j in (0..68).filter(|j| !held.contains(j)) {
            let (p, q) = (r.projected_px[j], moved.points[j]);
            let off = (p[0] - q[0]).hypot(p[1] - q[1]);
            assert!(off <= 0.5, "{what}: landmark {j} off by {off} px");
        }
    }
}

/// Other annotators, other caricatures: every landmark of each dev
/// caricature moved at random (Gaussian, sigma 1% of the face width, a
/// fixed seed; five draws per image), as a held-out set of the same kind
/// would differ. Every head stays clean (no crossing away from the lips:
/// the reach limit holds back what the skin cannot follow) and the
/// landmarks stay met: all 68 within 0.5 px RMS on every fit, the inner
/// ones within 0.05 px RMS on average. Measured 2026-12-21: none of the
/// 50 needed the reach limit, mean inner RMS 0.0088 px (with the kernels'
/// tips not rounded 3 did, held back at one or two eye landmarks, worst RMS
/// 0.32 px).
#[test]
fn randomly_moved_landmarks_fit_clean_heads_that_meet_them() {
    let mut uniform = common::xorshift_uniform(12345);
    let (mut inner_sum, mut fits, mut held) = (0.0, 0, 0);
    for n in DEV {
        let (image, txt) = common::dev_caricature(n);
        let base = Landmarks::read(&txt).unwrap();
        let (w, h) = image::image_dimensions(image).unwrap();
        let [x0, _, x1, _] = base.bounding_box();
        let sigma = 0.01 * (x1 - x0);
        for draw in 0..5 {
            let mut moved = base.clone();
            for p in &mut moved.points {
                // Box-Muller.
                let (u1, u2) = (uniform().max(1e-12), uniform());
                let r = (-2.0 * u1.ln()).sqrt() * sigma;
                p[0] += r * (std::f64::consts::TAU * u2).cos();
                p[1] += r * (std::f64::consts::TAU * u2).sin();
            }
            if moved.validate(w, h).is_err() {
                continue;
            }
            let r = fit_dev(n, &moved);
            let q = quality(&r);
            eprintln!(
                "dev {n} draw {draw}: crossing {} rms inner {:.4} all {:.4} held {:?}",
                q.crossing,
                r.rms_px.inner,
                r.rms_px.all,
                r.reach_limit.as_ref().map(|l| &l.held)
            );
            assert_eq!(q.crossing, 0, "dev {n} draw {draw}: crossing triangles");
            assert!(
                r.rms_px.all <= 0.5,
                "dev {n} draw {draw}: rms {:?}",
                r.rms_px
            );
            inner_sum += r.rms_px.inner;
            fits += 1;
            held += usize::from(r.reach_limit.is_some());
        }
    }
    assert!(fits >= 45, "only {fits} draws inside the images");
    let mean = inner_sum / fits as f64;
    eprintln!("{fits} fits, {held} held back, mean inner RMS {mean:.4} px");
    assert!(mean <= 0.05, "mean inner RMS {mean}");
}
