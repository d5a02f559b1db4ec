//! `fit --animation`: a recording becomes one glTF animation (a keyframe per
//! row, morph weights on the head and parts, the head's and eyes'
//! rotations), read back by real glTF consumers: the Khronos validator,
//! three.js's GLTFLoader in Node and Blender's importer. Bad recordings are
//! one error line and no file.
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

use caricature3d::expressions::ARKIT_NAMES;

fn run(args: &[&str]) -> (bool, String) {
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

/// `fit --example --out OUT --animation TAKE` plus `extra`.
fn fit_animated(out: &Path, take: &Path, extra: &[&str]) -> (bool, String) {
    let mut args = vec![
        "fit",
        "--example",
        "--out",
        out.to_str().unwrap(),
        "--animation",
        take.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

const FPS: usize = 30;
const SECONDS: usize = 3;
const FRAMES: usize = FPS * SECONDS + 1;

/// ARKit's name as Live Link Face writes it (`EyeBlinkLeft`).
fn capitalised(name: &str) -> String {
    let mut c = name.chars();
    let first = c.next().unwrap().to_ascii_uppercase();
    std::iter::once(first).chain(c).collect()
}

/// The weight of target `k` at frame `i` of the generated take.
fn weight(k: usize, i: usize) -> f32 {
    let t = i as f32 / FPS as f32;
    let v = 0.5 + 0.5 * (1.3 * t + 0.7 * k as f32).sin();
    (v * 1000.0).round() / 1000.0
}

/// The head's (0) and eyes' (1 left, 2 right) angles at frame `i` (rad).
fn angles(which: usize, i: usize) -> [f32; 3] {
    let t = i as f32 / FPS as f32;
    let a = 0.2 * (2.0 * t + which as f32).sin();
    [a, 0.5 * a, 0.25 * a].map(|x| (x * 1000.0).round() / 1000.0)
}

/// A Live Link Face CSV of `SECONDS` s at `FPS`, starting at 10:20:30:12.
fn live_link_face_take() -> String {
    let mut header = vec!["Timecode".to_string(), "BlendShapeCount".to_string()];
    header.extend(ARKIT_NAMES.iter().map(|n| capitalised(n)));
    for prefix in ["Head", "LeftEye", "RightEye"] {
        for axis in ["Yaw", "Pitch", "Roll"] {
            header.push(format!("{prefix}{axis}"));
        }
    }
    let mut text = header.join(",") + "\n";
    for i in 0..FRAMES {
        let frame = 12 + i;
        let seconds = 30 + frame / FPS;
        let mut row = vec![
            format!("10:20:{seconds:02}:{:02}.000", frame % FPS),
            "61".to_string(),
        ];
        row.extend((0..ARKIT_NAMES.len()).map(|k| weight(k, i).to_string()));
        for which in 0..3 {
            row.extend(angles(which, i).map(|a| a.to_string()));
        }
        text += &(row.join(",") + "\n");
    }
    text
}

fn node_index(doc: &serde_json::Value, name: &str) -> usize {
    doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .position(|n| n["name"] == name)
        .unwrap_or_else(|| panic!("no node {name}"))
}

/// The files every consumer test reads: the take, an animated .glb and
/// .gltf of the example (written once per test binary).
struct Animated {
    _dir: tempfile::TempDir,
    take: PathBuf,
    glb: PathBuf,
    gltf: PathBuf,
}

fn animated() -> &'static Animated {
    static FILES: OnceLock<Animated> = OnceLock::new();
    FILES.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let take = dir.path().join("take.csv");
        std::fs::write(&take, live_link_face_take()).unwrap();
        let glb = dir.path().join("head.glb");
        let gltf = dir.path().join("head.gltf");
        for out in [&glb, &gltf] {
            let (ok, stderr) = fit_animated(out, &take, &[]);
            assert!(ok, "{stderr}");
            assert!(
                stderr.contains(&format!("animation: {FRAMES} frames over 3.00 s")),
                "{stderr}"
            );
        }
        Animated {
            _dir: dir,
            take,
            glb,
            gltf,
        }
    })
}

