//! Face model import: ICT Face Model Light (ICT-FaceKit) read from its zip or
//! folder, cut to the face and the head and neck, triangulated, checked.
//!
//! Vertex `k` of every mesh here is ICT vertex `k` (0..11247).

mod obj;
mod source;
pub mod topology;

use std::path::{Path, PathBuf};

use glam::DVec3;

pub use obj::{ObjGeometry, parse_obj, parse_obj_bytes};
pub use source::{
    FACE_MODEL_ENV, FaceModelSource, MAX_ZIP_ENTRY_BYTES, ZipReader, locate_face_model,
};

use crate::mesh::TriMesh;

/// ICT vertices kept: the face (0..9408) and the head and neck (9409..11247).
pub const KEPT_VERTICES: usize = 11248;
/// ICT polygons kept (quads using only the kept vertices).
pub const KEPT_POLYGONS: usize = 11144;
/// Vertices of ICT's full face area (0..9408).
pub const FACE_AREA_VERTICES: usize = 9409;
/// Vertices of ICT's narrow face area (0..6705): the face without ears and neck.
pub const NARROW_FACE_VERTICES: usize = 6706;
/// The neutral mean face: the reference model.
pub const NEUTRAL_MESH: &str = "generic_neutral_mesh";

/// Errors of the face model import.
#[derive(Debug, thiserror::Error)]
pub enum FaceModelError {
    #[error("{path}: not found (expected {what})")]
    NotFound { path: PathBuf, what: String },
    #[error(
        "ICT-FaceKit not found: pass --face-model PATH or set CARICATURE3D_FACE_MODEL (tried {tried}); \
         to fetch it: git clone https://github.com/ICT-VGL/ICT-FaceKit"
    )]
    NotLocated { tried: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: corrupt or unreadable, expected {what}")]
    Corrupt { path: PathBuf, what: String },
    #[error("{file}:{line}: bad OBJ: {what}")]
    BadObj {
        file: String,
        line: usize,
        what: String,
    },
    #[error("{file}: expected {expected}, found {found}")]
    Mismatch {
        file: String,
        expected: String,
        found: String,
    },
    #[error("{file}: the surface is not a connected, oriented manifold with boundary: {source}")]
    Topology {
        file: String,
        source: topology::TopologyError,
    },
    #[error("ICT-FaceKit README.md: {0}")]
    Readme(String),
    #[error("no basis model named {0:?} in the face model")]
    UnknownMesh(String),
}

/// Landmark and contour vertex sets, from ICT-FaceKit's README.md.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LandmarkSets {
    /// The 68 landmark vertices in iBUG / Multi-PIE order.
    pub landmarks: [u32; 68],
}

/// The imported face model: reference mesh, landmarks and the names of the
/// meshes that can become basis models.
pub struct FaceModel {
    pub source: FaceModelSource,
    /// The neutral mean face, cut and triangulated.
    pub reference: TriMesh,
    pub landmark_sets: LandmarkSets,
    /// Quads of the kept region (ICT polygons 0..11143), for checking that
    /// every other mesh has the same topology.
    quads: Vec<Vec<u32>>,
    /// ARKit-style expression names listed in vertex_indices.json.
    pub expression_names: Vec<String>,
    /// identity000 ... identity099 present in the model.
    pub identity_names: Vec<String>,
}

impl FaceModel {
    /// The mean 68-point template of the reference (built on each call; the
    /// deformation space keeps one).
    pub fn landmark_template(&self) -> crate::landmarks::template::LandmarkTemplate {
        crate::landmarks::template::LandmarkTemplate::from_reference(
            &self.reference.positions,
            &self.landmark_sets.landmarks,
        )
    }

    /// Locates (see [`locate_face_model`]) and opens the face model.
    pub fn open(explicit: Option<&Path>) -> Result<Self, FaceModelError> {
        let path = locate_face_model(explicit)?;
        Self::open_at(&path)
    }

