//! The mouth parts' textures (teeth, gums and tongue, mouth socket): the
//! image's colours where the fitted camera sees a part through the drawn
//! mouth opening, the part's plain colour elsewhere. A mouth drawn open
//! without teeth (a baby's) then shows what is drawn there, not ICT's white
//! teeth; drawn teeth show on the teeth.
//!
//! Texture layout (our own, per fit; ICT's mouth parts are laid out over
//! several UDIM tiles): a vertex's texture coordinate is its projection by
//! the fitted camera into a square window of the image around the mouth
//! opening ([`MouthWindow`]), clamped to the window. The window's border
//! lies outside the opening, so whatever projects outside the window takes
//! the plain colour. Surfaces behind one another (a tooth's inner side, the
//! gums behind the teeth) share texels: they take the colour drawn in
//! front of them, which only the three-quarter views show. The teeth the
//! camera does not see take the drawn teeth's colour, or the drawn
//! opening's where no teeth are drawn ([`hidden_teeth_colour`]). A mouth
//! drawn closed ([`mouth_is_open`] false) shows nothing of them, so they
//! keep their plain colours: an expression that opens the jaw then shows
//! ICT's teeth, not the drawn lip line.

use glam::{DVec2, DVec3};

use super::eye_texture::{brightest_quarter, inside_polygon, luminance, pixels_inside};
use crate::fitting::Camera;
use crate::io::image_file::sample_bilinear;

/// Side of a mouth part's texture (pixels).
pub const MOUTH_TEXTURE_SIZE: u32 = 256;
/// The window's side over the opening's larger extent: a quarter of the
/// opening's size as a plain border on each side.
const WINDOW_PER_EXTENT: f64 = 1.5;
/// The smallest window side (image pixels), for an opening drawn as a point.
const MIN_WINDOW_PX: f64 = 8.0;

/// The inner lips' area over the outer lips' above which a drawn mouth is
/// open (its parts show through it).
pub const MIN_OPEN_AREA_RATIO: f64 = 0.15;

/// Whether the mouth is drawn open: the inner lips' polygon (landmarks
/// 60-67, image pixels) encloses more than [`MIN_OPEN_AREA_RATIO`] of the
/// outer lips' (48-59).
pub fn mouth_is_open(inner_px: &[DVec2], outer_px: &[DVec2]) -> bool {
    let outer = polygon_area(outer_px);
    outer > 0.0 && polygon_area(inner_px) > MIN_OPEN_AREA_RATIO * outer
}

/// The area of a simple polygon (image pixels squared; the shoelace
/// formula, either orientation).
pub fn polygon_area(p: &[DVec2]) -> f64 {
    let mut twice = 0.0;
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        twice += a.x * b.y - b.x * a.y;
    }
    0.5 * twice.abs()
}

/// The drawn opening's brightest quarter at least this bright (luminance,
/// 0-255) means teeth are drawn.
pub const MIN_TEETH_LUMINANCE: f64 = 150.0;

/// The colour (sRGB) of the teeth where the camera does not see them: the
/// mean of the brightest quarter of the pixels inside the drawn opening
/// `opening_px` (the inner lips' landmarks, image pixels, y down) where that
/// is at least [`MIN_TEETH_LUMINANCE`] (teeth drawn), else the mean of all
/// of them (a mouth drawn open without teeth: the teeth take its colour, so
/// a three-quarter view shows no teeth the drawing does not have); `plain`
/// where the opening holds no pixel.
pub fn hidden_teeth_colour(
    image: &image::RgbaImage,
    opening_px: &[DVec2],
    plain: [u8; 3],
) -> [u8; 3] {
    let pixels = pixels_inside(image, opening_px);
    if pixels.is_empty() {
        return plain;
    }
    let mean: [f64; 3] = std::array::from_fn(|k| {
        pixels.iter().map(|p| p.1[k] as f64).sum::<f64>() / pixels.len() as f64
    });
    match brightest_quarter(pixels) {
        Some(bright) if luminance(bright) >= MIN_TEETH_LUMINANCE => bright.map(|c| c.round() as u8),
        _ => mean.map(|c| c.round() as u8),
    }
}

/// A square window of the image (pixels, x right, y down) that the mouth
/// parts' texture coordinates address.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MouthWindow {
    /// Top-left corner (image pixels).
    pub origin_px: DVec2,
    /// Side (image pixels).
    pub side_px: f64,
}

