//! The mean 68-point template: the reference's landmark vertices seen from
//! the front, for placing landmarks on a new image before they are detected
//! or corrected.

use crate::deformation::DeformationSpace;
use crate::io::landmarks::{Landmarks, bounding_box};

/// The frontal projection `(x, -y)` of the reference's 68 landmark vertices,
/// normalised to the unit box (x right, y down, the points' bounding box is
/// [0, 1] x [0, 1]). Shape 68.
pub fn mean_template(space: &DeformationSpace) -> Vec<[f64; 2]> {
    let pts: Vec<[f64; 2]> = space
        .landmark_sets
        .landmarks
        .iter()
        .map(|&v| {
            let p = space.reference.positions[v as usize];
            [p.x, -p.y]
        })
        .collect();
    normalise_to_unit_box(&pts)
}

fn normalise_to_unit_box(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let [x0, y0, x1, y1] = bounding_box(pts);
    let (w, h) = ((x1 - x0).max(1e-12), (y1 - y0).max(1e-12));
    pts.iter()
        .map(|p| [(p[0] - x0) / w, (p[1] - y0) / h])
        .collect()
}

/// Any 2D template stretched so that its points' bounding box fills
/// `[x0, y0, x1, y1]` (image pixels).
pub fn place_in_box(template: &[[f64; 2]], face_box: [f64; 4]) -> Landmarks {
    let [x0, y0, x1, y1] = face_box;
    Landmarks {
        points: normalise_to_unit_box(template)
            .iter()
            .map(|p| [x0 + p[0] * (x1 - x0), y0 + p[1] * (y1 - y0)])
            .collect(),
    }
}

/// The template on a box centred in a `width x height` image, half the
/// image's smaller side wide, with the template's aspect ratio.
pub fn place_in_image_centre(
    template: &[[f64; 2]],
    width: u32,
    height: u32,
    aspect: f64,
) -> Landmarks {
    let side = 0.5 * width.min(height) as f64;
    let (w, h) = (side, side * aspect);
    let (cx, cy) = (0.5 * width as f64, 0.5 * height as f64);
    place_in_box(
        template,
        [cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h],
    )
}

/// Height over width of the reference's landmark box.
pub fn template_aspect(space: &DeformationSpace) -> f64 {
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for &v in &space.landmark_sets.landmarks {
        let p = space.reference.positions[v as usize];
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    (y1 - y0) / (x1 - x0).max(1e-12)
}
