//! The Sec. 5.2 baselines on dev caricatures: ours meets the landmarks far
//! better than every linear model; ARAP then pulls a baseline onto them.
mod common;

use caricature3d::baselines::linear_model::{LinearFitSettings, LinearModel, fit_linear};
use caricature3d::eval::arap_onto_landmarks;
use caricature3d::fitting::{CameraLandmarks, FitPrecomputation, FitSettings, fit};
use caricature3d::landmarks::Landmarks;

#[test]
fn ours_beats_the_linear_baselines_and_arap_meets_the_landmarks() {
    let space = common::space();
    let model = common::face_model();
    let pre = FitPrecomputation::new(space);
    let linear = LinearModel::load(model, 100).unwrap();
    let dev = common::shared_dir().join("caricature-data/dev");
    let settings = |lambda_reg: f64, expression_box: bool| LinearFitSettings {
        lambda_reg,
        expression_box,
        iterations: 6,
        camera_landmarks: CameraLandmarks::Inner,
    };
    for id in ["1", "13", "30"] {
        let landmarks = Landmarks::read(&dev.join(format!("{id}.txt"))).unwrap();
        let (w, h) = image::image_dimensions(dev.join(format!("{id}.jpg"))).unwrap();
        let ours = fit(
            space,
            &pre,
            &landmarks,
            [w, h],
            &FitSettings::default(),
            None,
            &|| false,
        )
        .unwrap();
        for (name, s) in [
            ("3DMM", settings(3000.0, false)),
            ("3DMM(-)", settings(0.0, false)),
            ("FWH", settings(3000.0, true)),
        ] {
            let base = fit_linear(
                &linear,
                &pre,
                &space.landmark_sets().landmarks,
                &landmarks,
                [w, h],
                &s,
            )
            .unwrap();
            eprintln!(
                "{id} {name}: RMS {:.3} px (ours {:.4})",
                base.rms_px.all, ours.rms_px.all
            );
            assert!(base.positions.iter().all(|p| p.is_finite()));
            assert!(
                ours.rms_px.all < base.rms_px.all,
                "{id}: {name} {} <= ours {}",
                base.rms_px.all,
                ours.rms_px.all
            );
            if name == "3DMM" {
                // ARAP onto the landmarks (Fig. 7), as the evaluation runs it.
                let (_, rms) = arap_onto_landmarks(
                    &base.positions,
                    &space.reference().triangles,
                    &base.landmark_vertices,
                    &base.camera,
                    &landmarks,
                )
                .unwrap();
                eprintln!("{id} {name}+ARAP: RMS {rms:.3} px");
                assert!(
                    rms < 0.1 * base.rms_px.all,
                    "ARAP left RMS {} of {}",
                    rms,
                    base.rms_px.all
                );
            }
        }
    }
}
