//! Evaluation pictures drawn headless: for one caricature, a sheet of the
//! image with its landmarks beside each method's mesh from the front and the
//! side (like the paper's Fig. 6), and a gallery of several results (Fig. 8).

use glam::{DVec3, Vec3};
use image::{Rgba, RgbaImage};

use super::{
    GpuContext, MeshRenderer, OffscreenTarget, OrbitCamera, RenderError, RenderMesh, ShadingMode,
    ViewPreset,
};
use crate::landmarks::{LANDMARK_CONTOURS, Landmarks};

/// Side of one tile (pixels).
pub const TILE: u32 = 256;

/// Draws meshes of one topology into square tiles.
pub struct SheetRenderer {
    gpu: GpuContext,
    renderer: MeshRenderer,
    target: OffscreenTarget,
}

impl SheetRenderer {
    /// A headless renderer for meshes with `triangles`.
    pub fn new(triangles: &[[u32; 3]]) -> Result<Self, RenderError> {
        let gpu = GpuContext::headless()?;
        let mut renderer = MeshRenderer::new(&gpu);
        renderer.set_topology(&gpu, triangles);
        let target = OffscreenTarget::new(&gpu, [TILE, TILE]);
        Ok(Self {
            gpu,
            renderer,
            target,
        })
    }

    /// `positions` (cm) seen from `view`, shaded, framed on the mesh.
    pub fn view(
        &mut self,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        view: ViewPreset,
    ) -> Result<RgbaImage, RenderError> {
        let mesh = RenderMesh::from_positions(positions, triangles, None);
        self.renderer.set_vertices(&self.gpu, &mesh)?;
        let points: Vec<Vec3> = positions.iter().map(|p| p.as_vec3()).collect();
        let mut camera = OrbitCamera::framing_points(&points);
        camera.set_view(view);
        self.renderer
            .render(&self.gpu, &self.target, &camera, ShadingMode::Shaded);
        self.target.read_back(&self.gpu)
    }
}

/// The image scaled into a tile (aspect kept, centred on white) with its
/// landmarks and their contour lines drawn in red.
pub fn landmark_tile(image: &RgbaImage, landmarks: &Landmarks) -> RgbaImage {
    let s = TILE as f64 / image.width().max(image.height()) as f64;
    let (w, h) = (
        ((image.width() as f64 * s) as u32).max(1),
        ((image.height() as f64 * s) as u32).max(1),
    );
    let small = image::imageops::resize(image, w, h, image::imageops::FilterType::Triangle);
    let mut tile = RgbaImage::from_pixel(TILE, TILE, Rgba([255, 255, 255, 255]));
    let (ox, oy) = ((TILE - w) / 2, (TILE - h) / 2);
    image::imageops::overlay(&mut tile, &small, ox as i64, oy as i64);
    let to_tile = |p: [f64; 2]| [p[0] * s + ox as f64, p[1] * s + oy as f64];
    let red = Rgba([220, 20, 30, 255]);
    for &(a, b, closed) in &LANDMARK_CONTOURS {
        let mut pairs: Vec<(usize, usize)> = (a..b).map(|k| (k, k + 1)).collect();
        if closed {
            pairs.push((b, a));
        }
        for (i, j) in pairs {
            let (p, q) = (to_tile(landmarks.points[i]), to_tile(landmarks.points[j]));
            let steps = ((q[0] - p[0]).hypot(q[1] - p[1]).ceil() as usize).max(1);
            for t in 0..=steps {
                let u = t as f64 / steps as f64;
                put(
                    &mut tile,
                    p[0] + (q[0] - p[0]) * u,
                    p[1] + (q[1] - p[1]) * u,
                    red,
                );
            }
        }
    }
    for p in &landmarks.points {
        let c = to_tile(*p);
        for dy in -1..=1 {
            for dx in -1..=1 {
                put(&mut tile, c[0] + dx as f64, c[1] + dy as f64, red);
            }
        }
    }
    tile
}

fn put(img: &mut RgbaImage, x: f64, y: f64, c: Rgba<u8>) {
    if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// Tiles side by side in rows of `columns`.
pub fn compose(tiles: &[RgbaImage], columns: usize) -> RgbaImage {
    let columns = columns.max(1);
    let rows = tiles.len().div_ceil(columns);
    let mut out = RgbaImage::from_pixel(
        columns as u32 * TILE,
        rows.max(1) as u32 * TILE,
        Rgba([255, 255, 255, 255]),
    );
    for (k, t) in tiles.iter().enumerate() {
        let (c, r) = ((k % columns) as i64, (k / columns) as i64);
        image::imageops::overlay(&mut out, t, c * TILE as i64, r * TILE as i64);
    }
    out
}
