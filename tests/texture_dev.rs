//! The head's texture on the ten dev caricatures: no colour from a
//! drawing's plain background (above the brows the face outline's forehead
//! can reach past the drawn head, and on white-ground drawings it baked a
//! white arc over the crown); no triangle of any written object jumps
//! across its texture (the seams' vertices are split); the unseen skin
//! continues the seen skin beside it.

mod common;

use std::sync::OnceLock;

use caricature3d::fitting::background::{BACKGROUND_TOLERANCE, Background};
use caricature3d::fitting::skin::{delta_e76, srgb_to_lab};
use caricature3d::fitting::texture::{
    TEXTURE_SIZE, TextureBake, bake_texture, bake_texture_layers, cylindrical_uv,
};
use caricature3d::fitting::{FitPrecomputation, FitResult, FitSettings, fit};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::{assemble_head, write_assembled_with_targets};

/// A dev caricature fitted as `fit` does.
struct Fitted {
    n: u32,
    image: image::RgbaImage,
    result: FitResult,
}

/// The ten fits, made once for all the tests of this file.
fn fit_all() -> &'static [Fitted] {
    static FITTED: OnceLock<Vec<Fitted>> = OnceLock::new();
    FITTED.get_or_init(|| {
        let space = common::space();
        let pre = FitPrecomputation::new(space);
        common::DEV_IDS
            .iter()
            .map(|&n| {
                let (img, lmk) = common::dev_caricature(n);
                let image = load_image(&img).unwrap();
                let landmarks = Landmarks::read(&lmk).unwrap();
                let size = [image.width(), image.height()];
                let settings = FitSettings::default();
                let result =
                    fit(space, &pre, &landmarks, size, &settings, None, &|| false).unwrap();
                Fitted { n, image, result }
            })
            .collect()
    })
}

/// The widest extent in u or v of each triangle's texture coordinates.
fn spans(uv: &[[f32; 2]], triangles: &[[u32; 3]]) -> Vec<f32> {
    triangles
        .iter()
        .map(|t| {
            let c = t.map(|k| uv[k as usize]);
            let span =
                |i: usize| c[0][i].max(c[1][i]).max(c[2][i]) - c[0][i].min(c[1][i]).min(c[2][i]);
            span(0).max(span(1))
        })
        .collect()
}

/// An OBJ object's name, `vt` coordinates and faces' `vt` indices.
type ObjTexture = (String, Vec<[f32; 2]>, Vec<[u32; 3]>);

/// Per object of an OBJ file, its name, `vt` coordinates and the `vt`
/// indices of its faces (0-based within the object).
fn obj_texture_triangles(text: &str) -> Vec<ObjTexture> {
    let mut objects: Vec<ObjTexture> = Vec::new();
    let mut vt_base = 0usize;
    let mut vt_total = 0usize;
    for line in text.lines() {
        if let Some(name) = line.strip_prefix("o ") {
            vt_base = vt_total;
            objects.push((name.to_string(), Vec::new(), Vec::new()));
        } else if let Some(rest) = line.strip_prefix("vt ") {
            let v: Vec<f32> = rest.split(' ').map(|x| x.parse().unwrap()).collect();
            objects.last_mut().unwrap().1.push([v[0], v[1]]);
            vt_total += 1;
        } else if let Some(rest) = line.strip_prefix("f ") {
            let corners: Vec<&str> = rest.split(' ').collect();
            let vt: Vec<&str> = corners
                .iter()
                .map(|c| c.split('/').nth(1).unwrap())
                .collect();
            if vt.iter().all(|t| !t.is_empty()) {
                let t: Vec<u32> = vt
                    .iter()
                    .map(|t| (t.parse::<usize>().unwrap() - 1 - vt_base) as u32)
                    .collect();
                objects.last_mut().unwrap().2.push([t[0], t[1], t[2]]);
            }
        }
    }
    objects
}

