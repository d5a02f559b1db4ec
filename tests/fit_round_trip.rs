//! Fitting synthetic faces seen by known cameras, and the ten dev caricatures.
mod common;

use caricature3d::deformation::Weights;
use caricature3d::fitting::camera::{Camera, rotation_from_euler};
use caricature3d::fitting::{FitPrecomputation, FitSettings, fit};
use caricature3d::landmarks::Landmarks;
use caricature3d::mesh::{align_similarity, count_inverted_triangles, rms_distance};
use glam::{DMat3, DVec2, DVec3};

fn precomputation() -> &'static FitPrecomputation {
    static PRE: std::sync::OnceLock<FitPrecomputation> = std::sync::OnceLock::new();
    PRE.get_or_init(|| FitPrecomputation::new(common::space()))
}

/// A face from known weights, seen by a camera with the given yaw and roll
/// (degrees), framed in a 512-pixel image; its landmarks are the projections
/// of the inner landmark vertices and, for the jaw, of the silhouette points.
fn synthetic(
    weights: &Weights,
    pitch: f64,
    yaw: f64,
    roll: f64,
) -> (Vec<DVec3>, Camera, Landmarks) {
    let space = common::space();
    let mesh = space.reconstruct(weights).unwrap();
    let rotation = rotation_from_euler(pitch.to_radians(), yaw.to_radians(), roll.to_radians());
    let scale = 0.6 * 512.0 / space.face_width();
    let mut camera = Camera {
        scale,
        rotation,
        translation_up: DVec2::ZERO,
        image_height: 512.0,
    };
    // Centre the landmarks in the image.
    let lm = &space.landmark_sets().landmarks;
    let centre = lm
        .iter()
        .map(|&v| camera.project_up(mesh[v as usize]))
        .sum::<DVec2>()
        / 68.0;
    camera.translation_up = DVec2::new(256.0, -256.0) - centre;
    let mut vertices = *lm;
    let jaw = precomputation().silhouette.update(&mesh, &camera);
    vertices[..17].copy_from_slice(&jaw);
    let points = vertices
        .iter()
        .map(|&v| camera.project(mesh[v as usize]))
        .collect();
    (mesh, camera, Landmarks { points })
}

