//! Crossing triangle pairs: pairs of triangles sharing no vertex where an
//! edge of one passes through the other, the measure of "crossing
//! triangles" in the docs, the tests and the fit's reach limit.
//!
//! Candidates come from a dense uniform grid (cells twice the mean edge
//! length) filled by counting sort in the order of the boxes' low y, so
//! each cell's entries are sorted by it and a scan stops at the first box
//! that starts past the current one; a pair is tested only in the cell that
//! holds the low corner of its two bounding boxes' overlap, so each pair is
//! tested once and no set of seen pairs is kept. The cells are split
//! between two threads by their work (entries squared). A candidate pair is
//! tested exactly by each triangle's plane once ([`triangles_cross`]). On
//! the head (19k triangles away from the lips) this took 5-8 ms where a
//! hashed grid with a seen-pair set took 50-130 ms (docs/fitting.md, "The
//! reach limit"); 3.4 M instructions of its 40 M went to `floor` and nested
//! iterators over each box's cells, and 3.6 M to six segment tests per
//! candidate, each with its own plane (32.7 M in all once empty cells were
//! skipped before their coordinates are worked out; 28.7 M with cells
//! sorted by y and `near_lips` only near the lips). The candidate filter
//! without branches took a check of dev 1's head from 6.6 to 4.7 ms on one
//! thread (the same 16.6 M instructions, fewer mispredicted), and one sort
//! of the boxes by y instead of one per cell to 13.9 M.

use glam::DVec3;

/// Whether an edge of `s` passes through triangle `t` (strictly inside
/// both): for each edge `p q`, its ends on opposite sides of `t`'s plane
/// and the point where it meets the plane inside `t`'s three edges. The
/// plane's normal and the corners' signed distances to it are computed
/// once for the three edges, in the same floating-point operations as per
/// edge, so the answers are the same; a triangle wholly on one side of the
/// plane (most candidates on a smooth surface) is done after them.
fn edges_cross(s: [DVec3; 3], t: [DVec3; 3]) -> bool {
    let [a, b, c] = t;
    let n = (b - a).cross(c - a);
    let d = s.map(|p| n.dot(p - a));
    if (d[0] > 0.0 && d[1] > 0.0 && d[2] > 0.0) || (d[0] < 0.0 && d[1] < 0.0 && d[2] < 0.0) {
        return false;
    }
    [(0, 1), (1, 2), (2, 0)].into_iter().any(|(i, j)| {
        let (dp, dq) = (d[i], d[j]);
        if dp * dq >= 0.0 {
            return false;
        }
        let (p, q) = (s[i], s[j]);
        let x = p + (q - p) * (dp / (dp - dq));
        let inside = |u: DVec3, v: DVec3| n.dot((v - u).cross(x - u)) > 0.0;
        inside(a, b) && inside(b, c) && inside(c, a)
    })
}

/// Whether triangles `s` and `t` (corner positions) cross: an edge of
/// either passes through the other.
pub fn triangles_cross(s: [DVec3; 3], t: [DVec3; 3]) -> bool {
    edges_cross(s, t) || edges_cross(t, s)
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
    /// Whether the boxes of `self` and `other` overlap, given that
    /// `self.lo[1] <= other.lo[1] <= self.hi[1]` (a cell's entries are
    /// scanned in the order of their low y, up to the first that starts
    /// past `self`'s end): then they overlap in y, and the x and z tests
    /// are left, all four without branches.
    #[inline]
    fn overlaps_after(&self, other: &Entry) -> bool {
        (self.lo[0] <= other.hi[0])
            & (other.lo[0] <= self.hi[0])
            & (self.lo[2] <= other.hi[2])
            & (other.lo[2] <= self.hi[2])
    }

    /// Whether the triangles share a vertex (nine comparisons, without
    /// branches).
    #[inline]
    fn shares_a_vertex(&self, other: &Entry) -> bool {
        let [a, b, c] = self.vertices;
        let has =
            |v: u32| (other.vertices[0] == v) | (other.vertices[1] == v) | (other.vertices[2] == v);
        has(a) | has(b) | has(c)
    }
}

