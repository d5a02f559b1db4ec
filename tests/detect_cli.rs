//! `caricature3d detect`: automatic landmarks in every format, several faces
//! (--face N), no face (one-line message suggesting --eyes), the --eyes and
//! --box fallbacks, with and without dlib's model.

mod detect_support;

use std::path::Path;
use std::process::{Command, Output};

use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::landmarks::template::eye_centres;
use image::RgbaImage;

fn detect(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_caricature3d"))
        .arg("detect")
        .args(args)
        .current_dir(cwd)
        .env("CARICATURE3D_CACHE_DIR", cwd.join("cache"))
        .output()
        .expect("runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn astronaut_path() -> std::path::PathBuf {
    detect_support::fixture_dir().join("astronaut_face.png")
}

/// dlib's points on the astronaut (recorded from dlib-bin, its own detector box).
fn dlib_astronaut_points() -> Vec<[f64; 2]> {
    let text =
        std::fs::read_to_string(detect_support::fixture_dir().join("dlib_reference.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["images"][0]["cases"][0]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| [q[0].as_f64().unwrap(), q[1].as_f64().unwrap()])
        .collect()
}

#[test]
fn writes_automatic_landmarks_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dlib_astronaut_points();
    let img = astronaut_path();
    for name in ["a.txt", "a.pts", "a.json"] {
        let out = dir.path().join(name);
        let o = detect(
            &[
                "--image",
                img.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let lm = Landmarks::read(&out).unwrap();
        lm.validate(200, 200).unwrap();
        let e = detect_support::normalised_error(&lm.points, &reference);
        assert!(e < 0.05, "{name}: {e:.4} from dlib's own detection");
    }
}

#[test]
fn several_faces_are_listed_and_chosen_with_face() {
    let dir = tempfile::tempdir().unwrap();
    let face = load_image(&astronaut_path()).unwrap();
    let small = image::imageops::resize(&face, 140, 140, image::imageops::FilterType::Triangle);
    let mut canvas = RgbaImage::from_pixel(380, 220, image::Rgba([90, 90, 90, 255]));
    image::imageops::overlay(&mut canvas, &face, 0, 10);
    image::imageops::overlay(&mut canvas, &small, 220, 40);
    let img = dir.path().join("two.png");
    canvas.save(&img).unwrap();
    let out1 = dir.path().join("one.txt");
    let o = detect(
        &[
            "--image",
            img.to_str().unwrap(),
            "--out",
            out1.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("found 2 faces"), "{}", stderr(&o));
    assert!(stderr(&o).contains("--face N"), "{}", stderr(&o));
    let out2 = dir.path().join("two.txt");
    let o = detect(
        &[
            "--image",
            img.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
            "--face",
            "2",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (
        Landmarks::read(&out1).unwrap(),
        Landmarks::read(&out2).unwrap(),
    );
    let (ra, _) = eye_centres(&a.points);
    let (rb, _) = eye_centres(&b.points);
    assert!(
        ra[0] < 200.0 && rb[0] > 220.0,
        "largest first: {ra:?}, then {rb:?}"
    );
    let o = detect(
        &[
            "--image",
            img.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
            "--face",
            "3",
        ],
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("out of range"), "{}", stderr(&o));
}

#[test]
fn no_face_says_so_in_one_line_and_eyes_fallback_works() {
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("blank.png");
    RgbaImage::from_pixel(240, 200, image::Rgba([200, 190, 180, 255]))
        .save(&img)
        .unwrap();
    let out = dir.path().join("b.json");
    let o = detect(
        &[
            "--image",
            img.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(!o.status.success());
    let msg = stderr(&o);
    assert_eq!(msg.trim_end().lines().count(), 1, "{msg}");
    assert!(
        msg.contains("no face found") && msg.contains("--eyes X1,Y1,X2,Y2"),
        "{msg}"
    );
    assert!(!out.exists());
    // The fallback, unrefined: the eye centres are where they were given (either order).
    let o = detect(
        &[
            "--image",
            img.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--eyes",
            "150,90,90,95",
            "--no-refine",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let lm = Landmarks::read(&out).unwrap();
    let (r, l) = eye_centres(&lm.points);
    assert!(
        (r[0] - 90.0).abs() < 1e-6 && (r[1] - 95.0).abs() < 1e-6,
        "{r:?}"
    );
    assert!(
        (l[0] - 150.0).abs() < 1e-6 && (l[1] - 90.0).abs() < 1e-6,
        "{l:?}"
    );
    // Refined and from a box: 68 usable points.
    for extra in [["--eyes", "90,95,150,90"], ["--box", "60,50,180,190"]] {
        let o = detect(
            &[
                "--image",
                img.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                extra[0],
                extra[1],
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        Landmarks::read(&out).unwrap().validate(240, 200).unwrap();
    }
}

#[test]
fn missing_model_fails_clearly_and_the_fallback_uses_the_face_model_template() {
    let dir = tempfile::tempdir().unwrap();
    let img = astronaut_path();
    let out = dir.path().join("m.pts");
    let missing = dir.path().join("nowhere.dat");
    let o = detect(
        &[
            "--image",
            img.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--model",
            missing.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(!o.status.success());
    let msg = stderr(&o);
    assert_eq!(msg.trim_end().lines().count(), 1, "{msg}");
    assert!(
        msg.contains("nowhere.dat") && msg.contains("libdlib-data") && msg.contains("--eyes"),
        "{msg}"
    );
    // With the eye centres it still places 68 points (the face model's template).
    let o = detect(
        &[
            "--image",
            img.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--model",
            missing.to_str().unwrap(),
            "--eyes",
            "80,100,120,100",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("without refinement"), "{}", stderr(&o));
    let lm = Landmarks::read(&out).unwrap();
    lm.validate(200, 200).unwrap();
    let (r, l) = eye_centres(&lm.points);
    assert!(
        (r[0] - 80.0).abs() < 1e-6 && (l[0] - 120.0).abs() < 1e-6 && (r[1] - 100.0).abs() < 1e-6
    );
    assert!(
        lm.points[8][1] > 130.0,
        "the chin is below the eyes: {:?}",
        lm.points[8]
    );
}
