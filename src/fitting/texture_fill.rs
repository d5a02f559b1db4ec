//! The colour of the texels the image does not see (the crown, the back of
//! the head, the neck, the ears' backs): the fully seen texels' colours
//! carried smoothly outwards by push-pull (a pyramid of 2 x 2 weighted means,
//! then each level filled from the next coarser one, bilinearly), so that
//! skin continues down the neck and hair over the crown instead of the face
//! ending at a uniform fill. The texture's columns wrap (the cylindrical
//! unwrap's seam joins its left and right edges).

/// Texels per side of the finest fill cell: the fill is smooth, and at a
/// quarter of the texture's side it costs a sixteenth.
pub const CELL: usize = 4;

/// A square grid of colours with weights (row-major, side `size`).
struct Level {
    size: usize,
    /// Per texel `sum w c` (the colour times its weight) and `sum w`.
    colour: Vec<[f32; 3]>,
    weight: Vec<f32>,
}

impl Level {
    /// The 2 x 2 sums of `self` (side halved, at least 1).
    fn coarser(&self) -> Level {
        let size = (self.size / 2).max(1);
        let mut colour = vec![[0.0f32; 3]; size * size];
        let mut weight = vec![0.0f32; size * size];
        for y in 0..self.size {
            let cy = (y / 2).min(size - 1);
            for x in 0..self.size {
                let cx = (x / 2).min(size - 1);
                let (k, c) = (y * self.size + x, cy * size + cx);
                for (sum, v) in colour[c].iter_mut().zip(self.colour[k]) {
                    *sum += v;
                }
                weight[c] += self.weight[k];
            }
        }
        Level {
            size,
            colour,
            weight,
        }
    }

    /// The filled colour of `self` (shape size^2) from `coarse`, the filled
    /// next coarser level: each texel's own mean where its weight reaches 1,
    /// else blended with the coarser fill sampled at its centre.
    fn fill_from(&self, coarse: &Filled) -> Vec<[f32; 3]> {
        let mut out = Vec::with_capacity(self.size * self.size);
        for y in 0..self.size {
            let row = coarse.row(self.size, y);
            for x in 0..self.size {
                let k = y * self.size + x;
                let w = self.weight[k].min(1.0);
                let own = if self.weight[k] > 0.0 {
                    let inv = 1.0 / self.weight[k];
                    self.colour[k].map(|c| c * inv)
                } else {
                    [0.0; 3]
                };
                if w >= 1.0 {
                    out.push(own);
                    continue;
                }
                let p = coarse.at_row(self.size, x, &row);
                out.push([
                    own[0] * w + p[0] * (1.0 - w),
                    own[1] * w + p[1] * (1.0 - w),
                    own[2] * w + p[2] * (1.0 - w),
                ]);
            }
        }
        out
    }
}

impl Level {
    /// The unknown cells near the known ones take the colour of the nearest
    /// known cell (its mean with the known cells around it), blended into
    /// `colour` (this level's push-pull fill) linearly over `reach` cells:
    /// push-pull alone averages over a region as wide as the distance, so
    /// next to the known cells its colour is not theirs. Nearest by
    /// breadth-first steps (columns wrapping, rows clamped), known cells in
    /// row-major order first: the same input, the same fill.
    fn continue_nearest(&self, colour: &mut [[f32; 3]], reach: usize) {
        let n = self.size;
        let cells = n * n;
        let neighbours = |k: usize| {
            let (x, y) = (k % n, k / n);
            let mut around = [None; 4];
            around[0] = Some(y * n + (x + n - 1) % n);
            around[1] = Some(y * n + (x + 1) % n);
            around[2] = (y > 0).then(|| k - n);
            around[3] = (y + 1 < n).then(|| k + n);
            around.into_iter().flatten()
        };
        // Each known cell's colour smoothed over the known cells around it.
        let own = |k: usize| self.colour[k].map(|c| c / self.weight[k]);
        let mut nearest: Vec<Option<([f32; 3], usize)>> = vec![None; cells];
        let mut queue = std::collections::VecDeque::new();
        for k in (0..cells).filter(|&k| self.weight[k] > 0.0) {
            let (mut sum, mut count) = (own(k), 1.0f32);
            for j in neighbours(k).filter(|&j| self.weight[j] > 0.0) {
                let c = own(j);
                for i in 0..3 {
                    sum[i] += c[i];
                }
                count += 1.0;
            }
            nearest[k] = Some((sum.map(|v| v / count), 0));
            queue.push_back(k);
        }
        while let Some(k) = queue.pop_front() {
            let (c, d) = nearest[k].expect("queued cells are reached");
            if d >= reach {
                continue;
            }
            for j in neighbours(k) {
                if nearest[j].is_none() {
                    nearest[j] = Some((c, d + 1));
                    queue.push_back(j);
                }
            }
        }
        for (k, near) in nearest.iter().enumerate() {
            if let Some((c, d)) = near
                && self.weight[k] == 0.0
            {
                let t = *d as f32 / reach as f32;
                colour[k] = std::array::from_fn(|i| c[i] * (1.0 - t) + colour[k][i] * t);
            }
        }
        // The nearest colours run out from the known cells in streaks:
        // Gauss-Seidel sweeps of the unknown cells towards their
        // neighbours' mean (the known cells held) smooth them across.
        for _ in 0..SMOOTHING_SWEEPS {
            for k in (0..cells).filter(|&k| self.weight[k] == 0.0) {
                let mut mean = [0.0f32; 3];
                let mut count = 0.0f32;
                for j in neighbours(k) {
                    for i in 0..3 {
                        mean[i] += colour[j][i];
                    }
                    count += 1.0;
                }
                colour[k] = mean.map(|v| v / count);
            }
        }
    }
}

