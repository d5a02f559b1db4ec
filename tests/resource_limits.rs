//! Resource limits: landmark and session files over
//! 16 MiB are refused before they are read whole, error messages stay short
//! whatever the file holds, and `batch` on a folder of thousands of bad
//! files and unreadable entries reports each failure and keeps going.
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

#[cfg(feature = "editor")]
use caricature3d::app::session::{MAX_SESSION_FILE_BYTES, Session, SessionError};
use caricature3d::io::landmarks::{LandmarkError, LandmarkFormat, MAX_LANDMARK_FILE_BYTES};
use caricature3d::landmarks::Landmarks;

/// A sparse file of `size` bytes (nothing written: reading it whole would
/// still cost its size in memory).
fn sparse_file(path: &Path, size: u64) {
    std::fs::File::create(path).unwrap().set_len(size).unwrap();
}

#[test]
fn landmark_and_session_files_over_16_mib_are_refused_unread() {
    assert_eq!(MAX_LANDMARK_FILE_BYTES, 16 << 20);
    let dir = tempfile::tempdir().unwrap();
    for ext in ["txt", "pts", "json"] {
        let path = dir.path().join(format!("huge.{ext}"));
        sparse_file(&path, MAX_LANDMARK_FILE_BYTES + 1);
        let err = Landmarks::read(&path).unwrap_err();
        assert!(
            matches!(err, LandmarkError::TooLarge { size, .. } if size == MAX_LANDMARK_FILE_BYTES + 1),
            "{err}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("too large for a landmark file") && msg.contains("huge."),
            "{msg}"
        );
    }
    // Sessions are the editor's files.
    #[cfg(feature = "editor")]
    {
        assert_eq!(MAX_SESSION_FILE_BYTES, 16 << 20);
        let path = dir.path().join("huge.session.json");
        sparse_file(&path, 1 << 30);
        let err = Session::read(&path).unwrap_err();
        assert!(matches!(err, SessionError::TooLarge { .. }), "{err}");
        assert!(
            err.to_string().contains("too large for a session file"),
            "{err}"
        );
        // At the limit a file is read (and then refused for what it holds).
        let path = dir.path().join("limit.txt");
        sparse_file(&path, MAX_LANDMARK_FILE_BYTES);
        let err = Landmarks::read(&path).unwrap_err();
        assert!(matches!(err, LandmarkError::Parse { .. }), "{err}");
        // Not a regular file: refused, not waited on.
        let err = Landmarks::read(dir.path()).unwrap_err();
        assert!(
            matches!(err, LandmarkError::UnsupportedFormat { .. }),
            "{err}"
        );
        let folder = dir.path().join("folder.txt");
        std::fs::create_dir(&folder).unwrap();
        let err = Landmarks::read(&folder).unwrap_err();
        assert!(err.to_string().contains("not a regular file"), "{err}");
    }
}

#[test]
fn errors_quote_at_most_a_little_of_a_bad_line() {
    let line = "x".repeat(1 << 20);
    for format in [LandmarkFormat::Plain, LandmarkFormat::Pts] {
        let err = Landmarks::parse_bytes(line.as_bytes(), format, Path::new("long.txt"))
            .unwrap_err()
            .to_string();
        assert!(err.len() < 200, "{} bytes: {}", err.len(), &err[..200]);
    }
    let err = Landmarks::parse_bytes(&[0xff, 0xfe], LandmarkFormat::Plain, Path::new("bin.txt"))
        .unwrap_err();
    assert!(matches!(err, LandmarkError::NotText { .. }), "{err}");
}

fn example() -> (PathBuf, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/example");
    (dir.join("caricature.png"), dir.join("caricature.txt"))
}