/// The indices of `boxes` in the order of their low corners' y as f32 (the
/// value the entries hold; `f32::total_cmp`'s order, ties by index).
fn order_by_low_y(boxes: &[(DVec3, DVec3)]) -> Vec<usize> {
    // f32 bits mapped to integers of the same order: negative values
    // reversed, positive ones above them.
    let key = |y: f32| {
        let b = y.to_bits();
        if b >> 31 == 1 { !b } else { b | 0x8000_0000 }
    };
    let mut keyed: Vec<u64> = boxes
        .iter()
        .enumerate()
        .map(|(k, b)| (u64::from(key(b.0.y as f32)) << 32) | k as u64)
        .collect();
    keyed.sort_unstable();
    keyed
        .into_iter()
        .map(|x| (x & 0xffff_ffff) as usize)
        .collect()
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
    // The cell holding `p`: the quotients are >= 0 up to rounding, where
    // truncation is floor (the library call `floor` was a tenth of the
    // search's instructions), and a rounded -0.x clamps to 0 either way.
    let cell_of = |p: DVec3| {
        let c = (p - lo) / cell;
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
    // `visit(cell)` for each cell of a span, x fastest (plain loops: the
    // nested iterators were a tenth of the search's instructions).
    let for_cells_of = |&(l, h): &([usize; 3], [usize; 3]), visit: &mut dyn FnMut(usize)| {
        for z in l[2]..=h[2] {
            for y in l[1]..=h[1] {
                let row = (z * dims[1] + y) * dims[0];
                for x in l[0]..=h[0] {
                    visit(row + x);
                }
            }
        }
    };
    // Counting sort of (cell, kept triangle) entries.
    let cells = dims[0] * dims[1] * dims[2];
    let mut start = vec![0u32; cells + 1];
    for span in &spans {
        for_cells_of(span, &mut |c| start[c + 1] += 1);
    }
    for c in 0..cells {
        start[c + 1] += start[c];
    }
    // Each entry carries its box in f32, so a cell's candidates are read
    // from one run of memory; rounding is monotone, so the f32 overlap test
    // keeps every pair whose f64 boxes overlap.
    //
    // The boxes go into their cells in the order of their low y, which the
    // counting sort keeps in every cell (one sort of the boxes instead of
    // one per cell), so a pass over the entries after one stops at the
    // first that starts beyond its end. y, the head's vertical axis, leaves
    // fewer boxes overlapping along it than x or z (0.9 M fewer
    // instructions per check than x on dev 1, 13 and 44's heads; the
    // cell's widest axis was worse than either).
    let mut fill = start.clone();
    let mut entries = vec![Entry::default(); start[cells] as usize];
    for k in order_by_low_y(&boxes) {
        let (b, span) = (&boxes[k], &spans[k]);
        let entry = Entry {
            triangle: kept[k] as u32,
            vertices: triangles[kept[k]],
            lo: b.0.as_vec3().to_array(),
            hi: b.1.as_vec3().to_array(),
            low_cell: span.0.map(|c| c as u16),
        };
        for_cells_of(span, &mut |c| {
            entries[fill[c] as usize] = entry;
            fill[c] += 1;
        });
    }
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
    let pairs_in = |cells: std::ops::Range<usize>| {
        let mut pairs = Vec::new();
        for c in cells {
            let list = &entries[start[c] as usize..start[c + 1] as usize];
            if list.len() < 2 {
                continue;
            }
            let here = [
                c % dims[0],
                (c / dims[0]) % dims[1],
                c / (dims[0] * dims[1]),
            ];
            let here = here.map(|x| x as u16);
            for (i, ep) in list.iter().enumerate() {
                for eq in list[i + 1..].iter().take_while(|e| e.lo[1] <= ep.hi[1]) {
                    // Tested only in the cell of the overlap's low corner
                    // (`cell_of` is monotone on each axis). The three
                    // conditions are combined without branches: on dev 1's
                    // head the boxes overlap for 53% of the 348k candidates
                    // and all three hold for 2% (7.3k), so a branch per
                    // condition was mispredicted about as often as taken.
                    let low_here = (ep.low_cell[0].max(eq.low_cell[0]) == here[0])
                        & (ep.low_cell[1].max(eq.low_cell[1]) == here[1])
                        & (ep.low_cell[2].max(eq.low_cell[2]) == here[2]);
                    let test = u8::from(ep.overlaps_after(eq))
                        & u8::from(low_here)
                        & u8::from(!ep.shares_a_vertex(eq));
                    // `black_box` keeps the combination as computed (the
                    // compiler otherwise splits it back into branches).
                    if std::hint::black_box(test) == 0 {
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

    /// Whether segment `p q` crosses triangle `a b c`, one segment at a
    /// time (the test before `edges_cross` shared the plane between them).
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

    /// Random triangle pairs near each other, many of them crossing, some
    /// with a corner in the other's plane or sharing a corner's position:
    /// the shared-plane test answers as six separate segment tests do.
    #[test]
    fn the_shared_plane_test_answers_as_six_segment_tests() {
        let mut uniform = crate::util::uniform_stream(0x2545_f491_4f6c_dd1du64);
        let (mut crossing, mut total) = (0, 0);
        for round in 0..200_000 {
            let mut point = || DVec3::new(uniform(), uniform(), uniform());
            let s = [point(), point(), point()];
            let mut t = [point(), point(), point()];
            match round % 4 {
                // A corner of t in s's plane.
                1 => t[0] = s[0] * 0.3 + s[1] * 0.3 + s[2] * 0.4,
                // A corner at the same position.
                2 => t[1] = s[2],
                // t flat in z, s through it.
                3 => t.iter_mut().for_each(|p| p.z = 0.5),
                _ => {}
            }
            let reference = {
                let [a, b, c] = s;
                let [d, e, f] = t;
                segment_crosses_triangle(a, b, d, e, f)
                    || segment_crosses_triangle(b, c, d, e, f)
                    || segment_crosses_triangle(c, a, d, e, f)
                    || segment_crosses_triangle(d, e, a, b, c)
                    || segment_crosses_triangle(e, f, a, b, c)
                    || segment_crosses_triangle(f, d, a, b, c)
            };
            assert_eq!(triangles_cross(s, t), reference, "{s:?} {t:?}");
            crossing += usize::from(reference);
            total += 1;
        }
        assert!(crossing > total / 20, "{crossing} of {total} cross");
    }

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
