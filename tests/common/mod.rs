//! Shared test fixtures: the face model in ../shared and one deformation space
//! per test binary (cached on disk under target/ so that later runs load it).
#![allow(dead_code)]

pub mod glb;
pub mod xvfb;

use std::path::PathBuf;
use std::sync::OnceLock;

use caricature3d::deformation::cache::load_or_build;
use caricature3d::deformation::{BasisSpec, DeformationSpace};
use caricature3d::face_model::FaceModel;

pub fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

pub fn face_model_path() -> PathBuf {
    shared_dir().join("ict-facekit")
}

pub fn test_cache_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/test-cache")
}

pub fn face_model() -> &'static FaceModel {
    static MODEL: OnceLock<FaceModel> = OnceLock::new();
    MODEL.get_or_init(|| FaceModel::open_at(&face_model_path()).expect("ICT-FaceKit in ../shared"))
}

pub fn space() -> &'static DeformationSpace {
    static SPACE: OnceLock<DeformationSpace> = OnceLock::new();
    SPACE.get_or_init(|| {
        let (space, _) = load_or_build(
            face_model(),
            &BasisSpec::default(),
            &test_cache_dir(),
            &mut |_, _, _| {},
        )
        .expect("deformation space");
        space
    })
}

/// The deformation space behind an `Arc` (for the editor's solver thread),
/// loaded once per test binary from the same cache as [`space`].
pub fn shared_space() -> std::sync::Arc<DeformationSpace> {
    static SPACE: OnceLock<std::sync::Arc<DeformationSpace>> = OnceLock::new();
    SPACE
        .get_or_init(|| {
            let (space, _) = load_or_build(
                face_model(),
                &BasisSpec::default(),
                &test_cache_dir(),
                &mut |_, _, _| {},
            )
            .expect("deformation space");
            std::sync::Arc::new(space)
        })
        .clone()
}

/// The ten development caricatures of ../shared/caricature-data/dev.
pub const DEV_IDS: [u32; 10] = [1, 3, 6, 10, 13, 21, 23, 30, 36, 44];

/// A development caricature in ../shared (image, landmarks), read in place.
pub fn dev_caricature(n: u32) -> (PathBuf, PathBuf) {
    let dir = shared_dir().join("caricature-data/dev");
    (dir.join(format!("{n}.jpg")), dir.join(format!("{n}.txt")))
}

/// Development caricature `n`'s landmarks and its image's size (pixels).
pub fn dev_landmarks_and_size(n: u32) -> (caricature3d::landmarks::Landmarks, [u32; 2]) {
    let (image, landmark_file) = dev_caricature(n);
    let (w, h) = image::image_dimensions(&image).unwrap();
    (
        caricature3d::landmarks::Landmarks::read(&landmark_file).unwrap(),
        [w, h],
    )
}

/// The largest distance between a vertex the viewport shows (`shown`, f32
/// positions in the world frame, cm) and the same vertex of `expected`
/// (cm), pairwise.
pub fn farthest_shown_vertex_cm(expected: &[glam::DVec3], shown: &[[f32; 3]]) -> f64 {
    expected
        .iter()
        .zip(shown)
        .map(|(p, q)| p.distance(glam::DVec3::from_array(q.map(f64::from))))
        .fold(0.0, f64::max)
}

/// A deterministic stream of uniform numbers in [0, 1) from `seed`
/// (xorshift64, the top 53 bits).
pub fn xorshift_uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}
