//! The texture of a fitted caricature, baked from the image.
//!
//! Texture coordinates are a fixed cylindrical unwrap of the reference head
//! about a vertical axis through its middle (`u = 1/2 + atan2(x, z) / 2 pi`
//! about it, `v` = height; [`cylindrical_uv`]), so the face sits in the
//! middle of the texture and the cylinder's seam runs down the back of the
//! head and neck. Each texel is baked from the surface point it
//! covers: the point is projected with the fitted camera and takes the
//! image's colour where the image sees it (facing the camera and not hidden,
//! by a depth buffer in image space); elsewhere, and blended near the
//! outline, it takes its mirror texel's colour where the other side of the
//! face is seen, and beyond that the seen skin's colour carried outwards
//! (`texture_fill`, push-pull, from skin texels only: [`super::skin`]). Image
//! colours are taken only inside the drawn face (the jaw line closed over
//! the forehead, above the brows), and above the brows not from the
//! drawing's plain background ([`super::background`]), so the drawing's
//! background does not land on the neck, the hair line or the crown. The
//! seam and the unseen back of the head are therefore the fill, not image
//! colours smeared across the head.

use glam::{DVec2, DVec3};

use super::FitResult;
use super::outline_weight::OutlineWeight;
use super::skin::SkinModel;
use super::texture_mirror::{BakedBand, MirroredBand, mean_of_sources, mirror_band};
use crate::io::image_file::sample_bilinear;
use crate::landmarks::{pixel_centre, pixel_containing};
use crate::mesh::vertex_normals;

/// Side of the baked texture (pixels).
pub const TEXTURE_SIZE: u32 = 1024;

/// Height bins over which the unwrap's axis follows the head's middle.
pub const AXIS_BINS: usize = 24;

