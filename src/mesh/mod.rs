//! Triangle mesh in ICT vertex numbering, and the geometric helpers the
//! pipeline shares (normals, bounding sizes, inverted-triangle counts).

use glam::DVec3;

pub mod triangle_crossing;
pub mod uv_seams;

/// A triangle mesh. `positions[k]` is ICT vertex `k` (model units, centimetres,
/// +y up, +z out of the face); `triangles` index into `positions` and are
/// oriented counter-clockwise seen from outside the head.
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Area-weighted vertex normals (unit length; zero for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<DVec3> {
        vertex_normals(&self.positions, &self.triangles)
    }
}

/// Area-weighted unit vertex normals of `positions` (shape n) for `triangles`.
pub fn vertex_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut normals = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    for n in &mut normals {
        *n = n.normalize_or_zero();
    }
    normals
}

/// The centre of the axis-aligned bounding box of `positions` (the point
/// the head turns about in a recording's animation and in the editor's
/// preview of it); the origin for no positions.
pub fn bounding_box_centre(positions: &[DVec3]) -> DVec3 {
    if positions.is_empty() {
        return DVec3::ZERO;
    }
    let (lo, hi) = positions.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    0.5 * (lo + hi)
}

/// Unnormalised triangle normal (twice the area, along the normal).
pub fn triangle_normal(positions: &[DVec3], t: &[u32; 3]) -> DVec3 {
    let [a, b, c] = t.map(|i| positions[i as usize]);
    (b - a).cross(c - a)
}

/// Number of triangles whose orientation flipped from `reference` to
/// `deformed` (normal dot product not positive, or degenerate to zero area).
pub fn count_inverted_triangles(
    reference: &[DVec3],
    deformed: &[DVec3],
    triangles: &[[u32; 3]],
) -> usize {
    triangles
        .iter()
        .filter(|t| {
            let n0 = triangle_normal(reference, t);
            let n1 = triangle_normal(deformed, t);
            n0.dot(n1) <= 0.0
        })
        .count()
}

/// Width of the bounding box along x of the given vertices (model units).
pub fn x_extent(positions: &[DVec3], range: std::ops::Range<usize>) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in &positions[range] {
        lo = lo.min(p.x);
        hi = hi.max(p.x);
    }
    hi - lo
}

