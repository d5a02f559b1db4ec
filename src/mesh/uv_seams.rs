//! Texture coordinates with seams: where an unwrap cuts the surface (the
//! cylinder's seam down the back of the head, an eyeball's back pole),
//! the vertices on the cut get one texture vertex per side.
//!
//! Texture vertex `k < n` is mesh vertex `k` with its own unwrap
//! coordinates; texture vertex `n + j` is a copy of mesh vertex
//! `copy_of[j]` with the coordinates one side of the cut needs. Written
//! as glTF (one index per vertex for every attribute) the copies become
//! vertices after the mesh's own, so vertex `k < n` keeps its number; in
//! OBJ they are `vt` lines only, the `v` lines staying the mesh's.

use std::collections::HashMap;

/// A mesh's texture coordinates with the seam's vertices split.
#[derive(Clone, Debug, PartialEq)]
pub struct SeamedUv {
    /// Per texture vertex (u right, v up): the mesh's `n` vertices first,
    /// then the copies. A copy's `u` may lie past 1 (a texture that wraps
    /// in u, sampled with repeat).
    pub uv: Vec<[f32; 2]>,
    /// Per copy (texture vertex `n + j`), the mesh vertex it copies.
    pub copy_of: Vec<u32>,
    /// Per mesh triangle, in the same order, its corners' texture vertices.
    pub triangles: Vec<[u32; 3]>,
}

impl SeamedUv {
    /// Per-vertex coordinates with no seam: every corner uses its vertex's.
    pub fn per_vertex(uv: Vec<[f32; 2]>, triangles: &[[u32; 3]]) -> Self {
        Self {
            uv,
            copy_of: Vec::new(),
            triangles: triangles.to_vec(),
        }
    }

    /// From per-corner coordinates: `corner_uv(t, corners)` gives triangle
    /// `t`'s three corners' coordinates from its vertices' own
    /// (`vertex_uv`, shape n). A corner that keeps its vertex's coordinates
    /// uses the vertex; the others share one copy per vertex and
    /// coordinates, made in triangle order (the same input, the same
    /// numbering).
    pub fn from_corners(
        vertex_uv: Vec<[f32; 2]>,
        triangles: &[[u32; 3]],
        corner_uv: impl Fn(usize, [[f32; 2]; 3]) -> [[f32; 2]; 3],
    ) -> Self {
        let n = vertex_uv.len();
        let mut uv = vertex_uv;
        let mut copy_of = Vec::new();
        let mut copies: HashMap<(u32, u32, u32), u32> = HashMap::new();
        let mut out = Vec::with_capacity(triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            let own = tri.map(|k| uv[k as usize]);
            let corners = corner_uv(t, own);
            let mut texture_tri = *tri;
            for c in 0..3 {
                if corners[c] == own[c] {
                    continue;
                }
                let key = (tri[c], corners[c][0].to_bits(), corners[c][1].to_bits());
                let next = (n + copy_of.len()) as u32;
                let index = *copies.entry(key).or_insert_with(|| {
                    copy_of.push(tri[c]);
                    uv.push(corners[c]);
                    next
                });
                texture_tri[c] = index;
            }
            out.push(texture_tri);
        }
        Self {
            uv,
            copy_of,
            triangles: out,
        }
    }

    /// An unwrap whose `u` wraps around (a cylinder's angle, [0, 1]): each
    /// triangle spanning more than half the texture's width crosses the
    /// seam, and its corners with `u < 1/2` take `u + 1`, so that it spans
    /// its own few texels past the right edge (sampled with repeat). A
    /// triangle about the cylinder's axis itself (the angle undefined there:
    /// the bottom of the neck) spans more than a quarter either way; its corners
    /// all take its middle corner's `u`, a sliver along `v`.
    pub fn wrapped_in_u(vertex_uv: Vec<[f32; 2]>, triangles: &[[u32; 3]]) -> Self {
        let span = |u: [f32; 3]| u[0].max(u[1]).max(u[2]) - u[0].min(u[1]).min(u[2]);
        Self::from_corners(vertex_uv, triangles, |_, corners| {
            let own = span(corners.map(|c| c[0]));
            if own <= 0.25 {
                return corners;
            }
            let wrapped = if own > 0.5 {
                corners.map(|[u, v]| if u < 0.5 { [u + 1.0, v] } else { [u, v] })
            } else {
                corners
            };
            let u = wrapped.map(|c| c[0]);
            if span(u) <= 0.25 {
                return wrapped;
            }
            let middle = u[0].max(u[1]).min(u[0].min(u[1]).max(u[2]));
            wrapped.map(|[_, v]| [middle, v])
        })
    }

