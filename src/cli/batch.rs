//! `batch`: every image + landmark pair of a folder, fitted on a pool of
//! workers (`caricature3d::pipeline::batch`), a mesh and a report each, and
//! a summary in the folder's order.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use clap::Args;

use caricature3d::export::Format;
use caricature3d::fitting::{FitPrecomputation, FitResult};
use caricature3d::landmarks::Landmarks;
use caricature3d::pipeline::batch;

use super::Context;
use super::fit::{FitOptions, OutputPaths, fit_files, write_outputs};

#[derive(Args)]
pub struct BatchArgs {
    /// Folder of images, each with a landmark file of the same stem (.txt, .pts or .json)
    #[arg(long, value_name = "DIR")]
    dir: PathBuf,
    /// Output folder (created): a mesh and a report per image, summary.csv and summary.md
    #[arg(long, value_name = "OUTDIR")]
    out: PathBuf,
    /// Mesh format of the outputs
    #[arg(long, default_value = "glb", value_parser = ["glb", "obj", "gltf"])]
    format: String,
    /// Images fitted at the same time, each on one thread (default: the
    /// machine's cores, at most 4); 1 fits them one after another, each
    /// using two threads. The files written are the same either way.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=64))]
    jobs: Option<u32>,
    #[command(flatten)]
    options: FitOptions,
}

const IMAGE_EXTENSIONS: [&str; 6] = ["jpg", "jpeg", "png", "webp", "bmp", "gif"];

/// Image + landmark pairs in `dir`, sorted by name.
pub fn find_pairs(dir: &Path) -> Result<Vec<(String, PathBuf, Option<PathBuf>)>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?
    {
        // An entry the system cannot list is reported and skipped.
        let path = match entry {
            Ok(entry) => entry.path(),
            Err(e) => {
                eprintln!(
                    "caricature3d: {}: an entry cannot be read ({e}); skipped",
                    dir.display()
                );
                continue;
            }
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        if !ext
            .as_deref()
            .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e))
        {
            continue;
        }
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let landmarks = ["txt", "pts", "json"]
            .iter()
            .map(|e| dir.join(format!("{stem}.{e}")))
            .find(|p| p.is_file());
        out.push((stem, path, landmarks));
    }
    out.sort_by_key(|a| natural_key(&a.0));
    Ok(out)
}

/// One image of a batch: RMS all, inner, jaw (px) and the time (ms), or why
/// it failed.
struct BatchRow {
    stem: String,
    outcome: Result<[f64; 4], String>,
}

/// Longest error kept per failed image of a batch (characters).
const MAX_BATCH_ERROR_CHARS: usize = 300;

/// An error message cut to [`MAX_BATCH_ERROR_CHARS`].
fn short_error(message: &str) -> String {
    if message.chars().count() <= MAX_BATCH_ERROR_CHARS {
        message.to_string()
    } else {
        let cut: String = message.chars().take(MAX_BATCH_ERROR_CHARS).collect();
        format!("{cut}...")
    }
}

fn natural_key(s: &str) -> (u64, String) {
    (s.parse::<u64>().unwrap_or(u64::MAX), s.to_string())
}

