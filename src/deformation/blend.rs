//! Blending the basis deformations (Eq. 5):
//! `T_i(w) = exp(sum_l w_R,l log R_l,i) (I + sum_l w_S,l S'_l,i)`.

use faer::{Col, MatRef};
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::geometry::rotation::exp_rotation;

/// Combination weights `w = (w_R, w_S)`, one of each per basis model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// `w_R` (shape m).
    pub rotation: Vec<f64>,
    /// `w_S` (shape m).
    pub scale: Vec<f64>,
}

impl Weights {
    pub fn zeros(m: usize) -> Self {
        Self {
            rotation: vec![0.0; m],
            scale: vec![0.0; m],
        }
    }
    pub fn len(&self) -> usize {
        self.rotation.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rotation.is_empty()
    }
    /// `w` times `k` (the exaggeration of Fig. 2).
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            rotation: self.rotation.iter().map(|w| w * k).collect(),
            scale: self.scale.iter().map(|w| w * k).collect(),
        }
    }
    /// `(w_R, w_S)` stacked (shape 2m).
    pub fn to_vec(&self) -> Vec<f64> {
        self.rotation.iter().chain(&self.scale).copied().collect()
    }
    pub fn from_slice(theta: &[f64]) -> Self {
        let m = theta.len() / 2;
        Self {
            rotation: theta[..m].to_vec(),
            scale: theta[m..].to_vec(),
        }
    }
    /// The same numbers bit for bit (`==` would also match `0.0` with
    /// `-0.0`): whatever is computed from one is computed from the other.
    pub fn same_bits(&self, other: &Self) -> bool {
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        same(&self.rotation, &other.rotation) && same(&self.scale, &other.scale)
    }
}

/// A symmetric 3x3 matrix from its six entries `(xx, yy, zz, xy, xz, yz)`.
pub fn sym_from6(s: [f64; 6]) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(s[0], s[3], s[4]),
        DVec3::new(s[3], s[1], s[5]),
        DVec3::new(s[4], s[5], s[2]),
    )
}

/// The six entries `(xx, yy, zz, xy, xz, yz)` of a symmetric matrix.
pub fn sym_to6(m: DMat3) -> [f64; 6] {
    [
        m.x_axis.x,
        m.y_axis.y,
        m.z_axis.z,
        0.5 * (m.y_axis.x + m.x_axis.y),
        0.5 * (m.z_axis.x + m.x_axis.z),
        0.5 * (m.z_axis.y + m.y_axis.z),
    ]
}

/// The blended per-vertex quantities of Eq. 5 for one `w`.
#[derive(Clone, Debug)]
pub struct Blend {
    /// `phi_i = sum_l w_R,l log R_l,i` as rotation vectors (shape n, radians).
    pub rotation_vectors: Vec<DVec3>,
    /// `R_i = exp(phi_i)` (shape n).
    pub rotations: Vec<DMat3>,
    /// `S_i = I + sum_l w_S,l S'_l,i` (shape n).
    pub stretches: Vec<DMat3>,
}

impl Blend {
    /// An empty blend with room for `n` vertices.
    pub(crate) fn with_capacity(n: usize) -> Self {
        Self {
            rotation_vectors: Vec::with_capacity(n),
            rotations: Vec::with_capacity(n),
            stretches: Vec::with_capacity(n),
        }
    }

    /// An empty blend for the vertex range `range` of `n` vertices, with
    /// capacity for all `n` if it is the first range (which
    /// [`Self::concat`] then extends in place).
    pub(crate) fn with_capacity_for(range: &std::ops::Range<usize>, n: usize) -> Self {
        Self::with_capacity(if range.start == 0 { n } else { range.len() })
    }

    /// Appends one vertex's rotation vector, rotation and stretch.
    pub(crate) fn push(&mut self, v: DVec3, r: DMat3, s: DMat3) {
        self.rotation_vectors.push(v);
        self.rotations.push(r);
        self.stretches.push(s);
    }

    /// The vertex ranges' blends, one after the other (shape n in all). The
    /// first part is extended in place: give it capacity for all `n`
    /// ([`Self::with_capacity_for`]) and only the later parts are copied.
    pub(crate) fn concat(parts: impl IntoIterator<Item = Blend>, n: usize) -> Self {
        let mut parts = parts.into_iter();
        let Some(mut all) = parts.next() else {
            return Self::with_capacity(n);
        };
        for p in parts {
            all.rotation_vectors.extend(p.rotation_vectors);
            all.rotations.extend(p.rotations);
            all.stretches.extend(p.stretches);
        }
        all
    }

    /// `T_i(w) = R_i S_i` (shape n).
    pub fn gradients(&self) -> Vec<DMat3> {
        self.rotations
            .iter()
            .zip(&self.stretches)
            .map(|(r, s)| *r * *s)
            .collect()
    }
}

/// Evaluates Eq. 5. `log_rotations` is `(3n x m)` (column l: `log R_l,i` as
/// rotation vectors, rows `3i..3i+3`), `stretches` is `(6n x m)` (column l:
/// `S'_l,i` as six entries, rows `6i..6i+6`).
/// At `w = 0` every `T_i` is the identity, returned without streaming the
/// basis (exactly what the sums give: `exp(0) = I`, `S = I + 0`).
pub fn blend(log_rotations: MatRef<f64>, stretches: MatRef<f64>, w: &Weights) -> Blend {
    let n = log_rotations.nrows() / 3;
    if w.rotation.iter().chain(&w.scale).all(|&x| x == 0.0) {
        return Blend {
            rotation_vectors: vec![DVec3::ZERO; n],
            rotations: vec![DMat3::IDENTITY; n],
            stretches: vec![DMat3::IDENTITY; n],
        };
    }
    let wr = Col::<f64>::from_fn(w.rotation.len(), |l| w.rotation[l]);
    let ws = Col::<f64>::from_fn(w.scale.len(), |l| w.scale[l]);
    let phi: Col<f64> = log_rotations * &wr;
    let s: Col<f64> = stretches * &ws;
    let mut rotation_vectors = Vec::with_capacity(n);
    let mut rotations = Vec::with_capacity(n);
    let mut stretch_out = Vec::with_capacity(n);
    for i in 0..n {
        let v = DVec3::new(phi[3 * i], phi[3 * i + 1], phi[3 * i + 2]);
        rotation_vectors.push(v);
        rotations.push(exp_rotation(v));
        let six = [
            s[6 * i],
            s[6 * i + 1],
            s[6 * i + 2],
            s[6 * i + 3],
            s[6 * i + 4],
            s[6 * i + 5],
        ];
        stretch_out.push(DMat3::IDENTITY + sym_from6(six));
    }
    Blend {
        rotation_vectors,
        rotations,
        stretches: stretch_out,
    }
}
