//! The viewport's render pass drawn headless (lavapipe where there is no
//! GPU): the face covers the middle, its shading varies, the side view is
//! not the front view, the modes differ, vertex data is uploaded once; and
//! every WGSL file validates with naga.

mod common;

use std::path::PathBuf;

use caricature3d::render::{
    GpuContext, MeshRenderer, OffscreenTarget, OrbitCamera, RenderMesh, ShadingMode, ViewPreset,
};

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/render-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn luminance(p: &image::Rgba<u8>) -> f64 {
    0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2])
}

/// Mean absolute difference per channel (0-255).
fn mean_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let total: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    total as f64 / a.as_raw().len() as f64
}

#[test]
fn every_wgsl_file_validates_with_naga() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
        count += 1;
    }
    assert!(count >= 2, "found {count} WGSL files");
    // The renderer embeds exactly these files.
    assert_eq!(
        caricature3d::render::mesh_renderer::MESH_SHADER,
        std::fs::read_to_string(dir.join("mesh.wgsl")).unwrap()
    );
}

#[test]
fn the_face_renders_headless_in_every_mode_and_view() {
    let space = common::space();
    let gpu = GpuContext::headless().expect("a wgpu adapter (lavapipe in CI)");
    let mut renderer = MeshRenderer::new(&gpu);
    renderer.set_topology(&gpu, &space.reference().triangles);
    let mesh = RenderMesh::from_positions(
        &space.reference().positions,
        &space.reference().triangles,
        None,
    );
    renderer.set_vertices(&gpu, &mesh).unwrap();
    let markers: Vec<[f32; 3]> = space
        .landmark_sets()
        .landmarks
        .iter()
        .map(|&v| space.reference().positions[v as usize].as_vec3().to_array())
        .collect();
    renderer.set_markers(&gpu, &markers);
    let target = OffscreenTarget::new(&gpu, [320, 320]);
    // Frame the face (the landmark vertices), not the whole head.
    let marker_points: Vec<glam::Vec3> =
        markers.iter().map(|m| glam::Vec3::from_array(*m)).collect();
    let mut camera = OrbitCamera::framing_points(&marker_points);
    camera.distance_cm *= 1.3;

    let render = |renderer: &MeshRenderer, camera: &OrbitCamera, mode| {
        renderer.render(&gpu, &target, camera, mode);
        target.read_back(&gpu).unwrap()
    };
    let front = render(&renderer, &camera, ShadingMode::Shaded);
    front.save(out_dir().join("front_shaded.png")).unwrap();

    // The face covers the middle of the view.
    let background = *front.get_pixel(2, 2);
    let (w, h) = front.dimensions();
    let mut covered = 0;
    let mut lum = Vec::new();
    for y in h * 3 / 8..h * 5 / 8 {
        for x in w * 3 / 8..w * 5 / 8 {
            let p = front.get_pixel(x, y);
            if p.0[..3]
                .iter()
                .zip(&background.0[..3])
                .any(|(a, b)| a.abs_diff(*b) > 20)
            {
                covered += 1;
            }
            lum.push(luminance(p));
        }
    }
    let total = lum.len();
    assert!(
        covered * 100 >= total * 95,
        "{covered} of {total} central pixels show the face"
    );
    // Its shading varies.
    let mean = lum.iter().sum::<f64>() / total as f64;
    let sd = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / total as f64).sqrt();
    assert!(sd > 4.0, "luminance sd {sd:.2} in the middle");
    let (lo, hi) = lum
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), l| (lo.min(*l), hi.max(*l)));
    assert!(hi - lo > 40.0, "luminance range {lo:.0}..{hi:.0}");

    // The landmark markers are drawn (their red is nowhere else).
    let red = front
        .pixels()
        .filter(|p| p[0] > 200 && p[1] < 80 && p[2] < 80)
        .count();
    assert!(red > 68 * 8, "{red} marker pixels");

    // The side view differs from the front view.
    let mut side_camera = camera;
    side_camera.set_view(ViewPreset::Side);
    let side = render(&renderer, &side_camera, ShadingMode::Shaded);
    side.save(out_dir().join("side_shaded.png")).unwrap();
    let d = mean_difference(&front, &side);
    assert!(d > 8.0, "side vs front differ by {d:.2} per channel");
    let mut three_quarter = camera;
    three_quarter.set_view(ViewPreset::ThreeQuarter);
    let tq = render(&renderer, &three_quarter, ShadingMode::Shaded);
    tq.save(out_dir().join("three_quarter_shaded.png")).unwrap();
    assert!(mean_difference(&front, &tq) > 4.0 && mean_difference(&side, &tq) > 4.0);

    // Wireframe and textured differ from shaded.
    let wire = render(&renderer, &camera, ShadingMode::Wireframe);
    wire.save(out_dir().join("front_wireframe.png")).unwrap();
    assert!(mean_difference(&front, &wire) > 8.0);
    let checker = image::RgbaImage::from_fn(64, 64, |x, y| {
        if (x / 8 + y / 8) % 2 == 0 {
            image::Rgba([20, 200, 40, 255])
        } else {
            image::Rgba([230, 230, 240, 255])
        }
    });
    renderer.set_texture(&gpu, &checker);
    let uv: Vec<[f32; 2]> = space
        .reference()
        .positions
        .iter()
        .map(|p| [((p.x + 10.0) / 20.0) as f32, ((10.0 - p.y) / 20.0) as f32])
        .collect();
    let textured_mesh = RenderMesh::from_positions(
        &space.reference().positions,
        &space.reference().triangles,
        Some(uv),
    );
    renderer.set_vertices(&gpu, &textured_mesh).unwrap();
    let textured = render(&renderer, &camera, ShadingMode::Textured);
    textured.save(out_dir().join("front_textured.png")).unwrap();
    let green = textured
        .pixels()
        .filter(|p| p[1] > 100 && p[0] < 90 && p[2] < 90)
        .count();
    assert!(green > 2000, "{green} green texels on the face");

    // Only the two set_vertices calls uploaded vertex data.
    assert_eq!(renderer.vertex_upload_count(), 2);
}
