//! `caricature3d fit` on good and bad input: exit status, one clear line on
//! stderr, no output file unless it succeeded, byte-identical repeats, and
//! the .glb through the Khronos glTF Validator.
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn example() -> (PathBuf, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/example");
    (dir.join("caricature.png"), dir.join("caricature.txt"))
}

fn run(args: &[&str]) -> (bool, String) {
    // Build or load the cached space first, in-process, so the binary finds it.
    common::space();
    let out = Command::new(env!("CARGO_BIN_EXE_caricature3d"))
        .args(args)
        .arg("--cache-dir")
        .arg(common::test_cache_dir())
        .output()
        .expect("run the binary");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// A bad input: non-zero exit, exactly one line on stderr naming `expect`,
/// no panic, and no output file (nor its siblings or temporaries).
fn assert_refused(image: &Path, landmarks: &Path, out: &Path, expect: &str) {
    let (ok, stderr) = run(&[
        "fit",
        "--image",
        image.to_str().unwrap(),
        "--landmarks",
        landmarks.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok, "succeeded on bad input ({expect})");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line, got {stderr:?}");
    assert!(lines[0].starts_with("caricature3d: error: "), "{stderr}");
    assert!(
        lines[0].to_lowercase().contains(&expect.to_lowercase()),
        "expected {expect:?} in {stderr:?}"
    );
    assert!(!stderr.contains("panicked"));
    if let Some(dir) = out.parent()
        && dir.is_dir()
    {
        let left: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name())
            .collect();
        let stem = out.file_stem().unwrap().to_string_lossy().to_string();
        assert!(
            !left.iter().any(|n| n.to_string_lossy().contains(&stem)),
            "output left behind: {left:?}"
        );
    }
}

fn write_landmarks(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn bad_inputs_fail_with_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (image, landmarks) = example();
    let out = d.join("out.glb");
    let good: Vec<String> = std::fs::read_to_string(&landmarks)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();

    assert_refused(&d.join("missing.png"), &landmarks, &out, "missing.png");

    let corrupt = d.join("corrupt.jpg");
    std::fs::write(&corrupt, b"\xff\xd8\xff\xe0 this is not really a JPEG").unwrap();
    assert_refused(&corrupt, &landmarks, &out, "corrupt.jpg");

    let img = image::open(&image).unwrap();
    let mut jpeg = Vec::new();
    img.to_rgb8()
        .write_to(
            &mut std::io::Cursor::new(&mut jpeg),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
    let truncated = d.join("truncated.jpg");
    std::fs::write(&truncated, &jpeg[..jpeg.len() / 3]).unwrap();
    assert_refused(&truncated, &landmarks, &out, "truncated.jpg");

    // A PNG whose header claims 100000 x 100000 pixels (a decompression bomb).
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&100_000u32.to_be_bytes());
    ihdr.extend_from_slice(&100_000u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    let bomb = d.join("bomb.png");
    std::fs::write(&bomb, &png).unwrap();
    assert_refused(&bomb, &landmarks, &out, "too large");

    let short = write_landmarks(d, "short.txt", &good[..67].join("\n"));
    assert_refused(&image, &short, &out, "expected 68 landmarks, found 67");

    let mut nan = good.clone();
    nan[30] = "NaN 12".into();
    let nan = write_landmarks(d, "nan.txt", &nan.join("\n"));
    assert_refused(&image, &nan, &out, "not a finite number");

    let same = write_landmarks(d, "same.txt", &vec!["100 100"; 68].join("\n"));
    assert_refused(&image, &same, &out, "coincide");

    let mut far = good.clone();
    far[5] = "90000 40".into();
    let far = write_landmarks(d, "far.txt", &far.join("\n"));
    assert_refused(&image, &far, &out, "far outside");

    let unwritable = d.join("no/such/folder/out.glb");
    assert_refused(&image, &landmarks, &unwritable, "does not exist");
}

#[test]
fn the_same_input_gives_byte_identical_output_and_a_report() {
    let dirs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    let (image, landmarks) = example();
    let mut outputs = Vec::new();
    for dir in &dirs {
        // The same file name: the name is written inside the glTF.
        let out = dir.path().join("face.glb");
        let report = dir.path().join("face.json");
        let (ok, stderr) = run(&[
            "fit",
            "--image",
            image.to_str().unwrap(),
            "--landmarks",
            landmarks.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ]);
        assert!(ok, "{stderr}");
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        // The projection matrix takes the landmark vertices of the written
        // mesh to the projected pixels.
        assert_eq!(r["landmark_vertices"].as_array().unwrap().len(), 68);
        assert!(r["rms_px"]["inner"].as_f64().unwrap() <= 0.05);
        assert!(r["camera"]["projection"].as_array().unwrap().len() == 2);
        assert!(r["timing_ms"]["total"].as_f64().unwrap() > 0.0);
        outputs.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(outputs[0], outputs[1], "two runs wrote different meshes");
}

#[test]
fn obj_and_gltf_outputs_come_with_their_files() {
    let dir = tempfile::tempdir().unwrap();
    let (image, landmarks) = example();
    for name in ["face.obj", "face.gltf"] {
        let out = dir.path().join(name);
        let (ok, stderr) = run(&[
            "fit",
            "--image",
            image.to_str().unwrap(),
            "--landmarks",
            landmarks.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{stderr}");
    }
    for f in ["face.obj", "face.mtl", "face.png", "face.gltf", "face.bin"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    let obj = std::fs::read_to_string(dir.path().join("face.obj")).unwrap();
    // The head first (its vertices are the first 11248 `v` lines, ICT
    // 0..11247), then each part with ICT's vertex count for its range.
    let mut objects: Vec<(String, usize)> = Vec::new();
    for line in obj.lines() {
        if let Some(name) = line.strip_prefix("o ") {
            objects.push((name.to_string(), 0));
        } else if line.starts_with("v ") {
            objects.last_mut().expect("a `v` line before any `o`").1 += 1;
        }
    }
    let expected = [
        ("head", 11248),
        ("eye_left", 23021 - 21451),
        ("eye_right", 24591 - 23021),
        ("eye_socket_left", 13678 - 13294),
        ("eye_socket_right", 14062 - 13678),
        ("mouth_socket", 13294 - 11248),
        ("gums_tongue", 17039 - 14062),
        ("teeth", 21451 - 17039),
    ];
    let found: Vec<(&str, usize)> = objects.iter().map(|(n, c)| (n.as_str(), *c)).collect();
    assert_eq!(found, expected);
    let total: usize = expected.iter().map(|e| e.1).sum();
    assert_eq!(obj.lines().filter(|l| l.starts_with("vn ")).count(), total);
    // Texture coordinates: the head's (58 more on its seam), the two
    // eyeballs' (339 more each, at the back pole) and the mouth parts'
    // (socket, gums and tongue, teeth).
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("vt ")).count(),
        11248 + 58 + 2 * (1570 + 339) + 2046 + 2977 + 4412
    );
    assert_eq!(obj.lines().filter(|l| l.starts_with("g ")).count(), 8);
    assert_eq!(obj.lines().filter(|l| l.starts_with("usemtl ")).count(), 8);
    assert!(obj.contains("mtllib face.mtl"));
    let mtl = std::fs::read_to_string(dir.path().join("face.mtl")).unwrap();
    for (name, _) in expected {
        assert!(
            mtl.contains(&format!("newmtl {name}\n")),
            "{name} has no material"
        );
    }
    for f in [
        "face_eye_left.png",
        "face_eye_right.png",
        "face_mouth_socket.png",
        "face_gums_tongue.png",
        "face_teeth.png",
    ] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
        assert!(mtl.contains(&format!("map_Kd {f}")));
    }
    let gltf: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("face.gltf")).unwrap()).unwrap();
    let nodes: Vec<&str> = gltf["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap())
        .collect();
    assert_eq!(nodes, expected.map(|e| e.0));
    assert_eq!(gltf["materials"].as_array().unwrap().len(), 8);
    for uri in gltf["images"].as_array().unwrap() {
        let uri = uri["uri"].as_str().unwrap();
        assert!(dir.path().join(uri).is_file(), "{uri} missing");
    }
    // The texture is the caricature's colours on the face, not one flat colour.
    let tex = image::open(dir.path().join("face.png")).unwrap().to_rgb8();
    let centre = tex.get_pixel(tex.width() / 2, tex.height() * 2 / 5).0;
    let corner = tex.get_pixel(5, tex.height() - 5).0;
    let distinct: std::collections::HashSet<[u8; 3]> = tex.pixels().map(|p| p.0).collect();
    assert!(
        distinct.len() > 500,
        "texture has {} colours",
        distinct.len()
    );
    assert_ne!(centre, corner);
}

/// `--head-only` writes today's single head mesh: ICT vertices 0..11247 and
/// nothing else, in one object.
#[test]
fn head_only_writes_the_head_alone() {
    let dir = tempfile::tempdir().unwrap();
    let (image, landmarks) = example();
    for name in ["head.obj", "head.glb"] {
        let out = dir.path().join(name);
        let (ok, stderr) = run(&[
            "fit",
            "--image",
            image.to_str().unwrap(),
            "--landmarks",
            landmarks.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--head-only",
        ]);
        assert!(ok, "{stderr}");
    }
    let obj = std::fs::read_to_string(dir.path().join("head.obj")).unwrap();
    assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 11248);
    // ICT's vertices, and texture vertices for the 58 on the seam's far side.
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("vt ")).count(),
        11248 + 58
    );
    assert_eq!(obj.lines().filter(|l| l.starts_with("f ")).count(), 22288);
    assert!(
        !obj.lines()
            .any(|l| l.starts_with("o ") || l.starts_with("g "))
    );
    assert!(!dir.path().join("head_eye_left.png").exists());
    let glb = std::fs::read(dir.path().join("head.glb")).unwrap();
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    assert_eq!(doc["nodes"].as_array().unwrap().len(), 1);
    assert_eq!(doc["meshes"].as_array().unwrap().len(), 1);
    // The head alone still carries the expressions.
    let mesh = &doc["meshes"][0];
    assert_eq!(mesh["extras"]["targetNames"].as_array().unwrap().len(), 51);
    assert_eq!(
        mesh["primitives"][0]["targets"].as_array().unwrap().len(),
        51
    );
}

