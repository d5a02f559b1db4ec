//! `caricature3d edit [IMAGE | SESSION] [--landmarks FILE]` (and
//! `caricature3d` with no subcommand): the editor window.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context as _, Result};

use caricature3d::app::session::autosave_path_in;
use caricature3d::app::solver_worker::SpaceSource;
use caricature3d::app::{AUTOSAVE_INTERVAL, EditorOptions, run_editor_with};

#[derive(clap::Args, Default)]
pub struct EditArgs {
    /// The caricature image, or a session (*.session.json) to open (default: the bundled example, already fitted)
    #[arg(value_name = "IMAGE")]
    pub image: Option<PathBuf>,
    /// Its 68 landmarks (.txt, .pts or .json; default: the mean template placed on the image)
    #[arg(long, value_name = "FILE")]
    pub landmarks: Option<PathBuf>,
    /// Where unsaved work is autosaved (default: editor-autosave.session.json in the cache folder)
    #[arg(long, value_name = "FILE")]
    pub autosave: Option<PathBuf>,
    /// Open the last autosaved session (the one before it if the last is damaged)
    #[arg(long)]
    pub restore_autosave: bool,
    /// Seconds between autosaves of unsaved work (default 20)
    #[arg(long, value_name = "SECONDS")]
    pub autosave_every: Option<f64>,
}

pub fn run(ctx: &super::Context, args: EditArgs) -> Result<()> {
    let options = EditorOptions {
        image: args.image,
        landmarks: args.landmarks,
        space: SpaceSource::Open {
            face_model: ctx.face_model.clone(),
            cache_dir: ctx.cache_dir.clone(),
        },
        autosave_path: Some(
            args.autosave
                .unwrap_or_else(|| autosave_path_in(&ctx.cache_dir)),
        ),
    };
    let interval = match args.autosave_every {
        None => AUTOSAVE_INTERVAL,
        Some(s) if s.is_finite() && s > 0.0 && s < 1e9 => Duration::from_secs_f64(s),
        Some(s) => {
            anyhow::bail!("--autosave-every must be a positive number of seconds, got {s}")
        }
    };
    let restore = args.restore_autosave;
    run_editor_with(options, move |app| {
        app.set_autosave_interval(interval);
        if restore {
            app.restore_autosave();
        }
    })
    .map_err(|e| anyhow::anyhow!("{e}"))
    .context("the editor window failed")
}
