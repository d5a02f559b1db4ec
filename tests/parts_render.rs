//! Front and three-quarter renders of a dev caricature's textured head with
//! its parts (headless; lavapipe where there is no GPU), saved under
//! target/parts-renders/ for looking at. The drawing's renders stay there:
//! the dev data is not copied into the repository.
mod common;

use std::path::PathBuf;

use caricature3d::fitting::{FitPrecomputation, FitSettings, fit};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::assemble_head;
use caricature3d::render::{
    GpuContext, MeshRenderer, OffscreenTarget, OrbitCamera, RenderMesh, ShadingMode, ViewPreset,
};

#[test]
fn a_dev_caricature_renders_with_its_eyes_and_mouth() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/parts-renders");
    std::fs::create_dir_all(&dir).unwrap();
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let parts = PartsModel::new(common::face_model()).unwrap();
    let gpu = GpuContext::headless().expect("a wgpu adapter (lavapipe in CI)");
    let numbers: Vec<u32> = std::env::var("PARTS_RENDER_DEV")
        .ok()
        .map(|s| s.split(',').filter_map(|t| t.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1]);
    for n in numbers {
        let (img, lmk) = common::dev_caricature(n);
        let image = load_image(&img).unwrap();
        let landmarks = Landmarks::read(&lmk).unwrap();
        let size = [image.width(), image.height()];
        let settings = FitSettings::default();
        let result = fit(space, &pre, &landmarks, size, &settings, None, &|| false).unwrap();
        let head = assemble_head(space, Some(&parts), &result, &image, 1.0).unwrap();
        let display = head.display_mesh();
        // Render in the model's frame: undo the fitted camera's rotation so
        // that "front" is the drawing's view.
        let r = result.camera.rotation;
        let positions: Vec<glam::DVec3> = display.positions.iter().map(|p| r * *p).collect();
        let mut renderer = MeshRenderer::new(&gpu);
        renderer.set_topology(&gpu, &display.triangles);
        let normals: Vec<glam::DVec3> = display.normals.iter().map(|n| r * *n).collect();
        let mesh = RenderMesh::with_normals(&positions, &normals, display.uv_down.clone());
        renderer.set_vertices(&gpu, &mesh).unwrap();
        renderer.set_texture(&gpu, &display.atlas);
        let face: Vec<glam::Vec3> = result
            .landmark_vertices
            .iter()
            .map(|&v| (r * result.positions[v as usize]).as_vec3())
            .collect();
        let mut camera = OrbitCamera::framing_points(&face);
        camera.distance_cm *= 1.25;
        let target = OffscreenTarget::new(&gpu, [512, 512]);
        let mut views = Vec::new();
        for (name, view) in [
            ("front", ViewPreset::Front),
            ("three_quarter", ViewPreset::ThreeQuarter),
        ] {
            camera.set_view(view);
            renderer.render(&gpu, &target, &camera, ShadingMode::Textured);
            let picture = target.read_back(&gpu).unwrap();
            picture
                .save(dir.join(format!("dev{n}_{name}.png")))
                .unwrap();
            views.push(picture);
        }
        // The renders show something, and the two views differ.
        let background = *views[0].get_pixel(2, 2);
        let covered = views[0]
            .pixels()
            .filter(|p| {
                p.0[..3]
                    .iter()
                    .zip(&background.0[..3])
                    .any(|(a, b)| a.abs_diff(*b) > 20)
            })
            .count();
        assert!(covered > 512 * 512 / 5, "{covered} pixels show the head");
        assert_ne!(views[0], views[1]);
    }
}
