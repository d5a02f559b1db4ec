//! `fit`: one image; what `batch` (batch.rs) shares with it: the fit
//! options, reading the inputs, fitting, writing the outputs.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use clap::Args;

use caricature3d::deformation::DeformationSpace;
use caricature3d::export::Format;
use caricature3d::expressions::{
    ExpressionBasis, ExpressionNames, Recording, Transfer, expression_basis, read_recording,
};
use caricature3d::fitting::{FitPrecomputation, FitResult, FitSettings};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::{
    ExpressionOptions, fit_for_export, fit_report, write_expression_objs,
    write_result_with_expressions,
};
use caricature3d::segmentation::{DrawnHead, segment_drawn_head, write_debug_masks};

use super::{Context, LazyModel};

#[derive(Args, Clone)]
pub struct FitOptions {
    /// lambda of Eq. 14 on the normalised energies (paper: 0.01)
    #[arg(long, default_value_t = 0.01)]
    pub lambda: f64,
    /// Iterations of Algorithm 1 (paper: 4)
    #[arg(long, default_value_t = 4)]
    pub iterations: usize,
    /// Stop when |Delta E_def| < epsilon (paper: 1e-2)
    #[arg(long, default_value_t = 1e-2)]
    pub epsilon: f64,
    /// Scale the fitted weights by k before writing (Fig. 2's extrapolation)
    #[arg(long, default_value_t = 1.0, value_name = "K")]
    pub exaggeration: f64,
    /// The faithful plain path (refactor every iteration, dense-Jacobian LM)
    #[arg(long)]
    pub plain: bool,
    /// Keep the jaw-line landmarks on fixed vertices (no silhouette update)
    #[arg(long)]
    pub no_silhouette: bool,
    /// Meet every landmark as Eq. 15 does, even where the head's triangles
    /// then cross (the reach limit off: docs/fitting.md, "The reach limit")
    #[arg(long)]
    pub no_reach_limit: bool,
    /// Write the head alone (ICT vertices 0-11247), without the eyes, teeth,
    /// gums, tongue and mouth and eye sockets
    #[arg(long)]
    pub head_only: bool,
    /// Leave the expression morph targets out of .glb/.gltf
    #[arg(long)]
    pub no_expressions: bool,
    /// Names of the morph targets: arkit (51, ICT's split browInnerUp and
    /// cheekPuff summed, no tongueOut) or ict (ICT's own 53)
    #[arg(long, default_value = "arkit", value_parser = ["arkit", "ict"])]
    pub expression_names: String,
    /// How expressions are carried onto the caricature (docs/expressions.md)
    #[arg(long, default_value = "composed", value_parser = ["composed", "blend", "projected", "naive"])]
    pub expression_transfer: String,
}

impl FitOptions {
    /// The parts to place on each head (none with --head-only).
    pub fn parts_model(&self, model: &LazyModel) -> Result<Option<PartsModel>> {
        if self.head_only {
            Ok(None)
        } else {
            Ok(Some(PartsModel::new(model.get()?)?))
        }
    }
}

impl FitOptions {
    /// The expression transfer and names chosen.
    pub fn expression_choice(&self) -> (Transfer, ExpressionNames) {
        let transfer = match self.expression_transfer.as_str() {
            "blend" => Transfer::DeformationSpace,
            "projected" => Transfer::Projected,
            "naive" => Transfer::Naive,
            _ => Transfer::Composed,
        };
        let names = if self.expression_names == "ict" {
            ExpressionNames::Ict
        } else {
            ExpressionNames::Arkit
        };
        (transfer, names)
    }

    /// The expressions' basis, unless `--no-expressions` or `format` is OBJ.
    pub fn expression_basis(
        &self,
        space: &DeformationSpace,
        model: &LazyModel,
        format: Format,
    ) -> Result<Option<std::sync::Arc<ExpressionBasis>>> {
        if self.no_expressions || format == Format::Obj {
            return Ok(None);
        }
        let (transfer, _) = self.expression_choice();
        Ok(Some(expression_basis(
            space,
            model.get()?,
            transfer == Transfer::Projected,
        )?))
    }

