//! Writing an assembled head: OBJ, or glTF with the expressions' morph
//! targets and a recording's animation; one OBJ per expression for tools
//! without morph targets.

use super::{
    AssembledHead, FACE_OBJECT, NamedObject, PipelineError, assemble_head, head_positions,
    part_colour,
};
use std::path::Path;

use crate::deformation::DeformationSpace;
use crate::export::{
    AnimationChannel, ChannelValues, ExportAnimation, ExportError, ExportMesh, ExportObject,
    MorphTarget, Texture, export_mesh, export_objects, export_objects_animated,
};
use crate::expressions::animation::{Keyframes, is_eye_look};
use crate::expressions::{
    ExpressionBasis, ExpressionNames, ExpressionTargets, Recording, Transfer, expression_targets,
};
use crate::fitting::FitResult;
use crate::parts::{PartKind, PartsModel, place_parts};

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
    let pivot = crate::mesh::bounding_box_centre(&objects[0].positions);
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
            Some(_) if k > 0 => crate::parts::eyeball_centre(&o.positions, &o.triangles),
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

/// How `fit` writes the expressions.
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
