//! The head and its parts as named objects with their materials
//! ([`assemble_head`]): the texture bake, ICT's eyes, teeth and sockets placed
//! on the fitted head, the eyeball and mouth bakes.

use super::{FACE_OBJECT, PipelineError, head_positions};
use std::time::Instant;

use serde::Serialize;

use crate::deformation::DeformationSpace;
use crate::fitting::FitResult;
use crate::fitting::texture::bake_texture;
use crate::mesh::uv_seams::SeamedUv;
use crate::parts::{
    CameraRays, DrawnTeeth, EYE_LANDMARKS, HeadMoves, INNER_LIP_LANDMARKS, MouthWindow,
    OUTER_LIP_LANDMARKS, PartKind, PartsModel, TeethFit, TuckView, bake_eye_texture,
    bake_mouth_texture, close_lids, drawn_eye_outline, eye_texture, hidden_teeth_colour, lip_tuck,
    mouth_is_open, place_parts, sclera_colour, tuck_lips,
};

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
/// v up, [0, 1], the seam's vertices split: [`SeamedUv`]; present when the
/// material has a texture) and material.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedObject {
    pub name: String,
    pub positions: Vec<glam::DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub uv: Option<SeamedUv>,
    pub material: ObjectMaterial,
}

/// Time spent assembling (milliseconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct AssemblyTiming {
    pub head_texture_ms: f64,
    pub place_parts_ms: f64,
    pub bake_eyes_ms: f64,
    pub bake_mouth_ms: f64,
}

/// Everything written for a fit: the head first (ICT vertices 0..11247,
/// named `head`), then the parts in [`PartKind::ALL`] order, each keeping
/// ICT's vertex order within its range. The editor can render exactly these.
#[derive(Clone, Debug, PartialEq)]
pub struct AssembledHead {
    pub objects: Vec<NamedObject>,
    /// How the teeth were moved to a drawn grin's teeth (`None`: no teeth
    /// drawn, ICT's placement kept); the viewport follows it. The teeth's
    /// morph targets keep their deltas: the jaw's motion, wherever the
    /// teeth sit.
    pub teeth_fit: Option<TeethFit>,
    /// The head vertices moved after the parts were placed (applied to the
    /// head object): the lips' inner skin behind those teeth, the lids
    /// closed to the drawn eyes. The viewport follows them.
    pub head_moves: HeadMoves,
    pub timing_ms: AssemblyTiming,
}

