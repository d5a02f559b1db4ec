//! The whole job on files: read an image and its landmarks, fit, write the
//! textured mesh and the report. Shared by `caricature3d fit`, `batch` and
//! the editor's export, so they write exactly the same files.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::deformation::DeformationSpace;
use crate::export::{
    AnimationChannel, ChannelValues, ExportAnimation, ExportError, ExportMesh, ExportObject,
    MorphTarget, Texture, export_mesh, export_objects, export_objects_animated,
};
use crate::expressions::animation::Keyframes;
use crate::expressions::{
    ExpressionBasis, ExpressionError, ExpressionNames, ExpressionTargets, Recording, Transfer,
    expression_targets, eye_look_rotation,
};
use crate::fitting::texture::bake_texture;
use crate::fitting::{
    CameraReport, FitError, FitPrecomputation, FitResult, FitSettings, IterationReport, Rms,
    Timing, fit,
};
use crate::landmarks::Landmarks;
use crate::parts::{
    EYE_LANDMARKS, PartKind, PartsError, PartsModel, bake_eye_texture, eye_texture, place_parts,
    sclera_colour,
};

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
            names: space.basis_names(),
            rotation: &result.weights.rotation,
            scale: &result.weights.scale,
        },
        timing_ms: result.timing_ms,
    }
}

/// A material: a texture, or a plain base colour where there is none.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectMaterial {
    pub name: String,
    /// sRGB; the colour of an untextured object.
    pub base_colour_srgb: [u8; 3],
    /// RGBA8, indexed by the object's `uv`.
    pub texture: Option<image::RgbaImage>,
}

/// One object of the written head: positions (shape n, cm, the fitted
/// camera's world frame, +y up), triangles, texture coordinates (u right,
/// v up, [0, 1]; present when the material has a texture) and material.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedObject {
    pub name: String,
    pub positions: Vec<glam::DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub uv: Option<Vec<[f32; 2]>>,
    pub material: ObjectMaterial,
}

/// Time spent assembling (milliseconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct AssemblyTiming {
    pub head_texture_ms: f64,
    pub place_parts_ms: f64,
    pub bake_eyes_ms: f64,
}

/// Everything written for a fit: the head first (ICT vertices 0..11247,
/// named `head`), then the parts in [`PartKind::ALL`] order, each keeping
/// ICT's vertex order within its range. The editor can render exactly these.
#[derive(Clone, Debug, PartialEq)]
pub struct AssembledHead {
    pub objects: Vec<NamedObject>,
    pub timing_ms: AssemblyTiming,
}

impl AssembledHead {
    pub fn object(&self, name: &str) -> Option<&NamedObject> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// All objects as one mesh with one texture atlas, for renderers that
    /// take a single texture (the headless renders; the editor's viewport).
    /// Atlas: the first textured object 1024 x 1024 at the left, the other
    /// textured objects 512 x 512 in columns beside it, and a 64 x 64
    /// swatch of each untextured object's colour in the last column.
    pub fn display_mesh(&self) -> DisplayMesh {
        const HEAD: u32 = 1024;
        const TILE: u32 = 512;
        const SWATCH: u32 = 64;
        let textured = self
            .objects
            .iter()
            .filter(|o| o.material.texture.is_some() && o.uv.is_some())
            .count() as u32;
        let plain = self.objects.len() as u32 - textured;
        let columns = textured.saturating_sub(1).div_ceil(2);
        let width = HEAD + columns * TILE + SWATCH;
        let height = HEAD.max(plain * SWATCH);
        let mut atlas = image::RgbaImage::from_pixel(width, height, image::Rgba([0, 0, 0, 255]));
        let (mut positions, mut triangles, mut uv_down) = (Vec::new(), Vec::new(), Vec::new());
        let (mut t_index, mut p_index) = (0u32, 0u32);
        for o in &self.objects {
            let base = positions.len() as u32;
            positions.extend_from_slice(&o.positions);
            triangles.extend(o.triangles.iter().map(|t| t.map(|i| i + base)));
            let rect = match (&o.material.texture, &o.uv) {
                (Some(tex), Some(uv)) => {
                    let (x0, y0, side) = if t_index == 0 {
                        (0, 0, HEAD)
                    } else {
                        let k = t_index - 1;
                        (HEAD + (k / 2) * TILE, (k % 2) * TILE, TILE)
                    };
                    t_index += 1;
                    let tile = if tex.dimensions() == (side, side) {
                        tex.clone()
                    } else {
                        image::imageops::resize(
                            tex,
                            side,
                            side,
                            image::imageops::FilterType::Triangle,
                        )
                    };
                    image::imageops::replace(&mut atlas, &tile, x0 as i64, y0 as i64);
                    uv_down.extend(uv.iter().map(|[u, v]| {
                        [
                            (x0 as f32 + u * side as f32) / width as f32,
                            (y0 as f32 + (1.0 - v) * side as f32) / height as f32,
                        ]
                    }));
                    continue;
                }
                _ => {
                    let y0 = p_index * SWATCH;
                    p_index += 1;
                    (width - SWATCH, y0)
                }
            };
            let [r, g, b] = o.material.base_colour_srgb;
            for y in rect.1..(rect.1 + SWATCH).min(height) {
                for x in rect.0..width {
                    atlas.put_pixel(x, y, image::Rgba([r, g, b, 255]));
                }
            }
            let centre = [
                (rect.0 as f32 + 0.5 * SWATCH as f32) / width as f32,
                (rect.1 as f32 + 0.5 * SWATCH as f32) / height as f32,
            ];
            uv_down.extend(std::iter::repeat_n(centre, o.positions.len()));
        }
        DisplayMesh {
            positions,
            triangles,
            uv_down,
            atlas,
        }
    }
}

