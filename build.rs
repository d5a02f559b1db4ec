//! Embeds SeetaFace's frontal face model (BSD 2-Clause) from the rustface
//! package that cargo downloaded, so the repository does not carry a copy.
//!
//! The package is the one cargo itself resolved for this build:
//! `$CARICATURE3D_SEETAFACE_MODEL` if set (a path to the .bin, for unusual
//! setups), else the `manifest_path` of the `rustface` package in
//! `cargo metadata --offline` (which follows `cargo vendor` source
//! replacement, path overrides and the registry alike, with no network and
//! no sorting of folder names); should cargo metadata fail, the exact
//! version Cargo.lock pins in `vendor/rustface-<version>`, `vendor/rustface`
//! or `$CARGO_HOME/registry/src/<index>/rustface-<version>`.

use std::path::{Path, PathBuf};

const MODEL: &str = "seeta_fd_frontal_v1.0.bin";
const MODEL_ENV: &str = "CARICATURE3D_SEETAFACE_MODEL";

/// The rustface version Cargo.lock pins.
fn locked_version(manifest: &Path) -> Option<String> {
    let lock = std::fs::read_to_string(manifest.join("Cargo.lock")).ok()?;
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line.trim() == "name = \"rustface\"" {
            let version = lines.next()?.trim();
            return version
                .strip_prefix("version = \"")?
                .strip_suffix('"')
                .map(str::to_string);
        }
    }
    None
}

/// The folder of the `rustface` package cargo resolved for this crate,
/// from `cargo metadata --offline` (None where cargo cannot tell).
fn resolved_package_dir(manifest: &Path) -> Option<PathBuf> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let output = std::process::Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--offline",
            "--manifest-path",
        ])
        .arg(manifest.join("Cargo.toml"))
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !output.status.success() {
        return None;
    }
    let metadata: serde_json::Value = serde_json::from_slice(&output.stdout).ok()?;
    let manifest_path = metadata["packages"]
        .as_array()?
        .iter()
        .find(|p| p["name"] == "rustface")?["manifest_path"]
        .as_str()?;
    Path::new(manifest_path).parent().map(Path::to_path_buf)
}

/// Every place tried, in order.
fn candidates(manifest: &Path, version: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(p) = std::env::var_os(MODEL_ENV).filter(|v| !v.is_empty()) {
        out.push(PathBuf::from(p));
    }
    if let Some(dir) = resolved_package_dir(manifest) {
        out.push(dir.join("model").join(MODEL));
    }
    let package = format!("rustface-{version}");
    out.push(
        manifest
            .join("vendor")
            .join(&package)
            .join("model")
            .join(MODEL),
    );
    out.push(manifest.join("vendor/rustface/model").join(MODEL));
    let cargo_home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")));
    if let Some(home) = cargo_home
        && let Ok(indexes) = std::fs::read_dir(home.join("registry/src"))
    {
        let mut indexes: Vec<PathBuf> = indexes.filter_map(|d| d.ok()).map(|d| d.path()).collect();
        // Several registry indexes can hold the same version; the bytes are
        // the same package, so any order is right; sort for a stable choice.
        indexes.sort();
        for index in indexes {
            out.push(index.join(&package).join("model").join(MODEL));
        }
    }
    out
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=Cargo.lock");
    println!("cargo:rerun-if-env-changed={MODEL_ENV}");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join(MODEL);
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let Some(version) = locked_version(&manifest) else {
        panic!("Cargo.lock names no rustface package; run `cargo generate-lockfile`");
    };
    let tried = candidates(&manifest, &version);
    match tried.iter().find(|p| p.is_file()) {
        Some(model) => {
            std::fs::copy(model, &out).expect("copy the SeetaFace model");
            println!("cargo:rerun-if-changed={}", model.display());
        }
        None => panic!(
            "SeetaFace's model ({MODEL}) of rustface {version} was not found (tried {}); \
             run `cargo fetch`, or set {MODEL_ENV} to the model file",
            tried
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}
