//! The drawn head found in the drawing: the person cut from the ground by
//! GrabCut seeded from the 68 landmarks, then split into hair, skin and
//! clothes by the drawn skin's colour model.
//!
//! Seeds (image pixels, y down), on the image scaled to at most
//! [`WORK_SIDE_PX`] on its longer side:
//! - person: the face inside its outline (jaw 0-16 and brows 17-26),
//!   shrunk to 90% about its centre;
//! - background: a strip along the image's top, left and right borders
//!   ([`BORDER_STRIP`] of the longer side), where no head can reach it: not
//!   over the columns of a head that may be cut by the top edge, not
//!   beside a face that meets the side; along the bottom only beyond the
//!   shoulders (a bust is cut by the bottom edge);
//! - probably person: an ellipse over the head above the brows (1.6 face
//!   widths wide, reaching 0.9 face heights above them), the face outline
//!   grown by a quarter, and the neck below the chin;
//! - probably background: the rest.
//!
//! Then, in the person: hair is what the skin model rejects above the
//! nose's tip outside the face outline and the brows (crown, fringe over
//! the forehead, beside the temples); clothes what it rejects below the
//! chin; skin the rest.

use glam::DVec2;

use super::grab_cut::{GrabCutSettings, Seed, grab_cut};
use super::mask::Mask;
use crate::fitting::skin::{SkinModel, brow_bands};
use crate::geometry::polygon::{inside_polygon, scaled_about_centre};

/// The longer side (pixels) of the image GrabCut runs on.
pub const WORK_SIDE_PX: u32 = 200;
/// The face outline shrunk to this about its centre is certainly person.
pub const INNER_FACE: f64 = 0.9;
/// The background strip's width, as a fraction of the longer side.
pub const BORDER_STRIP: f64 = 0.02;

/// Errors of the segmentation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SegmentationError {
    #[error("segmentation needs 68 landmarks, got {0}")]
    LandmarkCount(usize),
    #[error("the landmarks are not all finite")]
    NonFinite,
    #[error("the image is too small to segment ({0}x{1} pixels; at least 8x8)")]
    TooSmall(u32, u32),
    #[error("the face's landmarks lie outside the image")]
    FaceOutside,
}

/// The drawn head's masks, at the image's size.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawnHead {
    /// The drawn person (head, hair, neck, clothes).
    pub person: Mask,
    pub hair: Mask,
    pub skin: Mask,
    pub clothes: Mask,
}

/// The face outline: jaw 0-16, then the brows 26 down to 17.
pub fn face_outline(landmarks_px: &[DVec2]) -> Vec<DVec2> {
    (0..17)
        .chain((17..27).rev())
        .map(|k| landmarks_px[k])
        .collect()
}

/// Finds the drawn head in `image` from its 68 landmarks (image pixels).
pub fn segment_drawn_head(
    image: &image::RgbaImage,
    landmarks_px: &[[f64; 2]],
) -> Result<DrawnHead, SegmentationError> {
    if landmarks_px.len() != 68 {
        return Err(SegmentationError::LandmarkCount(landmarks_px.len()));
    }
    if landmarks_px.iter().flatten().any(|v| !v.is_finite()) {
        return Err(SegmentationError::NonFinite);
    }
    let (width, height) = (image.width(), image.height());
    if width < 8 || height < 8 {
        return Err(SegmentationError::TooSmall(width, height));
    }
    let lm: Vec<DVec2> = landmarks_px.iter().map(|p| DVec2::from(*p)).collect();
    let nose = lm[30];
    if nose.x < 0.0 || nose.y < 0.0 || nose.x >= width as f64 || nose.y >= height as f64 {
        return Err(SegmentationError::FaceOutside);
    }
    // The working image.
    let scale = (f64::from(WORK_SIDE_PX) / f64::from(width.max(height))).min(1.0);
    let (ww, wh) = (
        ((f64::from(width) * scale).round() as u32).max(8),
        ((f64::from(height) * scale).round() as u32).max(8),
    );
    let small = image::imageops::resize(image, ww, wh, image::imageops::FilterType::Triangle);
    let (sx, sy) = (
        f64::from(ww) / f64::from(width),
        f64::from(wh) / f64::from(height),
    );
    let to_work = |p: DVec2| DVec2::new(p.x * sx, p.y * sy);
    let work: Vec<DVec2> = lm.iter().map(|p| to_work(*p)).collect();
    let seeds = seeds_of(&work, ww as usize, wh as usize);
    let rgb: Vec<[f64; 3]> = small
        .pixels()
        .map(|p| [p.0[0], p.0[1], p.0[2]].map(f64::from))
        .collect();
    let person_bits = grab_cut(
        &rgb,
        ww as usize,
        wh as usize,
        &seeds,
        &GrabCutSettings::default(),
    );
    let small_person = Mask {
        width: ww as usize,
        height: wh as usize,
        bits: person_bits,
    };
    // The person joined to the face, holes filled.
    let nose_work = to_work(nose);
    let joined = small_person
        .component_at(
            (nose_work.x as usize).min(ww as usize - 1),
            (nose_work.y as usize).min(wh as usize - 1),
        )
        .with_holes_filled();
    // At the image's size, with the certain face (its seed) at full
    // resolution.
    let mut person = joined.resized(width as usize, height as usize);
    let inner = scaled_about_centre(&face_outline(&lm), INNER_FACE);
    for [x, y] in crate::geometry::polygon::pixels_inside_polygon(&inner, [width, height]) {
        person.bits[y as usize * width as usize + x as usize] = true;
    }
    Ok(split_person(image, &lm, person.with_holes_filled()))
}

