//! Crossing triangle pairs: pairs of triangles sharing no vertex where an
//! edge of one passes through the other, the measure of "crossing
//! triangles" in the docs, the tests and the fit's reach limit.
//!
//! Candidates come from a dense uniform grid (cells twice the mean edge
//! length) filled by counting sort, each cell's entries sorted by their
//! boxes' low x so a scan stops at the first box that starts past the
//! current one; a pair is tested only in the cell that holds the low corner
//! of its two bounding boxes' overlap, so each pair is tested once and no
//! set of seen pairs is kept. The cells are split between two threads by
//! their work (entries squared). On the head (19k triangles away from the
//! lips) this takes 5-8 ms where a hashed grid with a seen-pair set took
//! 50-130 ms (docs/fitting.md, "The reach limit").

use glam::DVec3;

/// Whether segment `p q` crosses triangle `a b c` (strictly inside both).
fn segment_crosses_triangle(p: DVec3, q: DVec3, a: DVec3, b: DVec3, c: DVec3) -> bool {
    let n = (b - a).cross(c - a);
    let dp = n.dot(p - a);
    let dq = n.dot(q - a);
    if dp * dq >= 0.0 {
        return false;
    }
    let x = p + (q - p) * (dp / (dp - dq));
    let inside = |u: DVec3, v: DVec3| n.dot((v - u).cross(x - u)) > 0.0;
    inside(a, b) && inside(b, c) && inside(c, a)
}

/// Whether triangles `s` and `t` (corner positions) cross: an edge of
/// either passes through the other.
pub fn triangles_cross(s: [DVec3; 3], t: [DVec3; 3]) -> bool {
    let [a, b, c] = s;
    let [d, e, f] = t;
    segment_crosses_triangle(a, b, d, e, f)
        || segment_crosses_triangle(b, c, d, e, f)
        || segment_crosses_triangle(c, a, d, e, f)
        || segment_crosses_triangle(d, e, a, b, c)
        || segment_crosses_triangle(e, f, a, b, c)
        || segment_crosses_triangle(f, d, a, b, c)
}

/// A triangle (index into the kept ones) in a grid cell, with its box.
#[derive(Clone, Copy, Default)]
struct Entry {
    triangle: u32,
    vertices: [u32; 3],
    lo: [f32; 3],
    hi: [f32; 3],
    /// The grid cell of the box's low corner.
    low_cell: [u16; 3],
}

impl Entry {
    fn overlaps(&self, other: &Entry) -> bool {
        (0..3).all(|a| self.lo[a] <= other.hi[a] && other.lo[a] <= self.hi[a])
    }
}

/// Most grid cells the search allocates; a larger grid gets coarser cells.
const MAX_CELLS: usize = 1 << 22;

