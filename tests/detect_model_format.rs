//! The .dat reader and the tree walk on small models written here in dlib's
//! serialisation (dlib/serialize.h): control-byte integers, mantissa and
//! exponent floats, matrices with negative sizes, vectors with a length.

use std::path::Path;

use caricature3d::detect::refine::refine;
use caricature3d::detect::shape_predictor::{ModelError, ShapePredictor};
use caricature3d::detect::{DetectError, FaceBox};
use caricature3d::landmarks::Landmarks;
use image::GrayImage;

/// dlib's integer: a control byte (byte count, 0x80 if negative), then the
/// magnitude little-endian, as few bytes as hold it (0 takes one byte).
fn int(out: &mut Vec<u8>, v: i64) {
    let mut m = v.unsigned_abs();
    let mut bytes = Vec::new();
    loop {
        bytes.push((m & 0xFF) as u8);
        m >>= 8;
        if m == 0 {
            break;
        }
    }
    out.push(bytes.len() as u8 | if v < 0 { 0x80 } else { 0 });
    out.extend(bytes);
}

/// dlib's float: mantissa and exponent; values here are multiples of 2^-20.
fn float(out: &mut Vec<u8>, v: f32) {
    if v.is_infinite() {
        int(out, 0);
        int(out, if v > 0.0 { 32000 } else { 32001 });
        return;
    }
    let m = (v as f64 * (1u64 << 20) as f64).round() as i64;
    assert_eq!(
        m as f64 / (1u64 << 20) as f64,
        v as f64,
        "{v} must be a multiple of 2^-20"
    );
    int(out, m);
    int(out, -20);
}

fn column(out: &mut Vec<u8>, values: &[f32], new_format: bool) {
    let n = values.len() as i64;
    if new_format {
        int(out, -n);
        int(out, -1);
    } else {
        int(out, n);
        int(out, 1);
    }
    for &v in values {
        float(out, v);
    }
}

/// Snapped to multiples of 2^-20 so they serialise exactly.
fn q(v: f64) -> f32 {
    ((v * (1u64 << 20) as f64).round() / (1u64 << 20) as f64) as f32
}

fn mean_shape(parts: usize) -> Vec<f32> {
    (0..parts)
        .flat_map(|k| {
            [
                q(0.05 + (k % 10) as f64 / 10.0),
                q(0.05 + (k / 10) as f64 / 7.0),
            ]
        })
        .collect()
}

struct Tree {
    splits: Vec<(u64, u64, f32)>,
    leaves: Vec<Vec<f32>>,
}

/// One cascade level: its trees, anchor landmarks and offsets.
type Level = (Vec<Tree>, Vec<u64>, Vec<[f32; 2]>);

/// A model: the mean shape and its levels.
fn serialise(mean: &[f32], levels: &[Level]) -> Vec<u8> {
    let mut out = Vec::new();
    int(&mut out, 1);
    column(&mut out, mean, true);
    int(&mut out, levels.len() as i64);
    for (trees, _, _) in levels {
        int(&mut out, trees.len() as i64);
        for t in trees {
            int(&mut out, t.splits.len() as i64);
            for &(a, b, th) in &t.splits {
                int(&mut out, a as i64);
                int(&mut out, b as i64);
                float(&mut out, th);
            }
            int(&mut out, t.leaves.len() as i64);
            for (i, l) in t.leaves.iter().enumerate() {
                column(&mut out, l, i % 2 == 0);
            }
        }
    }
    int(&mut out, levels.len() as i64);
    for (_, anchors, _) in levels {
        int(&mut out, anchors.len() as i64);
        for &a in anchors {
            int(&mut out, a as i64);
        }
    }
    int(&mut out, levels.len() as i64);
    for (_, _, deltas) in levels {
        int(&mut out, deltas.len() as i64);
        for d in deltas {
            float(&mut out, d[0]);
            float(&mut out, d[1]);
        }
    }
    out
}

fn shift(dim: usize, dx: f32, dy: f32) -> Vec<f32> {
    (0..dim).map(|i| if i % 2 == 0 { dx } else { dy }).collect()
}

