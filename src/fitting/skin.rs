//! The drawn face's skin: a colour model from the cheeks and the nose, and
//! the test of whether an image point shows skin (not hair, brows, eyes or
//! lips), for the texture's fill of what the drawing does not show.
//!
//! Colours are compared as CIE L*a*b* (D65) with the CIE76 difference
//! (Euclidean, [`delta_e76`]).

use glam::DVec2;

use crate::geometry::polygon::{inside_polygon, pixels_inside_polygon, scaled_about_centre};

/// sRGB's decoding of each 8-bit level to linear light.
fn linear_levels() -> &'static [f64; 256] {
    static LEVELS: std::sync::OnceLock<[f64; 256]> = std::sync::OnceLock::new();
    LEVELS.get_or_init(|| {
        std::array::from_fn(|k| {
            let c = k as f64 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        })
    })
}

/// Linear light of an sRGB channel value (0-255): exact at the 8-bit
/// levels, linear between them (the bake's bilinear samples lie between;
/// within 1e-5 of the exact curve there).
fn linear_of(c: f64) -> f64 {
    let levels = linear_levels();
    let c = c.clamp(0.0, 255.0);
    let k = (c as usize).min(254);
    let t = c - k as f64;
    levels[k] * (1.0 - t) + levels[k + 1] * t
}

