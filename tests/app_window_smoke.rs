//! The real binary in a window under Xvfb: `caricature3d edit IMAGE
//! --landmarks FILE` opens, fits, and a screenshot of the screen is not
//! blank (the image panel and the 3D view both show something).
//! Needs Xvfb and ImageMagick's `import` (installed by .ci/run); without
//! them the test says so and passes, except under CI, where it fails.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn screenshot(display: &str, path: &Path) -> Option<image::RgbaImage> {
    let status = Command::new("import")
        .args(["-display", display, "-window", "root"])
        .arg(path)
        .status()
        .ok()?;
    if !status.success() {
        return None;
    }
    image::open(path).ok().map(|i| i.to_rgba8())
}

/// Distinct colours (quantised) and luminance spread of a region.
fn variety(image: &image::RgbaImage, x0: u32, x1: u32) -> (usize, f64) {
    let mut colours = std::collections::HashSet::new();
    let mut lum = Vec::new();
    for y in (0..image.height()).step_by(2) {
        for x in (x0..x1).step_by(2) {
            let p = image.get_pixel(x, y);
            colours.insert((p[0] >> 3, p[1] >> 3, p[2] >> 3));
            lum.push(0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]));
        }
    }
    let mean = lum.iter().sum::<f64>() / lum.len().max(1) as f64;
    let sd = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len().max(1) as f64).sqrt();
    (colours.len(), sd)
}

#[test]
fn the_editor_window_opens_under_xvfb_and_is_not_blank() {
    if !(common::xvfb::have("Xvfb") && common::xvfb::have("import")) {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have Xvfb and ImageMagick (see .ci/run)"
        );
        eprintln!("skipped: Xvfb or ImageMagick's import is not installed");
        return;
    }
    let xvfb = common::xvfb::Xvfb::start();
    let display = xvfb.display.clone();
    let runtime = tempfile::tempdir().unwrap();

    let (image, landmarks) = common::dev_caricature(1);
    // `caricature3d edit IMAGE --landmarks FILE`, then `caricature3d` alone
    // (the bundled example).
    let runs: [(&str, Vec<std::ffi::OsString>); 2] = [
        (
            "xvfb_editor.png",
            vec![
                "edit".into(),
                image.into(),
                "--landmarks".into(),
                landmarks.into(),
                "--autosave".into(),
                runtime.path().join("autosave.session.json").into(),
            ],
        ),
        ("xvfb_editor_no_arguments.png", vec![]),
    ];
    for (shot_name, args) in runs {
        run_and_check(&display, runtime.path(), &args, shot_name);
    }
}

fn run_and_check(display: &str, runtime: &Path, args: &[std::ffi::OsString], shot_name: &str) {
    let mut editor = Command::new(env!("CARGO_BIN_EXE_caricature3d"));
    editor
        .arg("--cache-dir")
        .arg(common::test_cache_dir())
        .args(args)
        .env("DISPLAY", display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", runtime)
        .env("WINIT_UNIX_BACKEND", "x11")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(runtime.join("editor.err")).unwrap());
    let mut child = Killed(editor.spawn().expect("the editor starts"));

    // Wait until the screen shows the window with the image and the mesh.
    let shot_path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join(shot_name);
    let start = Instant::now();
    let mut last = (0, 0.0, 0, 0.0);
    loop {
        if let Ok(Some(status)) = child.0.try_wait() {
            let err = std::fs::read_to_string(runtime.join("editor.err")).unwrap_or_default();
            panic!("the editor exited ({status}): {err}");
        }
        std::thread::sleep(Duration::from_millis(1000));
        if let Some(shot) = screenshot(display, &shot_path) {
            let w = shot.width();
            let (left_colours, left_sd) = variety(&shot, 0, w / 2);
            let (right_colours, right_sd) = variety(&shot, w / 2, w);
            last = (left_colours, left_sd, right_colours, right_sd);
            if left_colours > 200 && left_sd > 10.0 && right_colours > 40 && right_sd > 10.0 {
                // Give the first fit time to reach the view, then check the
                // final screenshot again.
                std::thread::sleep(Duration::from_secs(6));
                let shot = screenshot(display, &shot_path).expect("a second screenshot");
                let (right_colours, right_sd) = variety(&shot, w / 2, w);
                assert!(
                    right_colours > 40 && right_sd > 10.0,
                    "{right_colours} {right_sd}"
                );
                assert!(child.0.try_wait().unwrap().is_none(), "the editor exited");
                break;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(90),
            "the screenshot stayed blank: (colours, sd) left/right {last:?}; stderr: {}",
            std::fs::read_to_string(runtime.join("editor.err")).unwrap_or_default()
        );
    }
}