pub fn batch(ctx: &Context, args: BatchArgs) -> Result<()> {
    let settings = args.options.settings()?;
    let pairs = find_pairs(&args.dir)?;
    if pairs.is_empty() {
        bail!(
            "{}: no images (jpg, png, webp, bmp, gif) found",
            args.dir.display()
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let (model, space) = ctx.model_and_space()?;
    let model = super::LazyModel::imported(model);
    let pre = FitPrecomputation::cached(&space, &ctx.cache_dir);
    let parts = args.options.parts_model(&model)?;
    let format = Format::from_path(Path::new(&format!("x.{}", args.format)))?;
    let basis = args.options.expression_basis(&space, &model, format)?;
    let workers = args
        .jobs
        .map_or_else(|| batch::default_workers(pairs.len()), |n| n as usize);
    let settings = batch::settings_for_workers(&settings, workers);
    batch::limit_linear_algebra_for_workers(workers);
    let bar = super::progress::Progress::new("fitting", pairs.len() as u64);
    // One small row per image (the figures, or the error cut to a line), so
    // memory stays bounded however many images the folder holds; each
    // failure is also reported when its turn in the folder's order comes.
    let mut rows: Vec<BatchRow> = Vec::with_capacity(pairs.len());
    let mut failures = 0;
    let fit_one = |(stem, image_path, landmarks_path): &(String, PathBuf, Option<PathBuf>)| {
        let outcome = (|| -> Result<FitResult> {
            if !std::fs::metadata(image_path)
                .with_context(|| format!("{}: cannot read", image_path.display()))?
                .is_file()
            {
                bail!("{}: not a regular file", image_path.display());
            }
            let lp = landmarks_path
                .as_ref()
                .with_context(|| format!("{stem}: no landmark file (.txt, .pts or .json)"))?;
            let landmarks = Landmarks::read(lp)?;
            let (image, landmarks, result) =
                fit_files(&space, &pre, image_path, landmarks, &settings)?;
            let out = args.out.join(format!("{stem}.{}", args.format));
            let report = args.out.join(format!("{stem}.report.json"));
            let (_, drawn_head) = super::fit::segment_for_report(&image, &landmarks);
            let paths = OutputPaths {
                mesh: &out,
                report: Some(&report),
                drawn_head: Some(&drawn_head),
                exaggeration: args.options.exaggeration,
                parts: parts.as_ref(),
                expressions: args.options.expression_options(basis.as_deref()),
            };
            write_outputs(&space, &image, &landmarks, &result, &settings, &paths)?;
            Ok(result)
        })();
        outcome
            .map(|r| {
                [
                    r.rms_px.all,
                    r.rms_px.inner,
                    r.rms_px.jaw,
                    r.timing_ms.total_ms,
                ]
            })
            .map_err(|e| short_error(&super::one_line(&e)))
    };
    batch::run_in_order(&pairs, workers, fit_one, |(stem, _, _), outcome| {
        bar.set_message(stem);
        if let Err(why) = &outcome {
            failures += 1;
            bar.println(&format!("caricature3d: {stem}: failed: {why}"));
        }
        rows.push(BatchRow {
            stem: stem.clone(),
            outcome,
        });
        bar.inc();
    });
    bar.finish();
    let mut csv = String::from("image,status,rms_all_px,rms_inner_px,rms_jaw_px,time_ms,error\n");
    let mut md = String::from(
        "| image | status | RMS all (px) | RMS inner (px) | RMS jaw (px) | time (ms) | error |\n| --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for BatchRow { stem, outcome } in &rows {
        match outcome {
            Ok([all, inner, jaw, time_ms]) => {
                csv.push_str(&format!(
                    "{stem},ok,{all:.4},{inner:.4},{jaw:.4},{time_ms:.1},\n"
                ));
                md.push_str(&format!(
                    "| {stem} | ok | {all:.4} | {inner:.4} | {jaw:.4} | {time_ms:.1} | |\n"
                ));
            }
            Err(e) => {
                csv.push_str(&format!("{stem},failed,,,,,\"{}\"\n", e.replace('"', "'")));
                md.push_str(&format!(
                    "| {stem} | failed | | | | | {} |\n",
                    e.replace('|', "/")
                ));
            }
        }
    }
    caricature3d::util::write_bytes_atomically(&args.out.join("summary.csv"), csv.as_bytes())?;
    caricature3d::util::write_bytes_atomically(&args.out.join("summary.md"), md.as_bytes())?;
    eprintln!(
        "caricature3d: fitted {} of {} images into {} (summary.csv, summary.md)",
        rows.len() - failures,
        rows.len(),
        args.out.display()
    );
    if failures > 0 {
        bail!(
            "{failures} of {} images failed (see {})",
            rows.len(),
            args.out.join("summary.md").display()
        );
    }
    Ok(())
}
