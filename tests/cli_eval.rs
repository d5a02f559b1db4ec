//! `caricature3d eval` on three dev caricatures: tables written, numbers
//! finite, ours below every baseline without ARAP.
mod common;

use std::process::Command;

#[test]
fn eval_writes_a_table_where_ours_beats_the_baselines() {
    common::space();
    let out = tempfile::tempdir().unwrap();
    let mut eval = Command::new(env!("CARGO_BIN_EXE_caricature3d"));
    eval.args(["eval", "--limit", "3", "--dir"])
        .arg(common::shared_dir().join("caricature-data/dev"))
        .arg("--out")
        .arg(out.path())
        .arg("--cache-dir")
        .arg(common::test_cache_dir());
    // A build without the renderer (`--no-default-features`) makes the
    // tables only.
    #[cfg(not(feature = "render"))]
    eval.arg("--no-pictures");
    let res = eval.output().unwrap();
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let csv = std::fs::read_to_string(out.path().join("table.csv")).unwrap();
    assert!(out.path().join("table.md").is_file());
    let rows: Vec<Vec<String>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 3 * 7, "{csv}");
    for r in &rows {
        for col in [2, 5, 6] {
            let v: f64 = r[col].parse().unwrap();
            assert!(v.is_finite() && v >= 0.0, "{r:?}");
        }
        let _: usize = r[3].parse().unwrap();
        let _: usize = r[4].parse().unwrap();
    }
    // The sheets: 9 tiles (image, then 4 methods x front and side), and the
    // mesh tiles are not blank in the face area.
    #[cfg(feature = "render")]
    for image in ["1", "3", "6"] {
        let sheet = image::open(out.path().join(format!("sheet_{image}.png")))
            .unwrap()
            .to_rgb8();
        assert_eq!((sheet.width(), sheet.height()), (9 * 256, 256));
        for tile in 1..9u32 {
            let mut values = std::collections::HashSet::new();
            for y in 96..160 {
                for x in 96..160 {
                    values.insert(sheet.get_pixel(tile * 256 + x, y).0);
                }
            }
            assert!(
                values.len() > 20,
                "sheet {image} tile {tile}: {} colours in the face area",
                values.len()
            );
        }
    }
    #[cfg(feature = "charts")]
    {
        let chart = image::open(out.path().join("error_per_method.png"))
            .unwrap()
            .to_rgb8();
        let colours: std::collections::HashSet<[u8; 3]> = chart.pixels().map(|p| p.0).collect();
        assert!(colours.len() > 10, "the bar chart is blank");
    }
    #[cfg(feature = "render")]
    {
        let gallery = image::open(out.path().join("gallery.png")).unwrap();
        assert_eq!(gallery.width(), 6 * 256);
    }
    for image in ["1", "3", "6"] {
        let rms = |m: &str| -> f64 {
            rows.iter()
                .find(|r| r[0] == image && r[1] == m)
                .unwrap_or_else(|| panic!("{image} {m}"))[2]
                .parse()
                .unwrap()
        };
        for baseline in ["3DMM", "3DMM(-)", "FWH"] {
            assert!(
                rms("Ours") < rms(baseline),
                "{image}: ours {} vs {baseline} {}",
                rms("Ours"),
                rms(baseline)
            );
        }
    }
}

/// A build without the renderer says so in one line when asked for the
/// pictures, and writes nothing.
#[cfg(not(feature = "render"))]
#[test]
fn eval_without_the_renderer_asks_for_no_pictures() {
    let out = tempfile::tempdir().unwrap();
    let target = out.path().join("eval");
    let res = Command::new(env!("CARGO_BIN_EXE_caricature3d"))
        .args(["eval", "--limit", "1", "--dir"])
        .arg(common::shared_dir().join("caricature-data/dev"))
        .arg("--out")
        .arg(&target)
        .output()
        .unwrap();
    assert!(!res.status.success());
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(
        stderr.contains("--no-pictures") && stderr.trim().lines().count() == 1,
        "{stderr}"
    );
    assert!(!target.exists(), "nothing is written");
}
