//! Measures the fitted head's mesh quality on a folder of annotated
//! caricatures (N.jpg + N.txt): crossing triangle pairs away from the lips,
//! folds (edges whose normals are more than 120 degrees apart), landmark RMS,
//! time, and the same after moving single landmarks (drags).
//!
//! `cargo run --release --example clean_head_sweep -- DIR [bending ...]`
//! (the data is read in place; nothing is copied).

use std::path::PathBuf;

use caricature3d::deformation::BasisSpec;
use caricature3d::deformation::cache::load_or_build;
use caricature3d::face_model::FaceModel;
use caricature3d::fitting::{FitPrecomputation, FitSettings, fit};
use caricature3d::io::landmarks::Landmarks;
use caricature3d::mesh::{
    count_crossing_triangle_pairs, count_folds, lip_triangles, max_edge_stretch,
};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(
        args.first()
            .map(String::as_str)
            .unwrap_or("../shared/caricature-data/dev"),
    );
    let drags = std::env::var("DRAGS").is_ok();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let model = FaceModel::open_at(&root.join("../shared/ict-facekit"))?;
    let (space, _) = load_or_build(
        &model,
        &BasisSpec::default(),
        &root.join("target/test-cache"),
        &mut |_, _, _| {},
    )?;
    let tris = &space.reference.triangles;
    let lm = space.landmark_sets.landmarks;
    let lip_vs: Vec<u32> = lm[48..68].to_vec();
    let ref_folds = count_folds(&space.reference.positions, tris, 120.0);
    let ref_mask = lip_triangles(
        &space.reference.positions,
        tris,
        &lip_vs,
        [lm[48], lm[54]],
        0.25,
    );
    let ref_cross =
        count_crossing_triangle_pairs(&space.reference.positions, tris, &|t| ref_mask[t]);
    let ref_away: Vec<[u32; 3]> = (0..tris.len())
        .filter(|&t| !ref_mask[t])
        .map(|t| tris[t])
        .collect();
    println!(
        "reference: folds {ref_folds} ({} away from the lips), crossing away from lips {ref_cross}",
        count_folds(&space.reference.positions, &ref_away, 120.0)
    );
    let mut names: Vec<(u32, PathBuf)> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "txt"))
        .filter_map(|p| {
            p.file_stem()?
                .to_str()?
                .parse::<u32>()
                .ok()
                .map(|n| (n, p.clone()))
        })
        .collect();
    names.sort();
    if let Ok(only) = std::env::var("IMAGES") {
        let keep: Vec<u32> = only.split(',').filter_map(|v| v.parse().ok()).collect();
        names.retain(|(n, _)| keep.contains(n));
    }
    let lambda: f64 = std::env::var("LAMBDA")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.01);
    let iterations: usize = std::env::var("ITER")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let epsilon: f64 = std::env::var("EPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1e-2);
    let p_step = match std::env::var("PSTEP").as_deref() {
        Ok("surface") => caricature3d::fitting::PStepMethod::Woodbury,
        _ => caricature3d::fitting::PStepMethod::Space,
    };
    let weight_ridge: f64 = std::env::var("RIDGE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(caricature3d::fitting::DEFAULT_WEIGHT_RIDGE);
    let settings = FitSettings {
        lambda,
        weight_ridge,
        iterations,
        epsilon,
        p_step,
        ..FitSettings::default()
    };
    let pre = FitPrecomputation::new(&space)?;
    println!("{p_step:?} lambda {lambda}");
    let mut tot = (0usize, 0usize, 0.0f64, 0.0f64, 0.0f64);
    for (n, txt) in &names {
        let landmarks = Landmarks::read(txt)?;
        let (w, h) = image::image_dimensions(dir.join(format!("{n}.jpg")))?;
        let quality = |lms: &Landmarks| -> anyhow::Result<(usize, usize, f64, f64, f64, f64)> {
            let r = fit(&space, &pre, lms, [w, h], &settings, None, &|| false)?;
            let mask = lip_triangles(&r.positions, tris, &lip_vs, [lm[48], lm[54]], 0.25);
            let cross =
                count_crossing_triangle_pairs(&r.positions, tris, &|t| mask[t] || ref_mask[t]);
            let folds = count_folds(&r.positions, tris, 120.0);
            let away: Vec<[u32; 3]> = (0..tris.len())
                .filter(|&t| !(mask[t] || ref_mask[t]))
                .map(|t| tris[t])
                .collect();
            println!(
                "     folds away from the lips: {}",
                count_folds(&r.positions, &away, 120.0)
            );
            let stretch = max_edge_stretch(&space.reference.positions, &r.positions, tris);
            Ok((
                cross,
                folds,
                r.rms_px.inner,
                r.rms_px.all,
                r.timing_ms.total,
                stretch,
            ))
        };
        let (cross, folds, inner, all, ms, stretch) = quality(&landmarks)?;
        if std::env::var("FOLDS").is_ok() {
            let r = fit(&space, &pre, &landmarks, [w, h], &settings, None, &|| false)?;
            let rp = &space.reference.positions;
            let p = &r.positions;
            let mut edge_faces: std::collections::HashMap<(u32, u32), Vec<usize>> =
                Default::default();
            for (k, t) in tris.iter().enumerate() {
                for e in 0..3 {
                    let (a, b) = (t[e], t[(e + 1) % 3]);
                    edge_faces.entry((a.min(b), a.max(b))).or_default().push(k);
                }
            }
            let mut hist = std::collections::BTreeMap::new();
            for ((a, _), f) in &edge_faces {
                if f.len() != 2 {
                    continue;
                }
                let n0 = caricature3d::mesh::triangle_normal(p, &tris[f[0]]).normalize_or_zero();
                let n1 = caricature3d::mesh::triangle_normal(p, &tris[f[1]]).normalize_or_zero();
                if n0 != glam::DVec3::ZERO
                    && n1 != glam::DVec3::ZERO
                    && n0.dot(n1) < (120f64).to_radians().cos()
                {
                    let c = rp[*a as usize];
                    let k = (0..68)
                        .min_by(|&x, &y| {
                            rp[lm[x] as usize]
                                .distance(c)
                                .total_cmp(&rp[lm[y] as usize].distance(c))
                        })
                        .unwrap();
                    let near_lips = ref_mask[f[0]] || ref_mask[f[1]];
                    *hist.entry((k, near_lips)).or_insert(0) += 1;
                }
            }
            println!("     folds by nearest landmark (near lips?): {hist:?}");
        }
        if std::env::var("DIAG").is_ok() {
            let r = fit(&space, &pre, &landmarks, [w, h], &settings, None, &|| false)?;
            let pw = caricature3d::mesh::align_similarity(
                &space.reconstruct(&r.weights)?,
                &r.positions,
                true,
            );
            let rp = &space.reference.positions;
            let near = |t: usize| -> usize {
                let c = tris[t].iter().map(|&v| rp[v as usize]).sum::<glam::DVec3>() / 3.0;
                (0..68)
                    .min_by(|&a, &b| {
                        rp[lm[a] as usize]
                            .distance(c)
                            .total_cmp(&rp[lm[b] as usize].distance(c))
                    })
                    .unwrap()
            };
            let mut ds: Vec<(f64, usize)> = (0..68)
                .map(|k| {
                    (
                        r.positions[r.landmark_vertices[k] as usize]
                            .distance(pw[r.landmark_vertices[k] as usize])
                            / space.face_width,
                        k,
                    )
                })
                .collect();
            ds.sort_by(|a, b| b.0.total_cmp(&a.0));
            println!(
                "     |D| at landmarks (face widths), largest: {:?}",
                &ds[..8]
                    .iter()
                    .map(|(d, k)| format!("{k}:{d:.3}"))
                    .collect::<Vec<_>>()
            );
            for (label, pos) in [("P'", &r.positions), ("P_w", &pw)] {
                let mask = lip_triangles(pos, tris, &lip_vs, [lm[48], lm[54]], 0.25);
                let pairs = caricature3d::mesh::crossing_triangle_pairs(pos, tris, &|t| {
                    mask[t] || ref_mask[t]
                });
                let mut hist = std::collections::BTreeMap::new();
                for (a, _) in &pairs {
                    *hist.entry(near(*a)).or_insert(0) += 1;
                }
                println!(
                    "     {label}: crossing {} near landmarks {:?}",
                    pairs.len(),
                    hist
                );
                for (a, b) in pairs.iter().step_by((pairs.len() / 6).max(1)) {
                    let ca = tris[*a]
                        .iter()
                        .map(|&v| rp[v as usize])
                        .sum::<glam::DVec3>()
                        / 3.0;
                    let cb = tris[*b]
                        .iter()
                        .map(|&v| rp[v as usize])
                        .sum::<glam::DVec3>()
                        / 3.0;
                    let na = caricature3d::mesh::triangle_normal(rp, &tris[*a]).normalize();
                    let nb = caricature3d::mesh::triangle_normal(rp, &tris[*b]).normalize();
                    println!(
                        "        pair {a} {b}: ref distance {:.3} cm, ref normals dot {:.2}, nz {:.2} {:.2}, verts {:?} {:?}",
                        ca.distance(cb),
                        na.dot(nb),
                        na.z,
                        nb.z,
                        tris[*a],
                        tris[*b]
                    );
                }
            }
        }
        println!(
            "{n:>3}: crossing {cross:>4} folds {folds:>3} rms inner {inner:.4} all {all:.4} stretch {stretch:.2} time {ms:.0} ms"
        );
        tot.0 += cross;
        tot.1 += folds;
        tot.2 += inner;
        tot.3 += all;
        tot.4 += ms;
        if drags {
            let [x0, y0, x1, _] = landmarks.bounding_box();
            let width = x1 - x0;
            let _ = y0;
            let lms: Vec<usize> = std::env::var("DRAG_LMS")
                .ok()
                .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
                .unwrap_or(vec![2usize, 8, 30, 33, 48, 54, 36, 39, 42, 45, 19, 24]);
            for &k in &lms {
                let mag: f64 = std::env::var("DRAG_MAG")
                    .ok()
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(0.25);
                for &(dx, dy) in &[
                    (0.0, mag),
                    (0.0, -mag),
                    (mag, 0.0),
                    (-mag, 0.0),
                    (0.7 * mag, 0.7 * mag),
                ] {
                    let mut moved = landmarks.clone();
                    moved.points[k][0] += dx * width;
                    moved.points[k][1] += dy * width;
                    if moved.validate(w, h).is_err() {
                        continue;
                    }
                    let (c, f, i, a, _, s) = quality(&moved)?;
                    if c > 0 && std::env::var("DIAG").is_ok() {
                        let r = fit(&space, &pre, &moved, [w, h], &settings, None, &|| false)?;
                        let pw = caricature3d::mesh::align_similarity(
                            &space.reconstruct(&r.weights)?,
                            &r.positions,
                            true,
                        );
                        let rp = &space.reference.positions;
                        let near = |t: usize| -> usize {
                            let c =
                                tris[t].iter().map(|&v| rp[v as usize]).sum::<glam::DVec3>() / 3.0;
                            (0..68)
                                .min_by(|&a, &b| {
                                    rp[lm[a] as usize]
                                        .distance(c)
                                        .total_cmp(&rp[lm[b] as usize].distance(c))
                                })
                                .unwrap()
                        };
                        for (label, pos) in [("P'", &r.positions), ("P_w", &pw)] {
                            let mask = lip_triangles(pos, tris, &lip_vs, [lm[48], lm[54]], 0.25);
                            let pairs =
                                caricature3d::mesh::crossing_triangle_pairs(pos, tris, &|t| {
                                    mask[t] || ref_mask[t]
                                });
                            let mut hist = std::collections::BTreeMap::new();
                            for (a, b) in &pairs {
                                *hist.entry((near(*a), near(*b))).or_insert(0) += 1;
                            }
                            println!(
                                "       {label}: crossing {} near landmark pairs {:?}",
                                pairs.len(),
                                hist
                            );
                            if label == "P'" {
                                for (a, b) in pairs.iter().step_by((pairs.len() / 4).max(1)) {
                                    let ca = tris[*a]
                                        .iter()
                                        .map(|&v| rp[v as usize])
                                        .sum::<glam::DVec3>()
                                        / 3.0;
                                    let cb = tris[*b]
                                        .iter()
                                        .map(|&v| rp[v as usize])
                                        .sum::<glam::DVec3>()
                                        / 3.0;
                                    let na = caricature3d::mesh::triangle_normal(rp, &tris[*a])
                                        .normalize();
                                    let nb = caricature3d::mesh::triangle_normal(rp, &tris[*b])
                                        .normalize();
                                    println!(
                                        "         ref distance {:.3} cm, normals dot {:.2}, nz {:.2} {:.2}, centroids {:.2?} {:.2?}",
                                        ca.distance(cb),
                                        na.dot(nb),
                                        na.z,
                                        nb.z,
                                        ca,
                                        cb
                                    );
                                }
                            }
                        }
                    }
                    if c > 0 || f > folds + 2 || s > 2.0 * stretch {
                        println!(
                            "     drag {k:>2} ({dx:+.2},{dy:+.2}): crossing {c:>4} folds {f:>3} rms {i:.3}/{a:.3} stretch {s:.2}"
                        );
                    }
                }
            }
        }
    }
    let k = names.len().max(1) as f64;
    println!(
        "total crossing {} images-mean folds {:.1} rms inner {:.4} all {:.4} time {:.0} ms",
        tot.0,
        tot.1 as f64 / k,
        tot.2 / k,
        tot.3 / k,
        tot.4 / k
    );
    Ok(())
}