/// A generated Live Link Face take of 3 s at 30 fps: one animation with one
/// keyframe per row from 0 to 3 s, the recording's weights in the head's
/// target order, the head and both eyeballs turning, each eyeball's node at
/// its centre under the head's.
#[test]
fn a_live_link_face_take_is_one_keyframe_per_row() {
    let files = animated();
    let (doc, bin) = common::glb::parts(&files.glb);
    let animations = doc["animations"].as_array().unwrap();
    assert_eq!(animations.len(), 1);
    let anim = &animations[0];
    let head = node_index(&doc, "head");
    let names: Vec<String> = doc["meshes"][doc["nodes"][head]["mesh"].as_u64().unwrap() as usize]
        ["extras"]["targetNames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    assert_eq!(names.len(), 51);
    let sampler_of = |node: usize, path: &str| -> &serde_json::Value {
        let c = anim["channels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["target"]["node"] == node && c["target"]["path"] == path)
            .unwrap_or_else(|| panic!("no {path} channel on node {node}"));
        &anim["samplers"][c["sampler"].as_u64().unwrap() as usize]
    };
    let weights = sampler_of(head, "weights");
    let input = &doc["accessors"][weights["input"].as_u64().unwrap() as usize];
    assert_eq!(input["count"], FRAMES);
    assert_eq!(input["min"][0].as_f64().unwrap(), 0.0);
    assert!((input["max"][0].as_f64().unwrap() - SECONDS as f64).abs() < 1e-5);
    let times = common::glb::floats(&doc, &bin, weights["input"].as_u64().unwrap() as usize);
    for (i, t) in times.iter().enumerate() {
        assert!(
            (t - i as f32 / FPS as f32).abs() < 1e-5,
            "frame {i} at {t} s"
        );
    }
    // The weights: frames x the head's targets, the CSV's values.
    let w = common::glb::floats(&doc, &bin, weights["output"].as_u64().unwrap() as usize);
    assert_eq!(w.len(), FRAMES * names.len());
    for name in ["jawOpen", "eyeBlinkLeft", "mouthSmileRight", "browInnerUp"] {
        let j = names.iter().position(|n| n == name).unwrap();
        let k = ARKIT_NAMES.iter().position(|n| *n == name).unwrap();
        for i in [0, 17, FRAMES - 1] {
            assert_eq!(w[i * names.len() + j], weight(k, i), "{name} at frame {i}");
        }
    }
    // The head turns: its rotations are the recording's angles, unit quaternions.
    let r = common::glb::floats(
        &doc,
        &bin,
        sampler_of(head, "rotation")["output"].as_u64().unwrap() as usize,
    );
    assert_eq!(r.len(), 4 * FRAMES);
    let q = caricature3d::expressions::animation::ypr_rotation(angles(0, 40));
    for c in 0..4 {
        assert!((r[4 * 40 + c] - q[c]).abs() < 1e-6);
    }
    // Every part with targets gets weights; the eyeballs turn about their centres.
    for part in ["eye_left", "eye_right", "teeth", "gums_tongue"] {
        let node = node_index(&doc, part);
        let mesh = &doc["meshes"][doc["nodes"][node]["mesh"].as_u64().unwrap() as usize];
        let count = mesh["extras"]["targetNames"].as_array().unwrap().len();
        let s = sampler_of(node, "weights");
        assert_eq!(
            doc["accessors"][s["output"].as_u64().unwrap() as usize]["count"],
            FRAMES * count,
            "{part}"
        );
        assert!(
            doc["nodes"][head]["children"]
                .as_array()
                .unwrap()
                .contains(&serde_json::json!(node)),
            "{part} is not under the head"
        );
    }
    for eye in ["eye_left", "eye_right"] {
        let node = node_index(&doc, eye);
        sampler_of(node, "rotation");
        // The eyeball's vertices sit around its node's origin.
        let mesh = &doc["meshes"][doc["nodes"][node]["mesh"].as_u64().unwrap() as usize];
        let pos = &doc["accessors"][mesh["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize];
        for c in 0..3 {
            let (lo, hi) = (
                pos["min"][c].as_f64().unwrap(),
                pos["max"][c].as_f64().unwrap(),
            );
            assert!(lo < 0.0 && hi > 0.0, "{eye}: {lo}..{hi} m about its origin");
            if c < 2 {
                assert!(
                    (lo + hi).abs() < 0.1 * (hi - lo),
                    "{eye} off-centre: {lo}..{hi}"
                );
            }
        }
        // Its eyeLook targets are keyed 0 (the node's rotation turns it).
        let names: Vec<&str> = mesh["extras"]["targetNames"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect();
        let look = names
            .iter()
            .position(|n| n.starts_with("eyeLook"))
            .unwrap_or_else(|| panic!("{eye} has no eyeLook target: {names:?}"));
        let w = common::glb::floats(
            &doc,
            &bin,
            sampler_of(node, "weights")["output"].as_u64().unwrap() as usize,
        );
        assert!((0..FRAMES).all(|i| w[i * names.len() + look] == 0.0));
    }
    // The scene's only root is the head.
    assert_eq!(doc["scenes"][0]["nodes"], serde_json::json!([head]));
}

/// ICT's names: the recording's ARKit columns drive ICT's 53 targets, the
/// split browInnerUp_L/_R each with ARKit's browInnerUp.
#[test]
fn ict_names_take_the_recording_too() {
    let files = animated();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ict.glb");
    let (ok, stderr) = fit_animated(
        &out,
        &files.take,
        &["--expression-names", "ict", "--head-only"],
    );
    assert!(ok, "{stderr}");
    let (doc, bin) = common::glb::parts(&out);
    let names: Vec<&str> = doc["meshes"][0]["extras"]["targetNames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 53);
    let anim = &doc["animations"][0];
    let sampler = &anim["samplers"][anim["channels"][0]["sampler"].as_u64().unwrap() as usize];
    assert_eq!(anim["channels"][0]["target"]["path"], "weights");
    let w = common::glb::floats(&doc, &bin, sampler["output"].as_u64().unwrap() as usize);
    assert_eq!(w.len(), FRAMES * 53);
    let brow = ARKIT_NAMES
        .iter()
        .position(|n| *n == "browInnerUp")
        .unwrap();
    let blink = ARKIT_NAMES
        .iter()
        .position(|n| *n == "eyeBlinkLeft")
        .unwrap();
    for (ict, k) in [
        ("browInnerUp_L", brow),
        ("browInnerUp_R", brow),
        ("eyeBlink_L", blink),
    ] {
        let j = names.iter().position(|n| *n == ict).unwrap();
        assert_eq!(w[30 * 53 + j], weight(k, 30), "{ict}");
    }
}

/// Each bad recording: one error line naming the problem, no output file;
/// an unknown extra column is a warning and the file is written.
#[test]
fn bad_recordings_are_one_error_and_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: [(&str, &str, &str); 6] = [
        ("empty.csv", "", "the recording is empty"),
        (
            "unknown.csv",
            "time,Mood,Colour\n0,1,2\n",
            "no known column",
        ),
        (
            "nan.csv",
            "time,jawOpen\n0,0.1\n0.033,high\n",
            ":3: column jawOpen: \"high\" is not a number",
        ),
        (
            "back.csv",
            "Timecode,BlendShapeCount,JawOpen\n10:00:00:05.000,61,0\n10:00:00:04.000,61,0\n",
            ":3: time goes backwards",
        ),
        ("header.csv", "time,jawOpen\n", "no frames"),
        (
            "short.csv",
            "time,jawOpen\n0,0.5,7\n",
            "fields, the header has 2",
        ),
    ];
    for (name, text, expect) in cases {
        let take = d.join(name);
        std::fs::write(&take, text).unwrap();
        let out = d.join(format!("{name}.glb"));
        let (ok, stderr) = fit_animated(&out, &take, &[]);
        assert!(!ok, "{name} was accepted");
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{name}: {stderr:?}");
        assert!(lines[0].starts_with("caricature3d: error: "), "{stderr}");
        assert!(
            lines[0].contains(expect),
            "{name}: expected {expect:?} in {stderr:?}"
        );
        assert!(!stderr.contains("panicked"));
        let left: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.contains(".glb"))
            .collect();
        assert!(left.is_empty(), "{name}: output left behind: {left:?}");
    }
    // OBJ has no animation.
    let take = d.join("ok.csv");
    std::fs::write(&take, "time,jawOpen,Mood\n0,0.5,3\n0.5,1,4\n").unwrap();
    let (ok, stderr) = fit_animated(&d.join("head.obj"), &take, &[]);
    assert!(!ok);
    assert!(stderr.contains("needs .glb or .gltf"), "{stderr}");
    assert!(!d.join("head.obj").exists() && !d.join("head.mtl").exists());
    // An unknown extra column: a warning, the animation written.
    let out = d.join("warned.glb");
    let (ok, stderr) = fit_animated(&out, &take, &["--head-only"]);
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("\"Mood\"") && stderr.contains("ignored"),
        "{stderr}"
    );
    let (doc, _) = common::glb::parts(&out);
    let sampler = &doc["animations"][0]["samplers"][0];
    assert_eq!(
        doc["accessors"][sampler["input"].as_u64().unwrap() as usize]["count"],
        2
    );
}

/// target/npm-tools with the Khronos validator and three.js (one install
/// at a time per test binary).
fn npm_tools() -> PathBuf {
    static LOCK: Mutex<()> = Mutex::new(());
    let _guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let tools = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/npm-tools");
    for (dir, package) in [
        ("gltf-validator", "gltf-validator@2.0.0-dev.3.10"),
        ("three", "three@0.170.0"),
    ] {
        if !tools.join("node_modules").join(dir).is_dir() {
            std::fs::create_dir_all(&tools).unwrap();
            let status = Command::new("npm")
                .args(["install", "--no-audit", "--no-fund", "--prefix"])
                .arg(&tools)
                .arg(package)
                .status()
                .expect("npm is needed for the glTF consumer tests (see .ci/run)");
            assert!(status.success(), "npm install {package} failed");
        }
    }
    tools
}

fn node(script_name: &str, script: &str, args: &[&Path]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(script_name);
    std::fs::write(&path, script).unwrap();
    let res = Command::new("node")
        .arg(&path)
        .args(args)
        .output()
        .expect("node");
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let stdout = String::from_utf8_lossy(&res.stdout);
    let last = stdout.lines().last().unwrap_or_default();
    serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {stdout}"))
}

/// The Khronos glTF Validator: the animated .glb and .gltf (+ .bin + .png)
/// have no errors and no warnings.
#[test]
fn the_animated_glb_and_gltf_pass_the_khronos_validator() {
    let files = animated();
    let tools = npm_tools();
    let script = r#"
        const fs = require('fs');
        const path = require('path');
        const validator = require(process.argv[2] + '/node_modules/gltf-validator');
        const file = process.argv[3];
        const options = {
          externalResourceFunction: (uri) => new Promise((resolve, reject) => {
            fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)),
              (err, data) => err ? reject(err.toString()) : resolve(new Uint8Array(data)));
          }),
        };
        validator.validateBytes(new Uint8Array(fs.readFileSync(file)), options)
          .then(r => { console.log(JSON.stringify(r)); })
          .catch(e => { console.error(e); process.exit(2); });
    "#;
    for file in [&files.glb, &files.gltf] {
        let report = node("validate.js", script, &[&tools, file]);
        let issues = &report["issues"];
        assert_eq!(issues["numErrors"], 0, "{}: {issues}", file.display());
        assert_eq!(issues["numWarnings"], 0, "{}: {issues}", file.display());
        assert_eq!(report["info"]["animationCount"], 1, "{}", file.display());
        assert_eq!(
            report["info"]["hasMorphTargets"],
            true,
            "{}",
            file.display()
        );
    }
}

