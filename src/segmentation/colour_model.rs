//! Gaussian mixtures of RGB colours (0-255 per channel), GrabCut's colour
//! model of the person and of the background: K full-covariance Gaussians,
//! their pixels assigned to the likeliest one and re-fitted each round.

/// Added to each covariance's diagonal (RGB units squared): keeps a flat
/// ground's component invertible.
pub const COVARIANCE_FLOOR: f64 = 4.0;

#[derive(Clone, Debug, PartialEq)]
struct Component {
    mean: [f64; 3],
    /// The inverse covariance.
    inverse: [[f64; 3]; 3],
    /// log(weight) - log(det covariance) / 2 - 3/2 log(2 pi).
    log_scale: f64,
}

/// A mixture of Gaussians over RGB.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourMixture {
    components: Vec<Component>,
}

fn inverse_and_determinant(m: [[f64; 3]; 3]) -> ([[f64; 3]; 3], f64) {
    let c = |r: usize, s: usize| m[r][s];
    let cof = [
        [
            c(1, 1) * c(2, 2) - c(1, 2) * c(2, 1),
            c(0, 2) * c(2, 1) - c(0, 1) * c(2, 2),
            c(0, 1) * c(1, 2) - c(0, 2) * c(1, 1),
        ],
        [
            c(1, 2) * c(2, 0) - c(1, 0) * c(2, 2),
            c(0, 0) * c(2, 2) - c(0, 2) * c(2, 0),
            c(0, 2) * c(1, 0) - c(0, 0) * c(1, 2),
        ],
        [
            c(1, 0) * c(2, 1) - c(1, 1) * c(2, 0),
            c(0, 1) * c(2, 0) - c(0, 0) * c(2, 1),
            c(0, 0) * c(1, 1) - c(0, 1) * c(1, 0),
        ],
    ];
    let det = c(0, 0) * cof[0][0] + c(0, 1) * cof[1][0] + c(0, 2) * cof[2][0];
    let inverse = cof.map(|row| row.map(|v| v / det));
    (inverse, det)
}

impl ColourMixture {
    /// The mixture of `samples` grouped by `assignment` (a component index
    /// per sample, below `k`); components without samples are left out.
    /// `None` without samples.
    pub fn fit(samples: &[[f64; 3]], assignment: &[usize], k: usize) -> Option<Self> {
        let mut count = vec![0usize; k];
        let mut sum = vec![[0.0; 3]; k];
        let mut product = vec![[[0.0; 3]; 3]; k];
        for (z, &c) in samples.iter().zip(assignment) {
            count[c] += 1;
            for r in 0..3 {
                sum[c][r] += z[r];
                for s in 0..3 {
                    product[c][r][s] += z[r] * z[s];
                }
            }
        }
        let total: usize = count.iter().sum();
        if total == 0 {
            return None;
        }
        let components = (0..k)
            .filter(|&c| count[c] > 0)
            .map(|c| {
                let n = count[c] as f64;
                let mean = sum[c].map(|v| v / n);
                let mut covariance = [[0.0; 3]; 3];
                for r in 0..3 {
                    for s in 0..3 {
                        covariance[r][s] = product[c][r][s] / n - mean[r] * mean[s];
                    }
                    covariance[r][r] += COVARIANCE_FLOOR;
                }
                let (inverse, det) = inverse_and_determinant(covariance);
                let weight = n / total as f64;
                Component {
                    mean,
                    inverse,
                    log_scale: weight.ln()
                        - 0.5 * det.max(1e-12).ln()
                        - 1.5 * (2.0 * std::f64::consts::PI).ln(),
                }
            })
            .collect();
        Some(Self { components })
    }

    fn component_log_density(c: &Component, z: [f64; 3]) -> f64 {
        let d = [z[0] - c.mean[0], z[1] - c.mean[1], z[2] - c.mean[2]];
        let mut q = 0.0;
        for r in 0..3 {
            for s in 0..3 {
                q += d[r] * c.inverse[r][s] * d[s];
            }
        }
        c.log_scale - 0.5 * q
    }

