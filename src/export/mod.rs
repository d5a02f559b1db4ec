//! Mesh export: Wavefront OBJ (+ MTL + PNG texture) and glTF 2.0 (.glb, or
//! .gltf with its .bin and image). Every file is written to a temporary file
//! first and renamed into place, so a failed export leaves nothing behind.

pub mod fixed_decimal;
pub mod gltf;
pub mod obj;

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::mesh::uv_seams::SeamedUv;

/// Errors of exporting.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{path}: cannot write ({source})")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{0}: unsupported output type (use .obj, .glb or .gltf)")]
    UnsupportedFormat(PathBuf),
    #[error(
        "morph target {name:?} of {object:?} has {found} deltas, the object {expected} vertices"
    )]
    MorphTargetSize {
        object: String,
        name: String,
        expected: usize,
        found: usize,
    },
    #[error("encoding the texture failed: {0}")]
    Texture(String),
    #[error(
        "the texture coordinates of {object:?} do not fit it ({texture_vertices} texture vertices for {vertices} vertices, or triangles that differ)"
    )]
    TextureCoordinates {
        object: String,
        vertices: usize,
        texture_vertices: usize,
    },
    #[error("{0}: an animation needs .glb or .gltf output (OBJ has no animation)")]
    AnimationNeedsGltf(PathBuf),
    #[error("the animation does not fit the objects: {0}")]
    Animation(String),
}

/// A mesh to export: positions in model units (cm, +y up), triangles, and
/// optionally texture coordinates (u right, v up, [0, 1], a copy past a
/// wrapping seam up to 1 + its width) with the RGBA8 texture image they
/// index.
pub struct ExportMesh<'a> {
    pub positions: &'a [DVec3],
    pub triangles: &'a [[u32; 3]],
    pub texture: Option<Texture<'a>>,
}

/// One named object of a multi-object export: its mesh (with or without a
/// texture), its material's name and its base colour (sRGB, used where it
/// has no texture).
pub struct ExportObject<'a> {
    /// Object / node / mesh name (OBJ `o` and `g`, glTF node and mesh).
    pub name: &'a str,
    pub material_name: &'a str,
    pub mesh: ExportMesh<'a>,
    pub base_colour_srgb: [u8; 3],
    /// Morph targets (glTF only; OBJ ignores them), default weight 0.
    pub morph_targets: Vec<MorphTarget<'a>>,
}

/// One morph target of an object: its name and position deltas (shape: the
/// object's vertices, cm, +y up). glTF writes them in metres, the names in
/// `mesh.extras.targetNames` and in each primitive's extras.
pub struct MorphTarget<'a> {
    pub name: &'a str,
    pub deltas: &'a [DVec3],
}

/// One glTF animation of an export, and the node layout it needs.
///
/// Each object's node is put at its origin (its mesh written relative to
/// it), so a rotation channel turns the object about that point, and under
/// its parent's node, so it follows the parent's rotation.
pub struct ExportAnimation<'a> {
    pub name: &'a str,
    /// Per object: its node's origin (cm, the export's frame, +y up).
    pub origins_cm: Vec<DVec3>,
    /// Per object: the object whose node is its parent (`None`: a scene
    /// root); a parent comes before its children.
    pub parents: Vec<Option<usize>>,
    /// Keyframe times (s), strictly increasing (glTF requires it).
    pub times_s: Vec<f32>,
    pub channels: Vec<AnimationChannel>,
}

/// One animated property of one object's node, linearly interpolated.
pub struct AnimationChannel {
    /// Index into the exported objects.
    pub object: usize,
    pub values: ChannelValues,
}

/// The keyframe values of a channel, one per keyframe time.
pub enum ChannelValues {
    /// The object's morph-target weights, in its target order (row-major:
    /// keyframes x targets).
    Weights(Vec<f32>),
    /// The node's rotation relative to its parent, unit quaternions
    /// `[x, y, z, w]`.
    Rotation(Vec<[f32; 4]>),
}

/// A texture and the coordinates into it, with the seam's vertices split
/// ([`SeamedUv`]: OBJ writes its texture vertices as `vt` lines, glTF its
/// copies as vertices after the mesh's own).
pub struct Texture<'a> {
    pub uv: &'a SeamedUv,
    pub image: &'a image::RgbaImage,
}

/// Checks that `object`'s texture coordinates describe its mesh: one
/// texture vertex per mesh vertex (and the copies), one texture triangle
/// per triangle, every index in range.
fn check_texture_coordinates(object: &ExportObject) -> Result<(), ExportError> {
    let Some(texture) = &object.mesh.texture else {
        return Ok(());
    };
    let uv = texture.uv;
    let n = object.mesh.positions.len();
    let fits = uv.mesh_vertex_count() == n
        && uv.triangles.len() == object.mesh.triangles.len()
        && uv.copy_of.iter().all(|&k| (k as usize) < n)
        && uv
            .triangles
            .iter()
            .flatten()
            .all(|&k| (k as usize) < uv.uv.len());
    if fits {
        Ok(())
    } else {
        Err(ExportError::TextureCoordinates {
            object: object.name.to_string(),
            vertices: n,
            texture_vertices: uv.mesh_vertex_count(),
        })
    }
}

/// Output formats by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Obj,
    Glb,
    Gltf,
}

