//! The whole job on files: read an image and its landmarks, fit, write the
//! textured mesh and the report. Shared by `caricature3d fit`, `batch` and
//! the editor's export, so they write exactly the same files.

use std::path::Path;

use serde::Serialize;

use crate::deformation::DeformationSpace;
use crate::export::{ExportError, ExportMesh, Texture, export_mesh};
use crate::fitting::texture::bake_texture;
use crate::fitting::{CameraReport, FitResult, FitSettings, IterationReport, Rms, Timing};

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
    let (uv, texture) = bake_texture(
        &space.reference.positions,
        &space.reference.triangles,
        result,
        image,
    );
    let positions = if (exaggeration - 1.0).abs() > 1e-12 {
        exaggerated_positions(space, result, exaggeration)?
    } else {
        result.positions.clone()
    };
    export_mesh(
        &ExportMesh {
            positions: &positions,
            triangles: &space.reference.triangles,
            texture: Some(Texture {
                uv: &uv,
                image: &texture,
            }),
        },
        path,
    )?;
    Ok(())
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
}
