//! Replays every committed fuzz input (the minimised corpora in
//! `fuzz/corpus/<target>/` and the findings kept in
//! `fuzz/regressions/<target>/`) through the same drivers the libFuzzer
//! targets run (`fuzz/src/lib.rs`), on stable: a parser that panics, or
//! breaks a property the drivers assert, on any of them fails here.

use std::path::{Path, PathBuf};

#[path = "../fuzz/src/lib.rs"]
#[allow(dead_code)]
mod drivers;

fn fuzz_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(entries) => entries
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    files
}

#[test]
fn every_fuzz_target_has_a_driver_and_a_corpus() {
    let mut binaries: Vec<String> = files_in(&fuzz_dir().join("fuzz_targets"))
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().to_string())
        .collect();
    binaries.sort();
    let mut names: Vec<String> = drivers::TARGETS
        .iter()
        .map(|(n, _)| n.to_string())
        .collect();
    names.sort();
    assert_eq!(binaries, names, "fuzz_targets/*.rs and TARGETS differ");
    for name in names {
        let corpus = files_in(&fuzz_dir().join("corpus").join(&name));
        assert!(!corpus.is_empty(), "fuzz/corpus/{name}/ is empty");
    }
}

#[test]
fn every_corpus_and_regression_file_replays() {
    let mut replayed = 0;
    for (name, driver) in drivers::TARGETS {
        for sub in ["corpus", "regressions"] {
            for file in files_in(&fuzz_dir().join(sub).join(name)) {
                let bytes = std::fs::read(&file).unwrap();
                let outcome = std::panic::catch_unwind(|| driver(&bytes));
                assert!(outcome.is_ok(), "{name}: {} panics", file.display());
                replayed += 1;
            }
        }
    }
    assert!(replayed >= drivers::TARGETS.len(), "{replayed} files");
}
