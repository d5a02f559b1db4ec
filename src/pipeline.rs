//! The whole job on files: read an image and its landmarks, fit, write the
//! textured mesh and the report. Shared by `caricature3d fit`, `batch` and
//! the editor's export, so they write exactly the same files.

use std::path::Path;
use std::sync::Arc;

use serde::Serialize;

use crate::deformation::DeformationSpace;
use crate::export::{ExportError, ExportMesh, Texture, export_mesh};
use crate::fitting::texture::bake_texture;
use crate::fitting::{
    CameraReport, FitError, FitPrecomputation, FitResult, FitSettings, IterationReport, Rms,
    Timing, fit,
};
use crate::io::landmarks::Landmarks;

/// The JSON report of a fit (schema in the README).
#[derive(Serialize)]
pub struct FitReport<'a> {
    pub image_size: [u32; 2],
    pub settings: &'a FitSettings,
    pub camera: CameraReport,
    pub landmark_vertices: Vec<u32>,
    pub landmarks_px: &'a [[f64; 2]],
    pub projected_px: &'a [[f64; 2]],
    pub rms_px: Rms,
    pub iterations: &'a [IterationReport],
    pub weights: WeightsReport<'a>,
    pub timing_ms: Timing,
}

#[derive(Serialize)]
pub struct WeightsReport<'a> {
    pub names: &'a [String],
    pub rotation: &'a [f64],
    pub scale: &'a [f64],
}

/// The report of `result` for `landmarks_px`.
pub fn fit_report<'a>(
    space: &'a DeformationSpace,
    result: &'a FitResult,
    landmarks_px: &'a [[f64; 2]],
    settings: &'a FitSettings,
) -> FitReport<'a> {
    FitReport {
        image_size: result.image_size,
        settings,
        camera: result.camera.report(),
        landmark_vertices: result.landmark_vertices.to_vec(),
        landmarks_px,
        projected_px: &result.projected_px,
        rms_px: result.rms_px,
        iterations: &result.iterations,
        weights: WeightsReport {
            names: &space.basis_names,
            rotation: &result.weights.rotation,
            scale: &result.weights.scale,
        },
        timing_ms: result.timing_ms,
    }
}

/// Writes the fitted mesh, textured from `image`, to `path` (.obj, .glb,
/// .gltf). With `exaggeration != 1` the mesh is rebuilt from the weights
/// times `exaggeration` (Fig. 2), in the fitted camera frame.
pub fn write_result(
    path: &Path,
    space: &DeformationSpace,
    result: &FitResult,
    image: &image::RgbaImage,
    exaggeration: f64,
) -> Result<(), PipelineError> {
    let textures = bake_head_textures(space, result, image);
    let objects = head_objects(space, result, &textures, exaggeration)?;
    // The face is the one object written until the export takes parts.
    let face = &objects[0];
    export_mesh(
        &ExportMesh {
            positions: &face.positions,
            triangles: &face.triangles,
            texture: Some(Texture {
                uv: &face.uv,
                image: &face.texture,
            }),
        },
        path,
    )?;
    Ok(())
}

/// Fits `landmarks` exactly as `caricature3d fit` does: from `w = 0`, with
/// `settings` as given, to the end unless `should_stop` says so (the result
/// then has `stopped`; the CLI never stops). The editor's fit after a drag
/// is this call too, so its preview is the export.
pub fn fit_for_export(
    space: &DeformationSpace,
    pre: &FitPrecomputation,
    landmarks: &Landmarks,
    image_size: [u32; 2],
    settings: &FitSettings,
    should_stop: &dyn Fn() -> bool,
) -> Result<FitResult, FitError> {
    fit(
        space,
        pre,
        landmarks,
        image_size,
        settings,
        None,
        should_stop,
    )
}

/// The name of the face object of the exported head.
pub const FACE_OBJECT: &str = "face";

