//! Subcommands. Errors are `anyhow` here, at the binary's edge.

mod batch;
#[cfg(feature = "charts")]
mod chart;
mod detect;
#[cfg(feature = "editor")]
mod edit;
mod eval;
mod fit;
mod model;
mod progress;

use std::path::PathBuf;

use anyhow::Result;
use clap::{Parser, Subcommand};

use caricature3d::deformation::cache::{
    CacheOutcome, default_cache_dir, load_cached, load_or_build, open_model_and_space,
};
use caricature3d::deformation::{BasisSpec, DeformationSpace};
use caricature3d::face_model::{FaceModel, FaceModelSource, locate_face_model};

#[derive(Parser)]
#[command(
    name = "caricature3d",
    version,
    about = "2D caricature to 3D caricature head (Wu et al., CVPR 2018)"
)]
pub struct Cli {
    /// ICT-FaceKit: its folder or its zip (default: $CARICATURE3D_FACE_MODEL, then ../shared/ict-facekit and other default places)
    #[arg(long, global = true, value_name = "PATH")]
    face_model: Option<PathBuf>,
    /// Where the built deformation space is cached (default: $CARICATURE3D_CACHE_DIR or ~/.cache/caricature3d)
    #[arg(long, global = true, value_name = "DIR")]
    cache_dir: Option<PathBuf>,
    /// With no subcommand the editor opens (as `caricature3d edit`).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// The editor: the caricature with draggable landmarks beside a live 3D preview
    #[cfg(feature = "editor")]
    Edit(edit::EditArgs),
    /// Fit a 3D caricature to an image's 68 landmarks (Algorithm 1) and write it textured
    Fit(fit::FitArgs),
    /// Fit every image + landmark pair in a folder, with a report each and a summary
    Batch(batch::BatchArgs),
    /// Our method and the Sec. 5.2 baselines (3DMM, 3DMM(-), FWH stand-in, each with ARAP) on a folder, as a table like Table 1
    Eval(eval::EvalArgs),
    /// The face model and the deformation space
    Model {
        #[command(subcommand)]
        command: model::ModelCommand,
    },
    /// Make a face from deformation weights (Eq. 5, 7, 8) and write it as OBJ or glTF
    Morph(model::MorphArgs),
    /// 68 landmarks for an image: found automatically (SeetaFace + dlib's regression trees), or placed from two eye centres (--eyes) or a face box (--box)
    Detect(detect::DetectArgs),
}

pub fn run() -> Result<()> {
    let cli = Cli::parse();
    let ctx = Context {
        face_model: cli.face_model,
        cache_dir: cli.cache_dir.unwrap_or_else(default_cache_dir),
    };
    #[cfg(feature = "editor")]
    let command = cli
        .command
        .unwrap_or_else(|| Command::Edit(edit::EditArgs::default()));
    #[cfg(not(feature = "editor"))]
    let command = cli.command.ok_or_else(|| {
        anyhow::anyhow!("this build has no editor (built without the `editor` feature): give a subcommand, see --help")
    })?;
    match command {
        #[cfg(feature = "editor")]
        Command::Edit(args) => edit::run(&ctx, args),
        Command::Fit(args) => fit::run(&ctx, args),
        Command::Batch(args) => batch::batch(&ctx, args),
        Command::Eval(args) => eval::run(&ctx, args),
        Command::Model { command } => model::run(&ctx, command),
        Command::Morph(args) => model::morph(&ctx, args),
        Command::Detect(args) => detect::run(&ctx, args),
    }
}

/// Options every subcommand shares.
pub struct Context {
    pub face_model: Option<PathBuf>,
    pub cache_dir: PathBuf,
}

impl Context {
    pub fn open_model(&self) -> Result<FaceModel> {
        Ok(FaceModel::open(self.face_model.as_deref())?)
    }

    /// Loads the deformation space from the cache, or builds it with a
    /// progress bar on stderr.
    pub fn space(&self, model: &FaceModel) -> Result<DeformationSpace> {
        with_build_progress(|progress| {
            load_or_build(model, &BasisSpec::default(), &self.cache_dir, progress)
        })
    }

