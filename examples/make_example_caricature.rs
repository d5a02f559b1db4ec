//! Draws the bundled example caricature (assets/example/caricature.png) and
//! writes its 68 landmarks (assets/example/caricature.txt). Everything is
//! made here from a parametric cartoon face: no third-party art.
//!
//! `cargo run --example make_example_caricature`

use std::f64::consts::PI;
use std::path::PathBuf;

use image::{Rgba, RgbaImage};

type P = [f64; 2];

/// The 68 landmarks of the cartoon, in iBUG order (pixels, y down).
fn landmarks() -> Vec<P> {
    let mut pts = Vec::with_capacity(68);
    // Jaw 0-16: a long-chinned egg, from the face's right temple (image left)
    // round the chin to the left temple.
    let (cx, cy) = (256.0, 250.0);
    for k in 0..17 {
        let t = PI - k as f64 * PI / 16.0;
        let ry = if t.sin() > 0.0 { 205.0 } else { 150.0 };
        let rx = 142.0 - 22.0 * t.sin().powi(4);
        pts.push([cx + rx * t.cos(), cy + ry * t.sin() * 1.0]);
    }
    // Brows 17-21 (image left), 22-26 (image right): high, arched.
    for k in 0..5 {
        let u = k as f64 / 4.0;
        pts.push([
            148.0 + 86.0 * u,
            172.0 - 22.0 * (PI * (0.15 + 0.7 * u)).sin() + 6.0 * u,
        ]);
    }
    for k in 0..5 {
        let u = k as f64 / 4.0;
        pts.push([
            278.0 + 86.0 * u,
            178.0 - 22.0 * (PI * (0.15 + 0.7 * (1.0 - u))).sin() - 6.0 * (1.0 - u),
        ]);
    }
    // Nose bridge 27-30: a long nose.
    for k in 0..4 {
        pts.push([256.0, 205.0 + 34.0 * k as f64]);
    }
    // Nose base 31-35: a wide bulb.
    for k in 0..5 {
        let u = k as f64 / 4.0 - 0.5;
        pts.push([256.0 + 96.0 * u, 318.0 + 14.0 * (1.0 - 4.0 * u * u)]);
    }
    // Eyes 36-41 and 42-47: small, round.
    // Both eyes start at their image-left corner (36: outer corner of the
    // face's right eye, 42: inner corner of the left eye) and go over the top.
    let eye = |cx: f64, cy: f64| -> Vec<P> {
        let (rx, ry) = (27.0, 15.0);
        let order = [
            PI,
            2.0 * PI / 3.0,
            PI / 3.0,
            0.0,
            -PI / 3.0,
            -2.0 * PI / 3.0,
        ];
        order
            .iter()
            .map(|&t| [cx + rx * t.cos(), cy - ry * t.sin()])
            .collect()
    };
    pts.extend(eye(196.0, 222.0));
    pts.extend(eye(316.0, 222.0));
    // Outer lips 48-59: a big grin.
    let (mx, my, mw) = (256.0, 392.0, 86.0);
    for k in 0..7 {
        let u = k as f64 / 6.0;
        let x = mx - mw + 2.0 * mw * u;
        // Upper lip: raised towards the middle, with a dip (the cupid's bow) at 51.
        let bow = if k == 3 { 6.0 } else { 0.0 };
        pts.push([
            x,
            my - 18.0 * (PI * u).sin() - 12.0 * (1.0 - (2.0 * u - 1.0).abs()).sqrt() + bow,
        ]);
    }
    for k in 1..6 {
        let u = 1.0 - k as f64 / 6.0;
        pts.push([mx - mw + 2.0 * mw * u, my + 40.0 * (PI * u).sin()]);
    }
    // Inner lips 60-67: an open mouth.
    for k in 0..5 {
        let u = k as f64 / 4.0;
        pts.push([
            mx - 0.8 * mw + 1.6 * mw * u,
            my + 4.0 - 6.0 * (PI * u).sin(),
        ]);
    }
    for k in 1..4 {
        let u = 1.0 - k as f64 / 4.0;
        pts.push([
            mx - 0.8 * mw + 1.6 * mw * u,
            my + 4.0 + 24.0 * (PI * u).sin(),
        ]);
    }
    assert_eq!(pts.len(), 68);
    pts
}

