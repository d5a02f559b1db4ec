//! The objects the editor's viewport shows: the export's own head and parts,
//! with the baked textures (so the preview is what `fit` writes).

use super::{PipelineError, assemble_head, exaggerated_positions};
use std::sync::Arc;

use crate::deformation::DeformationSpace;
use crate::fitting::FitResult;
use crate::mesh::uv_seams::SeamedUv;
use crate::parts::{HeadMoves, PartKind, PartsModel, TeethFit, place_parts};

/// The name of the head object (the face, head and neck, ICT 0-11247).
pub const FACE_OBJECT: &str = "head";

/// A texture and the per-vertex coordinates into it (u right, v up).
#[derive(Clone)]
pub struct ObjectTexture {
    /// The mesh's own vertices' coordinates (shape n).
    pub uv: Arc<Vec<[f32; 2]>>,
    /// The coordinates with the unwrap's seam split, where it has one (the
    /// export's: a viewer draws these to show no seam).
    pub seams: Option<Arc<SeamedUv>>,
    pub image: Arc<image::RgbaImage>,
}

/// The textures the export carries for one fit, by object name (a plain
/// material as a 1x1 texture). They do not depend on the exaggeration, so
/// they are baked once per fit.
#[derive(Clone)]
pub struct HeadTextures {
    pub by_object: Vec<(String, ObjectTexture)>,
    /// The teeth's move to the drawn teeth ([`AssembledHead::teeth_fit`]).
    ///
    /// [`AssembledHead::teeth_fit`]: super::AssembledHead::teeth_fit
    pub teeth_fit: Option<TeethFit>,
    /// The lips' inner skin behind those teeth
    /// and the lids closed to the drawn eyes
    /// ([`AssembledHead::head_moves`](super::AssembledHead::head_moves)).
    pub head_moves: HeadMoves,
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
    /// [`ObjectTexture::seams`].
    pub seams: Option<Arc<SeamedUv>>,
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
    let (teeth_fit, head_moves) = (assembled.teeth_fit, assembled.head_moves);
    let by_object = assembled
        .objects
        .into_iter()
        .map(|o| {
            let n = o.positions.len();
            let texture = match (o.uv, o.material.texture) {
                // The mesh's own coordinates, and the seamed ones where
                // the unwrap cuts it.
                (Some(uv), Some(image)) => ObjectTexture {
                    uv: Arc::new(uv.uv[..n.min(uv.uv.len())].to_vec()),
                    seams: (!uv.copy_of.is_empty()).then(|| Arc::new(uv)),
                    image: Arc::new(image),
                },
                _ => {
                    let [r, g, b] = o.material.base_colour_srgb;
                    ObjectTexture {
                        uv: Arc::new(vec![[0.5, 0.5]; n]),
                        seams: None,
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
    Ok(HeadTextures {
        by_object,
        teeth_fit,
        head_moves,
    })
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
    let mut head = head_positions(space, result, k)?;
    let face = texture_of(FACE_OBJECT)?;
    let mut objects = Vec::new();
    if let Some(parts) = parts {
        for (reference, mut placed) in parts.parts.iter().zip(place_parts(parts, &head)?) {
            let name = reference.kind.name();
            let t = texture_of(name)?;
            if let Some(fit) = textures
                .teeth_fit
                .filter(|_| placed.kind == PartKind::Teeth)
            {
                fit.apply(&mut placed.positions);
            }
            objects.push(HeadObject {
                name: name.to_string(),
                positions: placed.positions,
                triangles: Arc::new(reference.geometry.triangles.clone()),
                uv: t.uv,
                seams: t.seams,
                texture: t.image,
            });
        }
    }
    // The parts hang on the fitted head; then its lips go behind the teeth
    // and its lids close to the drawn eyes (as `assemble_head` does).
    textures.head_moves.apply(&mut head);
    objects.insert(
        0,
        HeadObject {
            name: FACE_OBJECT.to_string(),
            positions: head,
            triangles: Arc::new(space.reference().triangles.clone()),
            uv: face.uv,
            seams: face.seams,
            texture: face.image,
        },
    );
    Ok(objects)
}
