//! Rays of the fitted (scaled orthographic, Eq. 11) camera against a
//! triangle soup: which surface the camera sees at an image point.

use glam::{DVec2, DVec3};

use crate::fitting::Camera;

/// The first surface a camera ray meets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Index of the object in the list given to [`CameraRays::new`].
    pub object: usize,
    /// Triangle index within that object.
    pub triangle: usize,
    /// Barycentric weights of the hit on the triangle's corners.
    pub barycentric: [f64; 3],
    /// Depth towards the viewer, `p . towards_viewer` (cm; larger is nearer).
    pub depth_cm: f64,
}

/// One object seen by the camera: projected vertices (image pixels, y
/// down), their depths towards the viewer (cm) and its triangles.
type ProjectedObject = (Vec<DVec2>, Vec<f64>, Vec<[u32; 3]>);

/// Projected triangles binned on a grid in image space.
pub struct CameraRays {
    /// Per object: projected vertices (image pixels, y down) and depths (cm).
    projected: Vec<ProjectedObject>,
    origin_px: DVec2,
    cell_px: f64,
    columns: usize,
    rows: usize,
    /// Per cell: (object, triangle).
    cells: Vec<Vec<(u32, u32)>>,
}

fn edge(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

impl CameraRays {
    /// `objects`: per object its positions (shape n, cm, the camera's world
    /// frame) and triangles. Every triangle counts, whichever way it faces.
    pub fn new(camera: &Camera, objects: &[(&[DVec3], &[[u32; 3]])]) -> Self {
        let towards = camera.towards_viewer();
        let projected: Vec<ProjectedObject> = objects
            .iter()
            .map(|(p, t)| {
                (
                    p.iter().map(|q| DVec2::from(camera.project(*q))).collect(),
                    p.iter().map(|q| q.dot(towards)).collect(),
                    t.to_vec(),
                )
            })
            .collect();
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for (q, _, _) in &projected {
            for p in q {
                if p.is_finite() {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
            }
        }
        if !lo.is_finite() || !hi.is_finite() {
            lo = DVec2::ZERO;
            hi = DVec2::ONE;
        }
        let extent = (hi - lo).max_element().max(1e-9);
        let cell_px = extent / 256.0;
        let columns = ((hi.x - lo.x) / cell_px).floor() as usize + 1;
        let rows = ((hi.y - lo.y) / cell_px).floor() as usize + 1;
        let mut cells = vec![Vec::new(); columns * rows];
        for (oi, (q, _, tris)) in projected.iter().enumerate() {
            for (ti, t) in tris.iter().enumerate() {
                let [a, b, c] = t.map(|i| q[i as usize]);
                let (tlo, thi) = (a.min(b).min(c), a.max(b).max(c));
                if !tlo.is_finite() || !thi.is_finite() {
                    continue;
                }
                let x0 = ((tlo.x - lo.x) / cell_px).floor() as usize;
                let x1 = (((thi.x - lo.x) / cell_px).floor() as usize).min(columns - 1);
                let y0 = ((tlo.y - lo.y) / cell_px).floor() as usize;
                let y1 = (((thi.y - lo.y) / cell_px).floor() as usize).min(rows - 1);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        cells[y * columns + x].push((oi as u32, ti as u32));
                    }
                }
            }
        }
        Self {
            projected,
            origin_px: lo,
            cell_px,
            columns,
            rows,
            cells,
        }
    }

    /// The nearest surface on the ray through image point `point_in_image`
    /// (pixels, y down), or `None` where the ray misses everything.
    pub fn first_hit(&self, point_in_image: [f64; 2]) -> Option<RayHit> {
        let p = DVec2::from(point_in_image);
        let cell = (p - self.origin_px) / self.cell_px;
        if !(cell.x >= 0.0 && cell.y >= 0.0) {
            return None;
        }
        let (cx, cy) = (cell.x as usize, cell.y as usize);
        if cx >= self.columns || cy >= self.rows {
            return None;
        }
        let mut best: Option<RayHit> = None;
        for &(oi, ti) in &self.cells[cy * self.columns + cx] {
            let (q, depth, tris) = &self.projected[oi as usize];
            let [a, b, c] = tris[ti as usize].map(|i| i as usize);
            let area = edge(q[a], q[b], q[c]);
            if area.abs() < 1e-12 {
                continue;
            }
            let w = [
                edge(q[b], q[c], p) / area,
                edge(q[c], q[a], p) / area,
                edge(q[a], q[b], p) / area,
            ];
            if w.iter().any(|&x| x < 0.0) {
                continue;
            }
            let d = w[0] * depth[a] + w[1] * depth[b] + w[2] * depth[c];
            if best.is_none_or(|h| d > h.depth_cm) {
                best = Some(RayHit {
                    object: oi as usize,
                    triangle: ti as usize,
                    barycentric: w,
                    depth_cm: d,
                });
            }
        }
        best
    }
}