/// Level 1: features at points 0 and 1; a depth-2 tree:
/// node 0: f0 - f1 > 10 ? node 1 : node 2; node 1: f1 - f0 > 300 ? leaf 0 : leaf 1;
/// node 2: f0 - f1 > -300 ? leaf 2 : leaf 3. Leaves: y + 0.25, x + 0.125, x - 0.125, y - 0.25.
/// Level 2: zero leaves, an infinite threshold, negative offsets.
fn test_model() -> Vec<u8> {
    let mean = mean_shape(68);
    let dim = mean.len();
    let tree = Tree {
        splits: vec![(0, 1, 10.0), (1, 0, 300.0), (0, 1, -300.0)],
        leaves: vec![
            shift(dim, 0.0, 0.25),
            shift(dim, 0.125, 0.0),
            shift(dim, -0.125, 0.0),
            shift(dim, 0.0, -0.25),
        ],
    };
    let level2 = Tree {
        splits: vec![(0, 1, f32::INFINITY)],
        leaves: vec![vec![0.0; dim], vec![0.0; dim]],
    };
    serialise(
        &mean,
        &[
            (vec![tree], vec![0, 1], vec![[0.0, 0.0], [0.0, 0.0]]),
            (
                vec![level2],
                vec![5, 67],
                vec![[-0.03125, 0.5], [0.25, -1.5]],
            ),
        ],
    )
}

fn image_with(p0: u8, p1: u8) -> GrayImage {
    // Box (0,0)-(100,100): point 0 at (5, 5), point 1 at (15, 5).
    let mut img = GrayImage::from_pixel(101, 101, image::Luma([50]));
    img.put_pixel(5, 5, image::Luma([p0]));
    img.put_pixel(15, 5, image::Luma([p1]));
    img
}

#[test]
fn reads_a_model_and_walks_the_trees() {
    let p = ShapePredictor::from_bytes(&test_model(), Path::new("test.dat")).expect("valid model");
    assert_eq!(
        (p.num_parts(), p.num_levels(), p.trees_per_level()),
        (68, 2, 1)
    );
    let mean = p.mean_shape();
    assert!((mean[0][0] - 0.05).abs() < 1e-6 && (mean[11][1] - (0.05 + 1.0 / 7.0)).abs() < 1e-6);
    let b = FaceBox {
        left: 0.0,
        top: 0.0,
        right: 100.0,
        bottom: 100.0,
    };
    // Bright point 0, dark point 1: f0 - f1 = 200 > 10, then node 1, leaf 1 (x + 0.125).
    let a = p.predict(&image_with(250, 50), b);
    // Dark point 0: f0 - f1 = -200, node 2, -200 > -300: leaf 2 (x - 0.125).
    let c = p.predict(&image_with(50, 250), b);
    // Equal: 0 > 10 fails, node 2, leaf 2 as well.
    let e = p.predict(&image_with(50, 50), b);
    for (k, mk) in mean.iter().enumerate() {
        let m = [100.0 * mk[0], 100.0 * mk[1]];
        assert!(
            (a.points[k][0] - (m[0] + 12.5)).abs() < 1e-4 && (a.points[k][1] - m[1]).abs() < 1e-4
        );
        assert!(
            (c.points[k][0] - (m[0] - 12.5)).abs() < 1e-4 && (c.points[k][1] - m[1]).abs() < 1e-4
        );
        assert!((e.points[k][0] - (m[0] - 12.5)).abs() < 1e-4);
    }
    // The box maps the shape: twice the box, twice the offsets.
    let big = GrayImage::from_pixel(201, 201, image::Luma([50]));
    let d = p.predict(
        &big,
        FaceBox {
            left: 0.0,
            top: 0.0,
            right: 200.0,
            bottom: 200.0,
        },
    );
    assert!((d.points[3][0] - (200.0 * mean[3][0] - 25.0)).abs() < 1e-4);
}

