//! `eval`: our method and the Sec. 5.2 baselines on every image + landmark
//! pair of a folder, with a table like the paper's Table 1.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use clap::Args;
use glam::{DVec2, DVec3};

use caricature3d::baselines::arap::{ArapConstraints, ArapPrecomputation};
use caricature3d::baselines::linear_model::{LinearFitSettings, LinearModel, fit_linear};
use caricature3d::deformation::extract_weights::extract_weights;
use caricature3d::fitting::{Camera, FitPrecomputation, FitSettings, fit, landmark_rms};
use caricature3d::io::landmarks::Landmarks;
use caricature3d::mesh::{count_crossing_triangle_pairs, count_inverted_triangles};
use caricature3d::render::ViewPreset;
use caricature3d::render::sheet::{SheetRenderer, compose, landmark_tile};

use super::Context;
use super::fit::{find_pairs, read_inputs};

#[derive(Args)]
pub struct EvalArgs {
    /// Folder of images, each with a landmark file of the same stem
    #[arg(long, value_name = "DIR")]
    dir: PathBuf,
    /// Output folder (created): table.csv, table.md, sheet_<image>.png (the
    /// caricature, then ours, 3DMM, 3DMM(-) and FWH from the front and the
    /// side), gallery.png, error_per_method.png
    #[arg(long, value_name = "OUTDIR")]
    out: PathBuf,
    /// Use at most this many images (sorted by name)
    #[arg(long)]
    limit: Option<usize>,
    /// Skip the PNG sheets and the gallery (no graphics adapter needed)
    #[arg(long)]
    no_pictures: bool,
}

struct Row {
    image: String,
    method: &'static str,
    rms_px: f64,
    inverted: usize,
    /// Pairs of crossing triangles away from the lips.
    crossing: usize,
    /// E_def (normalised by the face width squared) of the mesh against the
    /// deformation space: how well the space's best weights explain it.
    e_def: f64,
    time_ms: f64,
}

/// Mesh quality figures of one result: (inverted triangles, crossing pairs
/// away from the lips, E_def).
fn quality(
    space: &caricature3d::deformation::DeformationSpace,
    positions: &[DVec3],
    lips: &[bool],
) -> (usize, usize, f64) {
    let triangles = &space.reference.triangles;
    let inverted = count_inverted_triangles(&space.reference.positions, positions, triangles);
    let crossing = count_crossing_triangle_pairs(positions, triangles, &|t| lips[t]);
    let lm = caricature3d::lm::LmSettings {
        max_iterations: 30,
        energy_tolerance: 1e-4,
        ..Default::default()
    };
    let e_def = extract_weights(space, positions, &space.weight_hessian, &lm)
        .map(|(_, r)| r.final_energy / (space.face_width * space.face_width))
        .unwrap_or(f64::NAN);
    (inverted, crossing, e_def)
}

/// Triangles of the lips (within 0.75 mouth widths of the mouth's centre on
/// the reference), where closed lips already touch and cross on ICT's mesh.
fn lip_triangles(space: &caricature3d::deformation::DeformationSpace) -> Vec<bool> {
    let r = &space.reference.positions;
    let lm = space.landmark_sets.landmarks;
    let centre = (48..68).map(|k| r[lm[k] as usize]).sum::<DVec3>() / 20.0;
    let width = r[lm[48] as usize].distance(r[lm[54] as usize]);
    space
        .reference
        .triangles
        .iter()
        .map(|t| {
            ((r[t[0] as usize] + r[t[1] as usize] + r[t[2] as usize]) / 3.0).distance(centre)
                < 0.75 * width
        })
        .collect()
}

fn arap_onto_landmarks(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    vertices: &[u32; 68],
    camera: &Camera,
    landmarks: &Landmarks,
) -> Result<(Vec<DVec3>, f64)> {
    let targets: Vec<(u32, DVec2)> = vertices
        .iter()
        .zip(&landmarks.points)
        .map(|(&v, p)| (v, DVec2::new(p[0], -p[1])))
        .collect();
    let c = ArapConstraints {
        handles: &[],
        landmarks: &targets,
        camera: Some(camera),
        handle_weight: 0.0,
        landmark_weight: 1e4,
    };
    let pre = ArapPrecomputation::new(positions, triangles, &c)?;
    let moved = pre.solve(positions, 10);
    let projected: Vec<[f64; 2]> = vertices
        .iter()
        .map(|&v| camera.project(moved[v as usize]))
        .collect();
    let rms = landmark_rms(&projected, &landmarks.points)?.all;
    Ok((moved, rms))
}

