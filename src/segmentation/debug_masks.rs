//! The drawn head's masks as PNG files, for looking at what the
//! segmentation found (`caricature3d fit --debug-masks DIR`).

use std::path::Path;

use super::drawn_head::DrawnHead;
use super::mask::Mask;

/// The overlay's colours (sRGB): hair, skin, clothes; the background is
/// the drawing darkened.
const HAIR: [u8; 3] = [230, 60, 200];
const SKIN: [u8; 3] = [250, 200, 60];
const CLOTHES: [u8; 3] = [60, 150, 250];

fn mask_image(mask: &Mask) -> image::GrayImage {
    image::GrayImage::from_fn(mask.width as u32, mask.height as u32, |x, y| {
        image::Luma([if mask.get(x as usize, y as usize) {
            255
        } else {
            0
        }])
    })
}

/// The drawing with the background darkened and hair, skin and clothes
/// tinted half-way to their colours.
pub fn overlay(image: &image::RgbaImage, head: &DrawnHead) -> image::RgbaImage {
    image::RgbaImage::from_fn(image.width(), image.height(), |x, y| {
        let p = image.get_pixel(x, y).0;
        let (u, v) = (x as usize, y as usize);
        let tint = if head.hair.get(u, v) {
            Some(HAIR)
        } else if head.clothes.get(u, v) {
            Some(CLOTHES)
        } else if head.skin.get(u, v) {
            Some(SKIN)
        } else {
            None
        };
        let rgb: [u8; 3] = match tint {
            Some(t) => std::array::from_fn(|k| ((u16::from(p[k]) + u16::from(t[k])) / 2) as u8),
            None => std::array::from_fn(|k| p[k] / 4),
        };
        image::Rgba([rgb[0], rgb[1], rgb[2], 255])
    })
}

/// Writes `person.png`, `hair.png`, `skin.png`, `clothes.png` (white on
/// black) and `overlay.png` into `dir` (created), each through a
/// temporary file.
pub fn write_debug_masks(
    dir: &Path,
    image: &image::RgbaImage,
    head: &DrawnHead,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let encode = |write: &dyn Fn(&mut std::io::Cursor<Vec<u8>>) -> image::ImageResult<()>| {
        let mut bytes = std::io::Cursor::new(Vec::new());
        write(&mut bytes).map_err(std::io::Error::other)?;
        Ok::<_, std::io::Error>(bytes.into_inner())
    };
    for (name, mask) in [
        ("person", &head.person),
        ("hair", &head.hair),
        ("skin", &head.skin),
        ("clothes", &head.clothes),
    ] {
        let png = encode(&|b| mask_image(mask).write_to(b, image::ImageFormat::Png))?;
        crate::util::write_bytes_atomically(&dir.join(format!("{name}.png")), &png)?;
    }
    let png = encode(&|b| overlay(image, head).write_to(b, image::ImageFormat::Png))?;
    crate::util::write_bytes_atomically(&dir.join("overlay.png"), &png)
}