impl MouthWindow {
    /// The window centred on the bounding box of `opening_px` (the inner
    /// lips' landmarks, image pixels), `WINDOW_PER_EXTENT` (1.5) times its
    /// larger extent. `None` when a point is not finite.
    pub fn around(opening_px: &[DVec2]) -> Option<Self> {
        if opening_px.is_empty() || !opening_px.iter().all(|p| p.is_finite()) {
            return None;
        }
        let (lo, hi) = opening_px.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let side_px = ((hi - lo).max_element() * WINDOW_PER_EXTENT).max(MIN_WINDOW_PX);
        Some(Self {
            origin_px: 0.5 * (lo + hi) - DVec2::splat(0.5 * side_px),
            side_px,
        })
    }

    /// Texture coordinates (u right, v up, [0, 1]) of `positions` (shape n,
    /// cm, the camera's world frame): their projections into the window,
    /// clamped to it.
    pub fn uv(&self, camera: &Camera, positions: &[DVec3]) -> Vec<[f32; 2]> {
        positions
            .iter()
            .map(|p| {
                let t = (DVec2::from(camera.project(*p)) - self.origin_px) / self.side_px;
                let t = if t.is_finite() { t } else { DVec2::ZERO };
                [
                    t.x.clamp(0.0, 1.0) as f32,
                    (1.0 - t.y.clamp(0.0, 1.0)) as f32,
                ]
            })
            .collect()
    }

    /// The image point (pixels, y down) of texel `(x, y)`'s centre.
    fn texel_in_image(&self, x: u32, y: u32) -> DVec2 {
        let size = f64::from(MOUTH_TEXTURE_SIZE);
        self.origin_px + DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5) * (self.side_px / size)
    }
}

/// Bakes a mouth part's texture for `window`: the image's colour (bilinear)
/// at each texel inside the drawn opening `opening_px` (the inner lips'
/// landmarks, image pixels, y down), `plain` (sRGB) elsewhere.
pub fn bake_mouth_texture(
    window: &MouthWindow,
    image: &image::RgbaImage,
    opening_px: &[DVec2],
    plain: [u8; 3],
) -> image::RgbaImage {
    let mut tex = image::RgbaImage::from_pixel(
        MOUTH_TEXTURE_SIZE,
        MOUTH_TEXTURE_SIZE,
        image::Rgba([plain[0], plain[1], plain[2], 255]),
    );
    if image.width() == 0 || image.height() == 0 || opening_px.len() < 3 {
        return tex;
    }
    for y in 0..MOUTH_TEXTURE_SIZE {
        for x in 0..MOUTH_TEXTURE_SIZE {
            let q = window.texel_in_image(x, y);
            if inside_polygon(opening_px, q) {
                let c = sample_bilinear(image, [q.x, q.y]);
                let [r, g, b] = std::array::from_fn(|k| c[k].round().clamp(0.0, 255.0) as u8);
                tex.put_pixel(x, y, image::Rgba([r, g, b, 255]));
            }
        }
    }
    tex
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: DVec2, half: f64) -> Vec<DVec2> {
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(x, y)| c + half * DVec2::new(x, y))
            .collect()
    }

    #[test]
    fn the_window_holds_the_opening_with_a_plain_border() {
        let opening = square(DVec2::new(100.0, 50.0), 10.0);
        let w = MouthWindow::around(&opening).unwrap();
        assert_eq!(w.side_px, 30.0);
        assert_eq!(w.origin_px, DVec2::new(85.0, 35.0));
        let image = image::RgbaImage::from_pixel(200, 100, image::Rgba([10, 20, 30, 255]));
        let tex = bake_mouth_texture(&w, &image, &opening, [200, 0, 0]);
        // The border texels are plain, the middle ones the image's.
        for (x, y) in [(0, 0), (255, 128), (128, 255), (20, 20)] {
            assert_eq!(tex.get_pixel(x, y).0, [200, 0, 0, 255], "texel {x} {y}");
        }
        assert_eq!(tex.get_pixel(128, 128).0, [10, 20, 30, 255]);
        assert!(MouthWindow::around(&[DVec2::new(f64::NAN, 0.0)]).is_none());
        // Open: the inner square is a quarter of the outer one's area.
        let outer = square(DVec2::new(100.0, 50.0), 20.0);
        assert!(mouth_is_open(&opening, &outer));
        assert!(!mouth_is_open(
            &square(DVec2::new(100.0, 50.0), 5.0),
            &outer
        ));
        // A point-like opening still gets a window.
        assert_eq!(
            MouthWindow::around(&[DVec2::new(3.0, 4.0)])
                .unwrap()
                .side_px,
            MIN_WINDOW_PX
        );
    }
}
