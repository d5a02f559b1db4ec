//! Per-vertex deformation gradients `T_i` (Eq. 1) and the per-vertex edge
//! sums the energy of Eq. 6 needs.

use glam::{DMat3, DVec3};

use super::cotangent_weights::EdgeWeights;
use crate::mesh::outer;

/// `A_i = sum_{j in N_i} c_ij e_ij e_ij^T` (shape n, model units^2) with
/// `e_ij = p_i - p_j` on the reference.
pub fn edge_second_moments(positions: &[DVec3], w: &EdgeWeights) -> Vec<DMat3> {
    cross_moments(positions, positions, w)
}

/// `B_i = sum_{j in N_i} c_ij e'_ij e_ij^T` (shape n): deformed edges `e'`
/// against reference edges `e`.
pub fn cross_moments(deformed: &[DVec3], reference: &[DVec3], w: &EdgeWeights) -> Vec<DMat3> {
    let mut out = vec![DMat3::ZERO; reference.len()];
    for (&[i, j], &c) in w.edges.iter().zip(&w.weights) {
        let (i, j) = (i as usize, j as usize);
        let e = reference[i] - reference[j];
        let ed = deformed[i] - deformed[j];
        // e_ji = -e_ij, so the term is the same for both ends.
        let m = outer(ed, e) * c;
        out[i] += m;
        out[j] += m;
    }
    out
}

/// Normal "edge" of vertex i: the area-weighted normal scaled to a length of
/// sqrt(area), so it moves like an edge under rotation and uniform scale.
fn normal_edges(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let c = crate::mesh::triangle_normal(positions, t);
        for &v in t {
            n[v as usize] += c;
        }
    }
    n.into_iter()
        .map(|v| {
            let len = v.length();
            if len > 0.0 { v / len.sqrt() } else { v }
        })
        .collect()
}

/// Deformation gradients `T_i = argmin sum_j c_ij |e'_ij - T e_ij|^2` (Eq. 1),
/// for every vertex of `deformed` against `reference` (both shape n).
///
/// A one-ring is nearly planar, which leaves `T_i` almost undetermined along
/// the surface normal; as in deformation transfer (Sumner and Popovic 2004) a
/// normal edge `d_i` (area-weighted normal of length sqrt(ring area)) is added
/// with the mean weight of the ring, so `T_i` maps `d_i` to the deformed
/// `d'_i`. Then `T_i = B_i A_i^-1` with `A_i`, `B_i` including that term.
pub fn deformation_gradients(
    reference: &[DVec3],
    deformed: &[DVec3],
    triangles: &[[u32; 3]],
    w: &EdgeWeights,
) -> Vec<DMat3> {
    let mut a = edge_second_moments(reference, w);
    let mut b = cross_moments(deformed, reference, w);
    let mut ring_weight = vec![0.0f64; reference.len()];
    let mut ring_count = vec![0u32; reference.len()];
    for (&[i, j], &c) in w.edges.iter().zip(&w.weights) {
        for v in [i as usize, j as usize] {
            ring_weight[v] += c;
            ring_count[v] += 1;
        }
    }
    let d_ref = normal_edges(reference, triangles);
    let d_def = normal_edges(deformed, triangles);
    (0..reference.len())
        .map(|i| {
            let k = ring_weight[i] / ring_count[i].max(1) as f64;
            a[i] += outer(d_ref[i], d_ref[i]) * k;
            b[i] += outer(d_def[i], d_ref[i]) * k;
            b[i] * a[i].inverse()
        })
        .collect()
}
