//! Landmark files: plain, iBUG .pts and JSON, and their validation.
mod common;

use caricature3d::io::landmarks::LandmarkFormat;
use caricature3d::landmarks::{Landmarks, mirror_partner};
use std::path::Path;

fn sample() -> Landmarks {
    Landmarks {
        points: (0..68)
            .map(|k| {
                [
                    100.0 + 3.25 * k as f64,
                    50.5 + (k as f64 * 0.7).sin() * 40.0,
                ]
            })
            .collect(),
    }
}

#[test]
fn every_format_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let lm = sample();
    for name in ["a.txt", "a.pts", "a.json"] {
        let p = dir.path().join(name);
        lm.write(&p, Some([640, 480])).unwrap();
        let back = Landmarks::read(&p).unwrap();
        for (a, b) in lm.points.iter().zip(&back.points) {
            assert!(
                (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                "{name}"
            );
        }
    }
    // .pts is 1-based: the file holds x + 1, y + 1.
    let pts = lm.to_text(LandmarkFormat::Pts, None);
    assert!(pts.starts_with("version: 1\nn_points: 68\n{\n"));
    assert!(pts.contains(&format!(
        "{} {}",
        lm.points[0][0] + 1.0,
        lm.points[0][1] + 1.0
    )));
    // The dev annotations read as plain files.
    let dev = Landmarks::read(&common::shared_dir().join("caricature-data/dev/1.txt")).unwrap();
    assert_eq!(dev.points.len(), 68);
    let (w, h) =
        image::image_dimensions(common::shared_dir().join("caricature-data/dev/1.jpg")).unwrap();
    assert!(dev.validate(w, h).is_ok());
}

#[test]
fn bad_files_get_one_clear_error_each() {
    let path = Path::new("x.txt");
    let text = |pts: &[[f64; 2]]| {
        pts.iter()
            .map(|p| format!("{} {}\n", p[0], p[1]))
            .collect::<String>()
    };
    let lm = sample();
    let err = Landmarks::parse(&text(&lm.points[..67]), LandmarkFormat::Plain, path)
        .unwrap_err()
        .to_string();
    assert!(err.contains("expected 68 landmarks, found 67"), "{err}");
    let bad = text(&lm.points).replacen("100 ", "1o0 ", 1);
    let err = Landmarks::parse(&bad, LandmarkFormat::Plain, path)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("x.txt:1") && err.contains("not a number"),
        "{err}"
    );
    let inf = text(&lm.points).replacen("100 ", "inf ", 1);
    assert!(
        Landmarks::parse(&inf, LandmarkFormat::Plain, path)
            .unwrap_err()
            .to_string()
            .contains("finite")
    );
    let pts = "version: 1\nn_points: 68\n{\n1 2\n}\n";
    assert!(
        Landmarks::parse(pts, LandmarkFormat::Pts, Path::new("x.pts"))
            .unwrap_err()
            .to_string()
            .contains("n_points says 68")
    );
    assert!(
        Landmarks::parse(
            "{\"points\": [[1, 2]]",
            LandmarkFormat::Json,
            Path::new("x.json")
        )
        .is_err()
    );
    assert!(
        Landmarks::read(Path::new("x.csv"))
            .unwrap_err()
            .to_string()
            .contains("unsupported")
    );
    // Validation against the image.
    assert!(lm.validate(640, 480).is_ok());
    let mut far = lm.clone();
    far.points[3] = [5000.0, 10.0];
    assert!(
        far.validate(640, 480)
            .unwrap_err()
            .to_string()
            .contains("far outside")
    );
    let same = Landmarks {
        points: vec![[10.0, 10.0]; 68],
    };
    assert!(
        same.validate(640, 480)
            .unwrap_err()
            .to_string()
            .contains("coincide")
    );
    let mut nan = lm.clone();
    nan.points[7][1] = f64::NAN;
    assert!(
        nan.validate(640, 480)
            .unwrap_err()
            .to_string()
            .contains("finite")
    );
}

#[test]
fn mirror_partners_are_an_involution_that_swaps_sides() {
    for k in 0..68 {
        assert_eq!(mirror_partner(mirror_partner(k).unwrap()), Some(k));
    }
    assert_eq!(mirror_partner(0), Some(16));
    assert_eq!(mirror_partner(36), Some(45));
    assert_eq!(mirror_partner(39), Some(42));
    assert_eq!(mirror_partner(48), Some(54));
    assert_eq!(mirror_partner(30), Some(30));
    // Past the 68 points: no partner (it was an index panic).
    assert_eq!(mirror_partner(68), None);
    assert_eq!(mirror_partner(usize::MAX), None);
    // On the reference face, partners sit at mirrored x.
    let space = common::space();
    for k in 0..68 {
        let a = space.reference().positions[space.landmark_sets().landmarks[k] as usize];
        let b = space.reference().positions
            [space.landmark_sets().landmarks[mirror_partner(k).unwrap()] as usize];
        assert!(
            (a.x + b.x).abs() < 0.05 && (a.y - b.y).abs() < 0.05,
            "landmark {k}"
        );
    }
}
