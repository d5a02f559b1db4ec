//! Measures the fitted head's mesh quality on a folder of annotated
//! caricatures (N.jpg + N.txt): crossing triangle pairs away from the lips,
//! folds (edges whose normals are more than 120 degrees apart) on the whole
//! head and away from the lips, landmark RMS, the largest edge stretch and
//! the fit's time; optionally the same after moving single landmarks.
//!
//! `cargo run --release --example clean_head_sweep -- [DIR]` (default
//! ../shared/caricature-data/dev; the data is read in place, nothing is
//! copied). Settings and modes from the environment:
//! `PSTEP=surface` (the paper's per-vertex P'-step), `RIDGE`, `LAMBDA`,
//! `ITER`, `EPS` (the fit's settings), `IMAGES=1,13` (a subset),
//! `DRAGS=1` with `DRAG_MAG` (face widths, default 0.25) and `DRAG_LMS`
//! (landmarks, default jaw, chin, nose, mouth corners, eye corners, brows),
//! `REACH=0` (the reach limit off),
//! `DIAG=1` (where the crossings are, on P' and on the weights' face),
//! `WSTEPS=1` (each w-step's iterations), `STRETCH_DIAG=1` (a failing
//! drag's most stretched edges: their reference length and nearest
//! landmark). Drag failures are also counted
//! over the drags that keep the landmark drawing plausible.

use std::path::PathBuf;

use caricature3d::deformation::cache::load_or_build;
use caricature3d::deformation::{BasisSpec, DeformationSpace};
use caricature3d::face_model::FaceModel;
use caricature3d::fitting::{
    DEFAULT_WEIGHT_RIDGE, FitPrecomputation, FitResult, FitSettings, PStepMethod, fit,
};
use caricature3d::landmarks::{LANDMARK_CONTOURS, Landmarks};
use caricature3d::mesh::{
    align_similarity, count_folds, crossing_triangle_pairs, lip_triangles, max_edge_stretch,
    triangle_normal,
};
use glam::DVec3;

/// `name` from the environment, parsed, or `default`.
fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A comma-separated list from the environment.
fn env_list<T: std::str::FromStr>(name: &str) -> Option<Vec<T>> {
    std::env::var(name)
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.trim().parse().ok()).collect())
}

/// The segments of the landmark drawing (`LANDMARK_CONTOURS`, plus the
/// nose tip to the nose base's middle).
fn contour_segments() -> Vec<(usize, usize)> {
    let mut segments = vec![(30, 33)];
    for (first, last, closed) in LANDMARK_CONTOURS {
        segments.extend((first..last).map(|k| (k, k + 1)));
        if closed {
            segments.push((last, first));
        }
    }
    segments
}

/// Whether the open segments `a-b` and `c-d` cross.
fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let side = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    side(c, d, a) * side(c, d, b) < 0.0 && side(a, b, c) * side(a, b, d) < 0.0
}

/// Whether `p` lies inside the polygon `points[first..=last]`.
fn inside(p: [f64; 2], points: &[[f64; 2]], first: usize, last: usize) -> bool {
    let mut inside = false;
    for k in first..=last {
        let (a, b) = (points[k], points[if k == last { first } else { k + 1 }]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            inside = !inside;
        }
    }
    inside
}

/// Whether landmark `k`, moved, keeps the drawing plausible: none of its
/// segments crosses another segment of the drawing, and it has not entered
/// an eye or the mouth it does not belong to. A drag that breaks this (a
/// brow point past its neighbour, a lid point past the other lid) asks for
/// skin folded over itself in the image, which no one-to-one map of the
/// face meets exactly.
fn keeps_drawing_plausible(points: &[[f64; 2]], k: usize) -> bool {
    let segments = contour_segments();
    for &(a, b) in segments.iter().filter(|(a, b)| *a == k || *b == k) {
        for &(c, d) in &segments {
            if [c, d].iter().any(|v| *v == a || *v == b) {
                continue;
            }
            if segments_cross(points[a], points[b], points[c], points[d]) {
                return false;
            }
        }
    }
    [(36, 41), (42, 47), (48, 59)]
        .iter()
        .filter(|(first, last)| !(*first..=*last).contains(&k))
        .all(|&(first, last)| !inside(points[k], points, first, last))
}