    /// Opens the face model at `path` (folder or zip).
    pub fn open_at(path: &Path) -> Result<Self, FaceModelError> {
        Self::from_source(FaceModelSource::open(path)?)
    }

    /// Imports the face model from a zip archive held in memory (`path`
    /// names it in errors): the entry point of the zip fuzz target.
    pub fn from_zip_bytes(bytes: Vec<u8>, path: &Path) -> Result<Self, FaceModelError> {
        Self::from_source(FaceModelSource::from_zip_bytes(bytes, path)?)
    }

    /// Imports the face model from an opened source.
    pub fn from_source(source: FaceModelSource) -> Result<Self, FaceModelError> {
        let name = format!("{NEUTRAL_MESH}.obj");
        let text = source.read_model_file(&name)?;
        let geometry = parse_obj(&text, &name)?;
        let (reference, quads) = cut_and_triangulate(&geometry, &name)?;
        topology::check_manifold_with_boundary(reference.vertex_count(), &reference.triangles)
            .map_err(|e| FaceModelError::Topology {
                file: name.clone(),
                source: e,
            })?;
        let readme = source.read_readme()?;
        let landmark_sets = parse_landmark_sets(&readme)?;
        let names = source.mesh_names()?;
        let identity_names: Vec<String> = names
            .iter()
            .filter(|n| n.starts_with("identity"))
            .cloned()
            .collect();
        let expression_names = match source.read_model_file("vertex_indices.json") {
            Ok(json) => parse_expression_list(&json).unwrap_or_default(),
            Err(_) => Vec::new(),
        };
        let expression_names = if expression_names.is_empty() {
            names
                .iter()
                .filter(|n| !n.starts_with("identity") && *n != NEUTRAL_MESH)
                .cloned()
                .collect()
        } else {
            expression_names
                .into_iter()
                .filter(|n| names.contains(n))
                .collect()
        };
        Ok(Self {
            source,
            reference,
            landmark_sets,
            quads,
            expression_names,
            identity_names,
        })
    }

    /// Reads mesh `name` (file stem, such as `jawOpen`) and returns its kept
    /// vertex positions, after checking it has the reference's topology.
    pub fn load_positions(&self, name: &str) -> Result<Vec<DVec3>, FaceModelError> {
        let file = format!("{name}.obj");
        let text = self.source.read_model_file(&file)?;
        let geometry = parse_obj(&text, &file)?;
        if geometry.positions.len() < KEPT_VERTICES || geometry.polygons.len() < KEPT_POLYGONS {
            return Err(FaceModelError::Mismatch {
                file,
                expected: format!(
                    "at least {KEPT_VERTICES} vertices and {KEPT_POLYGONS} polygons (ICT topology)"
                ),
                found: format!(
                    "{} vertices and {} polygons",
                    geometry.positions.len(),
                    geometry.polygons.len()
                ),
            });
        }
        if geometry.polygons[..KEPT_POLYGONS] != self.quads[..] {
            return Err(FaceModelError::Mismatch {
                file,
                expected: "the same polygons as the neutral mesh".into(),
                found: "different polygons".into(),
            });
        }
        Ok(geometry.positions[..KEPT_VERTICES].to_vec())
    }

    /// Reads mesh `name` (file stem, such as `jawOpen`) whole: all of ICT's
    /// vertex positions (shape 26719, cm), parts included, after checking
    /// that its head region has the reference's topology.
    pub fn load_all_positions(&self, name: &str) -> Result<Vec<DVec3>, FaceModelError> {
        let file = format!("{name}.obj");
        let text = self.source.read_model_file(&file)?;
        let geometry = parse_obj(&text, &file)?;
        if geometry.polygons.len() < KEPT_POLYGONS
            || geometry.polygons[..KEPT_POLYGONS] != self.quads[..]
        {
            return Err(FaceModelError::Mismatch {
                file,
                expected: "the same polygons as the neutral mesh".into(),
                found: "different polygons".into(),
            });
        }
        Ok(geometry.positions)
    }