#[test]
fn batch_reports_every_failure_of_thousands_and_still_fits_the_good_image() {
    common::space();
    let input = tempfile::tempdir().unwrap();
    let output = tempfile::tempdir().unwrap();
    let (image, landmarks) = example();
    let dir = input.path();
    std::fs::copy(&image, dir.join("good.png")).unwrap();
    std::fs::copy(&landmarks, dir.join("good.txt")).unwrap();
    let bad_count = 2000;
    for i in 0..bad_count {
        let stem = format!("bad{i:04}");
        match i % 4 {
            // An image without landmarks.
            0 => std::fs::write(dir.join(format!("{stem}.png")), b"not a png").unwrap(),
            // A broken image with good landmarks.
            1 => {
                std::fs::write(dir.join(format!("{stem}.jpg")), b"\xff\xd8\xff garbage").unwrap();
                std::fs::copy(&landmarks, dir.join(format!("{stem}.txt"))).unwrap();
            }
            // Broken landmarks (read before the image).
            2 => {
                std::fs::write(dir.join(format!("{stem}.png")), b"\x89PNG\r\n\x1a\n").unwrap();
                std::fs::write(dir.join(format!("{stem}.pts")), "version: 1\n{\n1 2 3\n}\n")
                    .unwrap();
            }
            // An empty image and landmarks over the size limit.
            _ => {
                std::fs::write(dir.join(format!("{stem}.gif")), b"").unwrap();
                sparse_file(
                    &dir.join(format!("{stem}.json")),
                    MAX_LANDMARK_FILE_BYTES + 1,
                );
            }
        }
    }
    // Unreadable entries: a dangling link, a folder and a FIFO named as
    // images (opening the FIFO would wait forever).
    std::os::unix::fs::symlink("/nonexistent/caricature.png", dir.join("dangling.png")).unwrap();
    std::fs::create_dir(dir.join("folder.png")).unwrap();
    let fifo = Command::new("mkfifo")
        .arg(dir.join("pipe.png"))
        .status()
        .unwrap();
    assert!(fifo.success());
    for stem in ["dangling", "folder", "pipe"] {
        std::fs::copy(&landmarks, dir.join(format!("{stem}.txt"))).unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_caricature3d"))
        .args(["batch", "--no-expressions", "--dir"])
        .arg(dir)
        .arg("--out")
        .arg(output.path())
        .arg("--cache-dir")
        .arg(common::test_cache_dir())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "failures give a non-zero exit");
    let failed = bad_count + 3;
    assert!(
        stderr.contains(&format!("{failed} of {} images failed", failed + 1)),
        "{}",
        &stderr[stderr.len().saturating_sub(600)..]
    );
    assert_eq!(
        stderr.lines().filter(|l| l.contains(": failed: ")).count(),
        failed,
        "one line per failure as it happens"
    );
    let csv = std::fs::read_to_string(output.path().join("summary.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), failed + 1);
    let good: Vec<&&str> = rows.iter().filter(|r| r.contains(",ok,")).collect();
    assert_eq!(good.len(), 1, "only the good image fits");
    assert!(good[0].starts_with("good,ok,"), "{}", good[0]);
    assert!(output.path().join("good.glb").is_file());
    for (stem, why) in [
        ("bad0000", "no landmark file"),
        ("bad0001", "JPEG"),
        ("bad0002", "expected 'x y'"),
        ("bad0003", "too large for a landmark file"),
        ("dangling", "cannot read"),
        ("folder", "not a regular file"),
        ("pipe", "not a regular file"),
    ] {
        let row = rows
            .iter()
            .find(|r| r.starts_with(&format!("{stem},")))
            .unwrap_or_else(|| panic!("{stem} missing"));
        assert!(row.contains(",failed,") && row.contains(why), "{row}");
        assert!(row.len() < 400, "{row}");
    }
    // Nothing written for the failures.
    let written = std::fs::read_dir(output.path()).unwrap().count();
    assert_eq!(
        written, 4,
        "good.glb, good.report.json, summary.csv, summary.md"
    );
}

/// A zip entry of the face model that inflates beyond
/// `MAX_ZIP_ENTRY_BYTES` is refused before it is read (it used to be read
/// whole into memory, after reserving its declared size).
#[test]
fn a_face_model_zip_entry_over_the_limit_is_refused_unread() {
    use caricature3d::face_model::{FaceModel, FaceModelError, MAX_ZIP_ENTRY_BYTES};
    use std::io::Write;
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(true);
    zip.start_file(
        "ICT-FaceKit-master/FaceXModel/generic_neutral_mesh.obj",
        options,
    )
    .unwrap();
    let chunk = vec![b' '; 1 << 20];
    for _ in 0..(MAX_ZIP_ENTRY_BYTES >> 20) + 1 {
        zip.write_all(&chunk).unwrap();
    }
    let bytes = zip.finish().unwrap().into_inner();
    assert!(bytes.len() < 4 << 20, "{} bytes", bytes.len());
    let err = FaceModel::from_zip_bytes(bytes, Path::new("bomb.zip"))
        .err()
        .expect("refused");
    assert!(matches!(err, FaceModelError::Corrupt { .. }), "{err}");
    assert!(
        err.to_string().contains(&format!(
            "a zip entry of at most {MAX_ZIP_ENTRY_BYTES} bytes"
        )),
        "{err}"
    );
}
