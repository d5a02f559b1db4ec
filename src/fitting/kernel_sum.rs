//! Evaluating a sum of 3D biharmonic kernels with rounded tips,
//! `u(x) = sum_j b_j phi(x - c_j)`, `phi(d) = sqrt(|d|^2 + eps^2)`
//! ([`TIP_RADIUS`]; centres `c_j` and points `x` in face widths, weights
//! `b_j` in whatever unit the field has), and its Jacobian
//! `J(x) = sum_j b_j (x - c_j)^T / phi(x - c_j)` (a kernel contributes
//! nothing to `J` at its own centre), at many points: the space correction's field
//! (the P'-step of Eq. 15 over space deformations) and its flow
//! (`space_correction`) spend most of their time here.
//!
//! Four kernels per step in fixed lanes, summed in a fixed order, compiled
//! for AVX2 where the CPU has it (no FMA): every operation rounds as in the
//! baseline build, so the results are the same bit for bit on every machine.

use glam::{DMat3, DVec3};

/// Lanes per step.
const LANES: usize = 4;

/// The kernel's tip rounded over this radius (face widths; 0.4 mm on ICT's
/// head): `phi(x) = sqrt(|x - c|^2 + eps^2)` instead of the cone `|x - c|`,
/// whose tip at a landmark vertex sharpened the creases there (the eye
/// corners' lid margins) into folds. docs/fitting.md, "Where the folds
/// are": 0.003 against 0 and 0.01.
pub const TIP_RADIUS: f64 = 0.003;
const TIP_RADIUS_SQUARED: f64 = TIP_RADIUS * TIP_RADIUS;

/// The kernel at squared distance `d2` (face widths squared):
/// `sqrt(d2 + eps^2)`.
#[inline(always)]
pub(super) fn kernel(d2: f64) -> f64 {
    (d2 + TIP_RADIUS_SQUARED).sqrt()
}

/// The kernels' centres and weights in blocks of [`LANES`] (structure of
/// arrays), the last padded with zero weights.
pub(super) struct KernelSum {
    blocks: Vec<Block>,
}

#[derive(Clone, Copy, Default)]
struct Block {
    /// `centre[k][l]`: component k of lane l's centre.
    centre: [[f64; LANES]; 3],
    /// `weight[k][l]`: component k of lane l's weight.
    weight: [[f64; LANES]; 3],
}

impl KernelSum {
    /// `kernels`: `(c_j, b_j)` pairs.
    pub(super) fn new(kernels: impl IntoIterator<Item = (DVec3, DVec3)>) -> Self {
        let mut blocks: Vec<Block> = Vec::new();
        for (j, (c, b)) in kernels.into_iter().enumerate() {
            if j % LANES == 0 {
                blocks.push(Block::default());
            }
            let block = blocks.last_mut().expect("pushed above");
            for k in 0..3 {
                block.centre[k][j % LANES] = c[k];
                block.weight[k][j % LANES] = b[k];
            }
        }
        Self { blocks }
    }