fn blend(img: &mut RgbaImage, x: i64, y: i64, c: [u8; 3], a: f64) {
    if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    for (channel, target) in p.0.iter_mut().zip(c) {
        *channel = (*channel as f64 * (1.0 - a) + target as f64 * a).round() as u8;
    }
}

/// Fills a polygon (even-odd, with 4x4 supersampling at the edges).
fn fill(img: &mut RgbaImage, poly: &[P], c: [u8; 3]) {
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in poly {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let inside = |x: f64, y: f64| {
        let mut c = false;
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
                c = !c;
            }
        }
        c
    };
    for y in y0.floor() as i64..=y1.ceil() as i64 {
        for x in x0.floor() as i64..=x1.ceil() as i64 {
            let mut n = 0;
            for sy in 0..4 {
                for sx in 0..4 {
                    if inside(
                        x as f64 + (sx as f64 + 0.5) / 4.0,
                        y as f64 + (sy as f64 + 0.5) / 4.0,
                    ) {
                        n += 1;
                    }
                }
            }
            if n > 0 {
                blend(img, x, y, c, n as f64 / 16.0);
            }
        }
    }
}

/// A stroke of width `w` along a polyline (round joins).
fn stroke(img: &mut RgbaImage, line: &[P], w: f64, c: [u8; 3], closed: bool) {
    let n = line.len();
    let segs = if closed { n } else { n - 1 };
    let mut cover = std::collections::HashMap::<(i64, i64), f64>::new();
    for i in 0..segs {
        let (a, b) = (line[i], line[(i + 1) % n]);
        let (x0, x1) = (a[0].min(b[0]) - w, a[0].max(b[0]) + w);
        let (y0, y1) = (a[1].min(b[1]) - w, a[1].max(b[1]) + w);
        for y in y0.floor() as i64..=y1.ceil() as i64 {
            for x in x0.floor() as i64..=x1.ceil() as i64 {
                let p = [x as f64 + 0.5, y as f64 + 0.5];
                let d = [b[0] - a[0], b[1] - a[1]];
                let len2 = (d[0] * d[0] + d[1] * d[1]).max(1e-12);
                let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
                let q = [a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]];
                let dist = (q[0] * q[0] + q[1] * q[1]).sqrt();
                let alpha = (0.5 * w - dist + 0.5).clamp(0.0, 1.0);
                let e = cover.entry((x, y)).or_insert(0.0);
                *e = e.max(alpha);
            }
        }
    }
    for ((x, y), a) in cover {
        blend(img, x, y, c, a);
    }
}

fn ellipse(cx: f64, cy: f64, rx: f64, ry: f64, n: usize) -> Vec<P> {
    (0..n)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / n as f64;
            [cx + rx * t.cos(), cy + ry * t.sin()]
        })
        .collect()
}

