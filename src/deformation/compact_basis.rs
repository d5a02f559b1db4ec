//! The basis fields in a vertex-major f32 layout for the fast w-step:
//! blending (Eq. 5) and the gradient's pull-back to the weights both stream
//! the whole basis once, so they are memory-bound; f32 halves the bytes and
//! the vertex-major layout keeps each vertex's m fields together. Work is
//! split into a fixed number of vertex ranges on scoped threads and the
//! partial sums are added in a fixed order, so results are reproducible.

use faer::Mat;
use glam::DVec3;

use super::blend::{Blend, sym_from6};
use crate::geometry::rotation::exp_rotation;

/// Threads used for one pass.
pub const THREADS: usize = 2;

/// Per vertex i a block of nine rows of m values (`block = 9 m` floats at
/// `i * block`): rows 0-2 the x, y, z components of `log R_l,i` over l, rows
/// 3-8 the six entries of `S'_l,i` over l. Rows are contiguous in l, so the
/// blend is nine dot products and the pull-back nine axpys, both SIMD-friendly.
pub struct CompactBasis {
    pub vertex_count: usize,
    pub basis_len: usize,
    /// Row length: m rounded up to a multiple of 8 (zero padded).
    stride: usize,
    data: Vec<f32>,
}

fn ranges(n: usize) -> Vec<std::ops::Range<usize>> {
    let chunk = n.div_ceil(THREADS);
    (0..THREADS)
        .map(|t| (t * chunk).min(n)..((t + 1) * chunk).min(n))
        .collect()
}

/// `sum_l a_l b_l` with eight independent lanes (vectorises without fast-math).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    for (ca, cb) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
        for k in 0..8 {
            acc[k] += ca[k] * cb[k];
        }
    }
    acc.iter().sum()
}

impl CompactBasis {
    /// From the `(3n x m)` and `(6n x m)` matrices of the space.
    pub fn new(log_rotations: &Mat<f64>, stretches: &Mat<f64>) -> Self {
        let n = log_rotations.nrows() / 3;
        let m = log_rotations.ncols();
        let stride = m.div_ceil(8) * 8;
        let block = 9 * stride;
        let mut data = vec![0.0f32; n * block];
        for l in 0..m {
            let cr = log_rotations.col(l);
            let cs = stretches.col(l);
            for i in 0..n {
                for k in 0..3 {
                    data[i * block + k * stride + l] = cr[3 * i + k] as f32;
                }
                for k in 0..6 {
                    data[i * block + (3 + k) * stride + l] = cs[6 * i + k] as f32;
                }
            }
        }
        Self {
            vertex_count: n,
            basis_len: m,
            stride,
            data,
        }
    }

    /// Eq. 5 for all vertices; `theta = (w_R, w_S)` (shape 2m).
    pub fn blend(&self, theta: &[f64]) -> Blend {
        let n = self.vertex_count;
        let (wr, ws) = self.weight_rows(theta);
        let (wr, ws) = (&wr, &ws);
        let parts: Vec<Blend> = crate::util::map_parts(ranges(n), |range| {
            crate::util::vectorised(|| {
                let mut out = Blend {
                    rotation_vectors: Vec::with_capacity(range.len()),
                    rotations: Vec::with_capacity(range.len()),
                    stretches: Vec::with_capacity(range.len()),
                };
                for i in range {
                    let (v, r, s) = self.blend_vertex(i, wr, ws);
                    out.rotation_vectors.push(v);
                    out.rotations.push(r);
                    out.stretches.push(s);
                }
                out
            })
        });
        let mut all = Blend {
            rotation_vectors: Vec::with_capacity(n),
            rotations: Vec::with_capacity(n),
            stretches: Vec::with_capacity(n),
        };
        for p in parts {
            all.rotation_vectors.extend(p.rotation_vectors);
            all.rotations.extend(p.rotations);
            all.stretches.extend(p.stretches);
        }
        all
    }

    /// Pulls per-vertex gradients back to the weights:
    /// `g_w_R,l = sum_i log R_l,i . g_phi_i`, `g_w_S,l = sum_i S'_l,i . g_s_i`
    /// (`g_phi` shape n x 3, `g_s` shape n x 6), returned stacked (shape 2m).
    /// Sums run in f32 over blocks of 256 vertices and in f64 across blocks.
    pub fn pull_back(&self, g_phi: &[[f64; 3]], g_s: &[[f64; 6]]) -> Vec<f64> {
        let (n, stride) = (self.vertex_count, self.stride);
        let parts: Vec<Vec<f64>> = crate::util::map_parts(ranges(n), |range| {
            crate::util::vectorised(|| {
                let mut total = vec![0.0f64; 2 * stride];
                let mut acc = vec![0.0f32; 2 * stride];
                for (count, i) in range.enumerate() {
                    self.accumulate_vertex(i, &g_phi[i], &g_s[i], &mut acc);
                    flush_every_256(count, &mut acc, &mut total);
                }
                flush(&mut acc, &mut total);
                total
            })
        });
        self.sum_parts(parts)
    }