    /// `u(x)` (shape 3, the weights' unit).
    pub(super) fn value(&self, x: DVec3) -> DVec3 {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.sums_avx2::<false>(x) }.0;
        }
        self.sums::<false>(x).0
    }

    /// `u(x)` and `J(x)` (rows: the weights' components; columns: x, y, z).
    pub(super) fn value_and_jacobian(&self, x: DVec3) -> (DVec3, DMat3) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.sums_avx2::<true>(x) };
        }
        self.sums::<true>(x)
    }

    /// [`Self::sums`] with one AVX register per row of lanes: the same
    /// operations in the same order (no FMA), so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn sums_avx2<const JACOBIAN: bool>(&self, x: DVec3) -> (DVec3, DMat3) {
        use std::arch::x86_64::{
            __m256d, _mm256_add_pd, _mm256_div_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd,
            _mm256_setzero_pd, _mm256_sqrt_pd, _mm256_storeu_pd, _mm256_sub_pd,
        };
        // SAFETY (every load): each row of a block is four f64.
        let load = |row: &[f64; LANES]| unsafe { _mm256_loadu_pd(row.as_ptr()) };
        let xs = [
            _mm256_set1_pd(x.x),
            _mm256_set1_pd(x.y),
            _mm256_set1_pd(x.z),
        ];
        let mut u = [_mm256_setzero_pd(); 3];
        let mut j = [[_mm256_setzero_pd(); 3]; 3];
        let (one, tiny) = (_mm256_set1_pd(1.0), _mm256_set1_pd(TINY));
        for block in &self.blocks {
            let d: [__m256d; 3] = [
                _mm256_sub_pd(xs[0], load(&block.centre[0])),
                _mm256_sub_pd(xs[1], load(&block.centre[1])),
                _mm256_sub_pd(xs[2], load(&block.centre[2])),
            ];
            let r2 = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(d[0], d[0]), _mm256_mul_pd(d[1], d[1])),
                _mm256_mul_pd(d[2], d[2]),
            );
            let r = _mm256_sqrt_pd(_mm256_add_pd(r2, _mm256_set1_pd(TIP_RADIUS_SQUARED)));
            let b = [
                load(&block.weight[0]),
                load(&block.weight[1]),
                load(&block.weight[2]),
            ];
            for a in 0..3 {
                u[a] = _mm256_add_pd(u[a], _mm256_mul_pd(b[a], r));
            }
            if JACOBIAN {
                let inv = _mm256_div_pd(one, _mm256_add_pd(r, tiny));
                for c in 0..3 {
                    let unit = _mm256_mul_pd(d[c], inv);
                    for a in 0..3 {
                        j[a][c] = _mm256_add_pd(j[a][c], _mm256_mul_pd(b[a], unit));
                    }
                }
            }
        }
        let lanes = |v: __m256d| {
            let mut out = [0.0f64; LANES];
            // SAFETY: `out` holds four f64.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
            out
        };
        let u = u.map(lanes);
        let j = j.map(|row| row.map(lanes));
        reduce(&u, &j)
    }

    #[inline(always)]
    fn sums<const JACOBIAN: bool>(&self, x: DVec3) -> (DVec3, DMat3) {
        let mut u = [[0.0f64; LANES]; 3];
        // j[a][c]: component a of the weights times component c of the
        // unit direction.
        let mut j = [[[0.0f64; LANES]; 3]; 3];
        let x = x.to_array();
        for block in &self.blocks {
            let d: [[f64; LANES]; 3] =
                std::array::from_fn(|k| std::array::from_fn(|l| x[k] - block.centre[k][l]));
            let mut r = [0.0f64; LANES];
            for l in 0..LANES {
                r[l] = (d[0][l] * d[0][l]
                    + d[1][l] * d[1][l]
                    + d[2][l] * d[2][l]
                    + TIP_RADIUS_SQUARED)
                    .sqrt();
            }
            let b = &block.weight;
            for a in 0..3 {
                for l in 0..LANES {
                    u[a][l] += b[a][l] * r[l];
                }
            }
            if JACOBIAN {
                let mut inv = [0.0f64; LANES];
                for l in 0..LANES {
                    inv[l] = 1.0 / (r[l] + TINY);
                }
                for c in 0..3 {
                    let mut unit = [0.0f64; LANES];
                    for l in 0..LANES {
                        unit[l] = d[c][l] * inv[l];
                    }
                    for a in 0..3 {
                        for l in 0..LANES {
                            j[a][c][l] += b[a][l] * unit[l];
                        }
                    }
                }
            }
        }
        reduce(&u, &j)
    }
}

/// Added to a distance before it divides: `r + TINY` is `r` for any
/// distance between two points of a head, and keeps `1 / r` finite at a
/// centre, where the direction `d` is zero (no branch, so the lanes divide
/// together).
const TINY: f64 = 1e-300;