/// Per-vertex texture coordinates (u right, v up, [0, 1]) of the cylindrical
/// unwrap of `reference` (shape n, cm): `u = 1/2 + atan2(x - a_x, z - a_z) /
/// 2 pi` about a vertical axis `a(y)` that follows the head's middle, `v`
/// the height. `a(y)` is the mean `(x, z)` of the vertices in each of
/// [`AXIS_BINS`] slabs of height (smoothed, linear between slab centres),
/// its `x` the whole head's mean (the left-right symmetric reference's
/// mid-plane, so that the mirror of a point at `u` lies at `1 - u`):
/// at the face's height it lies near the whole head's centroid, so the face
/// keeps its share of the texture, and below the jaw in the middle of the
/// neck. One axis through the centroid (z = 5.7 cm on ICT's head) lay in
/// front of the throat (z = 5.2-5.4 cm): the seam cut down the front of the
/// neck, and 62 triangles there spanned the whole texture: lines from the
/// chin down and across the neck in every render.
pub fn cylindrical_uv(reference: &[DVec3]) -> Vec<[f32; 2]> {
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in reference {
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    let h = (y1 - y0).max(1e-12);
    let axis = unwrap_axis(reference, y0, h);
    reference
        .iter()
        .map(|p| {
            let v = (p.y - y0) / h;
            let a = axis(v);
            let theta = (p.x - a.x).atan2(p.z - a.y);
            let u = 0.5 + theta / (2.0 * std::f64::consts::PI);
            [u.clamp(0.0, 1.0) as f32, v.clamp(0.0, 1.0) as f32]
        })
        .collect()
}

/// The axis `(x, z)` (cm) of [`cylindrical_uv`] at relative height `v`
/// ([0, 1] from `y0` over `h`).
fn unwrap_axis(reference: &[DVec3], y0: f64, h: f64) -> impl Fn(f64) -> DVec2 {
    let bin_of = |y: f64| ((((y - y0) / h) * AXIS_BINS as f64) as usize).min(AXIS_BINS - 1);
    let mut sum = [DVec2::ZERO; AXIS_BINS];
    let mut count = [0usize; AXIS_BINS];
    for p in reference {
        let b = bin_of(p.y);
        sum[b] += DVec2::new(p.x, p.z);
        count[b] += 1;
    }
    let n = reference.len().max(1) as f64;
    let centroid = reference
        .iter()
        .fold(DVec2::ZERO, |acc, p| acc + DVec2::new(p.x, p.z))
        / n;
    // Its x is the head's mid-plane at every height, so that mirrored
    // points have mirrored coordinates (u -> 1 - u).
    let mut mean: Vec<DVec2> = (0..AXIS_BINS)
        .map(|b| {
            let mean = if count[b] > 0 {
                sum[b] / count[b] as f64
            } else {
                centroid
            };
            DVec2::new(centroid.x, mean.y)
        })
        .collect();
    // Smoothed by [1 2 1] / 4 twice, the ends kept.
    for _ in 0..2 {
        let before = mean.clone();
        for b in 1..AXIS_BINS - 1 {
            mean[b] = (before[b - 1] + 2.0 * before[b] + before[b + 1]) / 4.0;
        }
    }
    move |v: f64| {
        let x = (v * AXIS_BINS as f64 - 0.5).clamp(0.0, (AXIS_BINS - 1) as f64);
        // x >= 0, where truncation is floor (a library call in the baseline
        // x86-64 build).
        let b = (x as usize).min(AXIS_BINS - 2);
        let t = x - b as f64;
        mean[b] * (1.0 - t) + mean[b + 1] * t
    }
}

/// The drawn face's outline (image pixels): the jaw line (landmarks 0-16)
/// closed by the brows (26 back to 17) raised by half the brow-to-chin height.
pub fn face_outline(landmarks_px: &[[f64; 2]]) -> Vec<DVec2> {
    let p = |k: usize| DVec2::from(landmarks_px[k]);
    let brows = (17..27).map(p).sum::<DVec2>() / 10.0;
    let lift = 0.5 * (p(8) - brows).length();
    let up = (brows - p(8)).normalize_or(DVec2::new(0.0, -1.0));
    let mut outline: Vec<DVec2> = (0..17).map(p).collect();
    outline.extend((17..27).rev().map(|k| p(k) + up * lift));
    outline
}

fn edge(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// The triangles no texel of which can take an image colour, so that the
/// bake leaves them to the fill without rasterising them (the texture is
/// the same bytes): those whose projection (`projected`, image pixels)
/// lies wholly outside the outline's bounding box, and those facing away
/// from the camera at all three corners with unit corner normals at most 90
/// degrees apart. For the latter a texel's interpolated normal (barycentric
/// weights summing to 1, none below `-tol`, so at most two negative) has
/// `|sum w n|^2 >= 1/3 - 4.1 tol` and `(sum w n) . towards <= 2 tol`, so it
/// faces the camera by at most `2 tol / 0.55`, below the 0.05 where the
/// facing weight starts, while `tol < 0.005`.
fn unseen_triangles(
    triangles: &[[u32; 3]],
    normals: &[DVec3],
    towards: DVec3,
    projected: &[DVec2],
    outline: &[DVec2],
    tol: f64,
) -> Vec<bool> {
    let (lo, hi) = outline.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| i as usize);
            let (pa, pb, pc) = (projected[a], projected[b], projected[c]);
            let (p_lo, p_hi) = (pa.min(pb).min(pc), pa.max(pb).max(pc));
            if p_hi.x < lo.x || p_lo.x > hi.x || p_hi.y < lo.y || p_lo.y > hi.y {
                return true;
            }
            let n = [normals[a], normals[b], normals[c]];
            tol < 0.005
                && n.iter().all(|v| (v.length_squared() - 1.0).abs() < 1e-9)
                && n.iter().all(|v| v.dot(towards) <= 0.0)
                && n[0].dot(n[1]) >= 0.0
                && n[1].dot(n[2]) >= 0.0
                && n[0].dot(n[2]) >= 0.0
        })
        .collect()
}

/// `c.round() as u8` for `c >= 0` (half away from zero, saturating at
/// 255) without `f64::round`, which the baseline x86-64 build calls as a
/// library routine: three per texel were 17% of the bake's instructions.
#[inline]
fn round_to_u8(c: f64) -> u8 {
    let whole = c as u64;
    let up = c - whole as f64 >= 0.5;
    (whole + up as u64).min(255) as u8
}

/// Rows per band of the bake's passes (the depth buffer's image rows, the
/// texture's rows), dealt to the threads in turn.
const BAND_ROWS: usize = 32;

