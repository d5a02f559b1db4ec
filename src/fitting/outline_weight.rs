//! The texture bake's weight of an image point inside the drawn face's
//! outline: 1 well inside, 0 outside, ramping over a feather at the edge,
//! looked up through a grid so that only points near the outline compute
//! it, and computed there edge by edge with a bounding-box test that skips
//! the edges which cannot be the nearest.

use glam::DVec2;

/// One edge `a -> b` of the outline (image pixels), with what the distance
/// to it needs computed once.
#[derive(Clone, Copy, Debug)]
struct Edge {
    a: DVec2,
    b: DVec2,
    /// `b - a`.
    d: DVec2,
    /// `|d|^2`, at least 1e-12.
    length2: f64,
    /// The edge's bounding box.
    lo: DVec2,
    hi: DVec2,
}

/// The closed polygon's edges, in order.
fn edges(polygon: &[DVec2]) -> Vec<Edge> {
    (0..polygon.len())
        .map(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
            let d = b - a;
            Edge {
                a,
                b,
                d,
                length2: d.length_squared().max(1e-12),
                lo: a.min(b),
                hi: a.max(b),
            }
        })
        .collect()
}

/// Whether `q` is inside the polygon of `edges` (even-odd) and its squared
/// distance to the boundary; the distance's search starts at edge `first`
/// and skips every edge whose bounding box lies farther than the nearest
/// edge so far (with a margin far above rounding, so that the result is
/// the minimum over all edges, bit for bit).
fn inside_and_distance2(edges: &[Edge], q: DVec2, first: usize) -> (bool, f64) {
    let segment2 = |e: &Edge| {
        let t = ((q - e.a).dot(e.d) / e.length2).clamp(0.0, 1.0);
        (e.a + e.d * t - q).length_squared()
    };
    let mut nearest2 = edges.get(first).map_or(f64::INFINITY, segment2);
    let mut inside = false;
    for (i, e) in edges.iter().enumerate() {
        let (a, b) = (e.a, e.b);
        if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
        if i == first {
            continue;
        }
        let gap = (e.lo - q).max(q - e.hi).max(DVec2::ZERO);
        if gap.length_squared() > nearest2 * (1.0 + 1e-9) + 1e-9 {
            continue;
        }
        nearest2 = nearest2.min(segment2(e));
    }
    (inside, nearest2)
}

/// [`inside_and_distance2`] over every edge, the distance itself.
fn inside_and_distance(edges: &[Edge], q: DVec2, first: usize) -> (bool, f64) {
    let (inside, nearest2) = inside_and_distance2(edges, q, first);
    (inside, nearest2.sqrt())
}

/// The index of the edge nearest `q` (the first of equals).
fn nearest_edge(edges: &[Edge], q: DVec2) -> usize {
    let mut best = (f64::INFINITY, 0);
    for (i, e) in edges.iter().enumerate() {
        let t = ((q - e.a).dot(e.d) / e.length2).clamp(0.0, 1.0);
        let d2 = (e.a + e.d * t - q).length_squared();
        if d2 < best.0 {
            best = (d2, i);
        }
    }
    best.1
}

/// The weight of `q` inside the outline, 1 well inside, 0 outside, ramping
/// over `feather` pixels at the edge, looked up through a grid of cells of
/// `feather` pixels over the image: a cell whose centre lies at least
/// `feather` plus half the cell's diagonal from the outline is wholly
/// inside (weight 1) or wholly outside (weight 0), so only the cells along
/// the outline compute the weight, starting from the edge nearest the
/// cell's centre. Exact: the same values as computing it from every edge
/// everywhere.
pub struct OutlineWeight {
    edges: Vec<Edge>,
    feather: f64,
    cell: f64,
    columns: usize,
    rows: usize,
    /// Per cell: the weight of the whole cell, or the edge to start from.
    known: Vec<Cell>,
}

