//! The drawn head found in the drawing (`segmentation`): on drawings made
//! here with a known head, on the ten dev caricatures, and on bad inputs.
mod common;

use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::segmentation::drawn_head::face_outline;
use caricature3d::segmentation::{Mask, SegmentationError, segment_drawn_head};
use glam::DVec2;

/// A ground's colour at a pixel, with noise drawn from the source.
type Ground = Box<dyn Fn(u32, u32, &mut Noise) -> [f64; 3]>;

/// A small deterministic noise source (-1..1).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % 2001) as f64 / 1000.0 - 1.0
    }
}

/// A head drawn around dev 1's landmarks on `ground` (x, y -> RGB): skin
/// inside the face outline grown by 10% and a neck down to the bottom
/// edge, dark hair in an ellipse over the brows. Returns the image, the
/// person's mask and the hair's.
fn drawn_head(
    ground: &dyn Fn(u32, u32, &mut Noise) -> [f64; 3],
) -> (image::RgbaImage, Vec<[f64; 2]>, Mask, Mask) {
    let (landmarks, [w, h]) = common::dev_landmarks_and_size(1);
    let lm: Vec<DVec2> = landmarks.points.iter().map(|p| DVec2::from(*p)).collect();
    let face = caricature3d::geometry::polygon::scaled_about_centre(&face_outline(&lm), 1.1);
    let brow_y = (17..27).map(|k| lm[k].y).sum::<f64>() / 10.0;
    let face_width = lm[0].distance(lm[16]);
    let face_height = lm[8].y - brow_y;
    let centre_x = 0.5 * (lm[0].x + lm[16].x);
    let hair = |q: DVec2| {
        let (dx, dy) = (
            (q.x - centre_x) / (0.65 * face_width),
            (q.y - brow_y) / (0.7 * face_height),
        );
        dx * dx + dy * dy <= 1.0 && q.y <= brow_y + 0.1 * face_height
    };
    let neck = |q: DVec2| q.y >= lm[8].y - 5.0 && (q.x - lm[8].x).abs() <= 0.22 * face_width;
    let in_face = |q: DVec2| caricature3d::geometry::polygon::inside_polygon(&face, q);
    let mut noise = Noise(99);
    let (mut person, mut hair_mask) = (
        Mask::empty(w as usize, h as usize),
        Mask::empty(w as usize, h as usize),
    );
    let image = image::RgbaImage::from_fn(w, h, |x, y| {
        let q = DVec2::new(f64::from(x), f64::from(y));
        let k = y as usize * w as usize + x as usize;
        let rgb = if in_face(q) || neck(q) {
            person.bits[k] = true;
            [225.0, 180.0, 150.0].map(|c| c + 6.0 * noise.next())
        } else if hair(q) {
            person.bits[k] = true;
            hair_mask.bits[k] = true;
            [70.0, 42.0, 30.0].map(|c| c + 10.0 * noise.next())
        } else {
            ground(x, y, &mut noise)
        };
        let c = rgb.map(|v| v.clamp(0.0, 255.0) as u8);
        image::Rgba([c[0], c[1], c[2], 255])
    });
    (image, landmarks.points, person, hair_mask)
}

/// On a plain, a gradient and a painted ground (a coarse pattern of blues
/// and greens with brush noise) the drawn person is found to an
/// intersection over union of at least 0.95 with what was drawn, and its
/// hair to at least 0.8.
#[test]
fn a_drawn_head_is_found_on_plain_gradient_and_painted_grounds() {
    let grounds: [(&str, Ground); 3] = [
        (
            "plain",
            Box::new(|_, _, n: &mut Noise| [240.0, 238.0, 232.0].map(|c| c + 2.0 * n.next())),
        ),
        (
            "gradient",
            Box::new(|x, y, n: &mut Noise| {
                let t = f64::from(x + y) / 1000.0;
                [40.0 + 110.0 * t, 60.0 + 110.0 * t, 120.0 + 80.0 * t].map(|c| c + 3.0 * n.next())
            }),
        ),
        (
            "painted",
            Box::new(|x, y, n: &mut Noise| {
                let (u, v) = (f64::from(x) / 37.0, f64::from(y) / 53.0);
                let s = (u.sin() * v.cos() + 0.5 * (0.7 * u + 1.3 * v).sin()) * 0.5;
                [60.0 + 40.0 * s, 120.0 + 60.0 * s, 110.0 - 50.0 * s].map(|c| c + 18.0 * n.next())
            }),
        ),
    ];
    let mut failures = Vec::new();
    for (name, ground) in &grounds {
        let (image, landmarks, person, hair) = drawn_head(ground.as_ref());
        let found = segment_drawn_head(&image, &landmarks).unwrap();
        let (person_iou, hair_iou) = (found.person.iou(&person), found.hair.iou(&hair));
        eprintln!("{name}: person IoU {person_iou:.3}, hair IoU {hair_iou:.3}");
        if person_iou < 0.95 || hair_iou < 0.8 {
            failures.push((*name, person_iou, hair_iou));
        }
    }
    assert!(
        failures.is_empty(),
        "(ground, person IoU, hair IoU): {failures:?}"
    );
}