/// The objects of an [`AssembledHead`] merged for display.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayMesh {
    /// Positions (cm), objects concatenated in order.
    pub positions: Vec<glam::DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates into `atlas`, u right and v DOWN (the renderer's
    /// convention), in [0, 1].
    pub uv_down: Vec<[f32; 2]>,
    pub atlas: image::RgbaImage,
}

/// Base colours (sRGB) of the untextured parts.
pub fn part_colour(kind: PartKind) -> [u8; 3] {
    match kind {
        PartKind::Teeth => [236, 230, 212],
        PartKind::GumsTongue => [196, 98, 106],
        PartKind::MouthSocket => [112, 38, 44],
        PartKind::EyeSocketLeft | PartKind::EyeSocketRight => [206, 138, 132],
        PartKind::EyeLeft | PartKind::EyeRight => eye_texture::OFF_WHITE,
    }
}

/// Assembles the head of `result`, textured from `image`, and (with
/// `parts`) the parts placed on it. With `exaggeration != 1` the head is
/// rebuilt from the weights times `exaggeration` (Fig. 2), in the fitted
/// camera frame, and the parts are placed on that head; textures are baked
/// on the fitted head and carried by the texture coordinates.
pub fn assemble_head(
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    image: &image::RgbaImage,
    exaggeration: f64,
) -> Result<AssembledHead, PipelineError> {
    let mut timing = AssemblyTiming::default();
    let t0 = Instant::now();
    let (uv, texture) = bake_texture(
        &space.reference().positions,
        &space.reference().triangles,
        result,
        image,
    );
    timing.head_texture_ms = t0.elapsed().as_secs_f64() * 1e3;
    let positions = head_positions(space, result, exaggeration)?;
    let mut objects = vec![NamedObject {
        name: FACE_OBJECT.into(),
        positions,
        triangles: space.reference().triangles.clone(),
        uv: Some(uv),
        material: ObjectMaterial {
            name: FACE_OBJECT.into(),
            base_colour_srgb: [255, 255, 255],
            texture: Some(texture),
        },
    }];
    let Some(parts) = parts else {
        return Ok(AssembledHead {
            objects,
            timing_ms: timing,
        });
    };
    let t1 = Instant::now();
    let on_fitted = place_parts(parts, &result.positions)?;
    let placed = if (exaggeration - 1.0).abs() > 1e-12 {
        place_parts(parts, &objects[0].positions)?
    } else {
        on_fitted.clone()
    };
    timing.place_parts_ms = t1.elapsed().as_secs_f64() * 1e3;
    let t2 = Instant::now();
    let eyes_px: Vec<Vec<glam::DVec2>> = EYE_LANDMARKS
        .iter()
        .map(|r| {
            r.clone()
                .map(|k| glam::DVec2::from(result.projected_px[k]))
                .collect()
        })
        .collect();
    let sclera = sclera_colour(image, &eyes_px);
    for ((reference, fitted), placed) in parts.parts.iter().zip(&on_fitted).zip(placed) {
        let kind = reference.kind;
        let (uv, texture) = match kind.eye_side() {
            Some(side) if kind.is_eyeball() => {
                let tex = bake_eye_texture(
                    &fitted.positions,
                    &reference.geometry.triangles,
                    &reference.uv,
                    &result.camera,
                    image,
                    &eyes_px[side],
                    sclera,
                );
                (Some(reference.uv.clone()), Some(tex))
            }
            _ => (None, None),
        };
        objects.push(NamedObject {
            name: kind.name().into(),
            positions: placed.positions,
            triangles: reference.geometry.triangles.clone(),
            uv,
            material: ObjectMaterial {
                name: kind.name().into(),
                base_colour_srgb: if kind.is_eyeball() {
                    sclera
                } else {
                    part_colour(kind)
                },
                texture,
            },
        });
    }
    timing.bake_eyes_ms = t2.elapsed().as_secs_f64() * 1e3;
    Ok(AssembledHead {
        objects,
        timing_ms: timing,
    })
}