/// The lanes' sums, in a fixed order.
fn reduce(u: &[[f64; LANES]; 3], j: &[[[f64; LANES]; 3]; 3]) -> (DVec3, DMat3) {
    let total = |lanes: &[f64; LANES]| (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
    let value = DVec3::new(total(&u[0]), total(&u[1]), total(&u[2]));
    let jacobian = DMat3::from_cols(
        DVec3::new(total(&j[0][0]), total(&j[1][0]), total(&j[2][0])),
        DVec3::new(total(&j[0][1]), total(&j[1][1]), total(&j[2][1])),
        DVec3::new(total(&j[0][2]), total(&j[1][2]), total(&j[2][2])),
    );
    (value, jacobian)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kernels() -> Vec<(DVec3, DVec3)> {
        (0..7)
            .map(|k| {
                let t = k as f64;
                (
                    DVec3::new(
                        (t * 0.618).fract(),
                        (t * 0.414).fract(),
                        (t * 0.732).fract(),
                    ),
                    DVec3::new(t - 3.0, 0.5 * t, 1.0 - 0.25 * t) * 1e-2,
                )
            })
            .collect()
    }

    /// The sums are the kernels' own (the rounded tip's
    /// `sqrt(|x - c|^2 + eps^2)`), term by term, and the Jacobian is the
    /// value's derivative (central differences); at a centre that kernel
    /// adds nothing to the Jacobian, and its value there is `eps`, not 0.
    #[test]
    fn the_sums_are_the_kernels_and_the_jacobian_their_derivative() {
        let ks = kernels();
        let sum = KernelSum::new(ks.iter().copied());
        let x = DVec3::new(0.3, -0.2, 0.45);
        let direct: DVec3 = ks
            .iter()
            .map(|(c, b)| *b * (x.distance_squared(*c) + TIP_RADIUS * TIP_RADIUS).sqrt())
            .sum();
        let (u, jac) = sum.value_and_jacobian(x);
        assert!((u - direct).length() < 1e-15, "{u} vs {direct}");
        assert_eq!(sum.value(x), u);
        let h = 1e-6;
        for c in 0..3 {
            let mut e = DVec3::ZERO;
            e[c] = h;
            let numeric = (sum.value(x + e) - sum.value(x - e)) / (2.0 * h);
            assert!((jac.col(c) - numeric).length() < 1e-8, "column {c}");
        }
        let at_centre = ks[3].0;
        let expected: DMat3 = ks
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != 3)
            .map(|(_, (c, b))| {
                let d = (at_centre - *c) / kernel(at_centre.distance_squared(*c));
                DMat3::from_cols(*b * d.x, *b * d.y, *b * d.z)
            })
            .fold(DMat3::ZERO, |a, m| a + m);
        let (uc, jc) = sum.value_and_jacobian(at_centre);
        assert!(jc.abs_diff_eq(expected, 1e-12), "{jc} vs {expected}");
        let own: DVec3 = ks
            .iter()
            .map(|(c, b)| *b * kernel(at_centre.distance_squared(*c)))
            .sum();
        assert!((uc - own).length() < 1e-15);
        assert!((kernel(0.0) - TIP_RADIUS).abs() < 1e-18);
    }

    /// The AVX2 build (taken where the CPU has it) rounds exactly as the
    /// baseline build.
    #[test]
    fn the_vectorised_sums_equal_the_baseline_bit_for_bit() {
        let sum = KernelSum::new(kernels());
        for k in 0..50 {
            let t = k as f64;
            let x = DVec3::new(
                (t * 0.37).fract(),
                (t * 0.21).fract() - 0.5,
                (t * 0.53).fract(),
            );
            let (u, j) = sum.value_and_jacobian(x);
            let (ub, jb) = sum.sums::<true>(x);
            assert_eq!(u.to_array(), ub.to_array());
            assert_eq!(j.to_cols_array(), jb.to_cols_array());
        }
    }
}
