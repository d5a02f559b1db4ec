//! The mouth's parts kept under the skin of the cheeks and chin.
//!
//! The gums, tongue and mouth socket follow the inner lips' rim
//! ([`super::place_parts`]), so a grin drawn wider than ICT's mouth carries
//! their back ends sideways, out through a caricature's thinner cheeks (a
//! pink spot of gum on dev 13's far cheek in the three-quarter view). After
//! placing, each of their vertices away from the mouth opening is compared
//! with its nearest head vertex away from the opening and within
//! [`SKIN_REACH_CM`] of it (within [`SKIN_RADIUS_CM`] on the placed head,
//! found through a grid): closer than [`MIN_DEPTH_CM`]
//! under that vertex's skin (along its outward vertex normal), it is moved
//! in to that depth.

use glam::DVec3;

/// How deep under the skin a mouth part's vertex stays at least (cm).
pub const MIN_DEPTH_CM: f64 = 0.3;

/// Vertices closer than this fraction of the mouth rim's width to the rim
/// (on the reference) belong to the opening: neither checked nor skin.
pub const OPENING_FRACTION: f64 = 0.35;

/// The skin a part vertex is checked against lies within this distance
/// (cm, placed head).
pub const SKIN_RADIUS_CM: f64 = 1.5;

/// The skin around the mouth (cm, reference): farther than this from every
/// rim vertex, a head vertex is not skin the mouth's parts can reach.
pub const SKIN_REACH_CM: f64 = 6.0;

/// Reference vertices (of the head or a part, shape n, cm) away from the
/// mouth opening: farther than [`OPENING_FRACTION`] of the rim's width
/// from every vertex of `mouth_rim` (indices into `head`), and within
/// [`SKIN_REACH_CM`] of one.
pub fn away_from_opening(points: &[DVec3], head: &[DVec3], mouth_rim: &[u32]) -> Vec<u32> {
    let rim: Vec<DVec3> = mouth_rim.iter().map(|&v| head[v as usize]).collect();
    let (lo, hi) = rim
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.x), hi.max(p.x))
        });
    let opening = OPENING_FRACTION * (hi - lo).max(0.0);
    (0..points.len() as u32)
        .filter(|&k| {
            let p = points[k as usize];
            let nearest = rim
                .iter()
                .map(|r| r.distance(p))
                .fold(f64::INFINITY, f64::min);
            nearest > opening && nearest < SKIN_REACH_CM
        })
        .collect()
}

/// The skin vertices of a placed head (shape 11248, cm) with their outward
/// vertex normals, bucketed by cells of [`SKIN_RADIUS_CM`] over their
/// bounding box (a dense grid: one lookup per cell, no hashing); built once
/// per placement for all the mouth's parts.
pub struct SkinGrid<'a> {
    head: &'a [DVec3],
    normals: &'a [DVec3],
    origin: DVec3,
    size: [i64; 3],
    cells: Vec<Vec<u32>>,
}

impl<'a> SkinGrid<'a> {
    /// The grid of `skin` (vertex indices) on `head` with `normals`.
    pub fn new(head: &'a [DVec3], normals: &'a [DVec3], skin: &[u32]) -> Self {
        let (lo, hi) = skin.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), &v| (lo.min(head[v as usize]), hi.max(head[v as usize])),
        );
        let origin = lo;
        let extent = ((hi - lo) / SKIN_RADIUS_CM).floor();
        let size = [0, 1, 2].map(|a| extent[a].clamp(0.0, 1e4) as i64 + 1);
        let mut grid = Self {
            head,
            normals,
            origin,
            size,
            cells: vec![Vec::new(); (size[0] * size[1] * size[2]) as usize],
        };
        for &v in skin {
            if let Some(i) = grid.index(grid.cell(head[v as usize])) {
                grid.cells[i].push(v);
            }
        }
        grid
    }

    fn cell(&self, p: DVec3) -> [i64; 3] {
        let c = ((p - self.origin) / SKIN_RADIUS_CM).floor();
        [c.x as i64, c.y as i64, c.z as i64]
    }

    fn index(&self, c: [i64; 3]) -> Option<usize> {
        (0..3)
            .all(|a| (0..self.size[a]).contains(&c[a]))
            .then(|| ((c[2] * self.size[1] + c[1]) * self.size[0] + c[0]) as usize)
    }

    /// The nearest vertex to `p` within [`SKIN_RADIUS_CM`] (ties: the
    /// lower index).
    fn nearest(&self, p: DVec3) -> Option<u32> {
        let head = self.head;
        if !p.is_finite() {
            return None;
        }
        let c = self.cell(p);
        let mut best: (f64, Option<u32>) = (SKIN_RADIUS_CM, None);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(i) = self.index([c[0] + dx, c[1] + dy, c[2] + dz]) else {
                        continue;
                    };
                    for &v in &self.cells[i] {
                        let d = head[v as usize].distance(p);
                        if d < best.0 || (d == best.0 && best.1.is_some_and(|b| v < b)) {
                            best = (d, Some(v));
                        }
                    }
                }
            }
        }
        best.1
    }
}