#[derive(Clone, Copy, Debug)]
enum Cell {
    Whole(f64),
    Near(usize),
}

impl OutlineWeight {
    /// For `polygon` (image pixels, closed) in an image of `size` pixels
    /// (width, height).
    pub fn new(polygon: &[DVec2], feather: f64, size: [usize; 2]) -> Self {
        let edges = edges(polygon);
        let cell = feather.max(1.0);
        let columns = (size[0] as f64 / cell).ceil() as usize + 1;
        let rows = (size[1] as f64 / cell).ceil() as usize + 1;
        let half_diagonal = 0.5 * cell * std::f64::consts::SQRT_2;
        let mut known = Vec::with_capacity(columns * rows);
        for j in 0..rows {
            for i in 0..columns {
                let centre = DVec2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                let (inside, distance) = inside_and_distance(&edges, centre, 0);
                known.push(if inside && distance >= feather + half_diagonal {
                    Cell::Whole(1.0)
                } else if !inside && distance > half_diagonal {
                    Cell::Whole(0.0)
                } else {
                    Cell::Near(nearest_edge(&edges, centre))
                });
            }
        }
        Self {
            edges,
            feather,
            cell,
            columns,
            rows,
            known,
        }
    }

    /// The weight at `q` (image pixels).
    pub fn at(&self, q: DVec2) -> f64 {
        // The cell's column and row: for i, j >= 0 truncation is floor (a
        // library call in the baseline x86-64 build), and a negative or NaN
        // one is outside the grid either way.
        let (i, j) = (q.x / self.cell, q.y / self.cell);
        let first =
            if i >= 0.0 && j >= 0.0 && (i as usize) < self.columns && (j as usize) < self.rows {
                match self.known[j as usize * self.columns + i as usize] {
                    Cell::Whole(w) => return w,
                    Cell::Near(e) => e,
                }
            } else {
                0
            };
        match inside_and_distance(&self.edges, q, first) {
            (true, nearest) => (nearest / self.feather.max(1e-9)).min(1.0),
            (false, _) => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance over all edges, one after another, as the bake computed
    /// it before the bounding-box test.
    fn plain(polygon: &[DVec2], q: DVec2) -> (bool, f64) {
        let mut inside = false;
        let mut nearest2 = f64::INFINITY;
        for i in 0..polygon.len() {
            let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
            if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                inside = !inside;
            }
            let d = b - a;
            let t = ((q - a).dot(d) / d.length_squared().max(1e-12)).clamp(0.0, 1.0);
            nearest2 = nearest2.min((a + d * t - q).length_squared());
        }
        (inside, nearest2.sqrt())
    }

    #[test]
    fn the_pruned_distance_is_the_distance_over_every_edge() {
        // A face-like outline of 27 points: a jaw arc closed by a brow arc.
        let polygon: Vec<DVec2> = (0..27)
            .map(|k| {
                let t = k as f64 / 27.0 * std::f64::consts::TAU;
                let r = 180.0 + 25.0 * (3.0 * t).sin();
                DVec2::new(256.0 + r * t.cos(), 320.0 + 1.2 * r * t.sin())
            })
            .collect();
        let edges = edges(&polygon);
        let weight = OutlineWeight::new(&polygon, 14.0, [512, 640]);
        let mut near = 0;
        for y in 0..640 {
            for x in 0..512 {
                let q = DVec2::new(x as f64 + 0.37, y as f64 + 0.61);
                let want = plain(&polygon, q);
                for first in [0, 5, 26] {
                    assert_eq!(inside_and_distance(&edges, q, first), want, "{q}");
                }
                let w = match want {
                    (true, d) => (d / 14.0).min(1.0),
                    (false, _) => 0.0,
                };
                assert_eq!(weight.at(q), w, "{q}");
                near += usize::from(w > 0.0 && w < 1.0);
            }
        }
        assert!(near > 10_000, "{near} points in the feather");
    }
}
