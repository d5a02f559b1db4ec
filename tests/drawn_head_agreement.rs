//! How much of the drawing the 3D head gives back from the drawing's own
//! viewpoint, on the ten dev caricatures (`pipeline::drawn_head_agreement`):
//! the head's silhouette above the eyes against the project's mask of the
//! drawn head, and the front view's colours over the drawn head above the
//! chin.
mod common;

use caricature3d::fitting::{FitPrecomputation, FitSettings, fit};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::assemble_head;
use caricature3d::pipeline::drawn_head_agreement::drawn_head_agreement;
use caricature3d::segmentation::segment_drawn_head;

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// The figures of each dev caricature, their medians held to what the
/// head gives back today (docs/segmentation.md has the table): the
/// silhouette's IoU above the eyes at least [`MIN_MEDIAN_IOU`], the share
/// of the drawn head above the chin shown in the drawing's colour at least
/// [`MIN_MEDIAN_WITHIN`]. Missing, extra and wrong-colour pixels are
/// printed apart. The aims are 0.95 and 0.9: the head's outline, hair,
/// ears and neck must follow the drawing to reach them.
#[test]
fn the_front_view_gives_back_the_drawn_head() {
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let parts = PartsModel::new(common::face_model()).unwrap();
    let (mut ious, mut within) = (Vec::new(), Vec::new());
    eprintln!(
        "| dev | IoU above the eyes | within dE 20 | wrong colour | missing | extra (of the drawn head) |"
    );
    for n in common::DEV_IDS {
        let (img, lmk) = common::dev_caricature(n);
        let image = load_image(&img).unwrap();
        let landmarks = Landmarks::read(&lmk).unwrap();
        let size = [image.width(), image.height()];
        let result = fit(
            space,
            &pre,
            &landmarks,
            size,
            &FitSettings::default(),
            None,
            &|| false,
        )
        .unwrap();
        let head = assemble_head(space, Some(&parts), &result, &image, 1.0).unwrap();
        let drawn = segment_drawn_head(&image, &landmarks.points).unwrap();
        let a = drawn_head_agreement(
            &head,
            &result.camera,
            &image,
            &drawn.person,
            &landmarks.points,
        );
        let f = a.front_view;
        let share = |k: usize| k as f64 / f.drawn_px.max(1) as f64;
        eprintln!(
            "| {n} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            a.silhouette_iou_above_eyes,
            f.within_share(),
            share(f.wrong_colour_px),
            share(f.missing_px),
            share(f.extra_px)
        );
        assert_eq!(f.within_px + f.wrong_colour_px + f.missing_px, f.drawn_px);
        ious.push(a.silhouette_iou_above_eyes);
        within.push(f.within_share());
    }
    let (iou, share) = (median(ious), median(within));
    eprintln!("medians: IoU {iou:.3}, within {share:.3}");
    assert!(
        iou >= MIN_MEDIAN_IOU && share >= MIN_MEDIAN_WITHIN,
        "median IoU above the eyes {iou:.3}, median share within dE 20 {share:.3}"
    );
}

/// The medians measured: 0.78 and 0.86 (docs/segmentation.md).
const MIN_MEDIAN_IOU: f64 = 0.75;
const MIN_MEDIAN_WITHIN: f64 = 0.83;