/// A filled level: a colour per texel (row-major, side `size`).
pub struct Filled {
    size: usize,
    colour: Vec<[f32; 3]>,
}

impl Filled {
    /// The colour at the centre of texel `(x, y)` of a grid of side `side`
    /// over the same square, bilinear (columns wrapping, rows clamped).
    #[cfg(test)]
    pub fn at(&self, side: usize, x: usize, y: usize) -> [f32; 3] {
        self.at_row(side, x, &self.row(side, y))
    }

    /// Row `y`'s part of the bilinear sample at the centre of texel
    /// `(x, y)` of a grid of side `side` over the same square (computed once
    /// per row; [`Self::at_row`] finishes it).
    #[inline]
    pub fn row(&self, side: usize, y: usize) -> FillRow {
        let n = self.size;
        let scale = n as f32 / side as f32;
        // Casts, not `floor` (a library call in the baseline x86-64 build):
        // fy >= 0, and fx (in `at_row`) lies in [-0.5, n - 0.5).
        let fy = ((y as f32 + 0.5) * scale - 0.5).clamp(0.0, (n - 1) as f32);
        let y0 = (fy as usize).min(n - 1);
        FillRow {
            scale,
            above: y0 * n,
            below: (y0 + 1).min(n - 1) * n,
            ty: fy - y0 as f32,
        }
    }

    /// The colour at the centre of texel `x` of `row` (columns wrapping,
    /// rows clamped).
    #[inline]
    pub fn at_row(&self, side: usize, x: usize, row: &FillRow) -> [f32; 3] {
        let n = self.size;
        debug_assert!(x < side);
        let fx = (x as f32 + 0.5) * row.scale - 0.5;
        // The left neighbour wraps to the last column, the right one to the
        // first.
        let (x0, tx) = if fx < 0.0 {
            (n - 1, fx + 1.0)
        } else {
            let x0 = (fx as usize).min(n - 1);
            (x0, fx - x0 as f32)
        };
        let x1 = if x0 + 1 >= n { 0 } else { x0 + 1 };
        let (a, b) = (self.colour[row.above + x0], self.colour[row.above + x1]);
        let (c, d) = (self.colour[row.below + x0], self.colour[row.below + x1]);
        let ty = row.ty;
        let mut out = [0.0f32; 3];
        for i in 0..3 {
            let top = a[i] * (1.0 - tx) + b[i] * tx;
            let bottom = c[i] * (1.0 - tx) + d[i] * tx;
            out[i] = top * (1.0 - ty) + bottom * ty;
        }
        out
    }
}

/// One row's part of a bilinear sample of a [`Filled`] level.
pub struct FillRow {
    scale: f32,
    /// Offsets of the rows above and below the sample.
    above: usize,
    below: usize,
    ty: f32,
}

