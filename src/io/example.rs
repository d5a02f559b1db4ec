//! Where the bundled example caricature (`assets/example/`: `caricature.png`
//! and its landmarks `caricature.txt`, made by
//! `cargo run --example make_example_caricature`) is found, in order:
//!
//! 1. `<exe dir>/../share/caricature3d/example/` (an installed layout: the
//!    executable in `PREFIX/bin`, the example in `PREFIX/share`; for
//!    `cargo install`, `~/.cargo/share/caricature3d/example/`);
//! 2. `<exe dir>/assets/example/` (an unpacked folder beside the executable);
//! 3. the crate's own `assets/example/` (a checkout, `cargo run`).

use std::path::{Path, PathBuf};

/// The example's image and landmark file names.
pub const EXAMPLE_IMAGE: &str = "caricature.png";
pub const EXAMPLE_LANDMARKS: &str = "caricature.txt";

/// The bundled example was found nowhere.
#[derive(Debug, thiserror::Error)]
#[error(
    "the bundled example ({EXAMPLE_IMAGE} and {EXAMPLE_LANDMARKS}) was not found (tried {tried}); \
     install it with `cp -r assets/example PREFIX/share/caricature3d/`"
)]
pub struct ExampleNotFound {
    pub tried: String,
}

/// The folders searched, in order, for an executable at `exe`.
pub fn example_dirs(exe: Option<&Path>) -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(dir) = exe.and_then(Path::parent) {
        dirs.push(dir.join("../share/caricature3d/example"));
        dirs.push(dir.join("assets/example"));
    }
    dirs.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/example"));
    dirs
}

/// The example's image and landmark paths, for the running executable.
pub fn bundled_example() -> Result<(PathBuf, PathBuf), ExampleNotFound> {
    let exe = std::env::current_exe().ok();
    let dirs = example_dirs(exe.as_deref());
    dirs.iter()
        .map(|d| (d.join(EXAMPLE_IMAGE), d.join(EXAMPLE_LANDMARKS)))
        .find(|(image, landmarks)| image.is_file() && landmarks.is_file())
        .ok_or_else(|| ExampleNotFound {
            tried: dirs
                .iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        })
}