/// three.js's GLTFLoader (npm three, in Node): the head mesh's
/// morphTargetDictionary has the ARKit names and the clip lasts the take.
/// Node has no image decoder, so textures load as empty THREE.Texture.
#[test]
fn three_js_loads_the_targets_and_the_clip() {
    let files = animated();
    let tools = npm_tools();
    let script = r#"
        import fs from 'fs';
        import { pathToFileURL } from 'url';
        const [tools, file] = process.argv.slice(2);
        const THREE = await import(pathToFileURL(tools + '/node_modules/three/build/three.module.js'));
        const { GLTFLoader } = await import(pathToFileURL(tools + '/node_modules/three/examples/jsm/loaders/GLTFLoader.js'));
        const loader = new GLTFLoader();
        loader.register(() => ({ name: 'node_textures', loadTexture: () => Promise.resolve(new THREE.Texture()) }));
        const bytes = fs.readFileSync(file);
        const gltf = await loader.parseAsync(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), '');
        const head = gltf.scene.getObjectByName('head');
        const eye = gltf.scene.getObjectByName('eye_left');
        const clip = gltf.animations[0];
        console.log(JSON.stringify({
          isMesh: head.isMesh,
          names: Object.keys(head.morphTargetDictionary),
          influences: head.morphTargetInfluences.length,
          eyeParent: eye.parent.name,
          clips: gltf.animations.length,
          duration: clip.duration,
          tracks: clip.tracks.map(t => [t.name, t.times.length]),
        }));
    "#;
    let r = node("three.mjs", script, &[&tools, &files.glb]);
    assert_eq!(r["isMesh"], true);
    let names: Vec<&str> = r["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 51);
    for n in [
        "jawOpen",
        "eyeBlinkLeft",
        "mouthSmileRight",
        "browInnerUp",
        "cheekPuff",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    assert_eq!(r["influences"], 51);
    assert_eq!(r["eyeParent"], "head");
    assert_eq!(r["clips"], 1);
    assert!(
        (r["duration"].as_f64().unwrap() - SECONDS as f64).abs() < 1e-5,
        "{r}"
    );
    let tracks: Vec<(String, u64)> = r["tracks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (t[0].as_str().unwrap().to_string(), t[1].as_u64().unwrap()))
        .collect();
    for name in [
        "head.morphTargetInfluences",
        "head.quaternion",
        "eye_left.quaternion",
        "eye_right.quaternion",
    ] {
        let t = tracks
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no track {name} in {tracks:?}"));
        assert_eq!(t.1, FRAMES as u64, "{name}");
    }
}

/// Blender's glTF importer (`blender -b --python`, Debian's blender 3.4):
/// the head gets one shape key per ARKit target, and the animation comes
/// in as actions on the shape keys and on the head's and eyes' rotations
/// over the take's frames.
#[test]
fn blender_imports_the_shape_keys_and_the_action() {
    let files = animated();
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("import.py");
    let report = dir.path().join("report.json");
    std::fs::write(
        &script,
        r#"
import sys, json
import numpy
numpy.bool = bool  # Blender 3.4's glTF importer still uses numpy.bool
import bpy
glb, out = sys.argv[sys.argv.index('--') + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
scene = bpy.context.scene
report = {'fps': scene.render.fps / scene.render.fps_base, 'objects': {}, 'actions': {}}
for ob in bpy.data.objects:
    keys = ob.data.shape_keys if ob.type == 'MESH' else None
    report['objects'][ob.name] = {
        'parent': ob.parent.name if ob.parent else None,
        'shape_keys': [k.name for k in keys.key_blocks] if keys else [],
        'action': ob.animation_data.action.name if ob.animation_data and ob.animation_data.action else None,
        'key_action': keys.animation_data.action.name if keys and keys.animation_data and keys.animation_data.action else None,
    }
for a in bpy.data.actions:
    report['actions'][a.name] = {
        'range': list(a.frame_range),
        'paths': sorted({f.data_path for f in a.fcurves}),
        'keys': max((len(f.keyframe_points) for f in a.fcurves), default=0),
    }
json.dump(report, open(out, 'w'))
"#,
    )
    .unwrap();
    let started = std::time::Instant::now();
    let res = Command::new("blender")
        .args([
            "-b",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "--python",
        ])
        .arg(&script)
        .arg("--")
        .arg(&files.glb)
        .arg(&report)
        .output()
        .expect("blender is needed for this test (apt-get install blender; see .ci/run)");
    assert!(
        res.status.success() && report.is_file(),
        "blender failed: {}{}",
        String::from_utf8_lossy(&res.stdout),
        String::from_utf8_lossy(&res.stderr)
    );
    eprintln!(
        "blender: started, imported and reported in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let head = &r["objects"]["head"];
    let keys: Vec<&str> = head["shape_keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    // Blender's basis key, then one per target, named as ARKit names them.
    assert_eq!(keys.len(), 52, "{keys:?}");
    for n in ["jawOpen", "eyeBlinkLeft", "mouthSmileRight", "browInnerUp"] {
        assert!(keys.contains(&n), "{n} missing from {keys:?}");
    }
    assert_eq!(r["objects"]["eye_left"]["parent"], "head");
    let key_action = head["key_action"]
        .as_str()
        .expect("no shape-key action on the head");
    let a = &r["actions"][key_action];
    let paths: Vec<&str> = a["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert!(
        paths.contains(&"key_blocks[\"jawOpen\"].value"),
        "{paths:?}"
    );
    assert_eq!(a["keys"], FRAMES, "{a}");
    let fps = r["fps"].as_f64().unwrap();
    let range = a["range"].as_array().unwrap();
    let frames = range[1].as_f64().unwrap() - range[0].as_f64().unwrap();
    assert!(
        (frames / fps - SECONDS as f64).abs() < 1.5 / fps,
        "{frames} frames at {fps} fps"
    );
    let rotation = head["action"].as_str().expect("no action on the head");
    let paths = &r["actions"][rotation]["paths"];
    assert!(
        paths
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p == "rotation_quaternion"),
        "{paths}"
    );
}