/// The pairs `(s, t)`, `s < t`, of triangles (indices into `triangles`)
/// that cross each other and share no vertex, skipping triangles for which
/// `skip` is true; sorted. `positions` shape n (any length unit).
pub fn crossing_triangle_pairs(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    skip: &dyn Fn(usize) -> bool,
) -> Vec<(usize, usize)> {
    let kept: Vec<usize> = (0..triangles.len()).filter(|&t| !skip(t)).collect();
    if kept.len() < 2 {
        return Vec::new();
    }
    let corners = |t: usize| triangles[t].map(|i| positions[i as usize]);
    let mut edge_sum = 0.0;
    let boxes: Vec<(DVec3, DVec3)> = kept
        .iter()
        .map(|&t| {
            let [a, b, c] = corners(t);
            edge_sum += a.distance(b) + b.distance(c) + c.distance(a);
            (a.min(b).min(c), a.max(b).max(c))
        })
        .collect();
    if !edge_sum.is_finite() {
        return Vec::new();
    }
    let (lo, hi) = boxes.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), (a, b)| (lo.min(*a), hi.max(*b)),
    );
    let mut cell = (2.0 * edge_sum / (3.0 * kept.len() as f64)).max(1e-9);
    let dims = loop {
        let d = ((hi - lo) / cell).floor() + DVec3::ONE;
        let d = [d.x as usize, d.y as usize, d.z as usize];
        let fits = d.iter().all(|&x| x <= u16::MAX as usize);
        if fits && d[0].saturating_mul(d[1]).saturating_mul(d[2]) <= MAX_CELLS {
            break d;
        }
        cell *= 2.0;
    };
    let cell_of = |p: DVec3| {
        let c = ((p - lo) / cell).floor();
        [
            (c.x.max(0.0) as usize).min(dims[0] - 1),
            (c.y.max(0.0) as usize).min(dims[1] - 1),
            (c.z.max(0.0) as usize).min(dims[2] - 1),
        ]
    };
    // Each box's cells, from its low corner's to its high corner's.
    let spans: Vec<([usize; 3], [usize; 3])> = boxes
        .iter()
        .map(|(a, b)| (cell_of(*a), cell_of(*b)))
        .collect();
    let cells_of = |&(l, h): &([usize; 3], [usize; 3])| {
        (l[2]..=h[2]).flat_map(move |z| {
            (l[1]..=h[1]).flat_map(move |y| {
                let row = (z * dims[1] + y) * dims[0];
                (l[0]..=h[0]).map(move |x| row + x)
            })
        })
    };
    // Counting sort of (cell, kept triangle) entries.
    let cells = dims[0] * dims[1] * dims[2];
    let mut start = vec![0u32; cells + 1];
    for span in &spans {
        for c in cells_of(span) {
            start[c + 1] += 1;
        }
    }
    for c in 0..cells {
        start[c + 1] += start[c];
    }
    // Each entry carries its box in f32, so a cell's candidates are read
    // from one run of memory; rounding is monotone, so the f32 overlap test
    // keeps every pair whose f64 boxes overlap.
    let mut fill = start.clone();
    let mut entries = vec![Entry::default(); start[cells] as usize];
    for (k, (b, span)) in boxes.iter().zip(&spans).enumerate() {
        let entry = Entry {
            triangle: kept[k] as u32,
            vertices: triangles[kept[k]],
            lo: b.0.as_vec3().to_array(),
            hi: b.1.as_vec3().to_array(),
            low_cell: span.0.map(|c| c as u16),
        };
        for c in cells_of(span) {
            entries[fill[c] as usize] = entry;
            fill[c] += 1;
        }
    }
    // Each cell's entries by the low x of their boxes, so a pass over the
    // ones after an entry stops at the first that starts beyond its end.
    let sort_cells = |cells: std::ops::Range<usize>, part: &mut [Entry]| {
        let base = start[cells.start] as usize;
        for c in cells {
            let (a, b) = (start[c] as usize - base, start[c + 1] as usize - base);
            part[a..b].sort_unstable_by(|p, q| p.lo[0].total_cmp(&q.lo[0]));
        }
    };
    // Two threads over halves of the work, the pairs within cells (one
    // thread inside `util::on_one_thread`); the sort of the pairs found
    // makes the result independent of the split.
    let mut work = 0u64;
    let work_before: Vec<u64> = (0..=cells)
        .map(|c| {
            let before = work;
            if c < cells {
                work += u64::from(start[c + 1] - start[c]).pow(2);
            }
            before
        })
        .collect();
    let middle = work_before.partition_point(|&w| w < work / 2).min(cells);
    {
        let (low, high) = entries.split_at_mut(start[middle] as usize);
        crate::util::join(
            "crossing-sort",
            || sort_cells(0..middle, low),
            || sort_cells(middle..cells, high),
        );
    }
    let pairs_in = |cells: std::ops::Range<usize>| {
        let mut pairs = Vec::new();
        for c in cells {
            let list = &entries[start[c] as usize..start[c + 1] as usize];
            let here = [
                c % dims[0],
                (c / dims[0]) % dims[1],
                c / (dims[0] * dims[1]),
            ];
            let here = here.map(|x| x as u16);
            for (i, ep) in list.iter().enumerate() {
                for eq in list[i + 1..].iter().take_while(|e| e.lo[0] <= ep.hi[0]) {
                    // Tested only in the cell of the overlap's low corner
                    // (`cell_of` is monotone on each axis).
                    if !ep.overlaps(eq)
                        || (0..3).any(|a| ep.low_cell[a].max(eq.low_cell[a]) != here[a])
                        || ep.vertices.iter().any(|v| eq.vertices.contains(v))
                    {
                        continue;
                    }
                    let (s, t) = (ep.triangle as usize, eq.triangle as usize);
                    if triangles_cross(corners(s), corners(t)) {
                        pairs.push((s.min(t), s.max(t)));
                    }
                }
            }
        }
        pairs
    };
    let (mut pairs, upper) = crate::util::join(
        "crossing-pairs",
        || pairs_in(0..middle),
        || pairs_in(middle..cells),
    );
    pairs.extend(upper);
    pairs.sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair tested directly, for comparison.
    fn brute_force(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        for s in 0..triangles.len() {
            for t in s + 1..triangles.len() {
                let (ts, tt) = (triangles[s], triangles[t]);
                if ts.iter().any(|v| tt.contains(v)) {
                    continue;
                }
                let c = |t: [u32; 3]| t.map(|i| positions[i as usize]);
                if triangles_cross(c(ts), c(tt)) {
                    pairs.push((s, t));
                }
            }
        }
        pairs
    }

    /// Two crumpled grids of 10x10 quads, one through the other: the grid
    /// search finds exactly the pairs that testing every pair finds.
    #[test]
    fn the_grid_search_finds_what_testing_every_pair_finds() {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for sheet in 0..2 {
            let base = positions.len() as u32;
            for j in 0..11 {
                for i in 0..11 {
                    let (x, y) = (i as f64 * 0.1, j as f64 * 0.1);
                    let z = if sheet == 0 {
                        0.15 * (7.0 * x).sin() * (5.0 * y).cos()
                    } else {
                        0.12 * (4.0 * x + 3.0 * y).cos()
                    };
                    positions.push(DVec3::new(x + 0.03 * sheet as f64, y, z));
                }
            }
            for j in 0..10u32 {
                for i in 0..10u32 {
                    let v = base + j * 11 + i;
                    triangles.push([v, v + 1, v + 12]);
                    triangles.push([v, v + 12, v + 11]);
                }
            }
        }
        let expected = brute_force(&positions, &triangles);
        assert!(expected.len() > 20, "{} crossing pairs", expected.len());
        assert_eq!(
            crossing_triangle_pairs(&positions, &triangles, &|_| false),
            expected
        );
        let skip_first_half = |t: usize| t < 100;
        let kept: Vec<(usize, usize)> = expected
            .iter()
            .copied()
            .filter(|&(s, t)| !skip_first_half(s) && !skip_first_half(t))
            .collect();
        assert_eq!(
            crossing_triangle_pairs(&positions, &triangles, &skip_first_half),
            kept
        );
    }
}
