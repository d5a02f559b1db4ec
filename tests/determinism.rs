//! Speed must not cost determinism: the same input fitted twice in one
//! process, in two processes, and by `batch`'s parallel pool gives
//! byte-identical files. The only fields allowed to differ are the measured
//! times: in a report every key named `timing_ms` or ending in `_ms` (the
//! per-iteration `camera_ms`, `p_step_ms`, `w_step_ms`, `time_ms`), in a
//! batch summary the `time_ms` / `time (ms)` column; they are removed before
//! comparing.
mod common;

use std::path::Path;
use std::process::Command;

use caricature3d::expressions::{ExpressionNames, Transfer, expression_basis};
use caricature3d::fitting::{FitPrecomputation, FitSettings};
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::{
    ExpressionOptions, fit_for_export, fit_report, write_result_with_expressions,
};

/// A report's JSON without its measured times.
fn report_without_times(bytes: &[u8]) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                map.retain(|k, _| k != "timing_ms" && !k.ends_with("_ms"));
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value = serde_json::from_slice(bytes).expect("a JSON report");
    strip(&mut v);
    v
}

/// A summary (CSV or Markdown table) without its time column.
fn summary_without_times(text: &str, separator: char) -> Vec<Vec<String>> {
    let rows: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(separator).map(str::to_string).collect())
        .collect();
    let time = rows[0]
        .iter()
        .position(|h| h.trim() == "time_ms" || h.trim() == "time (ms)")
        .expect("a time column");
    rows.into_iter()
        .map(|mut r| {
            if r.len() > time {
                r.remove(time);
            }
            r
        })
        .collect()
}

fn assert_same_file(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(
        x == y,
        "{} and {} differ ({} and {} bytes)",
        a.display(),
        b.display(),
        x.len(),
        y.len()
    );
}

fn assert_same_report(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert_eq!(
        report_without_times(&x),
        report_without_times(&y),
        "{} and {} differ beyond their times",
        a.display(),
        b.display()
    );
}

#[test]
fn the_same_fit_twice_in_one_process_writes_the_same_bytes() {
    let space = common::space();
    let model = common::face_model();
    let pre = FitPrecomputation::new(space);
    let parts = PartsModel::new(model).unwrap();
    let basis = expression_basis(space, model, false).unwrap();
    let (image_path, landmarks_path) = common::dev_caricature(3);
    let image = caricature3d::io::image_file::load_image(&image_path).unwrap();
    let landmarks = Landmarks::read(&landmarks_path).unwrap();
    let settings = FitSettings::default();
    let dir = tempfile::tempdir().unwrap();
    for run in ["first", "second"] {
        let result = fit_for_export(
            space,
            &pre,
            &landmarks,
            [image.width(), image.height()],
            &settings,
            &|| false,
        )
        .unwrap();
        let options = ExpressionOptions {
            basis: &basis,
            transfer: Transfer::Composed,
            names: ExpressionNames::Arkit,
            animation: None,
        };
        write_result_with_expressions(
            &dir.path().join(format!("{run}.glb")),
            space,
            Some(&parts),
            &result,
            &image,
            1.0,
            Some(options),
        )
        .unwrap();
        let report = fit_report(space, &result, &landmarks.points, &settings);
        std::fs::write(
            dir.path().join(format!("{run}.json")),
            serde_json::to_vec_pretty(&report).unwrap(),
        )
        .unwrap();
    }
    assert_same_file(
        &dir.path().join("first.glb"),
        &dir.path().join("second.glb"),
    );
    assert_same_report(
        &dir.path().join("first.json"),
        &dir.path().join("second.json"),
    );
}

