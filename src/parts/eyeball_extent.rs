//! How far an eyeball reaches from its centre in each direction: ICT's
//! sclera is a sphere with the cornea's bulge in front (1.73 cm from the
//! centre on the gaze axis, 1.55-1.59 cm elsewhere).
//!
//! Placing an eyeball is affine, and an affine map keeps lines through the
//! centre and ratios along them, so whether a point lies inside a placed
//! (or placed and turned) eyeball is decided in the reference eyeball's
//! frame: `u = (A R)^-1 (p - c)` inside when `|u| < reach(u)`.

use glam::DVec3;

/// Bins of the angle from the gaze axis (0 ..= 180 degrees).
const POLAR_BINS: usize = 90;
/// Bins of the angle about the gaze axis.
const AZIMUTH_BINS: usize = 48;
/// Each triangle is sampled on a barycentric grid of this many steps per
/// edge.
const TRIANGLE_STEPS: usize = 8;

/// The reference eyeball's reach (cm) by direction from its centre.
#[derive(Clone, Debug)]
pub struct EyeballExtent {
    /// Reference centre ([`eyeball_centre`](super::eyeball_centre), cm).
    pub centre: DVec3,
    /// Unit gaze axis: from the centre towards the iris's centroid.
    pub axis: DVec3,
    /// Two unit axes across the gaze, `axis = across.0 x across.1`.
    across: (DVec3, DVec3),
    /// Per (polar, azimuth) bin, row-major, the largest distance from the
    /// centre of the eyeball's surface in that bin (cm): sampled on every
    /// triangle and vertex, bins no sample fell in filled from their
    /// neighbours.
    reach_cm: Vec<f64>,
}

impl EyeballExtent {
    /// The extent of the reference eyeball `positions` (shape `n_eyeball`,
    /// cm, the sclera first, then the iris) with `triangles` (local
    /// indices), about its [`eyeball_centre`](super::eyeball_centre).
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let sclera = super::SCLERA_LEFT.len().min(positions.len()).max(1);
        let centre = super::eyeball_centre(positions, triangles);
        let iris = &positions[sclera.min(positions.len())..];
        let axis = if iris.is_empty() {
            DVec3::Z
        } else {
            (iris.iter().copied().sum::<DVec3>() / iris.len() as f64 - centre)
                .normalize_or(DVec3::Z)
        };
        let first = axis.any_orthonormal_vector();
        let mut extent = Self {
            centre,
            axis,
            across: (first, axis.cross(first)),
            reach_cm: vec![0.0; POLAR_BINS * AZIMUTH_BINS],
        };
        let mut sample = |p: DVec3| {
            let u = p - centre;
            let r = u.length();
            if r > 0.0 {
                let b = extent.bin(u);
                extent.reach_cm[b] = extent.reach_cm[b].max(r);
            }
        };
        positions.iter().for_each(|p| sample(*p));
        let n = TRIANGLE_STEPS;
        for t in triangles {
            if t.iter().any(|&v| v as usize >= positions.len()) {
                continue;
            }
            let [a, b, c] = t.map(|v| positions[v as usize]);
            for i in 0..=n {
                for j in 0..=n - i {
                    let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
                    sample(a + x * (b - a) + y * (c - a));
                }
            }
        }
        extent.fill_empty_bins();
        extent
    }

    /// Bins no sample fell in take the largest reach of their filled
    /// neighbours, ring by ring.
    fn fill_empty_bins(&mut self) {
        let index = |p: usize, a: usize| p * AZIMUTH_BINS + a;
        for _ in 0..POLAR_BINS.max(AZIMUTH_BINS) {
            let empty: Vec<usize> = (0..self.reach_cm.len())
                .filter(|&b| self.reach_cm[b] <= 0.0)
                .collect();
            if empty.is_empty() || empty.len() == self.reach_cm.len() {
                return;
            }
            let before = self.reach_cm.clone();
            for b in empty {
                let (p, a) = (b / AZIMUTH_BINS, b % AZIMUTH_BINS);
                let mut best = 0.0f64;
                for dp in [-1i64, 0, 1] {
                    let q = p as i64 + dp;
                    if q < 0 || q >= POLAR_BINS as i64 {
                        continue;
                    }
                    for da in [AZIMUTH_BINS - 1, 0, 1] {
                        best = best.max(before[index(q as usize, (a + da) % AZIMUTH_BINS)]);
                    }
                }
                self.reach_cm[b] = best;
            }
        }
    }

    /// The bin of direction `u` (any length, not zero).
    fn bin(&self, u: DVec3) -> usize {
        let polar = self.axis.angle_between(u) / std::f64::consts::PI;
        let azimuth = u.dot(self.across.1).atan2(u.dot(self.across.0)) / std::f64::consts::TAU;
        let p = ((polar * POLAR_BINS as f64) as usize).min(POLAR_BINS - 1);
        let a = ((azimuth.rem_euclid(1.0) * AZIMUTH_BINS as f64) as usize).min(AZIMUTH_BINS - 1);
        p * AZIMUTH_BINS + a
    }

    /// The eyeball's reach along `offset` (cm; any length, from the
    /// reference centre, in the reference frame).
    pub fn reach_cm(&self, offset: DVec3) -> f64 {
        if offset.length_squared() <= 0.0 {
            return 0.0;
        }
        self.reach_cm[self.bin(offset)]
    }

    /// How far `offset` (cm, from the reference centre) lies outside the
    /// eyeball along its own direction: negative inside.
    pub fn clearance_cm(&self, offset: DVec3) -> f64 {
        offset.length() - self.reach_cm(offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit sphere of sclera, as many vertices as ICT's in antipodal
    /// pairs (their mean is the origin), and a "cornea" cap raised to 1.2
    /// around +z within 20 degrees.
    fn eyeball() -> Vec<DVec3> {
        let n = crate::parts::SCLERA_LEFT.len();
        let mut sclera = Vec::new();
        let mut cornea = Vec::new();
        'rings: for i in 0..18 {
            let theta = (i as f64 * 5.0).to_radians();
            for j in 0..24 {
                if sclera.len() + 2 > n {
                    break 'rings;
                }
                let phi = (j as f64 * 15.0).to_radians();
                let d = DVec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                );
                sclera.push(d);
                sclera.push(-d);
                if i <= 4 {
                    cornea.push(1.2 * d);
                }
            }
        }
        while sclera.len() + 2 <= n {
            sclera.extend([DVec3::X, -DVec3::X]);
        }
        sclera.resize(n, DVec3::ZERO);
        sclera.extend(cornea);
        sclera
    }

    #[test]
    fn the_cornea_reaches_further_than_the_sclera() {
        let e = EyeballExtent::new(&eyeball(), &[]);
        assert!(e.centre.length() < 1e-9, "{}", e.centre);
        assert!(e.axis.distance(DVec3::Z) < 1e-9, "{}", e.axis);
        assert!((e.reach_cm(DVec3::Z) - 1.2).abs() < 1e-9);
        assert!((e.reach_cm(DVec3::new(0.0, 0.2, 1.0)) - 1.2).abs() < 1e-9);
        assert!((e.reach_cm(DVec3::new(1.0, 0.0, 0.0)) - 1.0).abs() < 1e-9);
        assert!((e.reach_cm(-DVec3::Z) - 1.0).abs() < 1e-9);
        // Inside the cornea but outside the sclera: negative clearance.
        assert!(e.clearance_cm(DVec3::new(0.0, 0.0, 1.1)) < 0.0);
        assert!(e.clearance_cm(DVec3::new(1.05, 0.0, 0.0)) > 0.0);
    }
}