    /// What `write_outputs` needs of the expressions.
    pub fn expression_options<'a>(
        &self,
        basis: Option<&'a ExpressionBasis>,
    ) -> Option<ExpressionOptions<'a>> {
        let (transfer, names) = self.expression_choice();
        basis.map(|basis| ExpressionOptions {
            basis,
            transfer,
            names,
            animation: None,
        })
    }

    pub fn settings(&self) -> Result<FitSettings> {
        if !self.exaggeration.is_finite() {
            bail!("--exaggeration must be a finite number");
        }
        let base = if self.plain {
            FitSettings::plain()
        } else {
            FitSettings::default()
        };
        Ok(FitSettings {
            lambda: self.lambda,
            iterations: self.iterations,
            epsilon: self.epsilon,
            silhouette: !self.no_silhouette,
            reach_limit: !self.no_reach_limit,
            ..base
        })
    }
}

#[derive(Args)]
pub struct FitArgs {
    /// The caricature image (JPEG, PNG, WebP, BMP, GIF)
    #[arg(long, value_name = "IMG", required_unless_present = "example")]
    image: Option<PathBuf>,
    /// Its 68 landmarks (.txt "x y" lines, iBUG .pts, or .json)
    #[arg(long, value_name = "LMK", conflicts_with = "detect")]
    landmarks: Option<PathBuf>,
    /// Find the landmarks automatically instead of reading them
    #[arg(long)]
    detect: bool,
    /// Fit the bundled example caricature
    #[arg(long, conflicts_with_all = ["image", "landmarks", "detect"])]
    example: bool,
    /// Output mesh: .obj (+ .mtl + .png), .glb, or .gltf (+ .bin + .png)
    #[arg(long, value_name = "OUT")]
    out: PathBuf,
    /// JSON report (camera, landmarks, errors, energies, weights, timing)
    #[arg(long, value_name = "REPORT.json")]
    report: Option<PathBuf>,
    /// Also write one OBJ per expression (the head and parts with it at
    /// weight 1, untextured) into DIR (created)
    #[arg(long, value_name = "DIR", conflicts_with = "no_expressions")]
    expressions_dir: Option<PathBuf>,
    /// Also write the drawn head's masks, as the segmentation finds them
    /// (person, hair, skin, clothes, and an overlay on the drawing), as
    /// PNGs into DIR (created)
    #[arg(long, value_name = "DIR")]
    debug_masks: Option<PathBuf>,
    /// A face-capture recording to write as the .glb/.gltf's animation: a
    /// Live Link Face CSV (Timecode, ARKit names, head and eye angles) or a
    /// CSV with `time` in seconds and ARKit names (docs/expressions.md)
    #[arg(long, value_name = "TAKE.csv", conflicts_with = "no_expressions")]
    animation: Option<PathBuf>,
    /// Frame rate of the recording's Live Link Face timecodes
    #[arg(
        long,
        default_value_t = 30.0,
        value_name = "FPS",
        requires = "animation"
    )]
    fps: f32,
    #[command(flatten)]
    options: FitOptions,
}