/// The four most stretched edges of `dragged` against the reference (each
/// edge once), with their reference length, the nearest landmark vertex
/// and the same edge's stretch in `undragged` (shapes n, cm).
fn print_stretched_edges(space: &DeformationSpace, dragged: &[DVec3], undragged: &[DVec3]) {
    let rp = &space.reference().positions;
    let lmv = space.landmark_sets().landmarks;
    let stretch = |p: &[DVec3], a: usize, b: usize| p[a].distance(p[b]) / rp[a].distance(rp[b]);
    let mut edges: Vec<(f64, usize, usize)> = Vec::new();
    for t in &space.reference().triangles {
        for e in 0..3 {
            let (a, b) = (t[e] as usize, t[(e + 1) % 3] as usize);
            if a < b {
                edges.push((stretch(dragged, a, b), a, b));
            }
        }
    }
    edges.sort_by(|x, y| y.0.total_cmp(&x.0));
    edges.dedup_by(|x, y| (x.1, x.2) == (y.1, y.2));
    for &(st, a, b) in edges.iter().take(4) {
        let distance = |k: usize| rp[lmv[k] as usize].distance(rp[a]);
        let near = (0..68)
            .min_by(|&i, &j| distance(i).total_cmp(&distance(j)))
            .unwrap_or(0);
        println!(
            "       stretch {st:.2} edge {a}-{b} ref length {:.3} cm, near landmark {near} ({:.2} cm); undragged {:.2}",
            rp[a].distance(rp[b]),
            distance(near),
            stretch(undragged, a, b)
        );
    }
}

/// The quality figures of one mesh (shape n, cm).
struct Quality {
    crossing: Vec<(usize, usize)>,
    folds: usize,
    folds_away: usize,
    stretch: f64,
}

struct Measure<'a> {
    space: &'a DeformationSpace,
    lips: Vec<u32>,
    /// Triangles near the lips on the reference.
    near_ref: Vec<bool>,
}

impl Measure<'_> {
    fn quality(&self, positions: &[DVec3]) -> Quality {
        let tris = &self.space.reference().triangles;
        let lm = self.space.landmark_sets().landmarks;
        let near = lip_triangles(positions, tris, &self.lips, [lm[48], lm[54]], 0.25);
        let skip = |t: usize| near[t] || self.near_ref[t];
        let away: Vec<[u32; 3]> = (0..tris.len())
            .filter(|&t| !skip(t))
            .map(|t| tris[t])
            .collect();
        Quality {
            crossing: crossing_triangle_pairs(positions, tris, &skip),
            folds: count_folds(positions, tris, 120.0),
            folds_away: count_folds(positions, &away, 120.0),
            stretch: max_edge_stretch(&self.space.reference().positions, positions, tris),
        }
    }

    /// Where the crossings of `r`'s P' and of its weights' face lie: the
    /// nearest landmark of each pair's triangles (on the reference), and a
    /// few pairs' distance and normals on the reference.
    fn diagnose(&self, r: &FitResult) -> anyhow::Result<()> {
        let space = self.space;
        let (tris, rp) = (&space.reference().triangles, &space.reference().positions);
        let lm = space.landmark_sets().landmarks;
        let centroid = |t: usize| tris[t].iter().map(|&v| rp[v as usize]).sum::<DVec3>() / 3.0;
        let nearest = |t: usize| {
            let c = centroid(t);
            (0..68)
                .min_by(|&a, &b| {
                    rp[lm[a] as usize]
                        .distance(c)
                        .total_cmp(&rp[lm[b] as usize].distance(c))
                })
                .unwrap_or(0)
        };
        let face_of_weights = align_similarity(&space.reconstruct(&r.weights)?, &r.positions, true);
        for (label, positions) in [("P'", &r.positions), ("P_w", &face_of_weights)] {
            let pairs = self.quality(positions).crossing;
            let mut hist = std::collections::BTreeMap::new();
            for (a, b) in &pairs {
                *hist.entry((nearest(*a), nearest(*b))).or_insert(0) += 1;
            }
            println!(
                "       {label}: crossing {} near landmarks {hist:?}",
                pairs.len()
            );
            for (a, b) in pairs.iter().step_by((pairs.len() / 4).max(1)) {
                let (na, nb) = (
                    triangle_normal(rp, &tris[*a]).normalize(),
                    triangle_normal(rp, &tris[*b]).normalize(),
                );
                println!(
                    "         reference distance {:.3} cm, normals dot {:.2}, nz {:.2} {:.2}",
                    centroid(*a).distance(centroid(*b)),
                    na.dot(nb),
                    na.z,
                    nb.z
                );
            }
        }
        Ok(())
    }
}