pub fn run(ctx: &Context, args: EvalArgs) -> Result<()> {
    let mut pairs = find_pairs(&args.dir)?;
    pairs.retain(|p| p.2.is_some());
    if let Some(k) = args.limit {
        pairs.truncate(k);
    }
    if pairs.is_empty() {
        bail!("{}: no image + landmark pairs found", args.dir.display());
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let model = ctx.open_model()?;
    let space = ctx.space(&model)?;
    let pre = FitPrecomputation::new(&space)?;
    let mut pictures = if args.no_pictures {
        None
    } else {
        Some(
            SheetRenderer::new(&space.reference.triangles)
                .context("drawing the sheets (or pass --no-pictures)")?,
        )
    };
    let mut gallery = Vec::new();
    eprintln!(
        "caricature3d: loading the linear model (100 identity modes, {} expressions)",
        model.expression_names.len()
    );
    let linear = LinearModel::load(&model, 100)?;
    let triangles = &space.reference.triangles;
    let lips = lip_triangles(&space);
    let bar = indicatif::ProgressBar::new(pairs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("evaluating {bar:30} {pos}/{len} {msg}")
            .expect("template"),
    );
    let mut rows = Vec::new();
    let baselines: [(&'static str, &'static str, f64, bool); 3] = [
        ("3DMM", "3DMM+ARAP", 3000.0, false),
        ("3DMM(-)", "3DMM(-)+ARAP", 0.0, false),
        ("FWH", "FWH+ARAP", 3000.0, true),
    ];
    for (stem, image_path, lmk) in &pairs {
        bar.set_message(stem.clone());
        let landmarks = Landmarks::read(lmk.as_ref().expect("kept pairs have landmarks"))?;
        let image = read_inputs(image_path, &landmarks)?;
        let size = [image.width(), image.height()];
        let t = Instant::now();
        let ours = fit(
            &space,
            &pre,
            &landmarks,
            size,
            &FitSettings::default(),
            None,
            &|| false,
        )?;
        let mut tiles = Vec::new();
        if let Some(r) = pictures.as_mut() {
            tiles.push(landmark_tile(&image, &landmarks));
            for view in [ViewPreset::Front, ViewPreset::Side] {
                tiles.push(r.view(&ours.positions, triangles, view)?);
            }
            gallery.push(tiles[0].clone());
            gallery.push(tiles[1].clone());
        }
        let time_ms = t.elapsed().as_secs_f64() * 1e3;
        let (inverted, crossing, e_def) = quality(&space, &ours.positions, &lips);
        rows.push(Row {
            image: stem.clone(),
            method: "Ours",
            rms_px: ours.rms_px.all,
            inverted,
            crossing,
            e_def,
            time_ms,
        });
        for (name, arap_name, lambda_reg, expression_box) in baselines {
            let t = Instant::now();
            let settings = LinearFitSettings {
                lambda_reg,
                expression_box,
                iterations: 6,
                camera_landmarks: FitSettings::default().camera_landmarks,
            };
            let base = fit_linear(
                &linear,
                &pre,
                &space.landmark_sets.landmarks,
                &landmarks,
                size,
                &settings,
            )?;
            if let Some(r) = pictures.as_mut() {
                for view in [ViewPreset::Front, ViewPreset::Side] {
                    tiles.push(r.view(&base.positions, triangles, view)?);
                }
            }
            let time_ms = t.elapsed().as_secs_f64() * 1e3;
            let (inverted, crossing, e_def) = quality(&space, &base.positions, &lips);
            rows.push(Row {
                image: stem.clone(),
                method: name,
                rms_px: base.rms_px.all,
                inverted,
                crossing,
                e_def,
                time_ms,
            });
            let t = Instant::now();
            let (moved, rms) = arap_onto_landmarks(
                &base.positions,
                triangles,
                &base.landmark_vertices,
                &base.camera,
                &landmarks,
            )?;
            let time_ms = t.elapsed().as_secs_f64() * 1e3;
            let (inverted, crossing, e_def) = quality(&space, &moved, &lips);
            rows.push(Row {
                image: stem.clone(),
                method: arap_name,
                rms_px: rms,
                inverted,
                crossing,
                e_def,
                time_ms,
            });
        }
        if !tiles.is_empty() {
            let sheet = args.out.join(format!("sheet_{stem}.png"));
            let png = caricature3d::export::encode_png(&compose(&tiles, tiles.len()))?;
            caricature3d::util::write_bytes_atomically(&sheet, &png)?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if !gallery.is_empty() {
        let png = caricature3d::export::encode_png(&compose(&gallery, 6))?;
        caricature3d::util::write_bytes_atomically(&args.out.join("gallery.png"), &png)?;
    }
    let methods = [
        "Ours",
        "3DMM",
        "3DMM(-)",
        "FWH",
        "3DMM+ARAP",
        "3DMM(-)+ARAP",
        "FWH+ARAP",
    ];
    let mut csv = String::from(
        "image,method,rms_px,inverted_triangles,crossing_pairs_away_from_lips,e_def,time_ms\n",
    );
    for r in &rows {
        csv.push_str(&format!(
            "{},{},{:.5},{},{},{:.5},{:.1}\n",
            r.image, r.method, r.rms_px, r.inverted, r.crossing, r.e_def, r.time_ms
        ));
    }
    let mut md = String::from(
        "## Mean landmark RMS (E_error = sqrt(E_lan / 68), pixels) and mesh quality\n\n| method | mean RMS (px) | mean inverted triangles | mean crossing pairs away from the lips | mean E_def | mean time (ms) |\n| --- | --- | --- | --- | --- | --- |\n",
    );
    for m in methods {
        let sel: Vec<&Row> = rows.iter().filter(|r| r.method == m).collect();
        let k = sel.len().max(1) as f64;
        md.push_str(&format!(
            "| {m} | {:.4} | {:.1} | {:.1} | {:.4} | {:.0} |\n",
            sel.iter().map(|r| r.rms_px).sum::<f64>() / k,
            sel.iter().map(|r| r.inverted as f64).sum::<f64>() / k,
            sel.iter().map(|r| r.crossing as f64).sum::<f64>() / k,
            sel.iter().map(|r| r.e_def).sum::<f64>() / k,
            sel.iter().map(|r| r.time_ms).sum::<f64>() / k
        ));
    }
    md.push_str("\n## Per image (RMS px / inverted triangles)\n\n| image |");
    for m in methods {
        md.push_str(&format!(" {m} |"));
    }
    md.push_str("\n| --- |");
    for _ in methods {
        md.push_str(" --- |");
    }
    md.push('\n');
    for (stem, _, _) in &pairs {
        md.push_str(&format!("| {stem} |"));
        for m in methods {
            if let Some(r) = rows.iter().find(|r| &r.image == stem && r.method == m) {
                md.push_str(&format!(" {:.4} / {} |", r.rms_px, r.inverted));
            }
        }
        md.push('\n');
    }
    let bars: Vec<(String, f64)> = methods
        .iter()
        .map(|m| {
            let sel: Vec<&Row> = rows.iter().filter(|r| r.method == *m).collect();
            (
                m.to_string(),
                sel.iter().map(|r| r.rms_px).sum::<f64>() / sel.len().max(1) as f64,
            )
        })
        .collect();
    let chart = super::chart::bar_chart_png("Landmark error per method (Table 1)", &bars)?;
    caricature3d::util::write_bytes_atomically(&args.out.join("error_per_method.png"), &chart)?;
    caricature3d::util::write_bytes_atomically(&args.out.join("table.csv"), csv.as_bytes())?;
    caricature3d::util::write_bytes_atomically(&args.out.join("table.md"), md.as_bytes())?;
    eprintln!(
        "caricature3d: wrote {} and {}",
        args.out.join("table.csv").display(),
        args.out.join("table.md").display()
    );
    Ok(())
}
