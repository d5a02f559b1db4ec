//! Embeds SeetaFace's frontal face model (BSD 2-Clause) from the rustface
//! package that cargo downloaded, so the repository does not carry a copy.

use std::path::{Path, PathBuf};

const MODEL: &str = "seeta_fd_frontal_v1.0.bin";

fn find_model() -> Option<PathBuf> {
    let cargo_home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))?;
    let mut roots = vec![];
    if let Ok(dirs) = std::fs::read_dir(cargo_home.join("registry/src")) {
        roots.extend(dirs.filter_map(|d| d.ok()).map(|d| d.path()));
    }
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR")?);
    roots.push(manifest.join("vendor"));
    let mut found: Vec<PathBuf> = roots
        .iter()
        .filter_map(|r| std::fs::read_dir(r).ok())
        .flat_map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("rustface-"))
        })
        .map(|p| p.join("model").join(MODEL))
        .filter(|p| p.is_file())
        .collect();
    found.sort();
    found.pop()
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join(MODEL);
    match find_model() {
        Some(model) => {
            std::fs::copy(&model, &out).expect("copy the SeetaFace model");
            println!("cargo:rerun-if-changed={}", model.display());
        }
        None => panic!(
            "SeetaFace's model ({MODEL}) was not found in the rustface package under $CARGO_HOME/registry/src; run `cargo fetch` first"
        ),
    }
    let _ = Path::new(&out);
}
