//! `eval`: our method and the Sec. 5.2 baselines on every image + landmark
//! pair of a folder, with a table like the paper's Table 1.

use std::path::PathBuf;

use anyhow::{Context as _, Result, bail};
use clap::Args;

use caricature3d::eval::{Evaluation, table_csv, table_markdown};
#[cfg(feature = "charts")]
use caricature3d::eval::{METHODS, method_mean};
use caricature3d::fitting::FitPrecomputation;
use caricature3d::landmarks::Landmarks;
#[cfg(feature = "render")]
use caricature3d::render::{
    ViewPreset,
    sheet::{SheetRenderer, compose, landmark_tile},
};

use super::Context;
use super::batch::find_pairs;
use super::fit::read_inputs;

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
    /// Skip the PNG sheets and the gallery (no graphics adapter needed;
    /// always so in a build without the `render` feature)
    #[arg(long)]
    no_pictures: bool,
}

/// The sheets and the gallery (with the `render` feature).
#[cfg(feature = "render")]
struct Pictures {
    renderer: SheetRenderer,
    gallery: Vec<image::RgbaImage>,
}

#[cfg(feature = "render")]
impl Pictures {
    fn new(space: &caricature3d::deformation::DeformationSpace) -> Result<Self> {
        Ok(Self {
            renderer: SheetRenderer::new(&space.reference().triangles)
                .context("drawing the sheets (or pass --no-pictures)")?,
            gallery: Vec::new(),
        })
    }

    /// The sheet of one image: the caricature with its landmarks, then each
    /// mesh from the front and the side; the first two tiles join the gallery.
    fn sheet(
        &mut self,
        space: &caricature3d::deformation::DeformationSpace,
        image: &image::RgbaImage,
        landmarks: &Landmarks,
        meshes: &[caricature3d::eval::EvalMesh],
        path: &std::path::Path,
    ) -> Result<()> {
        let triangles = &space.reference().triangles;
        let mut tiles = vec![landmark_tile(image, landmarks)];
        for mesh in meshes {
            for view in [ViewPreset::Front, ViewPreset::Side] {
                tiles.push(self.renderer.view(&mesh.positions, triangles, view)?);
            }
        }
        self.gallery.push(tiles[0].clone());
        self.gallery.push(tiles[1].clone());
        let png = caricature3d::export::encode_png(&compose(&tiles, tiles.len()))?;
        caricature3d::util::write_bytes_atomically(path, &png)?;
        Ok(())
    }

    fn write_gallery(&self, path: &std::path::Path) -> Result<()> {
        if !self.gallery.is_empty() {
            let png = caricature3d::export::encode_png(&compose(&self.gallery, 6))?;
            caricature3d::util::write_bytes_atomically(path, &png)?;
        }
        Ok(())
    }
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
    #[cfg(not(feature = "render"))]
    if !args.no_pictures {
        bail!(
            "this build has no renderer (built without the `render` feature): pass --no-pictures"
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let (model, space) = ctx.model_and_space()?;
    let pre = FitPrecomputation::new(&space);
    #[cfg(feature = "render")]
    let mut pictures = if args.no_pictures {
        None
    } else {
        Some(Pictures::new(&space)?)
    };
    eprintln!(
        "caricature3d: loading the linear model ({} identity modes, {} expressions)",
        caricature3d::eval::LINEAR_IDENTITY_MODES,
        model.expression_names.len()
    );
    let evaluation = Evaluation::new(&model, &space, &pre)?;
    let bar = super::progress::Progress::new("evaluating", pairs.len() as u64);
    let mut rows = Vec::new();
    for (stem, image_path, lmk) in &pairs {
        bar.set_message(stem);
        let landmarks = Landmarks::read(lmk.as_ref().expect("kept pairs have landmarks"))?;
        let image = read_inputs(image_path, &landmarks)?;
        let size = [image.width(), image.height()];
        let (image_rows, _meshes) = evaluation.evaluate_image(stem, &landmarks, size)?;
        rows.extend(image_rows);
        #[cfg(feature = "render")]
        if let Some(p) = pictures.as_mut() {
            p.sheet(
                &space,
                &image,
                &landmarks,
                &_meshes,
                &args.out.join(format!("sheet_{stem}.png")),
            )?;
        }
        bar.inc();
    }
    bar.finish();
    #[cfg(feature = "render")]
    if let Some(p) = &pictures {
        p.write_gallery(&args.out.join("gallery.png"))?;
    }
    let stems: Vec<String> = pairs.iter().map(|p| p.0.clone()).collect();
    let csv = table_csv(&rows);
    let md = table_markdown(&rows, &stems);
    #[cfg(feature = "charts")]
    {
        let bars: Vec<(String, f64)> = METHODS
            .iter()
            .map(|m| (m.to_string(), method_mean(&rows, m, |r| r.rms_px)))
            .collect();
        let chart = super::chart::bar_chart_png("Landmark error per method (Table 1)", &bars)?;
        caricature3d::util::write_bytes_atomically(&args.out.join("error_per_method.png"), &chart)?;
    }
    caricature3d::util::write_bytes_atomically(&args.out.join("table.csv"), csv.as_bytes())?;
    caricature3d::util::write_bytes_atomically(&args.out.join("table.md"), md.as_bytes())?;
    eprintln!(
        "caricature3d: wrote {} and {}",
        args.out.join("table.csv").display(),
        args.out.join("table.md").display()
    );
    Ok(())
}