/// Per band of `band_rows` rows of a grid of `rows` rows, the triangles (in
/// order) whose rows `[y0, y1]` (`ranges`, per triangle; `None`: not drawn)
/// meet it.
fn triangles_by_band(
    ranges: impl Iterator<Item = Option<[usize; 2]>>,
    rows: usize,
    band_rows: usize,
) -> Vec<Vec<u32>> {
    let mut bands = vec![Vec::new(); rows.div_ceil(band_rows)];
    for (t, range) in ranges.enumerate() {
        if let Some([y0, y1]) = range.filter(|[y0, y1]| y0 <= y1 && *y0 < rows) {
            for band in &mut bands[y0 / band_rows..=y1.min(rows - 1) / band_rows] {
                band.push(t as u32);
            }
        }
    }
    bands
}

/// The pixels of a `w x h` grid (pixel `x` spanning `[x, x + 1)`) that
/// the bounding box of `corners` (grid units) touches, as inclusive column
/// and row ranges `([x0, x1], [y0, y1])`, clipped to the grid; `None` where
/// the box lies wholly left of or above it (a range may still be empty,
/// `x0 > x1`, where it lies right of or below it).
fn pixel_box(corners: [DVec2; 3], [w, h]: [usize; 2]) -> Option<([usize; 2], [usize; 2])> {
    let [a, b, c] = corners;
    let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
    let x0 = lo.x.floor().max(0.0) as usize;
    let x1 = (hi.x.ceil() as isize).min(w as isize - 1);
    let y0 = lo.y.floor().max(0.0) as usize;
    let y1 = (hi.y.ceil() as isize).min(h as isize - 1);
    (x1 >= 0 && y1 >= 0).then_some(([x0, x1 as usize], [y0, y1 as usize]))
}

/// The depth buffer of the fitted head in image space (shape `iw x ih`,
/// row-major; `depth` per vertex, larger nearer the viewer;
/// `NEG_INFINITY` where no triangle covers a pixel's centre): per pixel the
/// largest depth of the triangles (`proj`: the vertices in image pixels)
/// covering its centre, in bands of rows dealt to `threads` threads (a
/// maximum, so the same values however the work is split).
fn depth_buffer(
    triangles: &[[u32; 3]],
    proj: &[DVec2],
    depth: &[f64],
    [iw, ih]: [usize; 2],
    threads: usize,
) -> Vec<f64> {
    let mut zbuf = vec![f64::NEG_INFINITY; iw * ih];
    if iw == 0 || ih == 0 {
        return zbuf;
    }
    type Covered = (f64, [usize; 2], [usize; 2]);
    let covered: Vec<Option<Covered>> = triangles
        .iter()
        .map(|t| {
            let [pa, pb, pc] = t.map(|i| proj[i as usize]);
            let area = edge(pa, pb, pc);
            if area.abs() < 1e-12 {
                return None;
            }
            pixel_box([pa, pb, pc], [iw, ih]).map(|(columns, rows)| (area, columns, rows))
        })
        .collect();
    let by_band = triangles_by_band(covered.iter().map(|c| c.map(|c| c.2)), ih, BAND_ROWS);
    let bands: Vec<_> = zbuf
        .chunks_mut(BAND_ROWS * iw)
        .zip(&by_band)
        .enumerate()
        .collect();
    crate::util::map_parts_dealt(bands, threads, |(band, (zbuf, list))| {
        let first_row = band * BAND_ROWS;
        let last_row = first_row + zbuf.len() / iw - 1;
        for &t in list {
            let (area, [x0, x1], [y0, y1]) = covered[t as usize].expect("listed");
            let [a, b, c] = triangles[t as usize].map(|i| i as usize);
            let (pa, pb, pc) = (proj[a], proj[b], proj[c]);
            for y in y0.max(first_row)..=y1.min(last_row) {
                for x in x0..=x1 {
                    let p = DVec2::from(pixel_centre(x as u32, y as u32));
                    let (wa, wb, wc) = (
                        edge(pb, pc, p) / area,
                        edge(pc, pa, p) / area,
                        edge(pa, pb, p) / area,
                    );
                    if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                        continue;
                    }
                    let d = wa * depth[a] + wb * depth[b] + wc * depth[c];
                    let z = &mut zbuf[(y - first_row) * iw + x];
                    if d > *z {
                        *z = d;
                    }
                }
            }
        }
    });
    zbuf
}