    /// The mesh's vertex count `n`.
    pub fn mesh_vertex_count(&self) -> usize {
        self.uv.len() - self.copy_of.len()
    }

    /// `per_vertex` (shape n, one value per mesh vertex) per texture vertex
    /// (shape n + copies): the copies take their vertex's value.
    pub fn expand<T: Copy>(&self, per_vertex: &[T]) -> Vec<T> {
        let mut out = Vec::with_capacity(self.uv.len());
        out.extend_from_slice(per_vertex);
        out.extend(self.copy_of.iter().map(|&k| per_vertex[k as usize]));
        out
    }

    /// The widest extent, in `u` or `v`, of any triangle's texture
    /// coordinates (texture widths): below 1/4 where no triangle jumps
    /// across its texture.
    pub fn widest_triangle_span(&self) -> f32 {
        triangle_spans(&self.uv, &self.triangles).fold(0.0, f32::max)
    }
}

/// Per triangle, the larger of its `u` and `v` extents.
pub fn triangle_spans<'a>(
    uv: &'a [[f32; 2]],
    triangles: &'a [[u32; 3]],
) -> impl Iterator<Item = f32> + 'a {
    triangles.iter().map(move |t| {
        let c = t.map(|k| uv[k as usize]);
        let span = |i: usize| c[0][i].max(c[1][i]).max(c[2][i]) - c[0][i].min(c[1][i]).min(c[2][i]);
        span(0).max(span(1))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring of quads around a cylinder, u = angle: the quad between the
    /// last column and the first crosses the seam.
    fn ring(columns: usize) -> (Vec<[f32; 2]>, Vec<[u32; 3]>) {
        let mut uv = Vec::new();
        for row in 0..2 {
            for c in 0..columns {
                uv.push([(c as f32 + 0.5) / columns as f32, 0.05 * row as f32]);
            }
        }
        let mut triangles = Vec::new();
        for c in 0..columns {
            let d = (c + 1) % columns;
            let (a, b, e, f) = (c, d, c + columns, d + columns);
            triangles.push([a as u32, b as u32, f as u32]);
            triangles.push([a as u32, f as u32, e as u32]);
        }
        (uv, triangles)
    }

    #[test]
    fn the_seam_quad_gets_copies_past_the_right_edge() {
        let (uv, triangles) = ring(16);
        assert!(triangle_spans(&uv, &triangles).any(|s| s > 0.5));
        let seamed = SeamedUv::wrapped_in_u(uv.clone(), &triangles);
        // The first column's two vertices are copied once each.
        assert_eq!(seamed.copy_of, vec![0, 16]);
        assert_eq!(seamed.mesh_vertex_count(), 32);
        assert!(seamed.widest_triangle_span() <= 1.0 / 16.0 + 1e-6);
        assert_eq!(seamed.uv[32], [uv[0][0] + 1.0, 0.0]);
        // Every triangle's corners are the same mesh vertices.
        let mesh_of = |k: u32| {
            if (k as usize) < 32 {
                k
            } else {
                seamed.copy_of[k as usize - 32]
            }
        };
        for (t, s) in triangles.iter().zip(&seamed.triangles) {
            assert_eq!(*t, s.map(mesh_of));
        }
        // The others keep their vertices.
        assert_eq!(&seamed.triangles[..30], &triangles[..30]);
        assert_eq!(seamed.expand(&(0..32).collect::<Vec<u32>>())[32..], [0, 16]);
    }

    #[test]
    fn a_triangle_about_the_axis_becomes_a_sliver() {
        let uv = vec![[0.05, 0.0], [0.5, 0.01], [0.7, 0.0]];
        let seamed = SeamedUv::wrapped_in_u(uv, &[[0, 1, 2]]);
        let u: Vec<f32> = seamed.triangles[0]
            .iter()
            .map(|&k| seamed.uv[k as usize][0])
            .collect();
        assert_eq!(u, vec![0.7, 0.7, 0.7]);
        assert!(seamed.widest_triangle_span() <= 0.25);
    }

    #[test]
    fn coordinates_without_a_seam_are_left_alone() {
        let uv = vec![[0.1, 0.1], [0.2, 0.1], [0.1, 0.2]];
        let seamed = SeamedUv::wrapped_in_u(uv.clone(), &[[0, 1, 2]]);
        assert_eq!(seamed, SeamedUv::per_vertex(uv, &[[0, 1, 2]]));
    }
}
