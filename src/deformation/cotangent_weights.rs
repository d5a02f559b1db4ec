//! Cotangent edge weights `c_ij` of the reference mesh (Eq. 1, 6; Botsch and
//! Sorkine 2008), made robust for obtuse and boundary triangles.

use glam::DVec3;

/// Undirected edges `(i, j)` with `i < j` and their weights `c_ij` (dimensionless).
#[derive(Clone, Debug)]
pub struct EdgeWeights {
    pub edges: Vec<[u32; 2]>,
    pub weights: Vec<f64>,
}

/// Largest cotangent of one angle used.
pub const MAX_COTANGENT: f64 = 100.0;

/// Fraction of the mean weight below which a weight is clamped.
pub const MIN_WEIGHT_FRACTION: f64 = 1e-2;

/// `c_ij = (cot alpha_ij + cot beta_ij) / 2` summed over the (one or two)
/// triangles at edge ij, `alpha, beta` the angles opposite the edge.
///
/// Obtuse angles make cotangents negative, and a negative or zero weight
/// would make the P'-step matrix indefinite; weights are therefore clamped
/// from below to `MIN_WEIGHT_FRACTION` times the mean weight. Boundary edges
/// have one triangle and so one cotangent term; degenerate triangles have
/// their cotangents limited to `MAX_COTANGENT`. The resulting Laplacian
/// `(L x)_i = sum_j c_ij (x_i - x_j)` is symmetric and annihilates constants.
pub fn cotangent_weights(positions: &[DVec3], triangles: &[[u32; 3]]) -> EdgeWeights {
    let mut map: std::collections::HashMap<(u32, u32), f64> =
        std::collections::HashMap::with_capacity(triangles.len() * 2);
    for t in triangles {
        for k in 0..3 {
            let i = t[k];
            let j = t[(k + 1) % 3];
            let o = t[(k + 2) % 3];
            let (pi, pj, po) = (
                positions[i as usize],
                positions[j as usize],
                positions[o as usize],
            );
            let u = pi - po;
            let v = pj - po;
            let cross = u.cross(v).length();
            // Zero-area (degenerate) triangles, such as ICT's at the lip
            // corners, would give unbounded cotangents: limit |cot| to
            // MAX_COTANGENT (an angle of about 0.6 degrees).
            let cot = if cross > 0.0 {
                (u.dot(v) / cross).clamp(-MAX_COTANGENT, MAX_COTANGENT)
            } else {
                0.0
            };
            *map.entry((i.min(j), i.max(j))).or_insert(0.0) += 0.5 * cot;
        }
    }
    let mut pairs: Vec<((u32, u32), f64)> = map.into_iter().collect();
    pairs.sort_unstable_by_key(|(e, _)| *e);
    let mean = pairs.iter().map(|(_, w)| w.abs()).sum::<f64>() / pairs.len().max(1) as f64;
    let floor = MIN_WEIGHT_FRACTION * mean;
    EdgeWeights {
        edges: pairs.iter().map(|((i, j), _)| [*i, *j]).collect(),
        weights: pairs.iter().map(|(_, w)| w.max(floor)).collect(),
    }
}

impl EdgeWeights {
    /// `(L x)_i = sum_j c_ij (x_i - x_j)` for scalar `x` (shape n).
    pub fn apply_laplacian(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        for (&[i, j], &c) in self.edges.iter().zip(&self.weights) {
            let d = c * (x[i as usize] - x[j as usize]);
            out[i as usize] += d;
            out[j as usize] -= d;
        }
        out
    }
}