    /// [`Self::open_model`] and [`Self::space`] at once, the cache read
    /// beside the model's import ([`open_model_and_space`]).
    pub fn model_and_space(&self) -> Result<(FaceModel, DeformationSpace)> {
        let path = locate_face_model(self.face_model.as_deref())?;
        let source = FaceModelSource::open(&path)?;
        with_build_progress(|progress| {
            open_model_and_space(source, &BasisSpec::default(), &self.cache_dir, progress)
                .map(|(model, space, outcome)| ((model, space), outcome))
        })
    }

    /// The deformation space, and the face model opened but imported only
    /// when first used ([`LazyModel`]): with a usable cache, a fit written
    /// without parts or expressions never imports it. Without one, the model
    /// is imported and the space built as [`Self::space`] does.
    pub fn lazy_model_and_space(&self) -> Result<(LazyModel, DeformationSpace)> {
        let path = locate_face_model(self.face_model.as_deref())?;
        let source = FaceModelSource::open(&path)?;
        if let Some(space) = load_cached(&source, &BasisSpec::default(), &self.cache_dir)? {
            return Ok((LazyModel::new(source), space));
        }
        let model = FaceModel::from_source(source)?;
        let space = self.space(&model)?;
        Ok((LazyModel::imported(model), space))
    }
}

/// `load(progress)` with a progress bar on stderr that shows only when the
/// space is being built, and a line when it was built rather than loaded.
fn with_build_progress<T>(
    load: impl FnOnce(
        caricature3d::deformation::space::Progress,
    )
        -> std::result::Result<(T, CacheOutcome), caricature3d::deformation::SpaceError>,
) -> Result<T> {
    let mut bar = progress::Progress::hidden_until_used("building the deformation space", 0);
    let (loaded, outcome) =
        load(&mut |done, total, name| bar.set(done as u64, total as u64, name))?;
    bar.finish();
    report_cache_outcome(&outcome);
    Ok(loaded)
}

/// The face model, imported on first use.
pub struct LazyModel {
    source: std::cell::RefCell<Option<FaceModelSource>>,
    model: std::cell::OnceCell<std::result::Result<FaceModel, String>>,
}

impl LazyModel {
    pub fn new(source: FaceModelSource) -> Self {
        Self {
            source: std::cell::RefCell::new(Some(source)),
            model: std::cell::OnceCell::new(),
        }
    }

    pub fn imported(model: FaceModel) -> Self {
        Self {
            source: std::cell::RefCell::new(None),
            model: std::cell::OnceCell::from(Ok(model)),
        }
    }

    /// The model, imported now if it was not yet (an import that failed
    /// gives its error again).
    pub fn get(&self) -> Result<&FaceModel> {
        let imported = self
            .model
            .get_or_init(|| match self.source.borrow_mut().take() {
                Some(source) => FaceModel::from_source(source).map_err(|e| e.to_string()),
                None => Err("the face model was not opened".into()),
            });
        imported.as_ref().map_err(|e| anyhow::anyhow!("{e}"))
    }
}

/// A line on stderr when the space was built rather than loaded.
fn report_cache_outcome(outcome: &CacheOutcome) {
    match outcome {
        CacheOutcome::Loaded(_) => {}
        CacheOutcome::Built(p) => eprintln!(
            "caricature3d: built the deformation space, cached at {}",
            p.display()
        ),
        CacheOutcome::Rebuilt(p, why) => {
            eprintln!(
                "caricature3d: the cache was unusable ({why}); rebuilt it at {}",
                p.display()
            )
        }
        CacheOutcome::BuiltNotSaved(why) => {
            eprintln!("caricature3d: warning: could not cache the space: {why}")
        }
    }
}

/// An error and its causes on one line.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in e.chain() {
        let s = cause.to_string().replace('\n', " ");
        if !parts.iter().any(|p| p.contains(&s)) {
            parts.push(s);
        }
    }
    parts.join(": ")
}
