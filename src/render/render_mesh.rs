//! What the renderer draws: a mesh ready for upload ([`RenderMesh`], world
//! space, cm, +y up) and how its surface is shaded ([`ShadingMode`]).

use glam::{DVec3, Vec3};

/// How the surface is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ShadingMode {
    /// Lit skin colour.
    #[default]
    Shaded,
    /// Each object's texture (for the face, the texture the export
    /// carries), lit.
    Textured,
    /// Hidden-line wireframe: the triangle edges over a flat fill.
    Wireframe,
}

impl ShadingMode {
    pub(super) fn shader_value(self) -> f32 {
        match self {
            ShadingMode::Shaded => 0.0,
            ShadingMode::Textured => 1.0,
            ShadingMode::Wireframe => 2.0,
        }
    }
}

/// A mesh ready for upload: per-vertex positions and normals in world space
/// (cm, +y up) and texture coordinates (u right, v down, in [0, 1]; negative
/// where no image lies behind the vertex).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderMesh {
    pub positions_in_world: Vec<[f32; 3]>,
    pub normals_in_world: Vec<[f32; 3]>,
    pub uv: Vec<[f32; 2]>,
}

impl RenderMesh {
    /// Converts positions (normals from the triangles); with no `uv` every
    /// vertex gets "no image".
    pub fn from_positions(
        positions_in_world: &[DVec3],
        triangles: &[[u32; 3]],
        uv: Option<Vec<[f32; 2]>>,
    ) -> Self {
        let normals = crate::mesh::vertex_normals(positions_in_world, triangles);
        Self {
            positions_in_world: positions_in_world
                .iter()
                .map(|p| p.as_vec3().to_array())
                .collect(),
            normals_in_world: normals.iter().map(|n| n.as_vec3().to_array()).collect(),
            uv: uv.unwrap_or_else(|| vec![[-1.0, -1.0]; positions_in_world.len()]),
        }
    }

    /// Converts positions and their normals (shape n each) with texture
    /// coordinates (v down), for meshes whose normals are not their own
    /// triangles' (a seam's split vertices shaded as one surface).
    pub fn with_normals(
        positions_in_world: &[DVec3],
        normals_in_world: &[DVec3],
        uv: Vec<[f32; 2]>,
    ) -> Self {
        Self {
            positions_in_world: positions_in_world
                .iter()
                .map(|p| p.as_vec3().to_array())
                .collect(),
            normals_in_world: normals_in_world
                .iter()
                .map(|n| n.as_vec3().to_array())
                .collect(),
            uv,
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.positions_in_world.len()
    }

    pub fn positions_vec3(&self) -> Vec<Vec3> {
        self.positions_in_world
            .iter()
            .map(|p| Vec3::from_array(*p))
            .collect()
    }
}
