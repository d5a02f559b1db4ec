//! Front, three-quarter, side and back renders, textured, of fitted
//! caricature heads, one sheet per image: the top row the paper's
//! per-vertex P'-step and w-step with the head alone, the bottom row the
//! default fit with its eyes and mouth parts.
//!
//! `cargo run --release --example render_heads -- OUT_DIR [IMAGE LANDMARKS]...`
//! With no image pairs it renders the bundled example caricature. Headless
//! (lavapipe where there is no GPU).

use std::path::PathBuf;

use caricature3d::deformation::BasisSpec;
use caricature3d::deformation::cache::{default_cache_dir, load_or_build};
use caricature3d::face_model::FaceModel;
use caricature3d::fitting::{FitPrecomputation, FitSettings, PStepMethod, fit};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::PartsModel;
use caricature3d::pipeline::assemble_head;
use caricature3d::render::{
    GpuContext, MeshRenderer, OffscreenTarget, OrbitCamera, RenderMesh, ShadingMode, ViewPreset,
};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(
        args.first()
            .map(String::as_str)
            .unwrap_or("target/head-renders"),
    );
    std::fs::create_dir_all(&out)?;
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut inputs: Vec<(PathBuf, PathBuf)> = args[1.min(args.len())..]
        .chunks(2)
        .filter(|c| c.len() == 2)
        .map(|c| (PathBuf::from(&c[0]), PathBuf::from(&c[1])))
        .collect();
    if inputs.is_empty() {
        let dir = root.join("assets/example");
        inputs.push((dir.join("caricature.png"), dir.join("caricature.txt")));
    }
    let model = FaceModel::open(None)?;
    let (space, _) = load_or_build(
        &model,
        &BasisSpec::default(),
        &default_cache_dir(),
        &mut |_, _, _| {},
    )?;
    let pre = FitPrecomputation::new(&space);
    let parts = PartsModel::new(&model)?;
    let gpu = GpuContext::headless()?;
    let paper = FitSettings {
        p_step: PStepMethod::Woodbury,
        weight_ridge: 0.0,
        ..FitSettings::default()
    };
    for (image_path, landmarks_path) in inputs {
        let image = load_image(&image_path)?;
        let landmarks = Landmarks::read(&landmarks_path)?;
        let size = [image.width(), image.height()];
        let tile = 384u32;
        let mut sheet = image::RgbaImage::new(4 * tile, 2 * tile);
        for (row, (settings, with_parts)) in [(&paper, false), (&FitSettings::default(), true)]
            .into_iter()
            .enumerate()
        {
            let result = fit(&space, &pre, &landmarks, size, settings, None, &|| false)?;
            let head = assemble_head(&space, with_parts.then_some(&parts), &result, &image, 1.0)?;
            let display = head.display_mesh();
            // The model's frame: undo the fitted rotation so "front" is the
            // drawing's view.
            let r = result.camera.rotation;
            let positions: Vec<glam::DVec3> = display.positions.iter().map(|p| r * *p).collect();
            let mut renderer = MeshRenderer::new(&gpu);
            renderer.set_topology(&gpu, &display.triangles);
            let normals: Vec<glam::DVec3> = display.normals.iter().map(|n| r * *n).collect();
            let mesh = RenderMesh::with_normals(&positions, &normals, display.uv_down.clone());
            renderer.set_vertices(&gpu, &mesh)?;
            renderer.set_texture(&gpu, &display.atlas);
            let head: Vec<glam::Vec3> = result
                .positions
                .iter()
                .map(|p| (r * *p).as_vec3())
                .collect();
            let mut camera = OrbitCamera::framing_points(&head);
            camera.distance_cm *= 0.9;
            let target = OffscreenTarget::new(&gpu, [tile, tile]);
            for (column, yaw_deg) in [0.0f32, -45.0, -90.0, 180.0].into_iter().enumerate() {
                camera.set_view(ViewPreset::Front);
                camera.yaw_rad = yaw_deg.to_radians();
                renderer.render(&gpu, &target, &camera, ShadingMode::Textured);
                let picture = target.read_back(&gpu)?;
                image::imageops::replace(
                    &mut sheet,
                    &picture,
                    (column as u32 * tile) as i64,
                    (row as u32 * tile) as i64,
                );
            }
        }
        let stem = image_path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("head");
        let path = out.join(format!("{stem}_views.png"));
        sheet.save(&path)?;
        println!("{}", path.display());
    }
    Ok(())
}
