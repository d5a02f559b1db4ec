//! How much of the drawing the 3D head gives back from the drawing's own
//! viewpoint: seen from the fitted camera, the assembled head's silhouette
//! above the eyes against the drawn head's mask (the segmentation's
//! person), and over the drawn head above the chin the share of pixels
//! the head shows in the drawing's colour.
//!
//! Image points in pixels, x right, y down; "above" is along the face's
//! up direction in the image (from the chin, landmark 8, to the brows'
//! mean, 17-26), so a tilted face is measured along its own axis.

use glam::DVec2;
use serde::Serialize;

use super::AssembledHead;
use crate::fitting::Camera;
use crate::fitting::skin::{delta_e76, srgb_to_lab};
use crate::parts::CameraRays;
use crate::segmentation::Mask;

/// A pixel shows the drawing's colour within this CIE76 delta E.
pub const COLOUR_TOLERANCE_DE: f64 = 20.0;
/// At most this many pixels are looked at (a regular subsample beyond).
pub const MAX_SAMPLES: usize = 250_000;

/// The front view against the drawing, over the drawn head above the chin
/// (pixel counts of the subsample).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FrontViewAgreement {
    /// Pixels of the drawn head above the chin.
    pub drawn_px: usize,
    /// Of them, where the head shows the drawing's colour (within
    /// [`COLOUR_TOLERANCE_DE`]).
    pub within_px: usize,
    /// Of them, where the head shows another colour.
    pub wrong_colour_px: usize,
    /// Of them, where the head shows nothing.
    pub missing_px: usize,
    /// Pixels above the chin outside the drawn head that the head covers.
    pub extra_px: usize,
}

impl FrontViewAgreement {
    /// `within_px / drawn_px` (1 for no drawn head).
    pub fn within_share(&self) -> f64 {
        if self.drawn_px == 0 {
            1.0
        } else {
            self.within_px as f64 / self.drawn_px as f64
        }
    }
}

/// [`drawn_head_agreement`]'s figures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct DrawnHeadAgreement {
    /// Intersection over union, above the eyes, of the head's silhouette
    /// (every object) and the drawn person.
    pub silhouette_iou_above_eyes: f64,
    pub front_view: FrontViewAgreement,
}

/// The colour `head` shows at a hit: its object's texel (nearest) or its
/// plain colour.
fn colour_at(head: &AssembledHead, hit: &crate::parts::RayHit) -> [f64; 3] {
    let object = &head.objects[hit.object];
    let plain = object.material.base_colour_srgb.map(f64::from);
    let (Some(uv), Some(texture)) = (&object.uv, &object.material.texture) else {
        return plain;
    };
    let Some(t) = uv.triangles.get(hit.triangle) else {
        return plain;
    };
    let (mut u, mut v) = (0.0, 0.0);
    for (corner, weight) in t.iter().zip(hit.barycentric) {
        let c = uv.uv[*corner as usize];
        u += weight * f64::from(c[0]);
        v += weight * f64::from(c[1]);
    }
    let (w, h) = (texture.width(), texture.height());
    let x = ((u.rem_euclid(1.0) * f64::from(w)) as u32).min(w - 1);
    let y = (((1.0 - v) * f64::from(h)).max(0.0) as u32).min(h - 1);
    let p = texture.get_pixel(x, y).0;
    [p[0], p[1], p[2]].map(f64::from)
}

/// The agreement of `head` (assembled for a fit with camera `camera`) with
/// `image`, its drawn head `person` (the image's size) and its 68
/// landmarks `landmarks_px`.
pub fn drawn_head_agreement(
    head: &AssembledHead,
    camera: &Camera,
    image: &image::RgbaImage,
    person: &Mask,
    landmarks_px: &[[f64; 2]],
) -> DrawnHeadAgreement {
    if landmarks_px.len() != 68
        || person.width != image.width() as usize
        || person.height != image.height() as usize
    {
        return DrawnHeadAgreement::default();
    }
    let lm = |k: usize| DVec2::from(landmarks_px[k]);
    let chin = lm(8);
    let brows = (17..27).map(lm).sum::<DVec2>() / 10.0;
    let eyes = (36..48).map(lm).sum::<DVec2>() / 12.0;
    let up = (brows - chin).normalize_or(DVec2::new(0.0, -1.0));
    let objects: Vec<(&[glam::DVec3], &[[u32; 3]])> = head
        .objects
        .iter()
        .map(|o| (&o.positions[..], &o.triangles[..]))
        .collect();
    let rays = CameraRays::new(camera, &objects);
    let (w, h) = (person.width, person.height);
    let stride = ((w * h) as f64 / MAX_SAMPLES as f64).sqrt().ceil().max(1.0) as usize;
    let (mut both, mut either) = (0usize, 0usize);
    let mut front = FrontViewAgreement::default();
    for y in (0..h).step_by(stride) {
        for x in (0..w).step_by(stride) {
            let q = DVec2::new(x as f64, y as f64);
            if (q - chin).dot(up) <= 0.0 {
                continue;
            }
            let drawn = person.get(x, y);
            let hit = rays.first_hit(q.to_array());
            if (q - eyes).dot(up) > 0.0 {
                both += usize::from(drawn && hit.is_some());
                either += usize::from(drawn || hit.is_some());
            }
            match (drawn, hit) {
                (true, None) => {
                    front.drawn_px += 1;
                    front.missing_px += 1;
                }
                (true, Some(hit)) => {
                    front.drawn_px += 1;
                    let p = image.get_pixel(x as u32, y as u32).0;
                    let drawing = srgb_to_lab([p[0], p[1], p[2]].map(f64::from));
                    let shown = srgb_to_lab(colour_at(head, &hit));
                    if delta_e76(drawing, shown) <= COLOUR_TOLERANCE_DE {
                        front.within_px += 1;
                    } else {
                        front.wrong_colour_px += 1;
                    }
                }
                (false, Some(_)) => front.extra_px += 1,
                (false, None) => {}
            }
        }
    }
    DrawnHeadAgreement {
        silhouette_iou_above_eyes: if either == 0 {
            1.0
        } else {
            both as f64 / either as f64
        },
        front_view: front,
    }
}