/// Writes `assembled` to `path` (.obj, .glb, .gltf), every object named,
/// with its own material (see [`export_objects`]); a single object is
/// written as today's single mesh (no OBJ groups; glTF node named after the
/// file). With `targets` (glTF only) the head object gets every morph
/// target, each part object those that move it.
pub fn write_assembled_with_targets(
    assembled: &AssembledHead,
    targets: Option<&ExpressionTargets>,
    path: &Path,
) -> Result<(), PipelineError> {
    write_assembled_animated(assembled, targets, None, path)
}

/// [`write_assembled_with_targets`] with, from `recording`, one glTF
/// animation ([`recording_animation`]); an error for OBJ or without targets.
pub fn write_assembled_animated(
    assembled: &AssembledHead,
    targets: Option<&ExpressionTargets>,
    recording: Option<&Recording>,
    path: &Path,
) -> Result<(), PipelineError> {
    let morphs_of = |o: &NamedObject| -> Vec<MorphTarget> {
        let Some(t) = targets else {
            return Vec::new();
        };
        if o.name == FACE_OBJECT {
            return t
                .names
                .iter()
                .zip(&t.head)
                .map(|(name, deltas)| MorphTarget { name, deltas })
                .collect();
        }
        t.parts
            .iter()
            .find(|p| p.kind.name() == o.name)
            .map(|p| {
                p.targets
                    .iter()
                    .zip(&p.deltas)
                    .map(|(&k, deltas)| MorphTarget {
                        name: &t.names[k],
                        deltas,
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "mesh".into());
    let single = assembled.objects.len() == 1;
    let export: Vec<ExportObject> = assembled
        .objects
        .iter()
        .map(|o| ExportObject {
            name: &o.name,
            material_name: &o.material.name,
            mesh: ExportMesh {
                positions: &o.positions,
                triangles: &o.triangles,
                texture: match (&o.uv, &o.material.texture) {
                    (Some(uv), Some(image)) => Some(Texture { uv, image }),
                    _ => None,
                },
            },
            base_colour_srgb: o.material.base_colour_srgb,
            morph_targets: morphs_of(o),
        })
        .collect();
    let animation = match recording {
        Some(r) => {
            if crate::export::Format::from_path(path)? == crate::export::Format::Obj {
                return Err(ExportError::AnimationNeedsGltf(path.to_path_buf()).into());
            }
            let targets = targets.ok_or(PipelineError::AnimationWithoutTargets)?;
            Some(recording_animation(assembled, targets, r))
        }
        None => None,
    };
    if single && targets.is_none() {
        export_mesh(&export[0].mesh, path)?;
    } else if single {
        // As `export_mesh` writes one object (named after the file), with targets.
        let mut export = export;
        export[0].name = &stem;
        export[0].material_name = "caricature";
        export[0].base_colour_srgb = [255, 255, 255];
        export_objects_animated(&export, animation.as_ref(), path)?;
    } else {
        export_objects_animated(&export, animation.as_ref(), path)?;
    }
    Ok(())
}

/// The glTF animation of `recording` on `assembled` with `targets`:
///
/// - node layout: the head's node at the centre of the head's bounding box
///   (the point it turns about), every part's node its child, each eyeball's
///   node at the eyeball's centre (so it turns in place), the other parts'
///   at the head's;
/// - one keyframe per recording row ([`Keyframes`]), LINEAR;
/// - a morph-weights channel on the head and on every part with targets
///   (the recording's weights in each object's target order; ARKit or ICT
///   names, [`Recording::column_of`]);
/// - the head node's rotation from the head angles, each eyeball's (relative
///   to the head) from its eye's angles, as
///   [`ypr_rotation`](crate::expressions::animation::ypr_rotation) says.
///   Where the eyes' angles are present they turn the eyeballs, and the
///   eyeballs' own `eyeLook*` targets are keyed 0 so they do not turn twice
///   (the lids still follow the `eyeLook*` weights).
pub fn recording_animation(
    assembled: &AssembledHead,
    targets: &ExpressionTargets,
    recording: &Recording,
) -> ExportAnimation<'static> {
    let objects = &assembled.objects;
    let (lo, hi) = objects[0].positions.iter().fold(
        (
            glam::DVec3::splat(f64::INFINITY),
            glam::DVec3::splat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let pivot = 0.5 * (lo + hi);
    let eyeball_of = |o: &NamedObject| {
        PartKind::ALL
            .iter()
            .copied()
            .find(|k| k.is_eyeball() && k.name() == o.name)
    };
    let origins_cm = objects
        .iter()
        .enumerate()
        .map(|(k, o)| match eyeball_of(o) {
            Some(_) if k > 0 => crate::parts::eyeball_centre(&o.positions),
            _ => pivot,
        })
        .collect();
    let parents = (0..objects.len()).map(|k| (k > 0).then_some(0)).collect();
    let frames = Keyframes::of(recording);
    let mut channels = Vec::new();
    let head_names: Vec<&str> = targets.names.iter().map(String::as_str).collect();
    channels.push(AnimationChannel {
        object: 0,
        values: ChannelValues::Weights(frames.weights(recording, &head_names, &[])),
    });
    if let Some(ypr) = &recording.head_ypr_rad {
        channels.push(AnimationChannel {
            object: 0,
            values: ChannelValues::Rotation(frames.rotations(ypr)),
        });
    }
    for (k, o) in objects.iter().enumerate().skip(1) {
        let eyeball = eyeball_of(o);
        let eye_angles = match eyeball {
            Some(PartKind::EyeLeft) => recording.eye_left_ypr_rad.as_ref(),
            Some(PartKind::EyeRight) => recording.eye_right_ypr_rad.as_ref(),
            _ => None,
        };
        if let Some(part) = targets.parts.iter().find(|p| p.kind.name() == o.name) {
            let names: Vec<&str> = part
                .targets
                .iter()
                .map(|&t| targets.names[t].as_str())
                .collect();
            // ARKit's eyeLook names and ICT's both end in the side: the
            // eyeball's own eyeLook targets are those eye_look_rotation
            // knows under either naming.
            let zero: Vec<&str> = if eye_angles.is_some() {
                names.iter().copied().filter(|n| is_eye_look(n)).collect()
            } else {
                Vec::new()
            };
            channels.push(AnimationChannel {
                object: k,
                values: ChannelValues::Weights(frames.weights(recording, &names, &zero)),
            });
        }
        if let Some(ypr) = eye_angles {
            channels.push(AnimationChannel {
                object: k,
                values: ChannelValues::Rotation(frames.rotations(ypr)),
            });
        }
    }
    ExportAnimation {
        name: "recording",
        origins_cm,
        parents,
        times_s: frames.times_s,
        channels,
    }
}

/// Whether target `name` is an eyeLook target (ARKit's `eyeLookUpLeft` or
/// ICT's `eyeLookUp_L`).
fn is_eye_look(name: &str) -> bool {
    eye_look_rotation(name).is_some()
        || name
            .strip_suffix("Left")
            .map(|b| format!("{b}_L"))
            .or_else(|| name.strip_suffix("Right").map(|b| format!("{b}_R")))
            .is_some_and(|ict| eye_look_rotation(&ict).is_some())
}

/// Writes the fitted head, textured from `image`, and (unless `parts` is
/// `None`, `--head-only`) its eyes and mouth parts to `path` (.obj, .glb,
/// .gltf), without morph targets: [`write_result_with_expressions`] with none.
pub fn write_result(
    path: &Path,
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    image: &image::RgbaImage,
    exaggeration: f64,
) -> Result<(), PipelineError> {
    write_result_with_expressions(path, space, parts, result, image, exaggeration, None)
}

/// How `fit` writes the expressions (issue 10).
#[derive(Clone, Copy, Debug)]
pub struct ExpressionOptions<'a> {
    pub basis: &'a ExpressionBasis,
    pub transfer: Transfer,
    pub names: ExpressionNames,
    /// A recording to write as the glTF animation ([`recording_animation`];
    /// .glb/.gltf only: OBJ output is an error).
    pub animation: Option<&'a Recording>,
}

/// [`write_result`], and into .glb/.gltf (with `expressions`) one morph
/// target per expression on the head and on each part it moves
/// ([`expression_targets`]), and the expressions' animation when given.
/// OBJ files get no targets (and an animation is an error, before anything
/// is computed or written).
pub fn write_result_with_expressions(
    path: &Path,
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    image: &image::RgbaImage,
    exaggeration: f64,
    expressions: Option<ExpressionOptions>,
) -> Result<(), PipelineError> {
    let wants_targets = !matches!(
        crate::export::Format::from_path(path)?,
        crate::export::Format::Obj
    );
    let recording = expressions.and_then(|e| e.animation);
    if recording.is_some() && !wants_targets {
        return Err(ExportError::AnimationNeedsGltf(path.to_path_buf()).into());
    }
    let assembled = assemble_head(space, parts, result, image, exaggeration)?;
    let targets = match expressions {
        Some(e) if wants_targets => Some(expression_targets(
            space,
            parts,
            result,
            &assembled.objects[0].positions,
            exaggeration,
            e.basis,
            e.transfer,
            e.names,
        )?),
        _ => None,
    };
    write_assembled_animated(&assembled, targets.as_ref(), recording, path)
}

/// An untextured object of [`write_expression_objs`].
struct PlainObject<'t> {
    name: String,
    /// cm, +y up.
    positions: Vec<glam::DVec3>,
    triangles: &'t [[u32; 3]],
    colour: [u8; 3],
}

/// Writes one OBJ per expression target into `dir` (created), named
/// `<target>.obj` (+ its `.mtl`): the head (and with `parts` the parts) with
/// that target at weight 1, untextured (plain colours), in the fitted
/// camera's frame (cm, +y up). Returns the files' target names.
pub fn write_expression_objs(
    dir: &Path,
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    exaggeration: f64,
    expressions: ExpressionOptions,
) -> Result<Vec<String>, PipelineError> {
    std::fs::create_dir_all(dir).map_err(|e| ExportError::Write {
        path: dir.to_path_buf(),
        source: e,
    })?;
    let head = head_positions(space, result, exaggeration)?;
    let placed = match parts {
        Some(p) => place_parts(p, &head)?,
        None => Vec::new(),
    };
    let targets = expression_targets(
        space,
        parts,
        result,
        &head,
        exaggeration,
        expressions.basis,
        expressions.transfer,
        expressions.names,
    )?;
    let moved = |base: &[glam::DVec3], d: Option<&Vec<glam::DVec3>>| -> Vec<glam::DVec3> {
        match d {
            Some(d) => base.iter().zip(d).map(|(p, q)| *p + *q).collect(),
            None => base.to_vec(),
        }
    };
    for (k, name) in targets.names.iter().enumerate() {
        let mut objects = vec![PlainObject {
            name: FACE_OBJECT.to_string(),
            positions: moved(&head, Some(&targets.head[k])),
            triangles: &space.reference().triangles,
            colour: [230, 200, 180],
        }];
        if let Some(model) = parts {
            for (reference, on_head) in model.parts.iter().zip(&placed) {
                let kind = reference.kind;
                let delta = targets
                    .part(kind)
                    .and_then(|t| t.targets.iter().position(|&j| j == k).map(|i| &t.deltas[i]));
                objects.push(PlainObject {
                    name: kind.name().to_string(),
                    positions: moved(&on_head.positions, delta),
                    triangles: &reference.geometry.triangles,
                    colour: part_colour(kind),
                });
            }
        }
        let export: Vec<ExportObject> = objects
            .iter()
            .map(|o| ExportObject {
                name: &o.name,
                material_name: &o.name,
                mesh: ExportMesh {
                    positions: &o.positions,
                    triangles: o.triangles,
                    texture: None,
                },
                base_colour_srgb: o.colour,
                morph_targets: Vec::new(),
            })
            .collect();
        export_objects(&export, &dir.join(format!("{name}.obj")))?;
    }
    Ok(targets.names)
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
    #[error(transparent)]
    Parts(#[from] PartsError),
    #[error(transparent)]
    Expressions(#[from] ExpressionError),
    #[error("no texture was baked for the object {0:?}")]
    MissingTexture(String),
    #[error("an animation needs the expression morph targets (drop --no-expressions)")]
    AnimationWithoutTargets,
}

/// Fits `landmarks` exactly as `caricature3d fit` does: from `w = 0`, with
/// `settings` as given, to the end unless `should_stop` says so (the
/// result's `termination` then says where; the CLI never stops). The
/// editor's fit after a drag is this call too, so its preview is the export.
pub fn fit_for_export(
    space: &DeformationSpace,
    pre: &FitPrecomputation,
    landmarks: &Landmarks,
    image_size: [u32; 2],
    settings: &FitSettings,
    should_stop: &dyn crate::fitting::StopCheck,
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

/// The name of the head object (the face, head and neck, ICT 0-11247).
pub const FACE_OBJECT: &str = "head";

/// A texture and the per-vertex coordinates into it (u right, v up).
#[derive(Clone)]
pub struct ObjectTexture {
    pub uv: Arc<Vec<[f32; 2]>>,
    pub image: Arc<image::RgbaImage>,
}

/// The textures the export carries for one fit, by object name (a plain
/// material as a 1x1 texture). They do not depend on the exaggeration, so
/// they are baked once per fit.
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

/// Bakes the textures the export writes for `result` from `image`: those of
/// [`assemble_head`] (the head's, the eyeballs'; plain materials as 1x1
/// textures of their colour).
pub fn bake_head_textures(
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    image: &image::RgbaImage,
) -> Result<HeadTextures, PipelineError> {
    let assembled = assemble_head(space, parts, result, image, 1.0)?;
    let by_object = assembled
        .objects
        .into_iter()
        .map(|o| {
            let n = o.positions.len();
            let texture = match (o.uv, o.material.texture) {
                (Some(uv), Some(image)) => ObjectTexture {
                    uv: Arc::new(uv),
                    image: Arc::new(image),
                },
                _ => {
                    let [r, g, b] = o.material.base_colour_srgb;
                    ObjectTexture {
                        uv: Arc::new(vec![[0.5, 0.5]; n]),
                        image: Arc::new(image::RgbaImage::from_pixel(
                            1,
                            1,
                            image::Rgba([r, g, b, 255]),
                        )),
                    }
                }
            };
            (o.name, texture)
        })
        .collect();
    Ok(HeadTextures { by_object })
}

/// The head's positions as exported with exaggeration `k`: the fitted mesh,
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

/// The objects the export writes for `result` at exaggeration `k`, the head
/// first, then (with `parts`) the parts placed on that head, each with its
/// texture from `textures` (as [`assemble_head`] places them).
pub fn head_objects(
    space: &DeformationSpace,
    parts: Option<&PartsModel>,
    result: &FitResult,
    textures: &HeadTextures,
    k: f64,
) -> Result<Vec<HeadObject>, PipelineError> {
    let texture_of = |name: &str| {
        textures
            .get(name)
            .cloned()
            .ok_or_else(|| PipelineError::MissingTexture(name.to_string()))
    };
    let head = head_positions(space, result, k)?;
    let face = texture_of(FACE_OBJECT)?;
    let mut objects = Vec::new();
    if let Some(parts) = parts {
        for (reference, placed) in parts.parts.iter().zip(place_parts(parts, &head)?) {
            let name = reference.kind.name();
            let t = texture_of(name)?;
            objects.push(HeadObject {
                name: name.to_string(),
                positions: placed.positions,
                triangles: Arc::new(reference.geometry.triangles.clone()),
                uv: t.uv,
                texture: t.image,
            });
        }
    }
    objects.insert(
        0,
        HeadObject {
            name: FACE_OBJECT.to_string(),
            positions: head,
            triangles: Arc::new(space.reference().triangles.clone()),
            uv: face.uv,
            texture: face.image,
        },
    );
    Ok(objects)
}
