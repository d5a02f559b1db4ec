//! Process start: the whole `caricature3d fit --example
//! --out x.obj --head-only` process, wall time, the space already cached
//! (the first run, before timing, builds or loads it): loading the cache,
//! fitting, baking the texture and writing the OBJ, MTL and PNG. Target
//! 0.3 s on a 2-core machine; docs/benchmarks.md has the figures.

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};

fn fit_example(cache: &std::path::Path, out: &std::path::Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_caricature3d"))
        .arg("--cache-dir")
        .arg(cache)
        .args(["fit", "--example", "--head-only", "--out"])
        .arg(out)
        .stderr(std::process::Stdio::null())
        .status()
        .expect("run caricature3d");
    assert!(status.success(), "fit --example failed: {status}");
}

fn benches(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let cache = root.join("target/test-cache");
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("x.obj");
    fit_example(&cache, &out);
    let mut group = c.benchmark_group("process_start");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(15));
    group.bench_function("fit_example_head_only_obj", |b| {
        b.iter(|| fit_example(&cache, &out))
    });
    group.finish();
}

criterion_group! {
    name = process;
    // No plots: criterion's plotters backend panics where no font is installed.
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(process);
