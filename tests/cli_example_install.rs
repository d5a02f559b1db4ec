//! `fit --example` beside an installed executable: the binary copied into
//! `PREFIX/bin` finds the example in `PREFIX/share/caricature3d/example/`
//! before the crate's own copy (README's install line).
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn install(prefix: &Path) -> PathBuf {
    let bin = prefix.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let exe = bin.join("caricature3d");
    std::fs::copy(env!("CARGO_BIN_EXE_caricature3d"), &exe).unwrap();
    exe
}

fn fit_example(exe: &Path, cwd: &Path, out: &Path) -> (bool, String) {
    let o = Command::new(exe)
        .current_dir(cwd)
        .args(["fit", "--example", "--no-expressions", "--out"])
        .arg(out)
        .arg("--cache-dir")
        .arg(common::test_cache_dir())
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

#[test]
fn fit_example_finds_the_example_in_the_installed_share_folder() {
    common::space();
    let prefix = tempfile::tempdir().unwrap();
    let exe = install(prefix.path());
    let share = prefix.path().join("share/caricature3d/example");
    std::fs::create_dir_all(&share).unwrap();
    let crate_example = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/example");
    std::fs::copy(
        crate_example.join("caricature.png"),
        share.join("caricature.png"),
    )
    .unwrap();
    // First a broken landmark file there: the error names the installed
    // copy, so that is the one read (not the crate's).
    std::fs::write(share.join("caricature.txt"), "1 2\n").unwrap();
    let elsewhere = tempfile::tempdir().unwrap();
    let out = elsewhere.path().join("head.glb");
    let (ok, stderr) = fit_example(&exe, elsewhere.path(), &out);
    assert!(
        !ok && stderr.contains("share/caricature3d/example/caricature.txt"),
        "{stderr}"
    );
    assert!(!out.exists());
    // The real landmarks: the fit runs from any working folder.
    std::fs::copy(
        crate_example.join("caricature.txt"),
        share.join("caricature.txt"),
    )
    .unwrap();
    let (ok, stderr) = fit_example(&exe, elsewhere.path(), &out);
    assert!(ok, "{stderr}");
    assert!(std::fs::metadata(&out).unwrap().len() > 10_000);
}

#[test]
fn the_example_search_order_is_share_then_beside_the_exe_then_the_crate() {
    let dirs =
        caricature3d::io::example::example_dirs(Some(Path::new("/opt/c3d/bin/caricature3d")));
    assert_eq!(
        dirs,
        [
            PathBuf::from("/opt/c3d/bin/../share/caricature3d/example"),
            PathBuf::from("/opt/c3d/bin/assets/example"),
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/example"),
        ]
    );
}