fn glb_json(path: &Path) -> serde_json::Value {
    let glb = std::fs::read(path).unwrap();
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&glb[20..20 + json_len]).unwrap()
}

/// `--no-expressions` leaves the morph targets out; `--expression-names ict`
/// writes ICT's own 53 names.
#[test]
fn expression_flags_choose_the_targets() {
    let dir = tempfile::tempdir().unwrap();
    let (image, landmarks) = example();
    let fit = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "fit",
            "--image",
            image.to_str().unwrap(),
            "--landmarks",
            landmarks.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--head-only",
        ];
        args.extend_from_slice(extra);
        let (ok, stderr) = run(&args);
        assert!(ok, "{stderr}");
        glb_json(&out)
    };
    let none = fit("none.glb", &["--no-expressions"]);
    assert!(none["meshes"][0].get("extras").is_none());
    assert!(none["meshes"][0]["primitives"][0].get("targets").is_none());
    let ict = fit("ict.glb", &["--expression-names", "ict"]);
    let names = ict["meshes"][0]["extras"]["targetNames"]
        .as_array()
        .unwrap();
    assert_eq!(names.len(), 53);
    assert!(names.iter().any(|n| n == "eyeBlink_L"));
    assert!(names.iter().any(|n| n == "browInnerUp_R"));
}