fn main() -> anyhow::Result<()> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "../shared/caricature-data/dev".into()),
    );
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let model = FaceModel::open_at(&root.join("../shared/ict-facekit"))?;
    let (space, _) = load_or_build(
        &model,
        &BasisSpec::default(),
        &root.join("target/test-cache"),
        &mut |_, _, _| {},
    )?;
    let (tris, lm) = (
        &space.reference().triangles,
        space.landmark_sets().landmarks,
    );
    let lips: Vec<u32> = lm[48..68].to_vec();
    let near_ref = lip_triangles(
        &space.reference().positions,
        tris,
        &lips,
        [lm[48], lm[54]],
        0.25,
    );
    let measure = Measure {
        space: &space,
        lips,
        near_ref,
    };
    let reference = measure.quality(&space.reference().positions);
    println!(
        "reference: folds {} ({} away from the lips), crossing away from lips {}",
        reference.folds,
        reference.folds_away,
        reference.crossing.len()
    );
    let mut names: Vec<(u32, PathBuf)> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "txt"))
        .filter_map(|p| Some((p.file_stem()?.to_str()?.parse::<u32>().ok()?, p.clone())))
        .collect();
    names.sort();
    if let Some(keep) = env_list::<u32>("IMAGES") {
        names.retain(|(n, _)| keep.contains(n));
    }
    let settings = FitSettings {
        lambda: env_or("LAMBDA", 0.01),
        weight_ridge: env_or("RIDGE", DEFAULT_WEIGHT_RIDGE),
        reach_limit: env_or("REACH", 1) != 0,
        iterations: env_or("ITER", 4),
        epsilon: env_or("EPS", 1e-2),
        p_step: match std::env::var("PSTEP").as_deref() {
            Ok("surface") => PStepMethod::Woodbury,
            _ => PStepMethod::Space,
        },
        ..FitSettings::default()
    };
    let pre = FitPrecomputation::new(&space);
    let (drags, diag) = (
        std::env::var("DRAGS").is_ok(),
        std::env::var("DIAG").is_ok(),
    );
    println!(
        "{:?} lambda {} ridge {}",
        settings.p_step, settings.lambda, settings.weight_ridge
    );
    let (mut crossing, mut folds, mut folds_away, mut inner, mut all, mut ms) =
        (0, 0, 0, 0.0, 0.0, 0.0);
    let (mut drag_count, mut drag_failures, mut drag_ms) = (0usize, 0usize, 0.0);
    // Drags that keep the drawing plausible, and their failures.
    let (mut plausible_count, mut plausible_failures) = (0usize, 0usize);
    // Drags the reach limit held back: count, worst RMS over all 68, and
    // how short of its drag the moved landmark stopped (fraction).
    let (mut held_count, mut held_rms_all, mut held_off) = (0usize, 0.0f64, Vec::new());
    for (n, txt) in &names {
        let landmarks = Landmarks::read(txt)?;
        let (w, h) = image::image_dimensions(dir.join(format!("{n}.jpg")))?;
        let fit_of = |l: &Landmarks| fit(&space, &pre, l, [w, h], &settings, None, &|| false);
        let r = fit_of(&landmarks)?;
        let q = measure.quality(&r.positions);
        println!(
            "{n:>3}: crossing {:>4} folds {:>3} ({} away from the lips) rms inner {:.4} all {:.4} stretch {:.2} time {:.0} ms (camera {:.0}, P' {:.0}, w {:.0})",
            q.crossing.len(),
            q.folds,
            q.folds_away,
            r.rms_px.inner,
            r.rms_px.all,
            q.stretch,
            r.timing_ms.total_ms,
            r.timing_ms.camera_ms,
            r.timing_ms.p_step_ms,
            r.timing_ms.w_step_ms
        );
        if std::env::var_os("WSTEPS").is_some() {
            let its: Vec<String> = r
                .iterations
                .iter()
                .filter_map(|i| i.w_step.as_ref())
                .map(|w| format!("{}it/{}ev {:?}", w.iterations, w.evaluations, w.termination))
                .collect();
            println!("     w-steps: {}", its.join(", "));
        }
        if diag {
            measure.diagnose(&r)?;
        }
        crossing += q.crossing.len();
        folds += q.folds;
        folds_away += q.folds_away;
        inner += r.rms_px.inner;
        all += r.rms_px.all;
        ms += r.timing_ms.total_ms;
        if !drags {
            continue;
        }
        let [x0, _, x1, _] = landmarks.bounding_box();
        let step = env_or("DRAG_MAG", 0.25) * (x1 - x0);
        let moved_landmarks = env_list::<usize>("DRAG_LMS")
            .unwrap_or_else(|| vec![2, 8, 30, 33, 48, 54, 36, 39, 42, 45, 19, 24]);
        for k in moved_landmarks.into_iter().filter(|&k| k < 68) {
            for (dx, dy) in [(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (0.7, 0.7)] {
                let mut moved = landmarks.clone();
                moved.points[k][0] += dx * step;
                moved.points[k][1] += dy * step;
                if moved.validate(w, h).is_err() {
                    continue;
                }
                let rd = fit_of(&moved)?;
                let qd = measure.quality(&rd.positions);
                let plausible = keeps_drawing_plausible(&moved.points, k);
                drag_count += 1;
                plausible_count += usize::from(plausible);
                drag_ms += rd.timing_ms.total_ms;
                if let Some(reach) = &rd.reach_limit {
                    let p = rd.projected_px[k];
                    let off = (p[0] - moved.points[k][0]).hypot(p[1] - moved.points[k][1]);
                    held_count += 1;
                    held_rms_all = held_rms_all.max(rd.rms_px.all);
                    held_off.push(off / step);
                    println!(
                        "     drag {k:>2} ({dx:+.1},{dy:+.1}) held {:?} at {:.1} px ({} crossing pairs before, {} after, {} P'-steps): rms {:.3}/{:.3} px, landmark {k} {off:.1} px short of its {step:.1} px drag",
                        reach.held,
                        reach.cap_px.unwrap_or(f64::INFINITY),
                        reach.crossing_before,
                        reach.crossing_after,
                        reach.solves,
                        rd.rms_px.inner,
                        rd.rms_px.all,
                    );
                }
                if std::env::var_os("STRETCH_DIAG").is_some() && qd.stretch > 2.0 * q.stretch {
                    print_stretched_edges(&space, &rd.positions, &r.positions);
                }
                if !qd.crossing.is_empty() || qd.stretch > 2.0 * q.stretch {
                    drag_failures += 1;
                    plausible_failures += usize::from(plausible);
                    println!(
                        "     drag {k:>2} ({dx:+.1},{dy:+.1}): crossing {:>4} folds {:>3} rms {:.3}/{:.3} stretch {:.2}{}",
                        qd.crossing.len(),
                        qd.folds,
                        rd.rms_px.inner,
                        rd.rms_px.all,
                        qd.stretch,
                        if plausible {
                            ""
                        } else {
                            " (crosses the drawing)"
                        }
                    );
                    if diag && !qd.crossing.is_empty() {
                        measure.diagnose(&rd)?;
                    }
                }
            }
        }
    }
    let k = names.len().max(1) as f64;
    println!(
        "total crossing {crossing}; means: folds {:.1} ({:.1} away from the lips) rms inner {:.4} all {:.4} time {:.0} ms",
        folds as f64 / k,
        folds_away as f64 / k,
        inner / k,
        all / k,
        ms / k
    );
    if drags {
        println!(
            "drags: {drag_failures} of {drag_count} cross or stretch over twice the undragged; mean time {:.0} ms",
            drag_ms / drag_count.max(1) as f64
        );
        held_off.sort_by(f64::total_cmp);
        println!(
            "  the reach limit held back {held_count}: RMS over all 68 at most {held_rms_all:.2} px; the moved landmark stopped short of its drag by a median {:.0}%, at most {:.0}%",
            100.0 * held_off.get(held_off.len() / 2).copied().unwrap_or(0.0),
            100.0 * held_off.last().copied().unwrap_or(0.0)
        );
        println!(
            "  of them {plausible_failures} of the {plausible_count} drags that keep the drawing plausible (no landmark segment crossing another, no point entering another eye or the mouth)"
        );
    }
    Ok(())
}