/// Push-pull fill of a `size x size` texture given in runs of texels in
/// row-major order (`runs`: colours 0-255 and weights in [0, 1], each texel
/// counted by its weight: 1 known, 0 unknown). Returns the fill in
/// cells of [`CELL`] texels (a smooth field, sampled per texel with
/// [`Filled::row`] and [`Filled::at_row`]): around the known texels
/// their colours, carried outwards to the others over about `size /
/// coarsest` texels (the pyramid stops at side `coarsest`), and beyond
/// that `far`. `None` when no texel is known.
pub fn push_pull_fill(
    size: usize,
    runs: &[(&[[f64; 3]], &[f64])],
    coarsest: usize,
    far: [f64; 3],
) -> Option<Filled> {
    let cells = (size / CELL).max(1);
    let mut colour = vec![[0.0f32; 3]; cells * cells];
    let mut weight = vec![0.0f32; cells * cells];
    // Texel k = y size + x, counted along the runs (no division per texel).
    let (mut k, mut x, mut y) = (0, 0, 0);
    for (colours, weights) in runs {
        for (c, w) in colours.iter().zip(weights.iter()) {
            if *w > 0.0 && k < size * size {
                let cell = (y / CELL).min(cells - 1) * cells + (x / CELL).min(cells - 1);
                let w = w.min(1.0) as f32;
                for i in 0..3 {
                    colour[cell][i] += c[i] as f32 * w;
                }
                weight[cell] += w;
            }
            k += 1;
            x += 1;
            if x == size {
                (x, y) = (0, y + 1);
            }
        }
    }
    if k != size * size || !weight.iter().any(|&w| w > 0.0) {
        return None;
    }
    let mut levels = vec![Level {
        size: cells,
        colour,
        weight,
    }];
    while levels.last().is_some_and(|l| l.size > coarsest) {
        let next = levels.last().expect("a level").coarser();
        levels.push(next);
    }
    // Beyond the coarsest level's reach, the far fill.
    let far = Filled {
        size: 1,
        colour: vec![far.map(|c| c as f32)],
    };
    let top = levels.last().expect("a level");
    let mut filled = Filled {
        size: top.size,
        colour: top.fill_from(&far),
    };
    for level in levels.iter().rev().skip(1) {
        filled = Filled {
            size: level.size,
            colour: level.fill_from(&filled),
        };
    }
    levels[0].continue_nearest(&mut filled.colour, NEAR_REACH_CELLS);
    Some(filled)
}

/// How far (cells of [`CELL`] texels) the nearest known colour reaches
/// before the fill is push-pull's alone.
pub const NEAR_REACH_CELLS: usize = 16;

/// Sweeps that smooth the nearest colours' streaks (each spreads a cell's
/// colour about one cell further).
pub const SMOOTHING_SWEEPS: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_texels_keep_their_colour_and_the_rest_come_from_the_nearest() {
        let size = 64;
        let mut colour = vec![[0.0f64; 3]; size * size];
        let mut known = vec![false; size * size];
        // A red block at the left edge, a blue block in the middle.
        for y in 20..40 {
            for x in 0..8 {
                colour[y * size + x] = [200.0, 20.0, 20.0];
                known[y * size + x] = true;
            }
            for x in 30..40 {
                colour[y * size + x] = [20.0, 20.0, 200.0];
                known[y * size + x] = true;
            }
        }
        let weight: Vec<f64> = known.iter().map(|&k| f64::from(u8::from(k))).collect();
        let filled = push_pull_fill(size, &[(&colour, &weight)], 1, [110.0, 20.0, 110.0]).unwrap();
        let at = |x: usize, y: usize| filled.at(size, x, y);
        assert_eq!(at(4, 30), [200.0, 20.0, 20.0]);
        assert_eq!(at(35, 30), [20.0, 20.0, 200.0]);
        // Beside each block, its colour.
        let near_red = at(12, 30);
        let near_blue = at(44, 30);
        assert!(near_red[0] > 120.0 && near_red[2] < 100.0, "{near_red:?}");
        assert!(
            near_blue[2] > 120.0 && near_blue[0] < 100.0,
            "{near_blue:?}"
        );
        // Every texel gets a colour between the two.
        for y in 0..size {
            for x in 0..size {
                assert!(at(x, y).iter().all(|v| (19.9..=200.1).contains(v)));
            }
        }
        // The columns wrap: sampled past the right edge, the first
        // column's colour comes in.
        let two = Filled {
            size: 2,
            colour: vec![
                [200.0, 0.0, 0.0],
                [0.0, 0.0, 200.0],
                [200.0, 0.0, 0.0],
                [0.0, 0.0, 200.0],
            ],
        };
        assert_eq!(two.at(8, 7, 0), [75.0, 0.0, 125.0]);
        assert_eq!(two.at(8, 0, 0), [125.0, 0.0, 75.0]);
        assert!(push_pull_fill(4, &[(&[[9.0; 3]; 16], &[0.0; 16])], 1, [0.0; 3]).is_none());
        // With the pyramid stopped at side 8 (cells of 32 texels), texels
        // beyond its reach and the nearest colour's take the far colour;
        // beside the known block the nearest colour continues it.
        let big = 256;
        let mut colour = vec![[0.0f64; 3]; big * big];
        let mut weight = vec![0.0f64; big * big];
        for y in 120..136 {
            for x in 0..16 {
                colour[y * big + x] = [200.0, 20.0, 20.0];
                weight[y * big + x] = 1.0;
            }
        }
        let near_only = push_pull_fill(big, &[(&colour, &weight)], 8, [0.0, 250.0, 0.0]).unwrap();
        assert!(near_only.at(big, 128, 10)[1] > 200.0);
        assert_eq!(near_only.at(big, 4, 128), [200.0, 20.0, 20.0]);
        let beside = near_only.at(big, 24, 128);
        assert!(beside[0] > 150.0 && beside[1] < 100.0, "{beside:?}");
    }
}
