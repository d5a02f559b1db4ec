//! The eyeballs' texture: the image's colours where the fitted camera sees
//! the eyeball through the drawn eye opening, a plain sclera colour
//! elsewhere.
//!
//! Texture layout (our own, not ICT's): each eyeball's surface is unwrapped
//! by the azimuthal equidistant projection about its reference forward axis
//! (+z) from its centre (the sclera's centroid): the angle `theta` from +z
//! is the radius (`0.24 theta / pi`), the angle about +z the direction; the
//! sclera's disc is centred at `(0.25, 0.5)`, the iris's at `(0.75, 0.5)`,
//! so the two surfaces never share texels and the front of the eye (what
//! the camera sees) is the middle of each disc.

use glam::{DVec2, DVec3};

use crate::fitting::Camera;
use crate::io::image_file::sample_bilinear;
use crate::mesh::uv_seams::SeamedUv;
use crate::mesh::vertex_normals;

/// Side of an eyeball texture (pixels).
pub const EYE_TEXTURE_SIZE: u32 = 512;
/// The sclera colour when the drawn eyes have no bright enough pixels (sRGB).
pub const OFF_WHITE: [u8; 3] = [238, 234, 226];
/// Drawn eye whites darker than this luminance (0-255) give way to [`OFF_WHITE`].
pub const MIN_SCLERA_LUMINANCE: f64 = 150.0;

/// An eyeball's texture coordinates and texture.
#[derive(Clone, Debug, PartialEq)]
pub struct EyeBake {
    /// Per vertex (u right, v up, [0, 1]).
    pub uv: Vec<[f32; 2]>,
    pub texture: image::RgbaImage,
}

/// The texture coordinates of an eyeball (reference positions, shape n, cm;
/// the first `sclera_vertices` are the sclera, the rest the iris).
pub fn eyeball_uv(reference: &[DVec3], sclera_vertices: usize) -> Vec<[f32; 2]> {
    let centre = eyeball_unwrap_centre(reference, sclera_vertices);
    reference
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let d = (*p - centre).normalize_or(DVec3::Z);
            azimuthal(d, d, k < sclera_vertices)
        })
        .collect()
}

/// A triangle of an eyeball's unwrap wider than this (texture widths)
/// lies around the back pole (the others, stretched towards the disc's
/// rim, span less on ICT's eyeball: 0.099 at most).
const BACK_POLE_SPAN: f32 = 0.1;

/// [`eyeball_uv`] with the back pole's seam split (shape: `triangles`
/// index `reference`): the unwrap is one disc per surface whose rim is the
/// single point behind the eyeball, so a triangle around that point spans
/// the disc (up to half the texture). Its corners take their
/// own distance from the front (`theta`) and the direction about the
/// forward axis of the triangle's centre, a thin sliver at the disc's rim.
pub fn eyeball_seamed_uv(
    reference: &[DVec3],
    sclera_vertices: usize,
    triangles: &[[u32; 3]],
) -> SeamedUv {
    let centre = eyeball_unwrap_centre(reference, sclera_vertices);
    let uv = eyeball_uv(reference, sclera_vertices);
    SeamedUv::from_corners(uv, triangles, |t, corners| {
        let u = corners.map(|c| c[0]);
        let v = corners.map(|c| c[1]);
        let span = (u[0].max(u[1]).max(u[2]) - u[0].min(u[1]).min(u[2]))
            .max(v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2]));
        if span <= BACK_POLE_SPAN {
            return corners;
        }
        let tri = triangles[t].map(|k| k as usize);
        let mid = tri.iter().map(|&k| reference[k]).sum::<DVec3>() / 3.0 - centre;
        tri.map(|k| {
            let d = (reference[k] - centre).normalize_or(DVec3::Z);
            azimuthal(d, mid, k < sclera_vertices)
        })
    })
}

/// The unwrap's centre: the sclera's centroid (cm).
fn eyeball_unwrap_centre(reference: &[DVec3], sclera_vertices: usize) -> DVec3 {
    let n = sclera_vertices.clamp(1, reference.len().max(1));
    reference[..n.min(reference.len())]
        .iter()
        .copied()
        .sum::<DVec3>()
        / n as f64
}

/// The azimuthal equidistant coordinates of unit direction `d` (its angle
/// from +z the radius), with the direction about +z taken from `about`
/// (`d` itself, or a triangle's centre at the back pole), in the sclera's
/// disc or the iris's.
fn azimuthal(d: DVec3, about: DVec3, sclera: bool) -> [f32; 2] {
    let theta = d.z.clamp(-1.0, 1.0).acos();
    let phi = about.y.atan2(about.x);
    let r = 0.24 * theta / std::f64::consts::PI;
    let c = if sclera { 0.25 } else { 0.75 };
    [(c + r * phi.cos()) as f32, (0.5 + r * phi.sin()) as f32]
}

pub use crate::geometry::polygon::inside_polygon;
use crate::geometry::polygon::pixels_inside_polygon;