/// Root-mean-square distance between corresponding points.
pub fn rms_distance(a: &[DVec3], b: &[DVec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    let sum: f64 = a.iter().zip(b).map(|(p, q)| p.distance_squared(*q)).sum();
    (sum / a.len().max(1) as f64).sqrt()
}

/// Least-squares similarity transform (scale, rotation, translation) that maps
/// `from` onto `to` (Umeyama 1991); returns the transformed copy of `from`.
/// With `allow_scale = false` it is the rigid (Kabsch) fit.
pub fn align_similarity(from: &[DVec3], to: &[DVec3], allow_scale: bool) -> Vec<DVec3> {
    let (s, r, t) = similarity_transform(from, to, allow_scale);
    from.iter().map(|p| s * (r * *p) + t).collect()
}

/// The similarity `(s, R, t)` minimising `sum |s R from_i + t - to_i|^2`.
pub fn similarity_transform(
    from: &[DVec3],
    to: &[DVec3],
    allow_scale: bool,
) -> (f64, glam::DMat3, DVec3) {
    let n = from.len().max(1) as f64;
    let ca = from.iter().copied().sum::<DVec3>() / n;
    let cb = to.iter().copied().sum::<DVec3>() / n;
    let mut cov = glam::DMat3::ZERO;
    let mut var_a = 0.0;
    for (p, q) in from.iter().zip(to) {
        let a = *p - ca;
        let b = *q - cb;
        cov += outer(b, a);
        var_a += a.length_squared();
    }
    let polar = crate::geometry::polar::polar_decomposition(cov);
    let r = polar.rotation;
    let s = if allow_scale && var_a > 0.0 {
        // trace(R^T cov) / var_a
        let rt_cov = r.transpose() * cov;
        (rt_cov.x_axis.x + rt_cov.y_axis.y + rt_cov.z_axis.z) / var_a
    } else {
        1.0
    };
    let t = cb - s * (r * ca);
    (s, r, t)
}

/// Outer product `a b^T` as a 3x3 matrix.
pub fn outer(a: DVec3, b: DVec3) -> glam::DMat3 {
    glam::DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Number of pairs of triangles that cross each other (share no vertex and
/// one's edge passes through the other), skipping triangles for which `skip`
/// is true ([`crossing_triangle_pairs`]).
pub fn count_crossing_triangle_pairs(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    skip: &dyn Fn(usize) -> bool,
) -> usize {
    crossing_triangle_pairs(positions, triangles, skip).len()
}

pub use triangle_crossing::crossing_triangle_pairs;

/// Triangles near the lips: those with a vertex closer than
/// `fraction * mouth_width` to one of the lip landmark vertices
/// (`lip_vertices`, landmarks 48-67), where `mouth_width` is the distance
/// between the mouth corners `mouth_corners` (landmarks 48 and 54), all
/// measured on `positions` (shape n, model units). Closed lips touch, so
/// crossing-triangle counts skip these (`fraction = 0.25`: "away from the
/// lips" in docs and tests).
pub fn lip_triangles(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    lip_vertices: &[u32],
    mouth_corners: [u32; 2],
    fraction: f64,
) -> Vec<bool> {
    let near = near_lips(positions, lip_vertices, mouth_corners, fraction);
    triangles
        .iter()
        .map(|t| t.iter().any(|&v| near[v as usize]))
        .collect()
}

/// The vertices (shape n) closer than `fraction` of the mouth width (the
/// distance of the two `mouth_corners`) to any of `lip_vertices`.
pub fn near_lips(
    positions: &[DVec3],
    lip_vertices: &[u32],
    mouth_corners: [u32; 2],
    fraction: f64,
) -> Vec<bool> {
    let width = positions[mouth_corners[0] as usize].distance(positions[mouth_corners[1] as usize]);
    let radius = fraction * width;
    let radius2 = radius.powi(2);
    let lips: Vec<DVec3> = lip_vertices
        .iter()
        .map(|&v| positions[v as usize])
        .collect();
    // A point outside the lips' bounding box grown by 1.1 times the radius
    // is farther than the radius from every lip vertex on some axis alone,
    // with a margin rounding cannot cross: the distances are computed only
    // inside it (most of the head is outside, and a check calls this once).
    let reach = DVec3::splat(1.1 * radius);
    let (lo, hi) = lips.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), q| (lo.min(*q), hi.max(*q)),
    );
    let (lo, hi) = (lo - reach, hi + reach);
    positions
        .iter()
        .map(|p| {
            p.cmpge(lo).all()
                && p.cmple(hi).all()
                && lips.iter().any(|q| p.distance_squared(*q) < radius2)
        })
        .collect()
}

/// Folds: interior edges whose two triangles' normals are more than
/// `angle_deg` degrees apart (0 = flat, 180 = folded flat onto itself).
/// Degenerate (zero-area) triangles are skipped.
pub fn count_folds(positions: &[DVec3], triangles: &[[u32; 3]], angle_deg: f64) -> usize {
    let cos_limit = angle_deg.to_radians().cos();
    let mut edge_faces: std::collections::HashMap<(u32, u32), Vec<usize>> =
        std::collections::HashMap::new();
    for (k, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            edge_faces.entry((a.min(b), a.max(b))).or_default().push(k);
        }
    }
    let normals: Vec<DVec3> = triangles
        .iter()
        .map(|t| triangle_normal(positions, t).normalize_or_zero())
        .collect();
    edge_faces
        .values()
        .filter(|faces| faces.len() == 2)
        .filter(|faces| {
            let (a, b) = (normals[faces[0]], normals[faces[1]]);
            a != DVec3::ZERO && b != DVec3::ZERO && a.dot(b) < cos_limit
        })
        .count()
}