    /// log p(z) under the mixture.
    pub fn log_density(&self, z: [f64; 3]) -> f64 {
        let logs: Vec<f64> = self
            .components
            .iter()
            .map(|c| Self::component_log_density(c, z))
            .collect();
        let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        top + logs.iter().map(|l| (l - top).exp()).sum::<f64>().ln()
    }

    /// The index of the component likeliest to have drawn `z`.
    pub fn likeliest(&self, z: [f64; 3]) -> usize {
        (0..self.components.len())
            .max_by(|&a, &b| {
                Self::component_log_density(&self.components[a], z)
                    .total_cmp(&Self::component_log_density(&self.components[b], z))
            })
            .unwrap_or(0)
    }

    pub fn len(&self) -> usize {
        self.components.len()
    }

    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }
}

/// A first grouping of `samples` into `k` clusters: k-means (Lloyd, 8
/// rounds) from the samples at evenly spaced ranks of luminance.
pub fn initial_clusters(samples: &[[f64; 3]], k: usize) -> Vec<usize> {
    if samples.is_empty() || k == 0 {
        return vec![0; samples.len()];
    }
    let luminance = |z: &[f64; 3]| 0.299 * z[0] + 0.587 * z[1] + 0.114 * z[2];
    let mut order: Vec<usize> = (0..samples.len()).collect();
    order.sort_by(|&a, &b| luminance(&samples[a]).total_cmp(&luminance(&samples[b])));
    let mut centres: Vec<[f64; 3]> = (0..k)
        .map(|c| samples[order[((2 * c + 1) * samples.len()) / (2 * k)]])
        .collect();
    let nearest = |z: &[f64; 3], centres: &[[f64; 3]]| {
        (0..centres.len())
            .min_by(|&a, &b| {
                let d = |c: &[f64; 3]| (0..3).map(|r| (z[r] - c[r]).powi(2)).sum::<f64>();
                d(&centres[a]).total_cmp(&d(&centres[b]))
            })
            .unwrap_or(0)
    };
    let mut assignment = vec![0; samples.len()];
    for _ in 0..8 {
        for (a, z) in assignment.iter_mut().zip(samples) {
            *a = nearest(z, &centres);
        }
        let mut sum = vec![[0.0; 3]; k];
        let mut count = vec![0usize; k];
        for (z, &a) in samples.iter().zip(&assignment) {
            count[a] += 1;
            for r in 0..3 {
                sum[a][r] += z[r];
            }
        }
        for c in 0..k {
            if count[c] > 0 {
                centres[c] = sum[c].map(|v| v / count[c] as f64);
            }
        }
    }
    assignment
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_colour_clusters_are_told_apart() {
        let mut samples = Vec::new();
        for k in 0..200 {
            let jitter = (k % 7) as f64 - 3.0;
            samples.push([30.0 + jitter, 40.0 - jitter, 50.0]);
            samples.push([220.0 - jitter, 180.0, 160.0 + jitter]);
        }
        let clusters = initial_clusters(&samples, 2);
        assert_ne!(clusters[0], clusters[1]);
        assert!(clusters.iter().step_by(2).all(|&c| c == clusters[0]));
        let mixture = ColourMixture::fit(&samples, &clusters, 2).unwrap();
        assert_eq!(mixture.len(), 2);
        assert_eq!(mixture.likeliest([32.0, 38.0, 50.0]), clusters[0]);
        assert_eq!(mixture.likeliest([218.0, 181.0, 161.0]), clusters[1]);
        // A colour between them is less likely than either cluster's own.
        let mid = mixture.log_density([125.0, 110.0, 105.0]);
        assert!(mid < mixture.log_density([30.0, 40.0, 50.0]) - 10.0);
    }
}