/// A start shape or placement with another number of points than the
/// model's is an error, not a panic (it used to be an assert).
#[test]
fn predict_from_and_refine_refuse_a_start_shape_of_the_wrong_size() {
    let p = ShapePredictor::from_bytes(&test_model(), Path::new("test.dat")).expect("valid model");
    let image = image_with(50, 50);
    let b = FaceBox {
        left: 0.0,
        top: 0.0,
        right: 100.0,
        bottom: 100.0,
    };
    let mean = p.predict(&image, b);
    for n in [0, 5, 67, 69] {
        let start = Landmarks {
            points: vec![[10.0, 10.0]; n],
        };
        let err = p.predict_from(&image, b, &start).unwrap_err();
        assert!(
            matches!(err, DetectError::PointCount { expected: 68, found } if found == n),
            "{err}"
        );
        assert!(
            err.to_string().contains(&format!("has {n} points")),
            "{err}"
        );
        assert!(matches!(
            refine(&p, &image, &start),
            Err(DetectError::PointCount { .. })
        ));
    }
    // 68 points run: from the mean shape's own points, the same as predict.
    let again = p.predict_from(&image, b, &mean).unwrap();
    assert_eq!(again.points.len(), 68);
    assert!(refine(&p, &image, &mean).is_ok());
}

fn corrupt(bytes: &[u8]) -> String {
    match ShapePredictor::from_bytes(bytes, Path::new("bad.dat")) {
        Err(e @ ModelError::Corrupt { .. }) => e.to_string(),
        other => panic!("expected Corrupt, got {other:?}"),
    }
}

#[test]
fn rejects_malformed_models() {
    let good = test_model();
    assert!(corrupt(&good[..good.len() - 3]).contains("ends early"));
    let mut trailing = good.clone();
    trailing.push(0);
    assert!(corrupt(&trailing).contains("1 bytes after the model"));
    let mean = mean_shape(68);
    let dim = mean.len();
    let leaf = || vec![0.0f32; dim];
    // A split reading a feature pixel that does not exist.
    let bad_index = serialise(
        &mean,
        &[(
            vec![Tree {
                splits: vec![(0, 2, 1.0)],
                leaves: vec![leaf(), leaf()],
            }],
            vec![0, 1],
            vec![[0.0, 0.0]; 2],
        )],
    );
    assert!(corrupt(&bad_index).contains("beyond"));
    // Leaves that do not complete the tree.
    let incomplete = serialise(
        &mean,
        &[(
            vec![Tree {
                splits: vec![(0, 1, 1.0)],
                leaves: vec![leaf(), leaf(), leaf()],
            }],
            vec![0, 1],
            vec![[0.0, 0.0]; 2],
        )],
    );
    assert!(corrupt(&incomplete).contains("not a complete tree"));
    // A 5-point model (dlib's other predictor).
    let five = serialise(
        &mean_shape(5),
        &[(
            vec![Tree {
                splits: vec![(0, 1, 1.0)],
                leaves: vec![vec![0.0; 10], vec![0.0; 10]],
            }],
            vec![0, 1],
            vec![[0.0, 0.0]; 2],
        )],
    );
    assert!(corrupt(&five).contains("the model has 5 points"));
    // Leaves of the wrong length.
    let short_leaf = serialise(
        &mean,
        &[(
            vec![Tree {
                splits: vec![(0, 1, 1.0)],
                leaves: vec![vec![0.0; 4], vec![0.0; 4]],
            }],
            vec![0, 1],
            vec![[0.0, 0.0]; 2],
        )],
    );
    assert!(corrupt(&short_leaf).contains("a leaf of 4 values"));
    // An anchor landmark beyond the 68.
    let bad_anchor = serialise(
        &mean,
        &[(
            vec![Tree {
                splits: vec![(0, 1, 1.0)],
                leaves: vec![leaf(), leaf()],
            }],
            vec![0, 68],
            vec![[0.0, 0.0]; 2],
        )],
    );
    assert!(corrupt(&bad_anchor).contains("anchor landmark 68"));
    // dlib's old text float format.
    let mut text_float = Vec::new();
    int(&mut text_float, 1);
    int(&mut text_float, -136);
    int(&mut text_float, -1);
    text_float.extend(b"0.5 ".repeat(136));
    assert!(corrupt(&text_float).contains("old text format"));
    // An absurd count is caught before allocating.
    let mut huge = Vec::new();
    int(&mut huge, 1);
    column(&mut huge, &mean, true);
    int(&mut huge, 1i64 << 40);
    assert!(corrupt(&huge).contains("more than the rest of the file holds"));
}