/// The Khronos glTF Validator (npm package gltf-validator), installed on
/// first use under target/.
#[test]
fn the_glb_passes_the_khronos_gltf_validator() {
    let dir = tempfile::tempdir().unwrap();
    let (image, landmarks) = example();
    let out = dir.path().join("face.glb");
    let (ok, stderr) = run(&[
        "fit",
        "--image",
        image.to_str().unwrap(),
        "--landmarks",
        landmarks.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let tools = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/npm-tools");
    if !tools.join("node_modules/gltf-validator").is_dir() {
        std::fs::create_dir_all(&tools).unwrap();
        let status = Command::new("npm")
            .args(["install", "--no-audit", "--no-fund", "--prefix"])
            .arg(&tools)
            .arg("gltf-validator@2.0.0-dev.3.10")
            .status()
            .expect("npm is needed for the glTF validator test (see .ci/run)");
        assert!(status.success(), "npm install gltf-validator failed");
    }
    let script = r#"
        const fs = require('fs');
        const validator = require(process.argv[1] + '/node_modules/gltf-validator');
        validator.validateBytes(new Uint8Array(fs.readFileSync(process.argv[2])))
          .then(r => { console.log(JSON.stringify(r.issues)); })
          .catch(e => { console.error(e); process.exit(2); });
    "#;
    let res = Command::new("node")
        .arg("-e")
        .arg(script)
        .arg(&tools)
        .arg(&out)
        .output()
        .expect("node");
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let issues: serde_json::Value = serde_json::from_slice(&res.stdout).unwrap();
    assert_eq!(issues["numErrors"], 0, "validator errors: {issues}");
    assert_eq!(issues["numWarnings"], 0, "validator warnings: {issues}");
    // One named node, mesh and material per object, the head first.
    let glb = std::fs::read(&out).unwrap();
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let names = |key: &str| -> Vec<String> {
        doc[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n["name"].as_str().unwrap().to_string())
            .collect()
    };
    let expected = [
        "head",
        "eye_left",
        "eye_right",
        "eye_socket_left",
        "eye_socket_right",
        "mouth_socket",
        "gums_tongue",
        "teeth",
    ];
    assert_eq!(names("nodes"), expected);
    assert_eq!(names("meshes"), expected);
    assert_eq!(names("materials"), expected);
    assert_eq!(doc["scenes"][0]["nodes"].as_array().unwrap().len(), 8);
    // The head's positions come first: ICT's 11248, then the 58 copies on
    // its texture's seam.
    assert_eq!(
        doc["accessors"][0]["count"],
        11248 + 58,
        "the head's positions come first"
    );
    // The expressions: ARKit's names (no tongueOut), one target each, weights
    // 0; the parts that move carry the targets that move them.
    let head = &doc["meshes"][0];
    let target_names: Vec<&str> = head["extras"]["targetNames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(target_names.len(), 51);
    for n in [
        "eyeBlinkLeft",
        "eyeBlinkRight",
        "jawOpen",
        "mouthSmileLeft",
        "mouthSmileRight",
        "browInnerUp",
        "cheekPuff",
    ] {
        assert!(target_names.contains(&n), "{n} missing");
    }
    assert!(!target_names.contains(&"tongueOut"));
    assert!(
        !target_names
            .iter()
            .any(|n| n.ends_with("_L") || n.ends_with("_R"))
    );
    let prim = &head["primitives"][0];
    assert_eq!(prim["targets"].as_array().unwrap().len(), 51);
    assert_eq!(prim["extras"]["targetNames"], head["extras"]["targetNames"]);
    assert_eq!(head["weights"].as_array().unwrap().len(), 51);
    assert!(head["weights"].as_array().unwrap().iter().all(|w| w == 0.0));
    let teeth = doc["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "teeth")
        .unwrap();
    let teeth_names = teeth["extras"]["targetNames"].as_array().unwrap();
    assert!(teeth_names.iter().any(|n| n == "jawOpen"));
    assert!(!teeth_names.iter().any(|n| n == "eyeBlinkLeft"));
    assert_eq!(
        teeth["primitives"][0]["targets"].as_array().unwrap().len(),
        teeth_names.len()
    );
    eprintln!(
        "glTF validator: {} errors, {} warnings",
        issues["numErrors"], issues["numWarnings"]
    );
}

/// `fit --detect` finds the landmarks itself, and says what to do when the
/// detector finds no face.
#[test]
fn fit_detects_landmarks_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let image = common::shared_dir().join("caricature-data/dev/1.jpg");
    let out = dir.path().join("face.glb");
    let (ok, stderr) = run(&[
        "fit",
        "--image",
        image.to_str().unwrap(),
        "--detect",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(out.is_file());
    // A flat grey picture has no face.
    let blank = dir.path().join("blank.png");
    image::RgbaImage::from_pixel(300, 300, image::Rgba([128, 128, 128, 255]))
        .save(&blank)
        .unwrap();
    let out2 = dir.path().join("blank.glb");
    let (ok, stderr) = run(&[
        "fit",
        "--image",
        blank.to_str().unwrap(),
        "--detect",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert_eq!(
        stderr.lines().filter(|l| !l.trim().is_empty()).count(),
        1,
        "{stderr}"
    );
    assert!(stderr.contains("--eyes"), "{stderr}");
    assert!(!out2.exists());
}

/// `--expressions-dir` writes one OBJ per ARKit target: the head with it at
/// weight 1 (here the head alone), moved where the expression moves it.
#[test]
fn expressions_dir_writes_one_obj_per_target() {
    let dir = tempfile::tempdir().unwrap();
    let (image, landmarks) = example();
    let out = dir.path().join("head.obj");
    let exprs = dir.path().join("expressions");
    let (ok, stderr) = run(&[
        "fit",
        "--image",
        image.to_str().unwrap(),
        "--landmarks",
        landmarks.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--head-only",
        "--expressions-dir",
        exprs.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let objs: Vec<_> = std::fs::read_dir(&exprs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    assert_eq!(objs.len(), 51);
    let vertices = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("v "))
            .map(String::from)
            .collect()
    };
    let neutral = vertices(&out);
    let jaw = vertices(&exprs.join("jawOpen.obj"));
    assert_eq!(jaw.len(), 11248);
    let moved = jaw.iter().zip(&neutral).filter(|(a, b)| a != b).count();
    assert!(moved > 1000, "jawOpen moved {moved} vertices");
}

/// A brow point dragged onto its neighbour (dev 1's 19, 10% of the face
/// width toward 20): the report names it among the landmarks the reach
/// limit held back, with no crossing left; `--no-reach-limit` meets it and
/// reports no limit (docs/fitting.md, "The reach limit").
#[test]
fn the_report_says_which_landmarks_the_reach_limit_held_back() {
    let dir = tempfile::tempdir().unwrap();
    let (image, txt) = common::dev_caricature(1);
    let mut landmarks = caricature3d::landmarks::Landmarks::read(&txt).unwrap();
    let [x0, _, x1, _] = landmarks.bounding_box();
    landmarks.points[19][0] += 0.1 * (x1 - x0);
    let moved = dir.path().join("moved.txt");
    let lines: String = landmarks
        .points
        .iter()
        .map(|p| format!("{} {}\n", p[0], p[1]))
        .collect();
    std::fs::write(&moved, lines).unwrap();
    let mut reports = Vec::new();
    for extra in [None, Some("--no-reach-limit")] {
        let out = dir.path().join("face.obj");
        let report = dir.path().join("face.json");
        let mut args = vec![
            "fit",
            "--head-only",
            "--image",
            image.to_str().unwrap(),
            "--landmarks",
            moved.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ];
        args.extend(extra);
        let (ok, stderr) = run(&args);
        assert!(ok, "{stderr}");
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        reports.push(r);
    }
    let held = &reports[0]["reach_limit"];
    assert_eq!(reports[0]["settings"]["reach_limit"], true);
    assert!(
        held["held"]
            .as_array()
            .unwrap()
            .iter()
            .any(|k| k.as_u64() == Some(19)),
        "{held}"
    );
    assert!(held["crossing_before"].as_u64().unwrap() > 0, "{held}");
    assert_eq!(held["crossing_after"], 0, "{held}");
    assert!(held["cap_px"].as_f64().unwrap() >= 0.0, "{held}");
    assert_eq!(reports[1]["settings"]["reach_limit"], false);
    assert!(reports[1]["reach_limit"].is_null());
    assert!(reports[1]["rms_px"]["all"].as_f64().unwrap() <= 0.5);
}

/// `--debug-masks DIR` writes the drawn head's masks (person, hair, skin,
/// clothes: white on black at the image's size) and an overlay, and the
/// report carries their pixel counts; hair, skin and clothes add up to
/// the person.
#[test]
fn debug_masks_and_the_report_show_the_drawn_head() {
    let dir = tempfile::tempdir().unwrap();
    let (image, landmarks) = example();
    let masks = dir.path().join("masks");
    let report = dir.path().join("face.json");
    let (ok, stderr) = run(&[
        "fit",
        "--image",
        image.to_str().unwrap(),
        "--landmarks",
        landmarks.to_str().unwrap(),
        "--out",
        dir.path().join("face.obj").to_str().unwrap(),
        "--head-only",
        "--report",
        report.to_str().unwrap(),
        "--debug-masks",
        masks.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let drawing = image::open(&image).unwrap();
    let mut counts = Vec::new();
    for name in ["person", "hair", "skin", "clothes"] {
        let mask = image::open(masks.join(format!("{name}.png")))
            .unwrap()
            .to_luma8();
        assert_eq!(mask.dimensions(), (drawing.width(), drawing.height()));
        assert!(mask.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));
        counts.push(mask.pixels().filter(|p| p.0[0] == 255).count() as u64);
    }
    assert!(masks.join("overlay.png").is_file());
    assert!(counts[0] > 0 && counts[1] + counts[2] + counts[3] == counts[0]);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let drawn = &r["drawn_head"];
    for (name, count) in ["person_px", "hair_px", "skin_px", "clothes_px"]
        .iter()
        .zip(&counts)
    {
        assert_eq!(drawn[name].as_u64(), Some(*count), "{name}");
    }
    assert!(drawn["segment_ms"].as_f64().unwrap() > 0.0);
}
