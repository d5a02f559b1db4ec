//! What goes to the solver thread (solve, new k and export requests) and
//! what comes back ([`WorkerEvent`]).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use crate::deformation::DeformationSpace;
use crate::expressions::ExpressionTargets;
use crate::fitting::{FitResult, FitSettings};
use crate::landmarks::Landmarks;
use crate::mesh::uv_seams::SeamedUv;
use crate::render::RenderMesh;

/// Where the worker gets the deformation space.
#[derive(Clone)]
pub enum SpaceSource {
    /// Already loaded (tests, benchmarks).
    Loaded(Arc<DeformationSpace>),
    /// Open the face model and load (or build) the cached space.
    Open {
        face_model: Option<PathBuf>,
        cache_dir: PathBuf,
    },
}

/// What a solve is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveKind {
    /// While a point is dragged: from the previous solution's weights, with
    /// the request's (few) iterations, stopped early by newer landmarks; the
    /// face only, with the texture the viewport already has.
    Preview,
    /// What `caricature3d fit` writes for these landmarks and settings
    /// ([`crate::pipeline::fit_for_export`], from `w = 0`), with the
    /// export's objects and their baked textures.
    Final,
}

/// Fit these landmarks.
#[derive(Clone, Debug)]
pub struct SolveRequest {
    pub id: u64,
    pub landmarks: Landmarks,
    pub image_size: [u32; 2],
    pub settings: FitSettings,
    /// k: the shown mesh is rebuilt from the fitted weights times k.
    pub exaggeration: f64,
    pub kind: SolveKind,
    /// The image a final fit's textures are baked from (none: untextured).
    pub image: Option<Arc<image::RgbaImage>>,
    /// When the landmarks changed (for the latency figures).
    pub changed_at: Instant,
}

impl SolveRequest {
    /// Whether this asks for the fit of `landmarks` in an image of
    /// `image_size` with `settings`.
    pub(super) fn same_fit(
        &self,
        landmarks: &Landmarks,
        image_size: [u32; 2],
        settings: &FitSettings,
    ) -> bool {
        self.landmarks == *landmarks && self.image_size == image_size && self.settings == *settings
    }
}

/// Write the final fit of these landmarks and settings, textured from
/// `image`, as `caricature3d fit` does.
#[derive(Clone, Debug)]
pub struct ExportRequest {
    pub path: PathBuf,
    pub image: Arc<image::RgbaImage>,
    pub landmarks: Landmarks,
    pub settings: FitSettings,
    pub exaggeration: f64,
    /// The recording loaded in the Expressions panel, written as the glTF
    /// animation (.glb/.gltf; an OBJ gets none), as `fit --animation` does.
    pub animation: Option<Arc<crate::expressions::Recording>>,
}

/// Rebuild the last fit's mesh with another k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExaggerationRequest {
    pub id: u64,
    pub exaggeration: f64,
}

/// What the space looks like, for the viewport before the first fit.
pub struct SpaceInfo {
    pub space: Arc<DeformationSpace>,
    pub reference_mesh: RenderMesh,
    /// The reference's mean 68-point template (the space's own).
    pub template: crate::landmarks::template::LandmarkTemplate,
}

/// One named object for the viewport.
#[derive(Clone)]
pub struct ViewObject {
    pub name: String,
    /// Its own vertices (shape n: ICT's numbering, what expressions pose).
    pub mesh: RenderMesh,
    pub triangles: Arc<Vec<[u32; 3]>>,
    /// Its texture; none: keep the one the viewport has (a preview).
    pub texture: Option<Arc<image::RgbaImage>>,
    /// The texture's seam (u right, v up), where the unwrap cuts it: the
    /// viewport draws the copies of [`Self::drawn`], as the export writes.
    pub seams: Option<Arc<SeamedUv>>,
}

impl ViewObject {
    /// What the viewport draws: the mesh and its triangles, with the
    /// seam's vertices split where the texture has a seam (the copies
    /// after the mesh's own vertices, in the renderer's v-down
    /// coordinates).
    pub fn drawn(&self) -> (RenderMesh, Arc<Vec<[u32; 3]>>) {
        match &self.seams {
            Some(seams) if seams.mesh_vertex_count() == self.mesh.vertex_count() => (
                RenderMesh {
                    positions_in_world: seams.expand(&self.mesh.positions_in_world),
                    normals_in_world: seams.expand(&self.mesh.normals_in_world),
                    uv: seams.uv.iter().map(|[u, v]| [*u, 1.0 - *v]).collect(),
                },
                Arc::new(seams.triangles.clone()),
            ),
            _ => (self.mesh.clone(), self.triangles.clone()),
        }
    }
}

/// Meshes ready for the viewport.
pub struct SolvedMesh {
    /// The request this mesh answers (a solve, or a new k).
    pub id: u64,
    /// The solve whose fit it shows (`id` itself for a solve).
    pub fit_id: u64,
    pub fit: Arc<FitResult>,
    pub kind: SolveKind,
    /// The objects to show, the face first (for a final fit, the objects
    /// the export writes); the viewport shows exactly these.
    pub objects: Vec<ViewObject>,
    /// The landmark vertices in the shown mesh.
    pub markers_in_world: Vec<[f32; 3]>,
    pub exaggeration: f64,
    /// The fit alone (0 for a new k only).
    pub solve_ms: f64,
    /// Baking the export's textures (0 for a preview or a new k).
    pub bake_ms: f64,
    /// The fit was cut short by newer landmarks before its last iteration.
    pub stopped: bool,
    pub changed_at: Instant,
}

impl SolvedMesh {
    /// The face's mesh as shown.
    pub fn face(&self) -> &RenderMesh {
        &self.objects[0].mesh
    }

    /// What `caricature3d fit` writes for its landmarks: a final fit that
    /// ran to its end.
    pub fn is_final(&self) -> bool {
        self.kind == SolveKind::Final && !self.stopped
    }
}

/// The morph targets of a shown mesh's head, for the Expressions panel.
pub struct SolvedExpressions {
    /// The mesh (its id) whose head they move.
    pub id: u64,
    pub fit: Arc<FitResult>,
    pub exaggeration: f64,
    pub targets: Arc<ExpressionTargets>,
    /// The same in the form a pose sums (made on the solver thread too).
    pub pose: Arc<crate::app::expression_pose::PoseTargets>,
    /// Computing them on the solver thread.
    pub compute_ms: f64,
}

pub enum WorkerEvent {
    Loading(String),
    Ready(Arc<SpaceInfo>),
    LoadFailed(String),
    Solved(Box<SolvedMesh>),
    Expressions(Box<SolvedExpressions>),
    ExpressionsFailed {
        id: u64,
        message: String,
    },
    SolveFailed {
        id: u64,
        message: String,
    },
    Exported {
        path: PathBuf,
        result: Result<(), String>,
    },
}
