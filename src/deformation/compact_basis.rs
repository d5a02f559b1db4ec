//! The basis fields in a vertex-major f32 layout for the fast w-step:
//! blending (Eq. 5) and the gradient's pull-back to the weights both stream
//! the whole basis once, so they are memory-bound; f32 halves the bytes and
//! the vertex-major layout keeps each vertex's m fields together. Work is
//! split into a fixed number of vertex ranges on scoped threads and the
//! partial sums are added in a fixed order, so results are reproducible.

use faer::MatRef;

use super::shared_array::SharedArray;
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
    /// `n * 9 * stride` values; where the cache file's memory map holds
    /// them, there.
    data: SharedArray<f32>,
}

/// A vertex's energy and gradients from its blend: `(i, v_i, R_i, S_i) ->
/// (e_i, g_phi_i, g_s_i)` (rotation vector, rotation, stretch; the
/// gradients as in [`CompactBasis::pull_back`]).
pub type LocalEnergyGradient<'a> =
    dyn Fn(usize, DVec3, glam::DMat3, glam::DMat3) -> (f64, [f64; 3], [f64; 6]) + Sync + 'a;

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
    pub fn new(log_rotations: MatRef<f64>, stretches: MatRef<f64>) -> Self {
        let n = log_rotations.nrows() / 3;
        let m = log_rotations.ncols();
        let stride = Self::stride_for(m);
        let block = 9 * stride;
        let mut data = vec![0.0f32; n * block];
        // Tiles of vertices, so that the scattered writes of all m columns
        // stay in cache (one pass over the whole layout per column was 4 GB
        // of memory traffic).
        const TILE: usize = 64;
        for start in (0..n).step_by(TILE) {
            let tile = start..(start + TILE).min(n);
            for l in 0..m {
                let cr = log_rotations.col(l);
                let cs = stretches.col(l);
                for i in tile.clone() {
                    let out = &mut data[i * block..(i + 1) * block];
                    for k in 0..3 {
                        out[k * stride + l] = cr[3 * i + k] as f32;
                    }
                    for k in 0..6 {
                        out[(3 + k) * stride + l] = cs[6 * i + k] as f32;
                    }
                }
            }
        }
        Self {
            vertex_count: n,
            basis_len: m,
            stride,
            data: SharedArray::Owned(data),
        }
    }

    /// The row length for `m` basis models: `m` rounded up to a multiple of 8.
    pub fn stride_for(m: usize) -> usize {
        m.div_ceil(8) * 8
    }

    /// The layout of `n` vertices and `m` models from its values (as
    /// [`Self::values`] gives them), or why not.
    pub fn from_values(n: usize, m: usize, data: SharedArray<f32>) -> Result<Self, String> {
        let stride = Self::stride_for(m);
        if n.checked_mul(9 * stride) != Some(data.len()) {
            return Err(format!(
                "{} compact basis values for {n} vertices and {m} models",
                data.len()
            ));
        }
        Ok(Self {
            vertex_count: n,
            basis_len: m,
            stride,
            data,
        })
    }

    /// All values, vertex after vertex (`vertex_count * 9 * stride`).
    pub fn values(&self) -> &[f32] {
        &self.data
    }

    /// Eq. 5 for all vertices; `theta = (w_R, w_S)` (shape 2m).
    pub fn blend(&self, theta: &[f64]) -> Blend {
        let n = self.vertex_count;
        let (wr, ws) = self.weight_rows(theta);
        let (wr, ws) = (&wr, &ws);
        let parts: Vec<Blend> = crate::util::map_parts(ranges(n), |range| {
            let mut out = Blend::with_capacity_for(&range, n);
            for i in range {
                let (v, r, s) = self.blend_vertex(i, wr, ws);
                out.push(v, r, s);
            }
            out
        });
        Blend::concat(parts, n)
    }

    /// Pulls per-vertex gradients back to the weights:
    /// `g_w_R,l = sum_i log R_l,i . g_phi_i`, `g_w_S,l = sum_i S'_l,i . g_s_i`
    /// (`g_phi` shape n x 3, `g_s` shape n x 6), returned stacked (shape 2m).
    /// Sums run in f32 over blocks of 256 vertices and in f64 across blocks.
    pub fn pull_back(&self, g_phi: &[[f64; 3]], g_s: &[[f64; 6]]) -> Vec<f64> {
        let parts: Vec<Vec<f64>> = crate::util::map_parts(ranges(self.vertex_count), |range| {
            self.pull_back_range(range, |i| (0.0, g_phi[i], g_s[i])).0
        });
        self.sum_parts(parts)
    }

    /// The pull-back over one vertex range: `local(i)` gives vertex `i`'s
    /// energy and gradients `(e_i, g_phi_i, g_s_i)`, in vertex order; returns
    /// the range's sums (shape 2 stride: f32 over blocks of 256 vertices,
    /// f64 across blocks) and `sum e_i` (f64, vertex order).
    #[inline(always)]
    fn pull_back_range(
        &self,
        range: std::ops::Range<usize>,
        mut local: impl FnMut(usize) -> (f64, [f64; 3], [f64; 6]),
    ) -> (Vec<f64>, f64) {
        let stride = self.stride;
        let mut total = vec![0.0f64; 2 * stride];
        let mut acc = vec![0.0f32; 2 * stride];
        let mut energy = 0.0f64;
        for (count, i) in range.enumerate() {
            let (e, g_phi, g_s) = local(i);
            energy += e;
            self.accumulate_vertex(i, &g_phi, &g_s, &mut acc);
            flush_every_256(count, &mut acc, &mut total);
        }
        flush(&mut acc, &mut total);
        (total, energy)
    }

    /// Eq. 5 and the pull-back in one pass over the basis: per vertex `i`
    /// the blend `(v_i, R_i, S_i)`, then `local(i, v_i, R_i, S_i)` gives the
    /// vertex's energy and its gradients `(e_i, g_phi_i, g_s_i)` (as in
    /// [`Self::pull_back`]), which are pulled back while the vertex's rows
    /// are still in cache. The basis is streamed once instead of twice; the
    /// blend and the pulled-back gradient are bit for bit those of
    /// [`Self::blend`] followed by [`Self::pull_back`] (same vertex ranges,
    /// same order of sums). Returns the blend, the gradient (shape 2m) and
    /// `sum_i e_i` (summed in f64 in vertex order within each range, the
    /// ranges in order).
    pub fn blend_and_pull_back(
        &self,
        theta: &[f64],
        local: &LocalEnergyGradient<'_>,
    ) -> (Blend, Vec<f64>, f64) {
        let n = self.vertex_count;
        let (wr, ws) = self.weight_rows(theta);
        let (wr, ws) = (&wr, &ws);
        let parts: Vec<(Blend, (Vec<f64>, f64))> = crate::util::map_parts(ranges(n), |range| {
            let mut out = Blend::with_capacity_for(&range, n);
            let sums = self.pull_back_range(range, |i| {
                let (v, r, s) = self.blend_vertex(i, wr, ws);
                out.push(v, r, s);
                local(i, v, r, s)
            });
            (out, sums)
        });
        let (blends, sums): (Vec<Blend>, Vec<(Vec<f64>, f64)>) = parts.into_iter().unzip();
        let (gradient, energy) = self.sum_parts_with_energy(sums);
        (Blend::concat(blends, n), gradient, energy)
    }

    /// [`Self::blend_and_pull_back`] for a blend already made (`blend`, of
    /// this basis): the energies and gradients of `local` at its vertices,
    /// pulled back in the same pass (gradient shape 2m, and `sum_i e_i`).
    pub fn pull_back_local(
        &self,
        blend: &Blend,
        local: &LocalEnergyGradient<'_>,
    ) -> (Vec<f64>, f64) {
        let parts: Vec<(Vec<f64>, f64)> =
            crate::util::map_parts(ranges(self.vertex_count), |range| {
                self.pull_back_range(range, |i| {
                    local(
                        i,
                        blend.rotation_vectors[i],
                        blend.rotations[i],
                        blend.stretches[i],
                    )
                })
            });
        self.sum_parts_with_energy(parts)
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
        let block = 9 * self.stride;
        let d = dots9(&self.data[i * block..(i + 1) * block], self.stride, wr, ws);
        let v = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
        let six: [f64; 6] = [
            d[3] as f64,
            d[4] as f64,
            d[5] as f64,
            d[6] as f64,
            d[7] as f64,
            d[8] as f64,
        ];
        (v, exp_rotation(v), glam::DMat3::IDENTITY + sym_from6(six))
    }

    /// `acc += (log R_l,i . g_phi, S'_l,i . g_s)` over l (f32, shape 2 stride).
    #[inline(always)]
    fn accumulate_vertex(&self, i: usize, g_phi: &[f64; 3], g_s: &[f64; 6], acc: &mut [f32]) {
        let block = 9 * self.stride;
        let g = [
            g_phi[0] as f32,
            g_phi[1] as f32,
            g_phi[2] as f32,
            g_s[0] as f32,
            g_s[1] as f32,
            g_s[2] as f32,
            g_s[3] as f32,
            g_s[4] as f32,
            g_s[5] as f32,
        ];
        accumulate9(&self.data[i * block..(i + 1) * block], self.stride, &g, acc);
    }

    /// The per-range sums and energies of [`Self::pull_back_range`], each
    /// added in range order: the gradient (shape 2m) and the energy.
    fn sum_parts_with_energy(&self, parts: Vec<(Vec<f64>, f64)>) -> (Vec<f64>, f64) {
        let mut energy = 0.0;
        let mut sums = Vec::with_capacity(parts.len());
        for (g, e) in parts {
            sums.push(g);
            energy += e;
        }
        (self.sum_parts(sums), energy)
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

/// The nine dot products of one vertex's block `b` (nine rows of `stride`):
/// rows 0-2 with `wr`, rows 3-8 with `ws`. Runs compiled for AVX2 where the
/// CPU has it: only AVX2, not FMA, so every operation rounds as in the
/// baseline build and the results are bit for bit the same on every
/// machine, eight f32 lanes per instruction instead of four.
#[inline(always)]
fn dots9(b: &[f32], stride: usize, wr: &[f32], ws: &[f32]) -> [f32; 9] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { dots9_avx2(b, stride, wr, ws) };
    }
    dots9_baseline(b, stride, wr, ws)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dots9_avx2(b: &[f32], stride: usize, wr: &[f32], ws: &[f32]) -> [f32; 9] {
    dots9_baseline(b, stride, wr, ws)
}