/// The space correction's Gram table kept beside the cache (built on first
/// use, read after) gives a fit exactly what it computes without one; a
/// table damaged on disk (a flipped byte, a truncated file) is not trusted
/// but rebuilt; keeping a table removes those of older versions.
#[test]
fn the_kept_gram_table_changes_no_bit_and_a_damaged_one_is_rebuilt() {
    use caricature3d::fitting::gram_table::GramTable;
    let space = common::space();
    let (image_path, landmarks_path) = common::dev_caricature(1);
    let (w, h) = image::image_dimensions(&image_path).unwrap();
    let landmarks = Landmarks::read(&landmarks_path).unwrap();
    let fit = |pre: &FitPrecomputation| {
        let settings = FitSettings::default();
        caricature3d::fitting::fit(space, pre, &landmarks, [w, h], &settings, None, &|| false)
            .unwrap()
            .positions
    };
    let without = fit(&FitPrecomputation::new(space));
    let dir = tempfile::tempdir().unwrap();
    // A table of an older version goes when a new one is kept; another
    // space's table of this version stays.
    let table_of = |version: u64, fingerprint: u64| {
        let mut bytes = b"C3DGRAMT".to_vec();
        bytes.extend_from_slice(&version.to_le_bytes());
        bytes.extend_from_slice(&fingerprint.to_le_bytes());
        bytes.extend_from_slice(&[0u8; 16]);
        bytes
    };
    let old = dir.path().join("gram-0000000000000001.bin");
    let other = dir.path().join("gram-0000000000000002.bin");
    let version = u64::from(caricature3d::fitting::gram_table::TABLE_VERSION);
    std::fs::write(&old, table_of(version - 1, 1)).unwrap();
    std::fs::write(&other, table_of(version, 2)).unwrap();
    let built = FitPrecomputation::cached(space, dir.path());
    assert!(!old.exists() && other.exists());
    assert_eq!(fit(&built), without, "the table as built");
    let key = caricature3d::fitting::gram_table::fingerprint(space, &built.silhouette);
    let path = GramTable::path(dir.path(), key);
    assert!(GramTable::load(&path, key, space, &built.silhouette).is_some());
    assert_eq!(
        fit(&FitPrecomputation::cached(space, dir.path())),
        without,
        "the table read"
    );
    let good = std::fs::read(&path).unwrap();
    let mut flipped = good.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x40;
    for damaged in [
        flipped,
        good[..good.len() - 8].to_vec(),
        b"C3DGRAMT".to_vec(),
    ] {
        std::fs::write(&path, &damaged).unwrap();
        assert!(GramTable::load(&path, key, space, &built.silhouette).is_none());
        assert_eq!(fit(&FitPrecomputation::cached(space, dir.path())), without);
        assert_eq!(
            std::fs::read(&path).unwrap(),
            good,
            "rebuilt and kept again"
        );
    }
}

fn caricature3d() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_caricature3d"));
    c.arg("--cache-dir").arg(common::test_cache_dir());
    c
}

fn run_ok(mut command: Command) {
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{command:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_example_fitted_in_two_processes_writes_the_same_bytes() {
    common::space();
    let dirs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    for dir in &dirs {
        let mut c = caricature3d();
        c.args(["fit", "--example", "--out"])
            .arg(dir.path().join("head.glb"))
            .arg("--report")
            .arg(dir.path().join("report.json"));
        run_ok(c);
    }
    let (a, b) = (dirs[0].path(), dirs[1].path());
    assert_same_file(&a.join("head.glb"), &b.join("head.glb"));
    assert_same_report(&a.join("report.json"), &b.join("report.json"));
}

#[test]
fn a_parallel_batch_writes_what_fitting_each_image_alone_writes() {
    common::space();
    let input = tempfile::tempdir().unwrap();
    let dev = common::shared_dir().join("caricature-data/dev");
    let ids = ["3", "6", "10", "30"];
    for id in ids {
        for ext in ["jpg", "txt"] {
            std::fs::copy(
                dev.join(format!("{id}.{ext}")),
                input.path().join(format!("{id}.{ext}")),
            )
            .unwrap();
        }
    }
    let [parallel, sequential, alone] = std::array::from_fn(|_| tempfile::tempdir().unwrap());
    for (out, jobs) in [(&parallel, "2"), (&sequential, "1")] {
        let mut c = caricature3d();
        c.args(["batch", "--jobs", jobs, "--dir"])
            .arg(input.path())
            .arg("--out")
            .arg(out.path());
        run_ok(c);
    }
    for id in ids {
        let mut c = caricature3d();
        c.args(["fit", "--image"])
            .arg(input.path().join(format!("{id}.jpg")))
            .arg("--landmarks")
            .arg(input.path().join(format!("{id}.txt")))
            .arg("--out")
            .arg(alone.path().join(format!("{id}.glb")))
            .arg("--report")
            .arg(alone.path().join(format!("{id}.report.json")));
        run_ok(c);
    }
    for id in ids {
        let mesh = format!("{id}.glb");
        let report = format!("{id}.report.json");
        for other in [&sequential, &alone] {
            assert_same_file(&parallel.path().join(&mesh), &other.path().join(&mesh));
            assert_same_report(&parallel.path().join(&report), &other.path().join(&report));
        }
    }
    for (name, separator) in [("summary.csv", ','), ("summary.md", '|')] {
        let read = |d: &tempfile::TempDir| std::fs::read_to_string(d.path().join(name)).unwrap();
        let (p, s) = (read(&parallel), read(&sequential));
        assert_eq!(
            summary_without_times(&p, separator),
            summary_without_times(&s, separator),
            "{name}: the parallel and the sequential batch differ beyond the times"
        );
        let order: Vec<String> = summary_without_times(&p, separator)
            .iter()
            .skip(if separator == '|' { 2 } else { 1 })
            .map(|r| r[if separator == '|' { 1 } else { 0 }].trim().to_string())
            .collect();
        assert_eq!(order, ids, "{name}: rows in the folder's order");
    }
}