/// The largest edge stretch, `|e'| / |e|` over the edges of `triangles`, of
/// `deformed` against `reference` (both shape n, same units). Edges of zero
/// reference length are skipped.
pub fn max_edge_stretch(reference: &[DVec3], deformed: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    let mut worst: f64 = 0.0;
    for t in triangles {
        for e in 0..3 {
            let (a, b) = (t[e] as usize, t[(e + 1) % 3] as usize);
            let l0 = reference[a].distance(reference[b]);
            if l0 > 0.0 {
                worst = worst.max(deformed[a].distance(deformed[b]) / l0);
            }
        }
    }
    worst
}

/// Vertex pairs `(u, v)`, `u < v`, across an air gap: `v` is the nearest
/// vertex to `u` within `radius` (the positions' units) such that each
/// one's outward normal points at the other by at least `min_cos`
/// (`n_u . (x_v - x_u) >= min_cos |x_v - x_u|` and the same from `v`), as
/// the two sides of a crease or a closed eye do. Neighbours on a smooth
/// surface see each other at about 90 degrees, so they are not paired.
/// Sorted; each unordered pair once.
pub fn facing_vertex_pairs(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    radius: f64,
    min_cos: f64,
) -> Vec<(u32, u32)> {
    use std::collections::HashMap;
    let normals = vertex_normals(positions, triangles);
    let cell = radius.max(1e-9);
    let key = |v: DVec3| {
        (
            (v.x / cell).floor() as i64,
            (v.y / cell).floor() as i64,
            (v.z / cell).floor() as i64,
        )
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (i, (p, n)) in positions.iter().zip(&normals).enumerate() {
        if *n != DVec3::ZERO {
            grid.entry(key(*p)).or_default().push(i as u32);
        }
    }
    let mut pairs = Vec::new();
    for (u, (pu, nu)) in positions.iter().zip(&normals).enumerate() {
        if *nu == DVec3::ZERO {
            continue;
        }
        let (x, y, z) = key(*pu);
        let mut best: Option<(f64, u32)> = None;
        for cx in x - 1..=x + 1 {
            for cy in y - 1..=y + 1 {
                for cz in z - 1..=z + 1 {
                    for &v in grid.get(&(cx, cy, cz)).into_iter().flatten() {
                        let d = positions[v as usize] - *pu;
                        let len = d.length();
                        if v as usize == u || len >= radius || len <= 0.0 {
                            continue;
                        }
                        let facing = nu.dot(d) >= min_cos * len
                            && normals[v as usize].dot(-d) >= min_cos * len;
                        if facing && best.is_none_or(|(b, _)| len < b) {
                            best = Some((len, v));
                        }
                    }
                }
            }
        }
        if let Some((_, v)) = best {
            pairs.push((u.min(v as usize) as u32, u.max(v as usize) as u32));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lips' box is only a shortcut: random points about a lip-shaped
    /// ring, many of them near the radius, are near the lips exactly where
    /// some lip vertex is closer than the radius.
    #[test]
    fn near_lips_is_the_distance_test() {
        let mut uniform = crate::util::uniform_stream(0x9e37_79b9_7f4a_7c15u64);
        let mut positions: Vec<DVec3> = (0..20)
            .map(|k| {
                let a = k as f64 / 20.0 * std::f64::consts::TAU;
                DVec3::new(3.0 * a.cos(), 1.2 * a.sin(), 0.3 * a.cos() * a.cos())
            })
            .collect();
        for _ in 0..50_000 {
            positions.push(DVec3::new(
                10.0 * uniform() - 5.0,
                6.0 * uniform() - 3.0,
                4.0 * uniform() - 2.0,
            ));
        }
        positions.push(DVec3::splat(f64::NAN));
        let lips: Vec<u32> = (0..20).collect();
        let width = positions[0].distance(positions[10]);
        let radius2 = (0.25 * width).powi(2);
        let near = near_lips(&positions, &lips, [0, 10], 0.25);
        let expected: Vec<bool> = positions
            .iter()
            .map(|p| {
                lips.iter()
                    .any(|&q| p.distance_squared(positions[q as usize]) < radius2)
            })
            .collect();
        assert_eq!(near, expected);
        let count = near.iter().filter(|&&n| n).count();
        assert!(count > 1000 && count < 40_000, "{count} near");
    }
}