/// Fails early (before fitting) when `path`'s folder cannot take new files.
fn check_writable(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        bail!(
            "{}: the output folder {} does not exist",
            path.display(),
            dir.display()
        );
    }
    let probe = caricature3d::util::temporary_sibling(path)?;
    std::fs::write(&probe, b"")
        .with_context(|| format!("{}: cannot write there", path.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Reads the image and checks the landmarks against it.
pub fn read_inputs(image_path: &Path, landmarks: &Landmarks) -> Result<image::RgbaImage> {
    let image = load_image(image_path)?;
    landmarks
        .validate(image.width(), image.height())
        .with_context(|| format!("landmarks for {}", image_path.display()))?;
    Ok(image)
}

/// Reads the image and landmarks and fits.
pub fn fit_files(
    space: &DeformationSpace,
    pre: &FitPrecomputation,
    image_path: &Path,
    landmarks: Landmarks,
    settings: &FitSettings,
) -> Result<(image::RgbaImage, Landmarks, FitResult)> {
    let image = read_inputs(image_path, &landmarks)?;
    let size = [image.width(), image.height()];
    let result = fit_for_export(space, pre, &landmarks, size, settings, &|| false)?;
    Ok((image, landmarks, result))
}

/// The drawn head found in `image` (`None` where the segmentation
/// refused it), and its summary for the report: the masks' pixel counts
/// and the time taken, or the reason it could not run.
pub fn segment_for_report(
    image: &image::RgbaImage,
    landmarks: &Landmarks,
) -> (Option<DrawnHead>, serde_json::Value) {
    let t = std::time::Instant::now();
    match segment_drawn_head(image, &landmarks.points) {
        Ok(head) => {
            let summary = serde_json::json!({
                "person_px": head.person.count(),
                "hair_px": head.hair.count(),
                "skin_px": head.skin.count(),
                "clothes_px": head.clothes.count(),
                "segment_ms": t.elapsed().as_secs_f64() * 1e3,
            });
            (Some(head), summary)
        }
        Err(e) => (None, serde_json::json!({ "error": e.to_string() })),
    }
}

/// Where one fit's files go.
pub struct OutputPaths<'a> {
    pub mesh: &'a Path,
    pub report: Option<&'a Path>,
    /// The report's `drawn_head` ([`segment_for_report`]).
    pub drawn_head: Option<&'a serde_json::Value>,
    /// Weights scale of the written mesh (Fig. 2).
    pub exaggeration: f64,
    /// The parts written with the head (`None`: the head alone).
    pub parts: Option<&'a PartsModel>,
    /// The expression morph targets (`None`: none).
    pub expressions: Option<ExpressionOptions<'a>>,
}

/// Writes the mesh and (optionally) the report of one fit.
pub fn write_outputs(
    space: &DeformationSpace,
    image: &image::RgbaImage,
    landmarks: &Landmarks,
    result: &FitResult,
    settings: &FitSettings,
    paths: &OutputPaths,
) -> Result<()> {
    let (out, report, exaggeration) = (paths.mesh, paths.report, paths.exaggeration);
    // The report is encoded before anything is written, the mesh next, the
    // report last.
    let json = report
        .map(|_| {
            let mut value =
                serde_json::to_value(fit_report(space, result, &landmarks.points, settings))?;
            if let (Some(drawn), Some(object)) = (paths.drawn_head, value.as_object_mut()) {
                object.insert("drawn_head".into(), drawn.clone());
            }
            serde_json::to_vec_pretty(&value)
        })
        .transpose()?;
    write_result_with_expressions(
        out,
        space,
        paths.parts,
        result,
        image,
        exaggeration,
        paths.expressions,
    )?;
    if let (Some(report_path), Some(json)) = (report, json) {
        caricature3d::util::write_bytes_atomically(report_path, &json)
            .with_context(|| format!("{}: cannot write", report_path.display()))?;
    }
    Ok(())
}

/// Reads `--animation` (before anything is fitted or written), its
/// warnings on stderr.
fn read_animation(path: &Path, fps: f32, out: &Path) -> Result<Recording> {
    if Format::from_path(out)? == Format::Obj {
        bail!(
            "{}: --animation needs .glb or .gltf output (OBJ has no animation)",
            out.display()
        );
    }
    let recording = read_recording(path, fps)?;
    for w in &recording.warnings {
        eprintln!("caricature3d: warning: {}: {w}", path.display());
    }
    Ok(recording)
}

pub fn run(ctx: &Context, args: FitArgs) -> Result<()> {
    let settings = args.options.settings()?;
    Format::from_path(&args.out)?;
    let recording = args
        .animation
        .as_deref()
        .map(|p| read_animation(p, args.fps, &args.out))
        .transpose()?;
    check_writable(&args.out)?;
    if let Some(r) = &args.report {
        check_writable(r)?;
    }
    let (image_path, landmarks) = if args.example {
        let (img, lmk) = caricature3d::io::example::bundled_example()?;
        (img, Landmarks::read(&lmk)?)
    } else {
        let image_path = args.image.clone().expect("clap requires --image");
        let landmarks = match (&args.landmarks, args.detect) {
            (Some(p), _) => Landmarks::read(p)?,
            (None, true) => detect_for_fit(&image_path)?,
            (None, false) => bail!("give --landmarks FILE or --detect"),
        };
        (image_path, landmarks)
    };
    // Bad input fails here, before the face model is loaded.
    let image = read_inputs(&image_path, &landmarks)?;
    let drawn_head = (args.debug_masks.is_some() || args.report.is_some())
        .then(|| segment_for_report(&image, &landmarks));
    if let (Some(dir), Some((head, summary))) = (&args.debug_masks, &drawn_head) {
        let head = head.as_ref().with_context(|| {
            format!(
                "the drawn head's masks: {}",
                summary["error"].as_str().unwrap_or("")
            )
        })?;
        write_debug_masks(dir, &image, head)
            .with_context(|| format!("{}: cannot write the masks", dir.display()))?;
        eprintln!(
            "caricature3d: wrote the drawn head's masks to {}",
            dir.display()
        );
    }
    let (model, space) = if args.options.head_only
        && args.expressions_dir.is_none()
        && Format::from_path(&args.out)? == Format::Obj
    {
        // Nothing written needs the model's parts or expressions.
        ctx.lazy_model_and_space()?
    } else {
        let (model, space) = ctx.model_and_space()?;
        (LazyModel::imported(model), space)
    };
    let pre = FitPrecomputation::cached(&space, &ctx.cache_dir);
    let size = [image.width(), image.height()];
    let result = fit_for_export(&space, &pre, &landmarks, size, &settings, &|| false)?;
    let parts = args.options.parts_model(&model)?;
    let basis = args
        .options
        .expression_basis(&space, &model, Format::from_path(&args.out)?)?;
    let paths = OutputPaths {
        mesh: &args.out,
        report: args.report.as_deref(),
        drawn_head: drawn_head.as_ref().map(|d| &d.1),
        exaggeration: args.options.exaggeration,
        parts: parts.as_ref(),
        expressions: args
            .options
            .expression_options(basis.as_deref())
            .map(|e| ExpressionOptions {
                animation: recording.as_ref(),
                ..e
            }),
    };
    write_outputs(&space, &image, &landmarks, &result, &settings, &paths)?;
    if let Some(dir) = &args.expressions_dir {
        let basis = match &basis {
            Some(b) => b.clone(),
            None => expression_basis(
                &space,
                model.get()?,
                args.options.expression_choice().0 == Transfer::Projected,
            )?,
        };
        let options = args
            .options
            .expression_options(Some(&basis))
            .context("expression options")?;
        let names = write_expression_objs(
            dir,
            &space,
            parts.as_ref(),
            &result,
            args.options.exaggeration,
            options,
        )?;
        eprintln!(
            "caricature3d: wrote {} expression OBJs into {}",
            names.len(),
            dir.display()
        );
    }
    if let Some(r) = &recording {
        eprintln!(
            "caricature3d: animation: {} frames over {:.2} s",
            r.frame_count(),
            r.duration_s()
        );
    }
    eprintln!(
        "caricature3d: wrote {} (landmark RMS {:.3} px, inner {:.3} px, {:.0} ms)",
        args.out.display(),
        result.rms_px.all,
        result.rms_px.inner,
        result.timing_ms.total_ms
    );
    Ok(())
}

/// `fit --detect`: the largest face's landmarks, or a clear error that
/// points at `caricature3d detect`'s fallbacks.
fn detect_for_fit(image_path: &Path) -> Result<Landmarks> {
    use caricature3d::detect::{DetectOptions, detect_landmarks};
    let image = load_image(image_path)?;
    let detection = detect_landmarks(&image, &DetectOptions::default()).map_err(|e| {
        anyhow::anyhow!(
            "{e}; place the landmarks with `caricature3d detect --image {} --eyes X1,Y1,X2,Y2 --out LMK` and pass --landmarks LMK",
            image_path.display()
        )
    })?;
    if detection.faces.len() > 1 {
        eprintln!(
            "caricature3d: found {} faces; fitting the largest (use `caricature3d detect --face N` to choose)",
            detection.faces.len()
        );
    }
    let face = detection.faces.first().context("no face found")?;
    Ok(face.landmarks.clone())
}