/// The seeds of the working image (`lm`: landmarks in its pixels).
fn seeds_of(lm: &[DVec2], w: usize, h: usize) -> Vec<Seed> {
    let outline = face_outline(lm);
    let inner = scaled_about_centre(&outline, INNER_FACE);
    let grown = scaled_about_centre(&outline, 1.25);
    let face_width = lm[0].distance(lm[16]).max(1.0);
    let brow_y = (17..27).map(|k| lm[k].y).sum::<f64>() / 10.0;
    let chin = lm[8];
    let face_height = (chin.y - brow_y).max(1.0);
    let centre_x = 0.5 * (lm[0].x + lm[16].x);
    let (a, b) = (0.8 * face_width, 0.9 * face_height);
    let in_ellipse = |q: DVec2| {
        let (dx, dy) = ((q.x - centre_x) / a, (q.y - brow_y) / b);
        q.y <= brow_y && dx * dx + dy * dy <= 1.0
    };
    let neck = |q: DVec2| {
        q.y >= chin.y - 0.1 * face_height
            && q.y <= chin.y + 0.6 * face_height
            && (q.x - chin.x).abs() <= 0.3 * face_width
    };
    let strip = (BORDER_STRIP * w.max(h) as f64).max(2.0);
    // The head may be cut by the top edge: the ellipse reaches above it.
    let head_top = brow_y - b;
    let head_columns = |x: f64| (x - centre_x).abs() <= a;
    let face_rows = |y: f64| y >= head_top && y <= chin.y + 0.6 * face_height;
    let (face_left, face_right) = outline.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        (lo.min(p.x), hi.max(p.x))
    });
    let head_left = face_left.min(centre_x - a);
    let head_right = face_right.max(centre_x + a);
    let shoulders = |x: f64| (x - centre_x).abs() <= 1.5 * face_width;
    let mut seeds = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let q = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let border = (q.y < strip && !(head_top < strip && head_columns(q.x)))
                || (q.x < strip && !(head_left < strip && face_rows(q.y)))
                || (q.x > w as f64 - strip && !(head_right > w as f64 - strip && face_rows(q.y)))
                || (q.y > h as f64 - strip && !shoulders(q.x));
            let seed = if inside_polygon(&inner, q) {
                Seed::Person
            } else if border {
                Seed::Background
            } else if in_ellipse(q) || inside_polygon(&grown, q) || neck(q) {
                Seed::ProbablyPerson
            } else {
                Seed::ProbablyBackground
            };
            seeds.push(seed);
        }
    }
    seeds
}

/// Hair, skin and clothes within `person` (image size; `lm` in image
/// pixels).
fn split_person(image: &image::RgbaImage, lm: &[DVec2], person: Mask) -> DrawnHead {
    let (w, h) = (person.width, person.height);
    let points: Vec<[f64; 2]> = lm.iter().map(|p| p.to_array()).collect();
    let skin_model = SkinModel::of(image, &points);
    let outline = face_outline(lm);
    // The brows are the face's, not hair, whatever their colour.
    let brows = brow_bands(|k| lm[k]);
    let nose_tip_y = lm[30].y;
    let chin_y = lm[8].y;
    let (mut hair, mut skin, mut clothes) =
        (Mask::empty(w, h), Mask::empty(w, h), Mask::empty(w, h));
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if !person.bits[k] {
                continue;
            }
            let q = DVec2::new(x as f64, y as f64);
            let p = image.get_pixel(x as u32, y as u32).0;
            let rgb = [p[0], p[1], p[2]].map(f64::from);
            let in_face = inside_polygon(&outline, q) || brows.iter().any(|b| inside_polygon(b, q));
            let skin_coloured = skin_model.as_ref().is_some_and(|m| m.is_skin(q, rgb));
            if in_face || skin_coloured {
                skin.bits[k] = true;
            } else if q.y < nose_tip_y {
                hair.bits[k] = true;
            } else if q.y > chin_y {
                clothes.bits[k] = true;
            } else {
                // Beside the jaw, between the nose and the chin: hair
                // falling down the sides, or a collar; the nearer of the
                // two lines decides.
                if q.y - nose_tip_y < chin_y - q.y {
                    hair.bits[k] = true;
                } else {
                    clothes.bits[k] = true;
                }
            }
        }
    }
    DrawnHead {
        person,
        hair,
        skin,
        clothes,
    }
}