/// Bakes the texture of `result` (its positions and camera) from `image`.
/// Returns the per-vertex texture coordinates and the RGBA texture.
pub fn bake_texture(
    reference: &[DVec3],
    triangles: &[[u32; 3]],
    result: &FitResult,
    image: &image::RgbaImage,
) -> (Vec<[f32; 2]>, image::RgbaImage) {
    let (uv, texture, _) = bake(reference, triangles, result, image);
    (uv, texture)
}

/// A baked texture with what it was made of, per texel (row-major, side
/// [`TEXTURE_SIZE`], row 0 at the top: v = 1).
#[derive(Clone, Debug)]
pub struct TextureBake {
    /// Per-vertex texture coordinates ([`cylindrical_uv`]).
    pub uv: Vec<[f32; 2]>,
    pub texture: image::RgbaImage,
    /// How much of the texel's colour comes from the image, its own side's
    /// or (through the mirror) the other's: 0 unseen, 1 seen in full.
    pub seen: Vec<f32>,
    /// Whether the texel is seen skin, one source of the unseen skin's fill.
    pub skin: Vec<bool>,
}

/// [`bake_texture`] with its layers. Each texel of the unwrap is seen from
/// its own side where the fitted camera sees it, and otherwise through its
/// mirror texel (`u -> 1 - u`: the reference is left-right symmetric about
/// the unwrap's axis, so the mirror texel covers the mirrored surface
/// point), blended by their weights (own colour `w c`, the mirror's
/// `(1 - w) w_m c_m`). What neither side sees takes the seen skin's
/// colour ([`SkinModel`]: cheeks, temples, neck; no hair, brows, eyes or
/// lips): the nearest seen skin's beside it, push-pull's further out
/// (`texture_fill`), so the unseen skin continues the skin beside it.
pub fn bake_texture_layers(
    reference: &[DVec3],
    triangles: &[[u32; 3]],
    result: &FitResult,
    image: &image::RgbaImage,
) -> TextureBake {
    let (uv, texture, mirrored) = bake(reference, triangles, result, image);
    let seen = mirrored
        .iter()
        .flat_map(|b| b.seen.iter().map(|&w| w as f32))
        .collect();
    let skin = mirrored
        .iter()
        .flat_map(|b| b.source.iter().map(|&s| s >= 1.0))
        .collect();
    TextureBake {
        uv,
        texture,
        seen,
        skin,
    }
}