impl AssembledHead {
    pub fn object(&self, name: &str) -> Option<&NamedObject> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// All objects as one mesh with one texture atlas, for renderers that
    /// take a single texture (the headless renders; the editor's viewport).
    /// Atlas: the first textured object 1024 x 1024 at the left, its left
    /// quarter repeated to its right (where the copies past a wrapping seam
    /// read it, `u` up to 1.25), the other textured objects 512 x 512 in
    /// columns beside it, and a 64 x 64 swatch of each untextured object's
    /// colour in the last column.
    pub fn display_mesh(&self) -> DisplayMesh {
        const HEAD: u32 = 1024;
        const WRAP: u32 = HEAD / 4;
        const TILE: u32 = 512;
        const SWATCH: u32 = 64;
        let textured = self
            .objects
            .iter()
            .filter(|o| o.material.texture.is_some() && o.uv.is_some())
            .count() as u32;
        let plain = self.objects.len() as u32 - textured;
        let columns = textured.saturating_sub(1).div_ceil(2);
        let width = HEAD + WRAP + columns * TILE + SWATCH;
        let height = HEAD.max(plain * SWATCH);
        let mut atlas = image::RgbaImage::from_pixel(width, height, image::Rgba([0, 0, 0, 255]));
        let (mut positions, mut normals, mut triangles, mut uv_down) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut t_index, mut p_index) = (0u32, 0u32);
        for o in &self.objects {
            let base = positions.len() as u32;
            let rect = match (&o.material.texture, &o.uv) {
                (Some(tex), Some(seamed)) => {
                    // The seam's copies as vertices after the object's own.
                    positions.extend(seamed.expand(&o.positions));
                    normals.extend(
                        seamed.expand(&crate::mesh::vertex_normals(&o.positions, &o.triangles)),
                    );
                    triangles.extend(seamed.triangles.iter().map(|t| t.map(|i| i + base)));
                    let (x0, y0, side) = if t_index == 0 {
                        (0, 0, HEAD)
                    } else {
                        let k = t_index - 1;
                        (HEAD + WRAP + (k / 2) * TILE, (k % 2) * TILE, TILE)
                    };
                    let most_u = if t_index == 0 { 1.25 } else { 1.0 };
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
                    if side == HEAD {
                        let left = image::imageops::crop_imm(&tile, 0, 0, WRAP, HEAD).to_image();
                        image::imageops::replace(&mut atlas, &left, HEAD as i64, 0);
                    }
                    uv_down.extend(seamed.uv.iter().map(|[u, v]| {
                        [
                            (x0 as f32 + u.min(most_u) * side as f32) / width as f32,
                            (y0 as f32 + (1.0 - v) * side as f32) / height as f32,
                        ]
                    }));
                    continue;
                }
                _ => {
                    positions.extend_from_slice(&o.positions);
                    normals.extend(crate::mesh::vertex_normals(&o.positions, &o.triangles));
                    triangles.extend(o.triangles.iter().map(|t| t.map(|i| i + base)));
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
            normals,
            triangles,
            uv_down,
            atlas,
        }
    }
}

/// The objects of an [`AssembledHead`] merged for display.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayMesh {
    /// Positions (cm), objects concatenated in order, each textured
    /// object's seam copies after its own vertices.
    pub positions: Vec<glam::DVec3>,
    /// Unit vertex normals of each whole object (a seam copy has its
    /// vertex's, so the split shades as one surface).
    pub normals: Vec<glam::DVec3>,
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
        uv: Some(SeamedUv::wrapped_in_u(uv, &space.reference().triangles)),
        material: ObjectMaterial {
            name: FACE_OBJECT.into(),
            base_colour_srgb: [255, 255, 255],
            texture: Some(texture),
        },
    }];
    let Some(parts) = parts else {
        return Ok(AssembledHead {
            objects,
            teeth_fit: None,
            head_moves: HeadMoves::default(),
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
    let mouth_px: Vec<glam::DVec2> = INNER_LIP_LANDMARKS
        .map(|k| glam::DVec2::from(result.projected_px[k]))
        .collect();
    let outer_px: Vec<glam::DVec2> = OUTER_LIP_LANDMARKS
        .map(|k| glam::DVec2::from(result.projected_px[k]))
        .collect();
    // A closed mouth shows none of its parts: they keep their plain colours.
    let mouth_window =
        MouthWindow::around(&mouth_px).filter(|_| mouth_is_open(&mouth_px, &outer_px));
    let teeth = match mouth_window {
        Some(_) => hidden_teeth_colour(image, &mouth_px, part_colour(PartKind::Teeth)),
        None => part_colour(PartKind::Teeth),
    };
    // A drawn grin's teeth: the teeth moved and scaled to them, each row
    // up to its inner lip's rim (the middles of the upper and lower rims).
    let towards = result.camera.towards_viewer();
    let rim_depths_cm =
        [62, 66].map(|k| result.positions[result.landmark_vertices[k] as usize].dot(towards));
    let teeth_fit = mouth_window
        .and_then(|_| DrawnTeeth::find(image, &mouth_px))
        .and_then(|drawn| {
            let teeth = on_fitted.iter().find(|p| p.kind == PartKind::Teeth)?;
            let mut fit = TeethFit::fit(&teeth.positions, &result.camera, &drawn, rim_depths_cm)?;
            // Behind the skin from the fitted camera and from it turned
            // 45 degrees left, right and up from under the chin.
            let head = &result.positions;
            let rim: Vec<glam::DVec3> = INNER_LIP_LANDMARKS
                .map(|k| head[result.landmark_vertices[k] as usize])
                .collect();
            for turn in [
                glam::DMat3::IDENTITY,
                glam::DMat3::from_rotation_y(45f64.to_radians()),
                glam::DMat3::from_rotation_y(-45f64.to_radians()),
                glam::DMat3::from_rotation_x(-45f64.to_radians()),
            ] {
                let mut camera = result.camera;
                camera.rotation = turn * result.camera.rotation;
                let rays = CameraRays::new(&camera, &[(head, &space.reference().triangles)]);
                let opening: Vec<glam::DVec2> = rim
                    .iter()
                    .map(|p| glam::DVec2::from(camera.project(*p)))
                    .collect();
                fit.keep_behind_the_skin(&teeth.positions, &camera, &rays, &opening);
            }
            Some(fit)
        });
    let (mut on_fitted, mut placed) = (on_fitted, placed);
    if let Some(fit) = &teeth_fit {
        for part in on_fitted.iter_mut().chain(placed.iter_mut()) {
            if part.kind == PartKind::Teeth {
                fit.apply(&mut part.positions);
            }
        }
    }
    // The lips' inner skin behind those teeth, where the fitted camera or
    // one turned a little would see it in front of them. These moves are
    // found on the fitted head and kept for any exaggeration, as the
    // viewport keeps them.
    let mut head_moves = teeth_fit
        .and_then(|_| {
            let teeth = on_fitted.iter().find(|p| p.kind == PartKind::Teeth)?;
            let triangles = &parts.part(PartKind::Teeth)?.geometry.triangles;
            let head = &result.positions;
            let turn = lip_tuck::TUCK_VIEW_TURN_DEG.to_radians();
            let views: Vec<TuckView> = [
                glam::DMat3::IDENTITY,
                glam::DMat3::from_rotation_y(turn),
                glam::DMat3::from_rotation_y(-turn),
                glam::DMat3::from_rotation_x(turn),
                glam::DMat3::from_rotation_x(-turn),
            ]
            .into_iter()
            .map(|turn| {
                let mut camera = result.camera;
                camera.rotation = turn * result.camera.rotation;
                TuckView {
                    camera,
                    teeth_rays: CameraRays::new(&camera, &[(&teeth.positions, triangles)]),
                    opening_px: INNER_LIP_LANDMARKS
                        .map(|k| {
                            glam::DVec2::from(
                                camera.project(head[result.landmark_vertices[k] as usize]),
                            )
                        })
                        .collect(),
                }
            })
            .collect();
            Some(tuck_lips(head, &parts.inner_lips, towards, &views))
        })
        .unwrap_or_default();
    // The lids closed to the drawn eyes (a squint, a wink): no eyeball
    // outside them as the fitted camera sees it.
    for part in on_fitted.iter().filter(|p| p.kind.is_eyeball()) {
        let (Some(side), Some(reference)) = (part.kind.eye_side(), parts.part(part.kind)) else {
            continue;
        };
        head_moves.extend(close_lids(
            &result.positions,
            &parts.eye_rims[side],
            &result.camera,
            &drawn_eye_outline(&eyes_px[side]),
            (&part.positions, &reference.geometry.triangles),
        ));
    }
    head_moves.apply(&mut objects[0].positions);
    let mut bake_mouth_ms = 0.0;
    for ((reference, fitted), placed) in parts.parts.iter().zip(&on_fitted).zip(placed) {
        let kind = reference.kind;
        // The untextured colour, and a mouth texture's where unseen.
        let plain = match kind {
            _ if kind.is_eyeball() => sclera,
            PartKind::Teeth => teeth,
            _ => part_colour(kind),
        };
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
            _ => match mouth_window {
                Some(window) if kind.is_mouth() => {
                    let t = Instant::now();
                    let uv = window.uv(&result.camera, &fitted.positions);
                    let tex = bake_mouth_texture(&window, image, &mouth_px, plain);
                    bake_mouth_ms += t.elapsed().as_secs_f64() * 1e3;
                    let uv = SeamedUv::per_vertex(uv, &reference.geometry.triangles);
                    (Some(uv), Some(tex))
                }
                _ => (None, None),
            },
        };
        objects.push(NamedObject {
            name: kind.name().into(),
            positions: placed.positions,
            triangles: reference.geometry.triangles.clone(),
            uv,
            material: ObjectMaterial {
                name: kind.name().into(),
                base_colour_srgb: plain,
                texture,
            },
        });
    }
    timing.bake_eyes_ms = t2.elapsed().as_secs_f64() * 1e3 - bake_mouth_ms;
    timing.bake_mouth_ms = bake_mouth_ms;
    Ok(AssembledHead {
        objects,
        teeth_fit,
        head_moves,
        timing_ms: timing,
    })
}
