//! `caricature3d batch` over a folder: a mesh and report per image, a
//! summary of errors and times, and a non-zero exit when any image failed.
mod common;

use std::process::Command;

#[test]
fn batch_fits_a_folder_and_summarises() {
    common::space();
    let input = tempfile::tempdir().unwrap();
    let output = tempfile::tempdir().unwrap();
    let dev = common::shared_dir().join("caricature-data/dev");
    for id in ["3", "30"] {
        std::fs::copy(
            dev.join(format!("{id}.jpg")),
            input.path().join(format!("{id}.jpg")),
        )
        .unwrap();
        std::fs::copy(
            dev.join(format!("{id}.txt")),
            input.path().join(format!("{id}.txt")),
        )
        .unwrap();
    }
    // An image without landmarks.
    std::fs::copy(dev.join("6.jpg"), input.path().join("lonely.jpg")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_caricature3d"))
        .args(["batch", "--dir"])
        .arg(input.path())
        .arg("--out")
        .arg(output.path())
        .arg("--cache-dir")
        .arg(common::test_cache_dir())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "one image has no landmarks: {stderr}"
    );
    for f in [
        "3.glb",
        "3.report.json",
        "30.glb",
        "30.report.json",
        "summary.csv",
        "summary.md",
    ] {
        assert!(output.path().join(f).is_file(), "{f} missing ({stderr})");
    }
    assert!(!output.path().join("lonely.glb").exists());
    let csv = std::fs::read_to_string(output.path().join("summary.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(
        rows[1].starts_with("3,ok,") && rows[2].starts_with("30,ok,"),
        "{csv}"
    );
    assert!(
        rows[3].starts_with("lonely,failed,") && rows[3].contains("no landmark file"),
        "{csv}"
    );
    let md = std::fs::read_to_string(output.path().join("summary.md")).unwrap();
    assert!(md.contains("| 3 | ok |") && md.contains("| lonely | failed |"));
}