fn main() {
    let pts = landmarks();
    let (w, h) = (512u32, 640u32);
    let mut img = RgbaImage::from_fn(w, h, |_, y| {
        let t = y as f64 / h as f64;
        let c = [238.0 - 30.0 * t, 232.0 - 20.0 * t, 214.0 + 10.0 * t];
        Rgba([c[0] as u8, c[1] as u8, c[2] as u8, 255])
    });
    let ink = [40, 30, 35];
    // Ears, hair, face.
    fill(
        &mut img,
        &ellipse(108.0, 262.0, 26.0, 44.0, 48),
        [233, 180, 150],
    );
    fill(
        &mut img,
        &ellipse(404.0, 262.0, 26.0, 44.0, 48),
        [233, 180, 150],
    );
    stroke(
        &mut img,
        &ellipse(108.0, 262.0, 26.0, 44.0, 48),
        3.0,
        ink,
        true,
    );
    stroke(
        &mut img,
        &ellipse(404.0, 262.0, 26.0, 44.0, 48),
        3.0,
        ink,
        true,
    );
    let mut face: Vec<P> = pts[..17].to_vec();
    for k in 1..16 {
        let t = k as f64 * PI / 16.0;
        face.push([256.0 + 144.0 * t.cos(), 250.0 - 170.0 * t.sin()]);
    }
    fill(&mut img, &face, [240, 192, 160]);
    let hair: Vec<P> = (0..=24)
        .map(|k| {
            let t = PI + k as f64 * PI / 24.0;
            [
                256.0 + 160.0 * t.cos(),
                205.0 + 150.0 * t.sin() + 14.0 * (6.0 * t).sin(),
            ]
        })
        .chain((0..=12).map(|k| {
            let t = k as f64 * PI / 12.0;
            [256.0 + 150.0 * t.cos(), 150.0 - 40.0 * t.sin()]
        }))
        .collect();
    fill(&mut img, &hair, [92, 58, 40]);
    stroke(&mut img, &pts[..17], 4.0, ink, false);
    // Cheeks.
    fill(
        &mut img,
        &ellipse(170.0, 320.0, 30.0, 18.0, 40),
        [236, 160, 140],
    );
    fill(
        &mut img,
        &ellipse(342.0, 320.0, 30.0, 18.0, 40),
        [236, 160, 140],
    );
    // Brows.
    stroke(&mut img, &pts[17..22], 9.0, [70, 45, 30], false);
    stroke(&mut img, &pts[22..27], 9.0, [70, 45, 30], false);
    // Eyes.
    for e in [&pts[36..42], &pts[42..48]] {
        fill(&mut img, e, [250, 250, 250]);
        let c = [
            (e[1][0] + e[2][0] + e[4][0] + e[5][0]) / 4.0,
            (e[0][1] + e[3][1]) / 2.0,
        ];
        fill(&mut img, &ellipse(c[0], c[1], 9.0, 9.0, 24), [60, 90, 60]);
        fill(&mut img, &ellipse(c[0], c[1], 4.0, 4.0, 16), [10, 10, 10]);
        stroke(&mut img, e, 3.0, ink, true);
    }
    // Nose.
    let nose: Vec<P> = vec![
        pts[27],
        [pts[31][0] + 6.0, pts[30][1]],
        pts[31],
        pts[32],
        pts[33],
        pts[34],
        pts[35],
        [pts[35][0] - 6.0, pts[30][1]],
    ];
    fill(&mut img, &nose, [226, 170, 140]);
    stroke(
        &mut img,
        &[pts[31], pts[32], pts[33], pts[34], pts[35]],
        3.5,
        ink,
        false,
    );
    stroke(
        &mut img,
        &[pts[27], [pts[31][0] + 10.0, pts[30][1] - 6.0], pts[31]],
        2.5,
        ink,
        false,
    );
    // Mouth.
    fill(&mut img, &pts[48..60], [190, 60, 70]);
    fill(&mut img, &pts[60..68], [90, 25, 35]);
    let teeth: Vec<P> = pts[60..65]
        .iter()
        .copied()
        .chain([
            [pts[64][0] - 10.0, pts[64][1] + 8.0],
            [pts[60][0] + 10.0, pts[60][1] + 8.0],
        ])
        .collect();
    fill(&mut img, &teeth, [245, 245, 240]);
    stroke(&mut img, &pts[48..60], 3.5, ink, true);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/example");
    std::fs::create_dir_all(&dir).expect("assets folder");
    img.save(dir.join("caricature.png")).expect("write PNG");
    let text: String = pts
        .iter()
        .map(|p| format!("{:.2} {:.2}\n", p[0], p[1]))
        .collect();
    std::fs::write(dir.join("caricature.txt"), text).expect("write landmarks");
    println!("wrote {}", dir.display());
}
