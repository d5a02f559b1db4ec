//! The head's texture takes no colour from a drawing's plain background:
//! above the brows the face outline's forehead can reach past the drawn
//! head, and on white-ground drawings it baked a white arc over the crown.

mod common;

use caricature3d::fitting::background::{BACKGROUND_TOLERANCE, Background};
use caricature3d::fitting::texture::{TEXTURE_SIZE, bake_texture, cylindrical_uv};
use caricature3d::fitting::{FitPrecomputation, FitSettings, fit};
use caricature3d::landmarks::Landmarks;

/// Dev caricatures 13 and 21 are drawn on white with skin darker than it:
/// texels of the white ground above the brows (texture rows above the
/// brows' rows) were 5319 and 14350 before the background was left out;
/// a few stray texels may be the drawing's own highlights.
#[test]
fn no_white_ground_lands_above_the_brows() {
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let reference = &space.reference().positions;
    let lm = space.landmark_sets().landmarks;
    let uv = cylindrical_uv(reference);
    let brow_row = (17..27)
        .map(|k| ((1.0 - uv[lm[k] as usize][1]) * TEXTURE_SIZE as f32) as u32)
        .min()
        .unwrap();
    for n in [13, 21] {
        let (image_path, txt) = common::dev_caricature(n);
        let image = image::open(&image_path).unwrap().to_rgba8();
        assert!(Background::of(&image).is_some(), "dev {n}: a plain ground");
        let landmarks = Landmarks::read(&txt).unwrap();
        let size = [image.width(), image.height()];
        let settings = FitSettings::default();
        let r = fit(space, &pre, &landmarks, size, &settings, None, &|| false).unwrap();
        let (_, texture) = bake_texture(reference, &space.reference().triangles, &r, &image);
        let white = texture
            .enumerate_pixels()
            .filter(|(_, y, p)| {
                let d: f64 = (0..3).map(|k| (255.0 - p.0[k] as f64).powi(2)).sum();
                *y < brow_row && d.sqrt() <= BACKGROUND_TOLERANCE
            })
            .count();
        assert!(
            white <= 50,
            "dev {n}: {white} texels of the white ground above the brows"
        );
    }
}