impl SkinGrid<'_> {
    /// How far `p` (cm) lies above the skin of its nearest skin vertex
    /// within [`SKIN_RADIUS_CM`], along that vertex's outward normal
    /// (negative: under the skin); `None` with no skin vertex that near.
    pub fn height(&self, p: DVec3) -> Option<f64> {
        self.height_and_normal(p).map(|(h, _)| h)
    }

    /// [`Self::height`] and the outward normal it is measured along.
    fn height_and_normal(&self, p: DVec3) -> Option<(f64, DVec3)> {
        self.nearest(p).map(|v| {
            let n = self.normals[v as usize];
            ((p - self.head[v as usize]).dot(n), n)
        })
    }
}

/// Moves the `checked` vertices of `positions` (a placed part, shape
/// n_part, cm) that lie less than [`MIN_DEPTH_CM`] under the skin of their
/// nearest vertex of `skin`, when one is within [`SKIN_RADIUS_CM`], in to
/// that depth along its normal.
pub fn keep_under_skin(positions: &mut [DVec3], checked: &[u32], skin: &SkinGrid) {
    for &k in checked {
        let p = positions[k as usize];
        if let Some((height, n)) = skin.height_and_normal(p)
            && height > -MIN_DEPTH_CM
        {
            positions[k as usize] = p - n * (height + MIN_DEPTH_CM);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat skin at z = 0 facing +z: a checked vertex 0.3 cm above it
    /// comes back to 0.3 cm under it, one 0.5 cm under it stays, and an
    /// unchecked one above it stays too.
    #[test]
    fn a_vertex_through_the_skin_comes_back_under_it() {
        let head: Vec<DVec3> = (0..25)
            .map(|i| DVec3::new((i % 5) as f64 * 0.5, (i / 5) as f64 * 0.5, 0.0))
            .collect();
        let normals = vec![DVec3::Z; head.len()];
        let skin: Vec<u32> = (0..25).collect();
        let mut part = [
            DVec3::new(1.0, 1.0, 0.3),
            DVec3::new(0.5, 0.5, -0.5),
            DVec3::new(1.5, 1.5, 0.3),
        ];
        keep_under_skin(&mut part, &[0, 1], &SkinGrid::new(&head, &normals, &skin));
        assert!((part[0] - DVec3::new(1.0, 1.0, -0.3)).length() < 1e-12);
        assert_eq!(part[1], DVec3::new(0.5, 0.5, -0.5));
        assert_eq!(part[2], DVec3::new(1.5, 1.5, 0.3));
    }

    /// Points near the rim belong to the opening.
    #[test]
    fn points_near_the_mouth_rim_are_in_the_opening() {
        let head = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(4.0, 0.0, 0.0),
            DVec3::new(2.0, 0.5, 0.0),
            DVec3::new(2.0, 5.0, 0.0),
        ];
        let away = away_from_opening(&head, &head, &[0, 1, 2]);
        assert_eq!(away, vec![3]);
    }
}