/// The bake of [`bake_texture_layers`]: the coordinates, the texture and
/// the mirrored bands it was blended from.
fn bake(
    reference: &[DVec3],
    triangles: &[[u32; 3]],
    result: &FitResult,
    image: &image::RgbaImage,
) -> (Vec<[f32; 2]>, image::RgbaImage, Vec<MirroredBand>) {
    let uv = cylindrical_uv(reference);
    let skin_model = SkinModel::of(image, &result.projected_px);
    let positions = &result.positions;
    let cam = &result.camera;
    let (iw, ih) = (image.width() as usize, image.height() as usize);
    let towards = cam.towards_viewer();
    // Depth buffer in image space: larger depth is nearer the viewer.
    let proj: Vec<DVec2> = positions
        .iter()
        .map(|p| DVec2::from(cam.project(*p)))
        .collect();
    let depth: Vec<f64> = positions.iter().map(|p| p.dot(towards)).collect();
    let threads = crate::util::pass_threads();
    // The drawing's background (above the brows the outline's forehead may
    // reach past the drawn head: no colour from its plain ground there)
    // beside the depth buffer.
    let (zbuf, background) = crate::util::join(
        "bake-background",
        || depth_buffer(triangles, &proj, &depth, [iw, ih], threads),
        || super::background::Background::of(image),
    );
    let normals = vertex_normals(positions, triangles);
    let sample = |p: DVec2| sample_bilinear(image, [p.x, p.y]);
    let outline = face_outline(&result.projected_px);
    let feather = 0.03 * result.camera.scale * 18.0;
    let outline_weight = OutlineWeight::new(&outline, feather, [iw, ih]);
    let brows = (17..27)
        .map(|k| DVec2::from(result.projected_px[k]))
        .sum::<DVec2>()
        / 10.0;
    let up = (brows - DVec2::from(result.projected_px[8])).normalize_or(DVec2::new(0.0, -1.0));
    let on_background = |q: DVec2, pixel: [i64; 2]| {
        (q - brows).dot(up) > 0.0 && background.as_ref().is_some_and(|b| b.contains(pixel))
    };
    let size = TEXTURE_SIZE as usize;
    let tol = 0.01 * result.camera.scale.recip().max(0.0) + 1e-3;
    let depth_tol = 0.3; // cm: surface points this close behind the front surface count as seen
    let unseen = unseen_triangles(triangles, &normals, towards, &proj, &outline, tol);
    // Rasterise in texture space: per texel the visibility weight and colour,
    // in bands of BAND_ROWS rows dealt to the threads (`util::map_parts_dealt`:
    // the face covers a few of them, so two halves kept one core idle for
    // a third of the bake). Each texel's result depends on the triangles
    // alone, taken in order, so the texture does not depend on the bands.
    let uv_in_texels: Vec<DVec2> = uv
        .iter()
        .map(|t| DVec2::new(t[0] as f64 * size as f64, (1.0 - t[1] as f64) * size as f64))
        .collect();
    // Per triangle drawn: its corners, its doubled signed area and the
    // texels of its bounding box (columns, rows).
    type Drawn = ([usize; 3], f64, [usize; 2], [usize; 2]);
    let drawn: Vec<Option<Drawn>> = triangles
        .iter()
        .zip(&unseen)
        .map(|(t, &unseen)| {
            let [a, b, c] = t.map(|i| i as usize);
            let (ta, tb, tc) = (uv_in_texels[a], uv_in_texels[b], uv_in_texels[c]);
            // Triangles across the seam at the back wrap around the texture:
            // they stay uniform fill.
            let across_seam = (ta.x - tb.x)
                .abs()
                .max((tb.x - tc.x).abs())
                .max((ta.x - tc.x).abs())
                > 0.5 * size as f64;
            let area = edge(ta, tb, tc);
            if unseen || across_seam || area.abs() < 1e-12 {
                return None;
            }
            pixel_box([ta, tb, tc], [size, size])
                .map(|(columns, rows)| ([a, b, c], area, columns, rows))
        })
        .collect();
    let by_band = triangles_by_band(drawn.iter().map(|d| d.map(|d| d.3)), size, BAND_ROWS);
    let bands: Vec<(std::ops::Range<usize>, &[u32])> = by_band
        .iter()
        .enumerate()
        .map(|(k, list)| {
            (
                k * BAND_ROWS..((k + 1) * BAND_ROWS).min(size),
                list.as_slice(),
            )
        })
        .collect();
    let baked = crate::util::map_parts_dealt(bands, threads, |(rows, list)| {
        let mut colour = vec![[0.0f64; 3]; rows.len() * size];
        let mut weight = vec![-1.0f64; rows.len() * size];
        let mut skin = vec![false; rows.len() * size];
        let mut facing_of = vec![0.0f64; rows.len() * size];
        for &t in list {
            let ([a, b, c], area, [x0, x1], [y0, y1]) = drawn[t as usize].expect("listed");
            let (ta, tb, tc) = (uv_in_texels[a], uv_in_texels[b], uv_in_texels[c]);
            let (y0, y1) = (y0.max(rows.start), y1.min(rows.end - 1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                    let (wa, wb, wc) = (
                        edge(tb, tc, p) / area,
                        edge(tc, ta, p) / area,
                        edge(ta, tb, p) / area,
                    );
                    if wa < -tol || wb < -tol || wc < -tol {
                        continue;
                    }
                    let point = positions[a] * wa + positions[b] * wb + positions[c] * wc;
                    let normal =
                        (normals[a] * wa + normals[b] * wb + normals[c] * wc).normalize_or_zero();
                    let facing = normal.dot(towards);
                    let q = DVec2::from(cam.project(point));
                    let [qi, qj] = pixel_containing([q.x, q.y]);
                    let inside = qi >= 0 && qj >= 0 && qi < iw as i64 && qj < ih as i64;
                    let mut w = 0.0;
                    let facing_weight = ((facing - 0.05) / 0.25).clamp(0.0, 1.0);
                    if facing_weight > 0.0 && inside && !on_background(q, [qi, qj]) {
                        let zi = qj as usize * iw + qi as usize;
                        if point.dot(towards) >= zbuf[zi] - depth_tol {
                            w = facing_weight * outline_weight.at(q);
                        }
                    }
                    let k = (y - rows.start) * size + x;
                    if w > 0.0 {
                        let s = sample(q);
                        colour[k] = [s[0], s[1], s[2]];
                        skin[k] = skin_model.as_ref().is_none_or(|m| m.is_skin(q, colour[k]));
                        facing_of[k] = facing;
                    }
                    weight[k] = weight[k].max(w);
                }
            }
        }
        BakedBand {
            colour,
            weight,
            skin,
            facing: facing_of,
        }
    });
    // Each texel with its mirror's colour where its own side is not seen
    // in full: the mirror texel lies in the same row (band).
    let mirrored: Vec<MirroredBand> =
        crate::util::map_parts_dealt(baked.iter().collect(), threads, |band| {
            mirror_band(size, band)
        });
    // Without a skin model (no cheek pixels), every seen texel is a source.
    let far = match &skin_model {
        Some(m) => m.srgb,
        None => mean_of_sources(&mirrored).unwrap_or([200.0, 170.0, 150.0]),
    };
    let runs: Vec<(&[[f64; 3]], &[f64])> = mirrored
        .iter()
        .map(|b| (b.colour.as_slice(), b.source.as_slice()))
        .collect();
    // Carried all the way (the pyramid down to one cell): only skin is
    // carried, so no lips, brows or hair tint the neck and the crown.
    let carried = super::texture_fill::push_pull_fill(size, &runs, 1, far);
    // Each band's texels blended with the fill into its rows of the
    // texture, the bands dealt to the threads again.
    let mut tex = image::RgbaImage::new(TEXTURE_SIZE, TEXTURE_SIZE);
    let jobs: Vec<_> = tex
        .chunks_mut(BAND_ROWS * size * 4)
        .zip(&mirrored)
        .enumerate()
        .map(|(band, (rows, b))| (rows, &b.colour, &b.seen, band * BAND_ROWS))
        .collect();
    crate::util::map_parts_dealt(jobs, threads, |(rows, colour, seen, first_row)| {
        let lines = rows
            .chunks_exact_mut(size * 4)
            .zip(colour.chunks_exact(size))
            .zip(seen.chunks_exact(size));
        for (y, ((pixels, colour), seen)) in (first_row..).zip(lines) {
            let fill_row = carried.as_ref().map(|f| (f, f.row(size, y)));
            let texels = pixels.chunks_exact_mut(4).zip(colour).zip(seen);
            for (x, ((px, c), &w)) in texels.enumerate() {
                let fill = match &fill_row {
                    Some((f, row)) if w < 1.0 => f.at_row(size, x, row).map(|v| v as f64),
                    _ => far,
                };
                // Unseen (w = 0): `c w + fill (1 - w)` is the fill itself.
                let c: [f64; 3] = if w == 0.0 {
                    fill
                } else {
                    std::array::from_fn(|i| c[i] * w + fill[i] * (1.0 - w))
                };
                px.copy_from_slice(&[round_to_u8(c[0]), round_to_u8(c[1]), round_to_u8(c[2]), 255]);
            }
        }
    });
    (uv, tex, mirrored)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_to_bytes_matches_f64_round() {
        for k in 0..=600_000u32 {
            let c = k as f64 * 4.5e-4;
            assert_eq!(round_to_u8(c), c.round() as u8, "{c}");
        }
        for c in [
            0.0,
            0.5,
            1.5,
            2.499_999_999_999_999_6,
            254.5,
            255.0,
            255.49,
            300.0,
        ] {
            assert_eq!(round_to_u8(c), c.round() as u8, "{c}");
        }
    }
}