/// In every object of a .glb and an .obj written for the ten dev
/// caricatures, no triangle's texture coordinates span more than a quarter
/// of its texture. The cylinder's seam down the back of the head (106
/// head triangles spanned the whole texture) and the eyeballs' back poles
/// (44 triangles each) get split vertices; in the .glb the head's vertex
/// k < 11248 is still ICT vertex k, the copies after it.
#[test]
fn no_triangle_jumps_across_its_texture() {
    let space = common::space();
    let parts = PartsModel::new(common::face_model()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for f in fit_all() {
        let head = assemble_head(space, Some(&parts), &f.result, &f.image, 1.0).unwrap();
        let glb = dir.path().join(format!("{}.glb", f.n));
        let obj = dir.path().join(format!("{}.obj", f.n));
        write_assembled_with_targets(&head, None, &glb).unwrap();
        write_assembled_with_targets(&head, None, &obj).unwrap();
        let (doc, bin) = common::glb::parts(&glb);
        let meshes = common::glb::textured_meshes(&doc, &bin);
        assert_eq!(meshes.len(), head.objects.len());
        let mut textured = 0;
        for (name, uv, triangles) in &meshes {
            let Some(uv) = uv else { continue };
            textured += 1;
            let widest = spans(uv, triangles).into_iter().fold(0.0, f32::max);
            assert!(
                widest <= 0.25,
                "dev {}: .glb {name}: a triangle spans {widest}",
                f.n
            );
        }
        assert!(
            textured >= 3,
            "dev {}: the head and the eyeballs are textured",
            f.n
        );
        // The head's own vertices first, in ICT's order (glTF in metres).
        let head_positions = common::glb::floats(&doc, &bin, 0);
        assert!(
            head_positions.len() / 3 > 11248,
            "dev {}: the seam's copies follow",
            f.n
        );
        for (k, p) in head.objects[0].positions.iter().enumerate().step_by(97) {
            for i in 0..3 {
                assert!((head_positions[3 * k + i] as f64 - p[i] * 0.01).abs() < 1e-6);
            }
        }
        let text = std::fs::read_to_string(&obj).unwrap();
        assert_eq!(
            text.lines().filter(|l| l.starts_with("v ")).count(),
            head.objects
                .iter()
                .map(|o| o.positions.len())
                .sum::<usize>(),
            "the OBJ's vertices stay the objects' own"
        );
        for (name, uv, triangles) in obj_texture_triangles(&text) {
            if triangles.is_empty() {
                continue;
            }
            let widest = spans(&uv, &triangles).into_iter().fold(0.0, f32::max);
            assert!(
                widest <= 0.25,
                "dev {}: .obj {name}: a triangle spans {widest}",
                f.n
            );
        }
    }
}

/// The texture's layers of dev caricature `f` ([`bake_texture_layers`]).
fn layers(f: &Fitted) -> TextureBake {
    let space = common::space();
    let reference = &space.reference().positions;
    bake_texture_layers(reference, &space.reference().triangles, &f.result, &f.image)
}

/// The unseen texels joined to the back of the head (the texel at the
/// middle of the seam) through unseen texels, the texture's columns
/// wrapping: what lies around the face, not the holes inside it (the lids'
/// and nostrils' insides, which the camera does not see either).
fn unseen_around_the_face(bake: &TextureBake) -> Vec<bool> {
    let size = TEXTURE_SIZE as usize;
    let mut outer = vec![false; size * size];
    let start = (size / 2) * size;
    assert_eq!(bake.seen[start], 0.0, "the back of the head is unseen");
    let mut stack = vec![start];
    outer[start] = true;
    while let Some(k) = stack.pop() {
        let (x, y) = (k % size, k / size);
        let left = y * size + (x + size - 1) % size;
        let right = y * size + (x + 1) % size;
        let mut next = vec![left, right];
        if y > 0 {
            next.push(k - size);
        }
        if y + 1 < size {
            next.push(k + size);
        }
        for j in next {
            if !outer[j] && bake.seen[j] == 0.0 {
                outer[j] = true;
                stack.push(j);
            }
        }
    }
    outer
}

/// Between the seen skin at the face's edge and the unseen skin next to
/// it, the mean colour difference along the boundary is at most CIE76
/// delta E 5 on every dev caricature: for each unseen texel around the face
/// beside a seen one, the mean of the seen skin texels nearest it (the
/// smallest window of 4 to 32 texels that holds 20 of them) against the
/// mean of the unseen texels within 4. With the unseen skin taking the mean
/// of everything seen (hair, brows and lips included) beyond 32 texels, the
/// back of pale heads was browner than the face.
#[test]
fn unseen_skin_continues_the_seen_skin() {
    let size = TEXTURE_SIZE as usize;
    let mut failures = Vec::new();
    for f in fit_all() {
        let bake = layers(f);
        let lab: Vec<[f64; 3]> = bake
            .texture
            .pixels()
            .map(|p| srgb_to_lab([p.0[0] as f64, p.0[1] as f64, p.0[2] as f64]))
            .collect();
        let outer = unseen_around_the_face(&bake);
        let window = |x: usize, y: usize, r: usize| {
            (y.saturating_sub(r)..=(y + r).min(size - 1)).flat_map(move |j| {
                (x.saturating_sub(r)..=(x + r).min(size - 1)).map(move |i| j * size + i)
            })
        };
        let mean_of = |texels: &[usize]| -> [f64; 3] {
            std::array::from_fn(|i| {
                texels.iter().map(|&j| lab[j][i]).sum::<f64>() / texels.len() as f64
            })
        };
        let (mut sum, mut count) = (0.0, 0usize);
        for y in 0..size {
            for x in 0..size {
                let k = y * size + x;
                if !outer[k] || !window(x, y, 1).any(|j| bake.seen[j] > 0.0) {
                    continue;
                }
                // The seen skin nearest the boundary: the smallest window
                // (4 to 32 texels) holding 20 of its texels.
                let Some(skin) = (4..=32)
                    .step_by(4)
                    .map(|r| {
                        window(x, y, r)
                            .filter(|&j| bake.skin[j])
                            .collect::<Vec<_>>()
                    })
                    .find(|skin| skin.len() >= 20)
                else {
                    continue;
                };
                let unseen: Vec<usize> = window(x, y, 4).filter(|&j| outer[j]).collect();
                sum += delta_e76(mean_of(&skin), mean_of(&unseen));
                count += 1;
            }
        }
        let mean = sum / count.max(1) as f64;
        eprintln!(
            "dev {}: boundary delta E {mean:.2} over {count} texels",
            f.n
        );
        if count <= 100 || mean > 5.0 {
            failures.push((f.n, count, mean));
        }
    }
    assert!(
        failures.is_empty(),
        "(dev, boundary texels, mean delta E) over 5 or with too few texels: {failures:?}"
    );
}

/// Dev caricatures 13 and 21 are drawn on white with skin darker than it:
/// texels of the white ground above the brows (texture rows above the
/// brows' rows) were 5319 and 14350 before the background was left out;
/// a few stray texels may be the drawing's own highlights.
#[test]
fn no_white_ground_lands_above_the_brows() {
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let reference = &space.reference().positions;
    let lm = space.landmark_sets().landmarks;
    let uv = cylindrical_uv(reference);
    let brow_row = (17..27)
        .map(|k| ((1.0 - uv[lm[k] as usize][1]) * TEXTURE_SIZE as f32) as u32)
        .min()
        .unwrap();
    for n in [13, 21] {
        let (image_path, txt) = common::dev_caricature(n);
        let image = image::open(&image_path).unwrap().to_rgba8();
        assert!(Background::of(&image).is_some(), "dev {n}: a plain ground");
        let landmarks = Landmarks::read(&txt).unwrap();
        let size = [image.width(), image.height()];
        let settings = FitSettings::default();
        let r = fit(space, &pre, &landmarks, size, &settings, None, &|| false).unwrap();
        let (_, texture) = bake_texture(reference, &space.reference().triangles, &r, &image);
        let white = texture
            .enumerate_pixels()
            .filter(|(_, y, p)| {
                let d: f64 = (0..3).map(|k| (255.0 - p.0[k] as f64).powi(2)).sum();
                *y < brow_row && d.sqrt() <= BACKGROUND_TOLERANCE
            })
            .count();
        assert!(
            white <= 50,
            "dev {n}: {white} texels of the white ground above the brows"
        );
    }
}