    /// The reference (neutral) geometry of the parts in `ranges` (ICT vertex
    /// ranges, such as `21451..23021` for the left eyeball), read from the
    /// neutral mesh in one pass. See [`PartGeometry`].
    pub fn reference_parts(
        &self,
        ranges: &[std::ops::Range<u32>],
    ) -> Result<Vec<PartGeometry>, FaceModelError> {
        let file = format!("{NEUTRAL_MESH}.obj");
        let text = self.source.read_model_file(&file)?;
        let geometry = parse_obj(&text, &file)?;
        ranges
            .iter()
            .map(|r| part_geometry(&geometry, r.clone(), &file))
            .collect()
    }

    /// Width of the reference face area along x (model units): the scale that
    /// tolerances are stated in.
    pub fn face_width(&self) -> f64 {
        crate::mesh::x_extent(&self.reference.positions, 0..FACE_AREA_VERTICES)
    }
}

/// The geometry of one part of ICT's model: the vertices of one ICT vertex
/// range, in ICT's order (local vertex `k` is ICT vertex `first_vertex + k`).
#[derive(Clone, Debug, PartialEq)]
pub struct PartGeometry {
    /// ICT index of local vertex 0.
    pub first_vertex: u32,
    /// Positions (shape `n_part`, cm, +y up, +z out of the face).
    pub positions: Vec<DVec3>,
    /// The polygons whose corners all lie in the range, fanned into
    /// triangles (local indices, ICT's orientation).
    pub triangles: Vec<[u32; 3]>,
    /// ICT's texture coordinates per vertex (u right, v up, [0, 1]): the
    /// first polygon corner's `vt` that names the vertex; `[0, 0]` if none.
    pub uv: Vec<[f32; 2]>,
    /// Polygons that join the range to vertices outside it (ICT indices),
    /// such as the mouth socket's ring stitched to the inner lips.
    pub bridges: Vec<Vec<u32>>,
}

/// Cuts ICT vertex range `range` out of `geometry` (see [`PartGeometry`]).
pub fn part_geometry(
    geometry: &ObjGeometry,
    range: std::ops::Range<u32>,
    file: &str,
) -> Result<PartGeometry, FaceModelError> {
    if range.is_empty() || range.end as usize > geometry.positions.len() {
        return Err(FaceModelError::Mismatch {
            file: file.to_string(),
            expected: format!("vertices {}..{}", range.start, range.end),
            found: format!("{} vertices", geometry.positions.len()),
        });
    }
    let first = range.start;
    let positions = geometry.positions[range.start as usize..range.end as usize].to_vec();
    let mut uv: Vec<Option<[f32; 2]>> = vec![None; positions.len()];
    let mut inside = Vec::new();
    let mut bridges = Vec::new();
    for (pi, poly) in geometry.polygons.iter().enumerate() {
        let count = poly.iter().filter(|v| range.contains(v)).count();
        if count == 0 {
            continue;
        }
        if count < poly.len() {
            bridges.push(poly.clone());
        } else {
            inside.push(poly.iter().map(|v| v - first).collect::<Vec<u32>>());
        }
        if let Some(corners) = geometry.polygon_texcoords.get(pi) {
            for (v, t) in poly.iter().zip(corners) {
                if let (true, Some(t)) = (range.contains(v), t) {
                    let slot = &mut uv[(v - first) as usize];
                    if slot.is_none() {
                        let [u, w] = geometry.texcoords[*t as usize];
                        *slot = Some([u as f32, w as f32]);
                    }
                }
            }
        }
    }
    let triangles = triangulate(&inside, positions.len(), file)?;
    Ok(PartGeometry {
        first_vertex: first,
        positions,
        triangles,
        uv: uv.into_iter().map(|t| t.unwrap_or([0.0, 0.0])).collect(),
        bridges,
    })
}