/// CIE L*a*b* (D65 white) of an sRGB colour (0-255 per channel).
pub fn srgb_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    let linear = rgb.map(linear_of);
    let [r, g, b] = linear;
    let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
    let f = |t: f64| {
        if t > 216.0 / 24389.0 {
            t.cbrt()
        } else {
            (24389.0 / 27.0 * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// CIE76 colour difference of two L*a*b* colours.
pub fn delta_e76(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The landmarks (iBUG 68) around each cheek and the nose: the skin the
/// colour model is fitted to, each polygon shrunk to 80% about its centre
/// so that the drawing's outlines at its edges (jaw, lids, nose, lips)
/// stay out.
const SKIN_POLYGONS: [&[usize]; 3] = [
    &[1, 2, 3, 4, 48, 31, 40, 41, 36],
    &[15, 14, 13, 12, 54, 35, 47, 46, 45],
    &[27, 31, 33, 35],
];

/// How far from the skin's median a colour may lie and still be skin, as
/// multiples of the cheeks' own median spread, and their bounds: in hue and
/// saturation (the distance in a*, b*: hair, lips and brows differ there
/// most), darker (shadowed skin, against hair and brows), and lighter (a
/// painted highlight is still skin; white or grey hair is also far in a*,
/// b* from the skin's colour).
const SPREAD_FACTOR: f64 = 2.5;
const CHROMA_TOLERANCE: [f64; 2] = [8.0, 20.0];
const DARKER_TOLERANCE: [f64; 2] = [10.0, 25.0];
const LIGHTER_TOLERANCE: f64 = 40.0;

/// The drawn face's skin colour and what is not skin.
#[derive(Clone, Debug)]
pub struct SkinModel {
    /// The cheeks' and nose's median colour (L*a*b*, per channel).
    pub lab: [f64; 3],
    /// The same as sRGB (0-255).
    pub srgb: [f64; 3],
    /// A colour is skin-coloured within this distance of `lab` in a*, b*,
    /// at most `darker` below its L* and at most `lighter` above it.
    pub chroma_tolerance: f64,
    pub darker: f64,
    pub lighter: f64,
    /// Eyes, brows and lips (image pixels) with their bounding boxes: never
    /// skin, whatever their colour.
    features: Vec<(Vec<DVec2>, DVec2, DVec2)>,
}

impl SkinModel {
    /// The model of the skin of `image` from its 68 landmarks (image
    /// pixels, y down); `None` when the cheeks and nose cover no pixel.
    pub fn of(image: &image::RgbaImage, landmarks_px: &[[f64; 2]]) -> Option<Self> {
        if landmarks_px.len() != 68 || image.width() == 0 || image.height() == 0 {
            return None;
        }
        let p = |k: usize| DVec2::from(landmarks_px[k]);
        let mut samples: Vec<([f64; 3], [f64; 3])> = Vec::new();
        for polygon in SKIN_POLYGONS {
            let corners: Vec<DVec2> = polygon.iter().map(|&k| p(k)).collect();
            let shrunk = scaled_about_centre(&corners, 0.8);
            for [x, y] in pixels_inside_polygon(&shrunk, [image.width(), image.height()]) {
                let rgb = image.get_pixel(x, y).0;
                let rgb = [rgb[0], rgb[1], rgb[2]].map(f64::from);
                samples.push((rgb, srgb_to_lab(rgb)));
            }
        }
        if samples.is_empty() {
            return None;
        }
        let median = |values: &mut Vec<f64>| {
            values.sort_by(f64::total_cmp);
            values[values.len() / 2]
        };
        let lab: [f64; 3] =
            std::array::from_fn(|i| median(&mut samples.iter().map(|s| s.1[i]).collect()));
        let srgb: [f64; 3] =
            std::array::from_fn(|i| median(&mut samples.iter().map(|s| s.0[i]).collect()));
        let chroma_spread =
            median(&mut samples.iter().map(|s| chroma_distance(s.1, lab)).collect());
        let lightness_spread =
            median(&mut samples.iter().map(|s| (s.1[0] - lab[0]).abs()).collect());
        let within = |spread: f64, [lo, hi]: [f64; 2]| (SPREAD_FACTOR * spread).clamp(lo, hi);
        // Eyes grown to 1.6 times their size (lashes, lids' lines), the lips
        // to 1.15, each brow as a band half the brow-to-eye gap above and
        // below its line.
        let mut features = Vec::new();
        for eye in [36..42, 42..48] {
            let corners: Vec<DVec2> = eye.map(p).collect();
            features.push(scaled_about_centre(&corners, 1.6));
        }
        let lips: Vec<DVec2> = (48..60).map(p).collect();
        features.push(scaled_about_centre(&lips, 1.15));
        features.extend(brow_bands(p));
        let features = features
            .into_iter()
            .map(|f| {
                let (lo, hi) = f.iter().fold(
                    (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                    |(lo, hi), p| (lo.min(*p), hi.max(*p)),
                );
                (f, lo, hi)
            })
            .collect();
        Some(Self {
            lab,
            srgb,
            chroma_tolerance: within(chroma_spread, CHROMA_TOLERANCE),
            darker: within(lightness_spread, DARKER_TOLERANCE),
            lighter: LIGHTER_TOLERANCE,
            features,
        })
    }

    /// Whether image point `q` (pixels) of colour `rgb` (sRGB 0-255) shows
    /// skin: skin-coloured and on no eye, brow or lip.
    pub fn is_skin(&self, q: DVec2, rgb: [f64; 3]) -> bool {
        let lab = srgb_to_lab(rgb);
        let lighter = lab[0] - self.lab[0];
        chroma_distance(lab, self.lab) <= self.chroma_tolerance
            && (-self.darker..=self.lighter).contains(&lighter)
            && !self
                .features
                .iter()
                .any(|(f, lo, hi)| q.cmpge(*lo).all() && q.cmple(*hi).all() && inside_polygon(f, q))
    }
}

/// Each brow (landmarks 17-21, 22-26) as a band half its brow-to-eye gap
/// above and below its line (image pixels, `landmark(k)` the k-th
/// landmark): where the brow is drawn, whatever its colour.
pub fn brow_bands(landmark: impl Fn(usize) -> DVec2) -> [Vec<DVec2>; 2] {
    [(17..22, 36..42), (22..27, 42..48)].map(|(brow, eye)| {
        let line: Vec<DVec2> = brow.map(&landmark).collect();
        let brow_mid = line.iter().copied().sum::<DVec2>() / line.len() as f64;
        let eye_mid = eye.map(&landmark).sum::<DVec2>() / 6.0;
        let down = (eye_mid - brow_mid) * 0.5;
        let mut band: Vec<DVec2> = line.iter().map(|q| *q - down).collect();
        band.extend(line.iter().rev().map(|q| *q + down));
        band
    })
}

/// The distance of two L*a*b* colours in a*, b* alone.
fn chroma_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_of_known_colours() {
        let white = srgb_to_lab([255.0; 3]);
        assert!((white[0] - 100.0).abs() < 1e-3 && white[1].abs() < 1e-3 && white[2].abs() < 1e-3);
        assert!(srgb_to_lab([0.0; 3]).iter().all(|v| v.abs() < 1e-9));
        // sRGB red: L* 53.24, a* 80.09, b* 67.20.
        let red = srgb_to_lab([255.0, 0.0, 0.0]);
        for (v, e) in red.iter().zip([53.24, 80.09, 67.20]) {
            assert!((v - e).abs() < 0.05, "{red:?}");
        }
        assert!((delta_e76([50.0, 0.0, 0.0], [53.0, 4.0, 0.0]) - 5.0).abs() < 1e-12);
    }
}
