//! `caricature3d edit [IMAGE] [--landmarks FILE]` (and `caricature3d` with no
//! subcommand): the editor window.

use std::path::PathBuf;

use anyhow::{Context as _, Result};

use caricature3d::app::session::autosave_path_in;
use caricature3d::app::solver_worker::SpaceSource;
use caricature3d::app::{EditorOptions, run_editor};

#[derive(clap::Args, Default)]
pub struct EditArgs {
    /// The caricature image (default: the bundled example, already fitted)
    #[arg(value_name = "IMAGE")]
    pub image: Option<PathBuf>,
    /// Its 68 landmarks (.txt, .pts or .json; default: the mean template placed on the image)
    #[arg(long, value_name = "FILE")]
    pub landmarks: Option<PathBuf>,
    /// Where unsaved work is autosaved (default: editor-autosave.session.json in the cache folder)
    #[arg(long, value_name = "FILE")]
    pub autosave: Option<PathBuf>,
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
    run_editor(options)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("the editor window failed")
}
