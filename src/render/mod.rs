//! The wgpu mesh renderer, free of egui: an offscreen colour + depth target
//! with multisampling and a single-sample resolve texture, an orbit camera,
//! shaded / textured / wireframe modes, landmark markers and read-back to an
//! [`image::RgbaImage`]. The editor shows the resolve texture inside egui;
//! tests and evaluation tools use it headless through [`GpuContext::headless`].

pub mod camera;
pub mod gpu;
pub mod mesh_renderer;
pub mod render_mesh;
pub mod sheet;
mod surface_texture;
pub mod target;

pub use camera::{OrbitCamera, ViewPreset};
pub use gpu::GpuContext;
pub use mesh_renderer::MeshRenderer;
pub use render_mesh::{RenderMesh, ShadingMode};
pub use target::OffscreenTarget;

/// Errors of the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("no graphics adapter: {0}")]
    NoAdapter(String),
    #[error("cannot open the graphics device: {0}")]
    Device(String),
    #[error("reading the rendered image back failed: {0}")]
    ReadBack(String),
    #[error("mesh data is inconsistent: {0}")]
    InvalidMesh(String),
}