#[inline(always)]
fn dots9_baseline(b: &[f32], stride: usize, wr: &[f32], ws: &[f32]) -> [f32; 9] {
    let row = |k: usize| &b[k * stride..(k + 1) * stride];
    [
        dot(row(0), wr),
        dot(row(1), wr),
        dot(row(2), wr),
        dot(row(3), ws),
        dot(row(4), ws),
        dot(row(5), ws),
        dot(row(6), ws),
        dot(row(7), ws),
        dot(row(8), ws),
    ]
}

/// `acc[..stride] += sum_k<3 g_k row_k`, `acc[stride..] += sum_k>=3 g_k
/// row_k` for one vertex's block `b` (the pull-back's nine axpys; AVX2 as
/// [`dots9`] says).
#[inline(always)]
fn accumulate9(b: &[f32], stride: usize, g: &[f32; 9], acc: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { accumulate9_avx2(b, stride, g, acc) };
    }
    accumulate9_baseline(b, stride, g, acc)
}

/// [`accumulate9_baseline`] eight lanes at a time: each accumulator chunk
/// is loaded once, gets its rows' terms in row order (a multiply, then an
/// add, as the baseline rounds them) and is stored once: a third of the
/// instructions of nine row-by-row axpys, the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn accumulate9_avx2(b: &[f32], stride: usize, g: &[f32; 9], acc: &mut [f32]) {
    use std::arch::x86_64::{
        _mm256_add_ps, _mm256_loadu_ps, _mm256_mul_ps, _mm256_set1_ps, _mm256_storeu_ps,
    };
    assert!(stride.is_multiple_of(8) && b.len() >= 9 * stride && acc.len() >= 2 * stride);
    let gv = g.map(|x| _mm256_set1_ps(x));
    let (rows, sums) = (b.as_ptr(), acc.as_mut_ptr());
    let mut j = 0;
    while j < stride {
        // SAFETY: j + 8 <= stride; rows k < 9 lie within `b` and both
        // halves of `acc` hold `stride` values (asserted above).
        unsafe {
            let x = |k: usize| _mm256_loadu_ps(rows.add(k * stride + j));
            let mut r = _mm256_loadu_ps(sums.add(j));
            r = _mm256_add_ps(r, _mm256_mul_ps(x(0), gv[0]));
            r = _mm256_add_ps(r, _mm256_mul_ps(x(1), gv[1]));
            r = _mm256_add_ps(r, _mm256_mul_ps(x(2), gv[2]));
            _mm256_storeu_ps(sums.add(j), r);
            let mut s = _mm256_loadu_ps(sums.add(stride + j));
            for (k, gk) in gv.iter().enumerate().skip(3) {
                s = _mm256_add_ps(s, _mm256_mul_ps(x(k), *gk));
            }
            _mm256_storeu_ps(sums.add(stride + j), s);
        }
        j += 8;
    }
}

