//! The drawing's background: the pixels joined to the image's border
//! through colours close to the border's own, for drawings on a plain
//! ground. The texture bake takes no colour from them above the brows,
//! where the face outline's forehead reaches past a drawn head that is
//! lower than it assumes (dev caricatures 13 and 44: a white arc over the
//! crown).
//!
//! Pixels are indexed `(x, y)` from the top-left pixel (x right, y down),
//! as `crate::landmarks::pixel_containing` gives them.

use std::collections::VecDeque;

/// Largest RGB distance (0-255 per channel) from the border's colour that
/// still counts as background.
pub const BACKGROUND_TOLERANCE: f64 = 24.0;

/// The border has a ground colour when at least this fraction of its
/// pixels lies within [`BACKGROUND_TOLERANCE`] of their median.
pub const MIN_PLAIN_BORDER: f64 = 0.6;

/// The background is grown by this fraction of the image's diagonal (at
/// least one pixel), so that the anti-aliased edge of a drawn outline goes
/// with it.
pub const GROW_FRACTION: f64 = 0.004;

/// Which pixels are the drawing's plain background.
pub struct Background {
    width: usize,
    height: usize,
    /// Row-major, `width * height`.
    mask: Vec<bool>,
}

fn distance(a: [u8; 3], b: [f64; 3]) -> f64 {
    (0..3)
        .map(|k| (a[k] as f64 - b[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}

impl Background {
    /// The background of `image`, or `None` where its border has no plain
    /// colour (a photograph, a busy ground, a face cut by the frame).
    pub fn of(image: &image::RgbaImage) -> Option<Self> {
        let (width, height) = (image.width() as usize, image.height() as usize);
        if width < 3 || height < 3 {
            return None;
        }
        let rgb = |x: usize, y: usize| {
            let p = image.get_pixel(x as u32, y as u32).0;
            [p[0], p[1], p[2]]
        };
        let border: Vec<(usize, usize)> = (0..width)
            .flat_map(|x| [(x, 0), (x, height - 1)])
            .chain((1..height - 1).flat_map(|y| [(0, y), (width - 1, y)]))
            .collect();
        let ground: [f64; 3] = std::array::from_fn(|k| {
            let mut channel: Vec<u8> = border.iter().map(|&(x, y)| rgb(x, y)[k]).collect();
            channel.sort_unstable();
            channel[channel.len() / 2] as f64
        });
        let near = |x: usize, y: usize| distance(rgb(x, y), ground) <= BACKGROUND_TOLERANCE;
        let plain = border.iter().filter(|&&(x, y)| near(x, y)).count();
        if (plain as f64) < MIN_PLAIN_BORDER * border.len() as f64 {
            return None;
        }
        // Flood from the border through near-ground pixels (4-connected).
        let mut mask = vec![false; width * height];
        let mut queue: VecDeque<(usize, usize)> = VecDeque::new();
        for &(x, y) in &border {
            if near(x, y) && !mask[y * width + x] {
                mask[y * width + x] = true;
                queue.push_back((x, y));
            }
        }
        while let Some((x, y)) = queue.pop_front() {
            let neighbours = [
                (x.wrapping_sub(1), y),
                (x + 1, y),
                (x, y.wrapping_sub(1)),
                (x, y + 1),
            ];
            for (nx, ny) in neighbours {
                if nx < width && ny < height && !mask[ny * width + nx] && near(nx, ny) {
                    mask[ny * width + nx] = true;
                    queue.push_back((nx, ny));
                }
            }
        }
        // Grown by a few pixels (4-neighbour steps).
        let diagonal = ((width * width + height * height) as f64).sqrt();
        let steps = (GROW_FRACTION * diagonal).round().max(1.0) as usize;
        for _ in 0..steps {
            let before = mask.clone();
            for y in 0..height {
                for x in 0..width {
                    if before[y * width + x] {
                        continue;
                    }
                    let touches = (x > 0 && before[y * width + x - 1])
                        || (x + 1 < width && before[y * width + x + 1])
                        || (y > 0 && before[(y - 1) * width + x])
                        || (y + 1 < height && before[(y + 1) * width + x]);
                    mask[y * width + x] = touches;
                }
            }
        }
        Some(Self {
            width,
            height,
            mask,
        })
    }

    /// Whether pixel `(x, y)` is background (false outside the image).
    pub fn contains(&self, pixel: [i64; 2]) -> bool {
        let [x, y] = pixel;
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && self.mask[y as usize * self.width + x as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A white ground with a skin-coloured disc outlined in dark grey and a
    /// white highlight inside it.
    fn drawing(ground: [u8; 3]) -> image::RgbaImage {
        image::RgbaImage::from_fn(120, 100, |x, y| {
            let d = ((x as f64 - 60.0).powi(2) + (y as f64 - 50.0).powi(2)).sqrt();
            let c = if d < 8.0 {
                [255, 255, 255]
            } else if d < 36.0 {
                [225, 180, 150]
            } else if d < 39.0 {
                [40, 40, 40]
            } else {
                ground
            };
            image::Rgba([c[0], c[1], c[2], 255])
        })
    }

    #[test]
    fn the_ground_joined_to_the_border_is_background_and_an_enclosed_highlight_is_not() {
        let b = Background::of(&drawing([255, 255, 255])).expect("a plain ground");
        assert!(b.contains([0, 0]) && b.contains([119, 99]) && b.contains([5, 50]));
        // The dark outline's outer edge goes with the grown background.
        assert!(b.contains([60 + 39, 50]));
        // The skin and the white highlight inside the outline stay.
        assert!(!b.contains([60, 50]), "the enclosed highlight");
        assert!(!b.contains([60 + 20, 50]), "the skin");
        assert!(!b.contains([-1, 0]) && !b.contains([120, 0]));
    }

    #[test]
    fn a_busy_border_has_no_background() {
        let noisy = image::RgbaImage::from_fn(50, 40, |x, y| {
            let v = ((x * 37 + y * 91) % 256) as u8;
            image::Rgba([v, 255 - v, (v / 2) + 60, 255])
        });
        assert!(Background::of(&noisy).is_none());
    }
}
