//! One pixel origin (caricature3d::landmarks: the top-left pixel's centre at (0, 0)):
//! a landmark at a pixel's centre samples that pixel in the texture bake's
//! sampler and lands in the middle of that pixel's square in the editor's
//! preview.

#[cfg(feature = "editor")]
use caricature3d::app::image_panel::screen_from_image_at;
use caricature3d::io::image_file::sample_bilinear;
use caricature3d::landmarks::{pixel_centre, pixel_containing};

/// A 7x5 image whose every pixel has its own colour.
fn distinct_pixels() -> image::RgbaImage {
    image::RgbaImage::from_fn(7, 5, |x, y| {
        image::Rgba([(30 * x) as u8, (40 * y) as u8, (x * 5 + y) as u8, 255])
    })
}

#[test]
fn a_landmark_at_a_pixel_centre_samples_that_pixel_in_the_bake() {
    let img = distinct_pixels();
    for j in 0..img.height() {
        for i in 0..img.width() {
            let p = pixel_centre(i, j);
            assert_eq!(pixel_containing(p), [i64::from(i), i64::from(j)]);
            let want = img.get_pixel(i, j).0.map(f64::from);
            assert_eq!(sample_bilinear(&img, p), want, "pixel ({i}, {j})");
        }
    }
    // Halfway between two pixel centres: their mean; the corner of the
    // image (-1/2, -1/2) still belongs to the top-left pixel.
    let mid = sample_bilinear(&img, [2.5, 1.0]);
    let (a, b) = (img.get_pixel(2, 1).0, img.get_pixel(3, 1).0);
    assert_eq!(mid[0], 0.5 * (f64::from(a[0]) + f64::from(b[0])));
    assert_eq!(pixel_containing([-0.5, -0.5]), [0, 0]);
    assert_eq!(pixel_containing([0.49, 0.49]), [0, 0]);
    assert_eq!(pixel_containing([0.5, 0.5]), [1, 1]);
}

#[cfg(feature = "editor")]
#[test]
fn a_landmark_at_a_pixel_centre_is_drawn_in_that_pixel_in_the_preview() {
    // The preview draws the image over corner .. corner + zoom * size, so
    // pixel (i, j) fills corner + zoom * [i, i + 1] x [j, j + 1].
    let corner = egui::pos2(13.0, 7.0);
    let zoom = 4.0;
    let img = distinct_pixels();
    let image_min = screen_from_image_at(corner, zoom, [-0.5, -0.5]);
    assert_eq!(
        image_min, corner,
        "the image's corner is drawn at the corner"
    );
    for j in 0..img.height() {
        for i in 0..img.width() {
            let s = screen_from_image_at(corner, zoom, pixel_centre(i, j));
            let square_min = corner + egui::vec2(i as f32, j as f32) * zoom;
            let centre = square_min + egui::vec2(0.5, 0.5) * zoom;
            assert!(
                (s - centre).length() < 1e-4,
                "pixel ({i}, {j}): {s:?} vs {centre:?}"
            );
        }
    }
}