#[inline(always)]
fn accumulate9_baseline(b: &[f32], stride: usize, g: &[f32; 9], acc: &mut [f32]) {
    let (acc_r, acc_s) = acc.split_at_mut(stride);
    for (k, &gk) in g.iter().enumerate() {
        let target: &mut [f32] = if k < 3 { &mut *acc_r } else { &mut *acc_s };
        for (a, x) in target.iter_mut().zip(&b[k * stride..(k + 1) * stride]) {
            *a += x * gk;
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 build of the basis passes (taken where the CPU has it)
    /// rounds exactly as the baseline build: no FMA, the same lanes.
    #[test]
    fn the_vectorised_passes_equal_the_baseline_bit_for_bit() {
        let stride = 104;
        let value = |k: usize| ((k as f32 * 0.618_034).fract() - 0.5) * 1e-2;
        let b: Vec<f32> = (0..9 * stride).map(value).collect();
        let wr: Vec<f32> = (0..stride).map(|k| value(k + 7) * 30.0).collect();
        let ws: Vec<f32> = (0..stride).map(|k| value(k + 11) * 30.0).collect();
        assert_eq!(
            dots9(&b, stride, &wr, &ws),
            dots9_baseline(&b, stride, &wr, &ws)
        );
        let g: [f32; 9] = std::array::from_fn(|k| value(3 * k + 1) * 1e3);
        let mut fast = vec![0.25f32; 2 * stride];
        let mut plain = fast.clone();
        for _ in 0..3 {
            accumulate9(&b, stride, &g, &mut fast);
            accumulate9_baseline(&b, stride, &g, &mut plain);
        }
        assert_eq!(fast, plain);
        assert!(fast.iter().any(|a| *a != 0.25));
    }
}