    /// Eq. 5 and the pull-back in one pass over the basis: per vertex `i`
    /// the blend `(v_i, R_i, S_i)`, then `local(i, v_i, R_i, S_i)` gives the
    /// per-vertex gradients `(g_phi_i, g_s_i)` (as in [`Self::pull_back`]),
    /// which are pulled back while the vertex's rows are still in cache. The
    /// basis is streamed once instead of twice; the results are bit for bit
    /// those of [`Self::blend`] followed by [`Self::pull_back`] (same
    /// vertex ranges, same order of sums).
    pub fn blend_and_pull_back(
        &self,
        theta: &[f64],
        local: &(dyn Fn(usize, DVec3, glam::DMat3, glam::DMat3) -> ([f64; 3], [f64; 6]) + Sync),
    ) -> (Blend, Vec<f64>) {
        let (n, stride) = (self.vertex_count, self.stride);
        let (wr, ws) = self.weight_rows(theta);
        let (wr, ws) = (&wr, &ws);
        let parts: Vec<(Blend, Vec<f64>)> = crate::util::map_parts(ranges(n), |range| {
            crate::util::vectorised(|| {
                let mut out = Blend {
                    rotation_vectors: Vec::with_capacity(range.len()),
                    rotations: Vec::with_capacity(range.len()),
                    stretches: Vec::with_capacity(range.len()),
                };
                let mut total = vec![0.0f64; 2 * stride];
                let mut acc = vec![0.0f32; 2 * stride];
                for (count, i) in range.enumerate() {
                    let (v, r, s) = self.blend_vertex(i, wr, ws);
                    let (g_phi, g_s) = local(i, v, r, s);
                    self.accumulate_vertex(i, &g_phi, &g_s, &mut acc);
                    flush_every_256(count, &mut acc, &mut total);
                    out.rotation_vectors.push(v);
                    out.rotations.push(r);
                    out.stretches.push(s);
                }
                flush(&mut acc, &mut total);
                (out, total)
            })
        });
        let mut all = Blend {
            rotation_vectors: Vec::with_capacity(n),
            rotations: Vec::with_capacity(n),
            stretches: Vec::with_capacity(n),
        };
        let mut sums = Vec::with_capacity(parts.len());
        for (p, total) in parts {
            all.rotation_vectors.extend(p.rotation_vectors);
            all.rotations.extend(p.rotations);
            all.stretches.extend(p.stretches);
            sums.push(total);
        }
        (all, self.sum_parts(sums))
    }

    /// `theta = (w_R, w_S)` (shape 2m) as two zero-padded f32 rows.
    fn weight_rows(&self, theta: &[f64]) -> (Vec<f32>, Vec<f32>) {
        let (m, stride) = (self.basis_len, self.stride);
        let mut wr = vec![0.0f32; stride];
        let mut ws = vec![0.0f32; stride];
        for l in 0..m {
            wr[l] = theta[l] as f32;
            ws[l] = theta[m + l] as f32;
        }
        (wr, ws)
    }

    /// Eq. 5 at vertex `i`: the rotation vector, `R_i = exp(v_i)` and
    /// `S_i = I + S'_i`.
    #[inline(always)]
    fn blend_vertex(&self, i: usize, wr: &[f32], ws: &[f32]) -> (DVec3, glam::DMat3, glam::DMat3) {
        let stride = self.stride;
        let block = 9 * stride;
        let b = &self.data[i * block..(i + 1) * block];
        let row = |k: usize| &b[k * stride..(k + 1) * stride];
        let v = DVec3::new(
            dot(row(0), wr) as f64,
            dot(row(1), wr) as f64,
            dot(row(2), wr) as f64,
        );
        let six: [f64; 6] = std::array::from_fn(|k| dot(row(3 + k), ws) as f64);
        (v, exp_rotation(v), glam::DMat3::IDENTITY + sym_from6(six))
    }

    /// `acc += (log R_l,i . g_phi, S'_l,i . g_s)` over l (f32, shape 2 stride).
    #[inline(always)]
    fn accumulate_vertex(&self, i: usize, g_phi: &[f64; 3], g_s: &[f64; 6], acc: &mut [f32]) {
        let stride = self.stride;
        let block = 9 * stride;
        let b = &self.data[i * block..(i + 1) * block];
        let (acc_r, acc_s) = acc.split_at_mut(stride);
        for k in 0..3 {
            let g = g_phi[k] as f32;
            for (a, x) in acc_r.iter_mut().zip(&b[k * stride..(k + 1) * stride]) {
                *a += x * g;
            }
        }
        for k in 0..6 {
            let g = g_s[k] as f32;
            for (a, x) in acc_s.iter_mut().zip(&b[(3 + k) * stride..(4 + k) * stride]) {
                *a += x * g;
            }
        }
    }

    /// The per-range sums (each shape 2 stride) added in range order
    /// (shape 2m).
    fn sum_parts(&self, parts: Vec<Vec<f64>>) -> Vec<f64> {
        let (m, stride) = (self.basis_len, self.stride);
        let mut out = vec![0.0f64; 2 * m];
        for p in parts {
            for l in 0..m {
                out[l] += p[l];
                out[m + l] += p[stride + l];
            }
        }
        out
    }
}

/// Moves the f32 sums into the f64 totals after every 256 vertices.
#[inline]
fn flush_every_256(count: usize, acc: &mut [f32], total: &mut [f64]) {
    if count % 256 == 255 {
        flush(acc, total);
    }
}

fn flush(acc: &mut [f32], total: &mut [f64]) {
    for (t, a) in total.iter_mut().zip(acc.iter_mut()) {
        *t += *a as f64;
        *a = 0.0;
    }
}