impl Format {
    pub fn from_path(path: &Path) -> Result<Self, ExportError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("obj") => Ok(Self::Obj),
            Some("glb") => Ok(Self::Glb),
            Some("gltf") => Ok(Self::Gltf),
            _ => Err(ExportError::UnsupportedFormat(path.to_path_buf())),
        }
    }
}

/// Writes `mesh` to `path` in the format its extension names: one object,
/// named after the file in glTF, with no `o`/`g` lines in OBJ.
pub fn export_mesh(mesh: &ExportMesh, path: &Path) -> Result<(), ExportError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "mesh".into());
    let object = ExportObject {
        name: &stem,
        material_name: "caricature",
        mesh: ExportMesh {
            positions: mesh.positions,
            triangles: mesh.triangles,
            texture: mesh.texture.as_ref().map(|t| Texture {
                uv: t.uv,
                image: t.image,
            }),
        },
        base_colour_srgb: [255, 255, 255],
        morph_targets: Vec::new(),
    };
    export_objects(std::slice::from_ref(&object), path)
}

/// Writes `objects` to `path` in the format its extension names, in order:
/// OBJ with an `o`/`g` group and `usemtl` per object (when more than one),
/// one MTL material each and one PNG per textured object (the first's
/// `<stem>.png`, the others' `<stem>_<name>.png`); glTF with one named node
/// and mesh and one material per object. Staged: all files or none.
pub fn export_objects(objects: &[ExportObject], path: &Path) -> Result<(), ExportError> {
    export_objects_animated(objects, None, path)
}

/// [`export_objects`] with an optional glTF animation (an error for OBJ).
pub fn export_objects_animated(
    objects: &[ExportObject],
    animation: Option<&ExportAnimation>,
    path: &Path,
) -> Result<(), ExportError> {
    let format = Format::from_path(path)?;
    for object in objects {
        check_texture_coordinates(object)?;
    }
    match (format, animation) {
        (Format::Obj, Some(_)) => Err(ExportError::AnimationNeedsGltf(path.to_path_buf())),
        (Format::Obj, None) => obj::write_obj(objects, path),
        (Format::Glb, a) => gltf::write_glb(objects, a, path),
        (Format::Gltf, a) => gltf::write_gltf(objects, a, path),
    }
}

/// File name (no folder) of the texture of object `index` named `name`.
pub fn texture_file_name(stem: &str, index: usize, name: &str) -> String {
    if index == 0 {
        format!("{stem}.png")
    } else {
        format!("{stem}_{name}.png")
    }
}

/// sRGB 0-255 to linear 0-1 (glTF's `baseColorFactor` is linear).
pub fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The PNG encoding of an RGBA image.
pub fn encode_png(image: &image::RgbaImage) -> Result<Vec<u8>, ExportError> {
    let mut out = Vec::new();
    image::DynamicImage::ImageRgba8(image.clone())
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .map_err(|e| ExportError::Texture(e.to_string()))?;
    Ok(out)
}

/// A sibling of `path` with the same stem and another extension.
pub fn sibling(path: &Path, extension: &str) -> PathBuf {
    path.with_extension(extension)
}

/// Files written together: each goes to a temporary file first, and only
/// when all are written are they renamed into place; dropping an uncommitted
/// set removes its temporary files, so a failure leaves no output at all.
#[derive(Default)]
pub struct FileSet {
    staged: Vec<(PathBuf, PathBuf)>,
}

impl FileSet {
    /// Writes `bytes` to a temporary file beside `path`.
    pub fn stage(&mut self, path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
        let err = |e| ExportError::Write {
            path: path.to_path_buf(),
            source: e,
        };
        let tmp = crate::util::temporary_sibling(path).map_err(err)?;
        self.staged.push((tmp.clone(), path.to_path_buf()));
        std::fs::write(&tmp, bytes).map_err(err)
    }

    /// Renames every staged file into place.
    pub fn commit(mut self) -> Result<(), ExportError> {
        let staged = std::mem::take(&mut self.staged);
        for (k, (tmp, path)) in staged.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                for (t, _) in &staged[k..] {
                    let _ = std::fs::remove_file(t);
                }
                for (_, p) in &staged[..k] {
                    let _ = std::fs::remove_file(p);
                }
                return Err(ExportError::Write {
                    path: path.clone(),
                    source: e,
                });
            }
        }
        Ok(())
    }
}

impl Drop for FileSet {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod texture_coordinate_tests {
    use super::*;

    #[test]
    fn texture_coordinates_that_do_not_fit_the_mesh_write_nothing() {
        let positions = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let triangles = [[0, 1, 2]];
        let image = image::RgbaImage::new(2, 2);
        let short = SeamedUv::per_vertex(vec![[0.0, 0.0], [1.0, 0.0]], &triangles);
        let dir = tempfile::tempdir().unwrap();
        for name in ["x.glb", "x.obj"] {
            let object = ExportObject {
                name: "x",
                material_name: "x",
                mesh: ExportMesh {
                    positions: &positions,
                    triangles: &triangles,
                    texture: Some(Texture {
                        uv: &short,
                        image: &image,
                    }),
                },
                base_colour_srgb: [255; 3],
                morph_targets: Vec::new(),
            };
            let path = dir.path().join(name);
            let err = export_objects(std::slice::from_ref(&object), &path).unwrap_err();
            assert!(
                matches!(err, ExportError::TextureCoordinates { .. }),
                "{err}"
            );
            assert!(!path.exists());
        }
    }
}