/// Keeps ICT vertices 0..11247 and polygons 0..11143 and splits each quad
/// (a, b, c, d) into (a, b, c) and (a, c, d).
pub fn cut_and_triangulate(
    geometry: &ObjGeometry,
    file: &str,
) -> Result<(TriMesh, Vec<Vec<u32>>), FaceModelError> {
    if geometry.positions.len() < KEPT_VERTICES || geometry.polygons.len() < KEPT_POLYGONS {
        return Err(FaceModelError::Mismatch {
            file: file.to_string(),
            expected: format!(
                "ICT topology: at least {KEPT_VERTICES} vertices, {KEPT_POLYGONS} polygons"
            ),
            found: format!(
                "{} vertices, {} polygons",
                geometry.positions.len(),
                geometry.polygons.len()
            ),
        });
    }
    let quads = geometry.polygons[..KEPT_POLYGONS].to_vec();
    let triangles = triangulate(&quads, KEPT_VERTICES, file)?;
    Ok((
        TriMesh {
            positions: geometry.positions[..KEPT_VERTICES].to_vec(),
            triangles,
        },
        quads,
    ))
}

/// Fans each polygon from its first vertex; every polygon needs at least
/// three vertices and every index must be below `vertex_count`.
pub fn triangulate(
    polygons: &[Vec<u32>],
    vertex_count: usize,
    file: &str,
) -> Result<Vec<[u32; 3]>, FaceModelError> {
    let mut triangles = Vec::with_capacity(polygons.len() * 2);
    for (pi, poly) in polygons.iter().enumerate() {
        if poly.len() < 3 {
            return Err(FaceModelError::Mismatch {
                file: file.to_string(),
                expected: format!("polygon {pi} to have at least 3 vertices"),
                found: format!("{} vertices", poly.len()),
            });
        }
        if let Some(&bad) = poly.iter().find(|&&v| v as usize >= vertex_count) {
            return Err(FaceModelError::Mismatch {
                file: file.to_string(),
                expected: format!("polygon {pi} to use only vertices below {vertex_count}"),
                found: format!("vertex {bad}"),
            });
        }
        for k in 1..poly.len() - 1 {
            triangles.push([poly[0], poly[k], poly[k + 1]]);
        }
    }
    Ok(triangles)
}

/// Reads the landmark and jaw-line vertex lists from ICT-FaceKit's README.
pub fn parse_landmark_sets(readme: &str) -> Result<LandmarkSets, FaceModelError> {
    let list_after = |heading: &str| -> Result<Vec<u32>, FaceModelError> {
        let lines: Vec<&str> = readme.lines().collect();
        let at = lines
            .iter()
            .position(|l| l.trim_start().starts_with(heading))
            .ok_or_else(|| FaceModelError::Readme(format!("no section {heading:?}")))?;
        let line = lines[at + 1..]
            .iter()
            .find(|l| !l.trim().is_empty())
            .ok_or_else(|| FaceModelError::Readme(format!("section {heading:?} is empty")))?;
        line.split(',')
            .map(|t| {
                t.trim().parse::<u32>().map_err(|_| {
                    FaceModelError::Readme(format!(
                        "section {heading:?}: {:?} is not an index",
                        t.trim()
                    ))
                })
            })
            .collect()
    };
    let lm = list_after("Multi-PIE 68 point facial landmarks indices")?;
    let landmarks: [u32; 68] = lm.clone().try_into().map_err(|_| {
        FaceModelError::Readme(format!("expected 68 landmark vertices, found {}", lm.len()))
    })?;
    for &v in &landmarks {
        if v as usize >= KEPT_VERTICES {
            return Err(FaceModelError::Readme(format!(
                "landmark vertex {v} is outside the face and head (0..{})",
                KEPT_VERTICES - 1
            )));
        }
    }
    Ok(LandmarkSets { landmarks })
}

fn parse_expression_list(json: &str) -> Option<Vec<String>> {
    let value: serde_json::Value = serde_json::from_str(json).ok()?;
    let list = value.get("expressions")?.as_array()?;
    Some(
        list.iter()
            .filter_map(|v| v.as_str().map(str::to_string))
            .collect(),
    )
}
