//! `caricature3d detect`: 68 landmarks for an image, automatically (SeetaFace
//! face boxes + dlib's regression trees) or from two eye centres / a face
//! box (the mean template, refined by the trees when the model is there).

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, anyhow, bail};
use clap::Args;

use caricature3d::detect::refine::refine;
use caricature3d::detect::{
    DetectError, DetectOptions, LICENCE_NOTE, LandmarkDetector, ShapePredictor, locate_model,
    to_dlib_gray,
};
use caricature3d::io::image_file::load_image;
use caricature3d::io::landmarks::LandmarkFormat;
use caricature3d::landmarks::Landmarks;
use caricature3d::landmarks::template::{place_from_eyes, place_in_box};

use super::Context;

/// The fallback, said in every message where the automatic path fails.
const FALLBACK_HINT: &str = "give the two eye centres with --eyes X1,Y1,X2,Y2 (or a face box with --box X0,Y0,X1,Y1) to place the mean template instead";

#[derive(Args)]
#[command(after_help = LICENCE_NOTE)]
pub struct DetectArgs {
    /// The caricature (JPEG, PNG, WebP, BMP, GIF)
    #[arg(long, value_name = "IMG")]
    image: PathBuf,
    /// Where to write the 68 landmarks (.txt, .pts or .json)
    #[arg(long, value_name = "LMK")]
    out: PathBuf,
    /// dlib's shape_predictor_68_face_landmarks.dat (default: $CARICATURE3D_DLIB_MODEL, /usr/share/dlib/ from Debian's libdlib-data, $XDG_DATA_HOME/caricature3d/)
    #[arg(long, value_name = "PATH")]
    model: Option<PathBuf>,
    /// Which face when several are found (1 = the largest)
    #[arg(long, value_name = "N", default_value_t = 1)]
    face: usize,
    /// Skip detection: place the mean template from the two eye centres (pixels; the one further left in the image first, either order is accepted)
    #[arg(long, value_name = "X1,Y1,X2,Y2", value_parser = parse_four, conflicts_with = "face_box")]
    eyes: Option<[f64; 4]>,
    /// Skip detection: stretch the mean template over this face box (pixels: jaw sides, brow tops, chin)
    #[arg(long = "box", id = "face_box", value_name = "X0,Y0,X1,Y1", value_parser = parse_four)]
    face_box: Option<[f64; 4]>,
    /// With --eyes or --box: keep the template as placed, without running the regression trees from it
    #[arg(long)]
    no_refine: bool,
}

fn parse_four(s: &str) -> std::result::Result<[f64; 4], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("{t:?} is not a number"))
        })
        .collect::<std::result::Result<_, _>>()?;
    match v.as_slice() {
        [a, b, c, d] if v.iter().all(|x| x.is_finite()) => Ok([*a, *b, *c, *d]),
        _ => Err("expected four numbers separated by commas".into()),
    }
}

pub fn run(ctx: &Context, args: DetectArgs) -> Result<()> {
    LandmarkFormat::from_path(&args.out)?;
    let image = load_image(&args.image)?;
    let size = [image.width(), image.height()];
    let landmarks = if args.eyes.is_some() || args.face_box.is_some() {
        fallback(ctx, &args, &image)?
    } else {
        automatic(&args, &image)?
    };
    landmarks
        .validate(size[0], size[1])
        .context("the landmarks found are not usable")?;
    landmarks
        .write(&args.out, Some(size))
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!("caricature3d: wrote 68 landmarks to {}", args.out.display());
    Ok(())
}

fn automatic(args: &DetectArgs, image: &image::RgbaImage) -> Result<Landmarks> {
    let options = DetectOptions {
        model_path: args.model.clone(),
        ..DetectOptions::default()
    };
    let detector =
        LandmarkDetector::new(options).map_err(|e| anyhow!("{e}; or {FALLBACK_HINT}"))?;
    let detection = match detector.detect(image) {
        Ok(d) => d,
        Err(DetectError::NoFace { .. }) => {
            bail!("no face found in {}; {FALLBACK_HINT}", args.image.display())
        }
        Err(e) => bail!("{e}; or {FALLBACK_HINT}"),
    };
    let n = detection.faces.len();
    if n > 1 {
        let list: Vec<String> = detection
            .faces
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let b = f.detector_box;
                format!(
                    "{}: {:.0}x{:.0} at ({:.0}, {:.0}), score {:.1}",
                    i + 1,
                    b.width(),
                    b.height(),
                    b.left,
                    b.top,
                    f.score
                )
            })
            .collect();
        eprintln!(
            "caricature3d: found {n} faces, largest first ({}); using face {} (choose with --face N)",
            list.join("; "),
            args.face
        );
    }
    if args.face == 0 || args.face > n {
        bail!(
            "--face {} is out of range: {n} face{} found",
            args.face,
            if n == 1 { "" } else { "s" }
        );
    }
    Ok(detection.faces[args.face - 1].landmarks.clone())
}

fn fallback(ctx: &Context, args: &DetectArgs, image: &image::RgbaImage) -> Result<Landmarks> {
    let predictor = match load_predictor(args.model.as_deref()) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!(
                "caricature3d: {e}; placing the face model's mean template without refinement"
            );
            None
        }
    };
    let template = match &predictor {
        Some(p) => p.mean_shape(),
        None => face_model_template(ctx)?,
    };
    let placed = if let Some([x1, y1, x2, y2]) = args.eyes {
        let (image_left, image_right) = if x1 <= x2 {
            ([x1, y1], [x2, y2])
        } else {
            ([x2, y2], [x1, y1])
        };
        if (x1 - x2).hypot(y1 - y2) < 1.0 {
            bail!("the two eye centres given with --eyes are the same point");
        }
        place_from_eyes(&template, image_left, image_right)
    } else {
        let [x0, y0, x1, y1] = args.face_box.expect("--eyes or --box");
        if (x1 - x0).abs() < 2.0 || (y1 - y0).abs() < 2.0 {
            bail!("the face box given with --box is empty");
        }
        place_in_box(&template, [x0.min(x1), y0.min(y1), x0.max(x1), y0.max(y1)])
    };
    Ok(match (&predictor, args.no_refine) {
        (Some(p), false) => refine(p, &to_dlib_gray(image), &placed)?,
        _ => placed,
    })
}

fn load_predictor(explicit: Option<&Path>) -> Result<ShapePredictor, DetectError> {
    let path = locate_model(explicit)?;
    Ok(ShapePredictor::load(&path)?)
}

/// The face model's mean template, for when dlib's model is not available.
fn face_model_template(ctx: &Context) -> Result<Vec<[f64; 2]>> {
    let model = ctx
        .open_model()
        .context("neither dlib's model nor the face model is available for the template")?;
    Ok(model.landmark_template().points().to_vec())
}