fn angle_between(a: DMat3, b: DMat3) -> f64 {
    let r = a.transpose() * b;
    (((r.x_axis.x + r.y_axis.y + r.z_axis.z) - 1.0) * 0.5)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

#[test]
fn synthetic_faces_are_recovered_from_their_landmarks() {
    let space = common::space();
    let m = space.basis_len();
    let mut w = Weights::zeros(m);
    for (name, k) in [
        ("identity001", 0.4),
        ("identity004", -0.3),
        ("jawOpen", 0.3),
        ("mouthSmile_L", 0.4),
    ] {
        let l = space.basis_index(name).unwrap();
        w.rotation[l] = k;
        w.scale[l] = k;
    }
    for (pitch, yaw, roll) in [
        (0.0, 0.0, 0.0),
        (5.0, 40.0, 0.0),
        (-5.0, -40.0, 10.0),
        (0.0, 20.0, 20.0),
        (0.0, -25.0, -20.0),
    ] {
        let (truth, camera, landmarks) = synthetic(&w, pitch, yaw, roll);
        let result = fit(
            space,
            precomputation(),
            &landmarks,
            [512, 512],
            &FitSettings::default(),
            None,
            &|| false,
        )
        .unwrap();
        let aligned = align_similarity(&result.positions, &truth, true);
        let vertex_rms = rms_distance(&aligned, &truth) / space.face_width();
        let angle = angle_between(result.camera.rotation, camera.rotation);
        eprintln!(
            "pitch {pitch} yaw {yaw} roll {roll}: landmark RMS {:.4} px (inner {:.4}), vertex RMS {:.2}%, rotation off {angle:.2} deg, {:.0} ms",
            result.rms_px.all,
            result.rms_px.inner,
            100.0 * vertex_rms,
            result.timing_ms.total_ms
        );
        assert!(
            result.rms_px.all < 0.05,
            "landmark RMS {} px at yaw {yaw} roll {roll}",
            result.rms_px.all
        );
        assert!(
            vertex_rms < 0.02,
            "vertex RMS {:.2}% at yaw {yaw} roll {roll}",
            100.0 * vertex_rms
        );
        assert!(
            angle < 3.0,
            "rotation off by {angle} degrees at yaw {yaw} roll {roll}"
        );
    }
}

fn dev_set() -> Vec<(String, Landmarks, [u32; 2])> {
    let dir = common::shared_dir().join("caricature-data/dev");
    let mut out = Vec::new();
    for id in ["1", "3", "6", "10", "13", "21", "23", "30", "36", "44"] {
        let landmarks = Landmarks::read(&dir.join(format!("{id}.txt"))).unwrap();
        let (w, h) = image::image_dimensions(dir.join(format!("{id}.jpg"))).unwrap();
        out.push((id.to_string(), landmarks, [w, h]));
    }
    out
}

/// Where inverted triangles are allowed on a caricature fit: the lips with
/// the mouth corners (within 0.3 mouth widths of a lip landmark) and the
/// eyelids, where drawn mouths and eyes open, close and exaggerate past the
/// folds that ICT's own expression meshes already invert (mouthClose 416
/// triangles, eyeBlink 11), and within 0.05 face widths of a landmark vertex,
/// where the nearly hard landmark constraint of Eq. 15 pins a single vertex.
/// Anywhere else an inverted triangle fails the test.
fn unexplained_inversions(result: &caricature3d::fitting::FitResult) -> Vec<usize> {
    let space = common::space();
    let r = &space.reference().positions;
    let lm = space.landmark_sets().landmarks;
    let centre =
        |a: usize, b: usize| (a..b).map(|k| r[lm[k] as usize]).sum::<DVec3>() / (b - a) as f64;
    let (mouth, right_eye, left_eye) = (centre(48, 68), centre(36, 42), centre(42, 48));
    let mouth_width = r[lm[48] as usize].distance(r[lm[54] as usize]);
    let eye_width = r[lm[36] as usize].distance(r[lm[39] as usize]);
    let pins: Vec<DVec3> = result
        .landmark_vertices
        .iter()
        .map(|&v| r[v as usize])
        .collect();
    let lip_points: Vec<DVec3> = (48..68).map(|k| r[lm[k] as usize]).collect();
    space
        .reference()
        .triangles
        .iter()
        .enumerate()
        .filter(|(_, t)| {
            let n0 = caricature3d::mesh::triangle_normal(r, t);
            n0.dot(caricature3d::mesh::triangle_normal(&result.positions, t)) <= 0.0
        })
        .filter(|(_, t)| {
            let c = (r[t[0] as usize] + r[t[1] as usize] + r[t[2] as usize]) / 3.0;
            c.distance(mouth) > 0.75 * mouth_width
                && lip_points.iter().all(|p| p.distance(c) > 0.3 * mouth_width)
                && c.distance(right_eye) > 0.9 * eye_width
                && c.distance(left_eye) > 0.9 * eye_width
                && pins
                    .iter()
                    .all(|p| p.distance(c) > 0.05 * space.face_width())
        })
        .map(|(i, _)| i)
        .collect()
}

#[test]
fn the_dev_caricatures_fit_their_landmarks_with_sound_meshes() {
    let space = common::space();
    for (id, landmarks, size) in dev_set() {
        let result = fit(
            space,
            precomputation(),
            &landmarks,
            size,
            &FitSettings::default(),
            None,
            &|| false,
        )
        .unwrap();
        let inverted = count_inverted_triangles(
            &space.reference().positions,
            &result.positions,
            &space.reference().triangles,
        );
        let unexplained = unexplained_inversions(&result);
        eprintln!(
            "{id}: RMS all {:.4} inner {:.4} jaw {:.4} px, inverted {inverted} (unexplained {}), {:.0} ms, E_def {:?}",
            result.rms_px.all,
            result.rms_px.inner,
            result.rms_px.jaw,
            unexplained.len(),
            result.timing_ms.total_ms,
            result
                .iterations
                .iter()
                .map(|r| r.e_def)
                .collect::<Vec<_>>()
        );
        assert!(
            result.positions.iter().all(|p| p.is_finite()),
            "{id}: NaN in the mesh"
        );
        assert!(
            result.rms_px.inner <= 0.05,
            "{id}: inner RMS {}",
            result.rms_px.inner
        );
        assert!(result.rms_px.all <= 0.5, "{id}: RMS {}", result.rms_px.all);
        assert!(
            unexplained.is_empty(),
            "{id}: inverted triangles away from lips, eyelids and landmark pins: {unexplained:?}"
        );
    }
}