/// The pixels of `image` inside `polygon` (image pixels, y down): their
/// luminance (0-255) and sRGB colour.
pub fn pixels_inside(image: &image::RgbaImage, polygon: &[DVec2]) -> Vec<(f64, [u8; 3])> {
    pixels_inside_polygon(polygon, [image.width(), image.height()])
        .into_iter()
        .map(|[x, y]| {
            let [r, g, b, _] = image.get_pixel(x, y).0;
            (luminance([r, g, b].map(f64::from)), [r, g, b])
        })
        .collect()
}

/// Rec. 601 luminance of an sRGB colour (0-255).
pub fn luminance(c: [f64; 3]) -> f64 {
    0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]
}

/// The mean colour of the brightest quarter of `pixels` (from
/// [`pixels_inside`]), `None` for none.
pub fn brightest_quarter(mut pixels: Vec<(f64, [u8; 3])>) -> Option<[f64; 3]> {
    if pixels.is_empty() {
        return None;
    }
    pixels.sort_by(|a, b| b.0.total_cmp(&a.0));
    let top = &pixels[..pixels.len().div_ceil(4)];
    Some(std::array::from_fn(|k| {
        top.iter().map(|p| p.1[k] as f64).sum::<f64>() / top.len() as f64
    }))
}

/// The sclera colour of a drawing: the mean of the brightest quarter of the
/// pixels inside both drawn eyes (`eyes_px`: each eye's landmark polygon,
/// image pixels), or [`OFF_WHITE`] when that is darker than
/// [`MIN_SCLERA_LUMINANCE`] (eyes drawn as dark slits).
pub fn sclera_colour(image: &image::RgbaImage, eyes_px: &[Vec<DVec2>]) -> [u8; 3] {
    let pixels: Vec<(f64, [u8; 3])> = eyes_px
        .iter()
        .flat_map(|eye| pixels_inside(image, eye))
        .collect();
    match brightest_quarter(pixels) {
        Some(mean) if luminance(mean) >= MIN_SCLERA_LUMINANCE => mean.map(|c| c.round() as u8),
        _ => OFF_WHITE,
    }
}

fn edge(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// Bakes one placed eyeball's texture: each texel's surface point
/// (`positions`, shape n, cm, the camera's world frame; `triangles`; `uv`
/// from [`eyeball_uv`]) is projected with `camera`; where it faces the
/// camera and falls inside the drawn eye opening `eye_px` (the eye's six
/// landmarks, image pixels, y down) it takes the image's colour there
/// (bilinear), elsewhere `sclera`. Those are exactly the points the camera
/// sees through the opening, since the placed eyeball lies behind the lids.
pub fn bake_eye_texture(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    uv: &SeamedUv,
    camera: &Camera,
    image: &image::RgbaImage,
    eye_px: &[DVec2],
    sclera: [u8; 3],
) -> image::RgbaImage {
    let size = EYE_TEXTURE_SIZE as usize;
    let towards = camera.towards_viewer();
    let normals = vertex_normals(positions, triangles);
    let sample = |p: DVec2| -> [u8; 3] {
        let c = sample_bilinear(image, [p.x, p.y]);
        std::array::from_fn(|k| c[k].round().clamp(0.0, 255.0) as u8)
    };
    let mut tex = image::RgbaImage::from_pixel(
        EYE_TEXTURE_SIZE,
        EYE_TEXTURE_SIZE,
        image::Rgba([sclera[0], sclera[1], sclera[2], 255]),
    );
    if image.width() == 0
        || image.height() == 0
        || uv.mesh_vertex_count() != positions.len()
        || uv.triangles.len() != triangles.len()
    {
        return tex;
    }
    let to_tex = |k: u32| {
        let [u, v] = uv.uv[k as usize];
        DVec2::new(u as f64 * size as f64, (1.0 - v as f64) * size as f64)
    };
    let tol = 0.02;
    for (t, corners) in triangles.iter().zip(&uv.triangles) {
        let [a, b, c] = t.map(|i| i as usize);
        let [ta, tb, tc] = corners.map(to_tex);
        let area = edge(ta, tb, tc);
        if area.abs() < 1e-12 || (ta - tb).length().max((tb - tc).length()) > 0.25 * size as f64 {
            continue;
        }
        let lo = ta.min(tb).min(tc);
        let hi = ta.max(tb).max(tc);
        let x0 = lo.x.floor().max(0.0) as usize;
        let y0 = lo.y.floor().max(0.0) as usize;
        let x1 = (hi.x.ceil().max(0.0) as usize).min(size - 1);
        let y1 = (hi.y.ceil().max(0.0) as usize).min(size - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let w = [
                    edge(tb, tc, p) / area,
                    edge(tc, ta, p) / area,
                    edge(ta, tb, p) / area,
                ];
                if w.iter().any(|&v| v < -tol) {
                    continue;
                }
                let point = positions[a] * w[0] + positions[b] * w[1] + positions[c] * w[2];
                let normal = normals[a] * w[0] + normals[b] * w[1] + normals[c] * w[2];
                let q = DVec2::from(camera.project(point));
                if normal.dot(towards) > 0.0 && inside_polygon(eye_px, q) {
                    let [r, g, b] = sample(q);
                    tex.put_pixel(x as u32, y as u32, image::Rgba([r, g, b, 255]));
                }
            }
        }
    }
    tex
}