/// A texture and the per-vertex coordinates into it (u right, v up).
#[derive(Clone)]
pub struct ObjectTexture {
    pub uv: Arc<Vec<[f32; 2]>>,
    pub image: Arc<image::RgbaImage>,
}

/// The textures the export carries for one fit, by object name. They do
/// not depend on the exaggeration, so they are baked once per fit.
#[derive(Clone)]
pub struct HeadTextures {
    pub by_object: Vec<(String, ObjectTexture)>,
}

impl HeadTextures {
    pub fn get(&self, name: &str) -> Option<&ObjectTexture> {
        self.by_object
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t)
    }
}

/// One named object of the exported head with its own texture.
#[derive(Clone)]
pub struct HeadObject {
    pub name: String,
    /// cm, +y up, in the fitted camera's frame.
    pub positions: Vec<glam::DVec3>,
    pub triangles: Arc<Vec<[u32; 3]>>,
    pub uv: Arc<Vec<[f32; 2]>>,
    pub texture: Arc<image::RgbaImage>,
}

/// Bakes the textures the export writes for `result` from `image`.
pub fn bake_head_textures(
    space: &DeformationSpace,
    result: &FitResult,
    image: &image::RgbaImage,
) -> HeadTextures {
    let (uv, texture) = bake_texture(
        &space.reference.positions,
        &space.reference.triangles,
        result,
        image,
    );
    HeadTextures {
        by_object: vec![(
            FACE_OBJECT.to_string(),
            ObjectTexture {
                uv: Arc::new(uv),
                image: Arc::new(texture),
            },
        )],
    }
}

/// The face's positions as exported with exaggeration `k`: the fitted mesh,
/// or with `k != 1` the face rebuilt from `k * w` (Fig. 2).
pub fn head_positions(
    space: &DeformationSpace,
    result: &FitResult,
    k: f64,
) -> Result<Vec<glam::DVec3>, PipelineError> {
    if (k - 1.0).abs() > 1e-12 {
        exaggerated_positions(space, result, k)
    } else {
        Ok(result.positions.clone())
    }
}

/// The objects the export writes for `result` at exaggeration `k`, the face
/// first, each with its texture from `textures`.
pub fn head_objects(
    space: &DeformationSpace,
    result: &FitResult,
    textures: &HeadTextures,
    k: f64,
) -> Result<Vec<HeadObject>, PipelineError> {
    let face = textures
        .get(FACE_OBJECT)
        .ok_or_else(|| PipelineError::MissingTexture(FACE_OBJECT.to_string()))?;
    Ok(vec![HeadObject {
        name: FACE_OBJECT.to_string(),
        positions: head_positions(space, result, k)?,
        triangles: Arc::new(space.reference.triangles.clone()),
        uv: face.uv.clone(),
        texture: face.image.clone(),
    }])
}

/// The face rebuilt from `k * w`, moved (best similarity on the landmark
/// vertices) onto the fitted mesh so it stays in the camera frame.
pub fn exaggerated_positions(
    space: &DeformationSpace,
    result: &FitResult,
    k: f64,
) -> Result<Vec<glam::DVec3>, PipelineError> {
    let p = space.reconstruct(&result.weights.scaled(k))?;
    let from: Vec<glam::DVec3> = result
        .landmark_vertices
        .iter()
        .map(|&v| p[v as usize])
        .collect();
    let to: Vec<glam::DVec3> = result
        .landmark_vertices
        .iter()
        .map(|&v| result.positions[v as usize])
        .collect();
    let (s, r, t) = crate::mesh::similarity_transform(&from, &to, true);
    Ok(p.iter().map(|q| s * (r * *q) + t).collect())
}

/// Errors of the file pipeline.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Export(#[from] ExportError),
    #[error(transparent)]
    Space(#[from] crate::deformation::SpaceError),
    #[error("no texture was baked for the object {0:?}")]
    MissingTexture(String),
}
