//! Silhouette update of the jaw-line landmarks (Sec. 5.1, after Jiang et al.
//! and Zhu et al.'s landmark marching): for a turned face the image points
//! 0-16 lie on the outline of the rotated face, not on fixed vertices.
//!
//! For each jaw landmark k a line of candidate vertices is precomputed on the
//! reference: the narrow face area's vertices (ICT 0..6705: no ears, no neck)
//! within a band around the line through landmark k's vertex along the jaw
//! contour's outward normal `d_k` (in the frontal x-y plane). For a camera,
//! landmark k takes the candidate that projects farthest along the projected
//! outward direction: the point of the outline on that line.

use glam::{DVec2, DVec3};

use super::camera::Camera;
use crate::face_model::NARROW_FACE_VERTICES;

/// Candidate lines for landmarks 0..=16.
#[derive(Clone, Debug)]
pub struct SilhouetteLines {
    /// `candidates[k]`: vertex indices on landmark k's line.
    pub candidates: Vec<Vec<u32>>,
    /// Outward direction of landmark k in model coordinates (unit, z = 0).
    pub outward: Vec<DVec3>,
}

/// Number of jaw-line landmarks (0..=16).
pub const JAW_LANDMARKS: usize = 17;

impl SilhouetteLines {
    /// Precomputes the lines on the reference (positions shape n, cm).
    pub fn new(reference: &[DVec3], landmarks: &[u32; 68]) -> Self {
        let jaw: Vec<DVec2> = (0..JAW_LANDMARKS)
            .map(|k| reference[landmarks[k] as usize].truncate())
            .collect();
        let centre = jaw.iter().copied().sum::<DVec2>() / JAW_LANDMARKS as f64;
        let limit = NARROW_FACE_VERTICES.min(reference.len());
        let mut candidates = Vec::with_capacity(JAW_LANDMARKS);
        let mut outward = Vec::with_capacity(JAW_LANDMARKS);
        for k in 0..JAW_LANDMARKS {
            let prev = jaw[k.saturating_sub(1)];
            let next = jaw[(k + 1).min(JAW_LANDMARKS - 1)];
            let tangent = (next - prev).normalize();
            let mut normal = DVec2::new(tangent.y, -tangent.x);
            if normal.dot(jaw[k] - centre) < 0.0 {
                normal = -normal;
            }
            let spacing = 0.5 * (jaw[k] - prev).length().max((next - jaw[k]).length());
            let band = 0.5 * spacing;
            let reach = 4.0 * spacing.max(1e-9);
            let origin = jaw[k];
            let mut line: Vec<u32> = (0..limit)
                .filter(|&v| {
                    let d = reference[v].truncate() - origin;
                    d.dot(tangent).abs() <= band && d.dot(normal) >= -reach
                })
                .map(|v| v as u32)
                .collect();
            if !line.contains(&landmarks[k]) {
                line.push(landmarks[k]);
            }
            candidates.push(line);
            outward.push(normal.extend(0.0));
        }
        Self {
            candidates,
            outward,
        }
    }

    /// The jaw landmark vertices for `camera` on the mesh `positions` (cm):
    /// for each k, the candidate farthest along the projected outward direction.
    pub fn update(&self, positions: &[DVec3], camera: &Camera) -> [u32; JAW_LANDMARKS] {
        let [m0, m1] = camera.linear();
        let mut out = [0u32; JAW_LANDMARKS];
        for (k, slot) in out.iter_mut().enumerate() {
            let d = self.outward[k];
            let dir = DVec2::new(m0.dot(d), m1.dot(d)).normalize_or(DVec2::X);
            let best = self.candidates[k]
                .iter()
                .copied()
                .max_by(|&a, &b| {
                    let pa = positions[a as usize];
                    let pb = positions[b as usize];
                    let sa = DVec2::new(m0.dot(pa), m1.dot(pa)).dot(dir);
                    let sb = DVec2::new(m0.dot(pb), m1.dot(pb)).dot(dir);
                    sa.total_cmp(&sb).then(b.cmp(&a))
                })
                .expect("every line has its landmark vertex");
            *slot = best;
        }
        out
    }
}