/// On the ten dev caricatures the drawn person is one piece without holes
/// that holds the whole face, and leaves the image's top corners (a
/// twentieth of each side) to the ground.
#[test]
fn on_the_dev_caricatures_the_person_is_one_piece_holding_the_face() {
    let mut failures = Vec::new();
    for n in common::DEV_IDS {
        let (img, lmk) = common::dev_caricature(n);
        let image = load_image(&img).unwrap();
        let landmarks = Landmarks::read(&lmk).unwrap();
        let t = std::time::Instant::now();
        let head = segment_drawn_head(&image, &landmarks.points).unwrap();
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let person = &head.person;
        let (w, h) = (person.width, person.height);
        let nose = landmarks.points[30];
        let one_piece = person.component_at(nose[0] as usize, nose[1] as usize) == *person
            && person.with_holes_filled() == *person;
        let lm: Vec<DVec2> = landmarks.points.iter().map(|p| DVec2::from(*p)).collect();
        let face = caricature3d::geometry::polygon::scaled_about_centre(&face_outline(&lm), 0.9);
        let face_pixels =
            caricature3d::geometry::polygon::pixels_inside_polygon(&face, [w as u32, h as u32]);
        let face_held = face_pixels
            .iter()
            .all(|&[x, y]| person.get(x as usize, y as usize));
        let corner = |x0: usize| {
            (0..h / 20)
                .flat_map(|y| (x0..x0 + w / 20).map(move |x| (x, y)))
                .filter(|&(x, y)| person.get(x, y))
                .count()
        };
        let corners = corner(0) + corner(w - w / 20);
        let parts = [&head.hair, &head.skin, &head.clothes];
        let split = (0..w * h).all(|k| {
            let n_in = parts.iter().filter(|m| m.bits[k]).count();
            n_in == usize::from(person.bits[k])
        });
        eprintln!(
            "dev {n}: person {} px, hair {}, skin {}, clothes {}; {ms:.0} ms",
            person.count(),
            head.hair.count(),
            head.skin.count(),
            head.clothes.count()
        );
        if !(one_piece && face_held && corners == 0 && split) {
            failures.push((n, one_piece, face_held, corners, split));
        }
    }
    assert!(
        failures.is_empty(),
        "(dev, one piece, face held, person pixels in the top corners, hair/skin/clothes split the person): {failures:?}"
    );
}

/// Every input the fit accepts gets masks or a clear error, never a panic:
/// a drawing on a white ground, a face that fills the frame, a head cut by
/// the image's top edge; too small an image and landmarks that are not
/// 68 finite points are errors.
#[test]
fn bad_and_hard_inputs_give_masks_or_a_clear_error() {
    let (img, lmk) = common::dev_caricature(13);
    let image = load_image(&img).unwrap();
    let landmarks = Landmarks::read(&lmk).unwrap().points;
    // A white ground: the drawn face alone on white.
    let white = image::RgbaImage::from_pixel(image.width(), image.height(), image::Rgba([255; 4]));
    let head = segment_drawn_head(&white, &landmarks).unwrap();
    assert!(head.person.count() > 0);
    // The face filling the frame: the image cropped to the face's box.
    let (lo, hi) = landmarks
        .iter()
        .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        });
    let crop = image::imageops::crop_imm(
        &image,
        lo[0] as u32,
        lo[1] as u32,
        (hi[0] - lo[0]) as u32,
        (hi[1] - lo[1]) as u32,
    )
    .to_image();
    let moved: Vec<[f64; 2]> = landmarks
        .iter()
        .map(|p| [p[0] - lo[0].floor(), p[1] - lo[1].floor()])
        .collect();
    let head = segment_drawn_head(&crop, &moved).unwrap();
    assert!(head.person.count() > crop.width() as usize * crop.height() as usize / 2);
    // The head cut by the top edge: the image from the brows down.
    let brow_y = landmarks[19][1] as u32;
    let cut = image::imageops::crop_imm(&image, 0, brow_y, image.width(), image.height() - brow_y)
        .to_image();
    let moved: Vec<[f64; 2]> = landmarks
        .iter()
        .map(|p| [p[0], p[1] - f64::from(brow_y)])
        .collect();
    let head = segment_drawn_head(&cut, &moved).unwrap();
    assert!(head.person.count() > 0);
    // Errors.
    let tiny = image::RgbaImage::new(4, 4);
    assert_eq!(
        segment_drawn_head(&tiny, &landmarks).unwrap_err(),
        SegmentationError::TooSmall(4, 4)
    );
    assert_eq!(
        segment_drawn_head(&image, &landmarks[..60]).unwrap_err(),
        SegmentationError::LandmarkCount(60)
    );
    let mut broken = landmarks.clone();
    broken[3][0] = f64::NAN;
    assert_eq!(
        segment_drawn_head(&image, &broken).unwrap_err(),
        SegmentationError::NonFinite
    );
    let far: Vec<[f64; 2]> = landmarks.iter().map(|p| [p[0] + 1e5, p[1]]).collect();
    assert_eq!(
        segment_drawn_head(&image, &far).unwrap_err(),
        SegmentationError::FaceOutside
    );
    for e in [
        SegmentationError::TooSmall(4, 4),
        SegmentationError::NonFinite,
    ] {
        assert!(!e.to_string().contains('\n'));
    }
}
