//! The 3D viewport inside egui. The mesh is drawn by [`crate::render`] into
//! its own offscreen target (multisampled colour, depth buffer, resolved to
//! a single-sample texture) that is registered with egui-wgpu as a native
//! texture and shown as an image. It therefore looks the same in the window
//! and in egui_kittest, whose target is colour-only and single-sample. The
//! pass is recorded only when something changed (mesh, camera, mode, size),
//! and vertex data is uploaded only when a new mesh arrives.
//!
//! The scene is a list of named objects (the face first, then any parts the
//! export carries), each with its own texture: after a final fit these are
//! exactly the objects `caricature3d fit` writes, with the textures it
//! bakes; a preview during a drag moves the face and keeps its texture.

use std::sync::Arc;

use egui::{Color32, Rect, Sense, Vec2};

use super::solver_worker::ViewObject;
use crate::render::{
    GpuContext, MeshRenderer, OffscreenTarget, OrbitCamera, RenderMesh, ShadingMode, ViewPreset,
};

/// An object as the viewport shows it now.
#[derive(Clone)]
pub struct ShownObject {
    pub name: String,
    pub mesh: RenderMesh,
    pub triangles: Arc<Vec<[u32; 3]>>,
    /// The triangles drawn (the seam's copies in them).
    pub drawn_triangles: Arc<Vec<[u32; 3]>>,
    /// The texture uploaded for it (none: the blank one).
    pub texture: Option<Arc<image::RgbaImage>>,
}

pub struct Viewport {
    gpu: GpuContext,
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    renderer: MeshRenderer,
    target: Option<OffscreenTarget>,
    texture_id: Option<egui::TextureId>,
    pub camera: OrbitCamera,
    pub mode: ShadingMode,
    framed: bool,
    dirty: bool,
    renders: u64,
    last_rect: Rect,
    shown: Vec<ShownObject>,
}

impl Viewport {
    pub fn new(render_state: &egui_wgpu::RenderState) -> Self {
        let gpu = GpuContext::new(render_state.device.clone(), render_state.queue.clone());
        let renderer = MeshRenderer::new(&gpu);
        Self {
            gpu,
            egui_renderer: render_state.renderer.clone(),
            renderer,
            target: None,
            texture_id: None,
            camera: OrbitCamera::framing(glam::Vec3::ZERO, 12.0),
            mode: ShadingMode::Shaded,
            framed: false,
            dirty: true,
            renders: 0,
            last_rect: Rect::NOTHING,
            shown: Vec::new(),
        }
    }

    /// The face's triangles (once per space).
    pub fn set_topology(&mut self, triangles: &[[u32; 3]]) {
        self.renderer.set_topology(&self.gpu, triangles);
        self.dirty = true;
    }

    /// A new mesh for the face object alone, keeping its texture (the
    /// reference face before the first fit).
    pub fn set_mesh(
        &mut self,
        mesh: &RenderMesh,
        markers_in_world: &[[f32; 3]],
    ) -> Result<(), String> {
        self.renderer
            .set_vertices(&self.gpu, mesh)
            .map_err(|e| e.to_string())?;
        self.renderer.set_markers(&self.gpu, markers_in_world);
        self.frame_on(mesh);
        self.dirty = true;
        Ok(())
    }

    /// Shows exactly `objects` (uploads their vertices now; topology and
    /// textures only when they changed; an object without a texture keeps
    /// the one it has). Objects not in the list are removed. The first mesh
    /// frames the camera.
    pub fn set_objects(
        &mut self,
        objects: &[ViewObject],
        markers_in_world: &[[f32; 3]],
    ) -> Result<(), String> {
        let previous = std::mem::take(&mut self.shown);
        // Everything the renderer holds that is not in the list goes, the
        // reference face shown before the first fit included.
        let stale: Vec<String> = self
            .renderer
            .object_names()
            .into_iter()
            .filter(|name| !objects.iter().any(|o| o.name == *name))
            .map(str::to_string)
            .collect();
        for name in &stale {
            self.renderer.remove_object(name);
        }
        for object in objects {
            let before = previous.iter().find(|p| p.name == object.name);
            // Drawn with the texture's seam split, as the export writes it.
            let (drawn_mesh, drawn_triangles) = object.drawn();
            if before.is_none_or(|b| *b.drawn_triangles != *drawn_triangles) {
                self.renderer
                    .set_object_topology(&self.gpu, &object.name, &drawn_triangles);
            }
            self.renderer
                .set_object_vertices(&self.gpu, &object.name, &drawn_mesh)
                .map_err(|e| e.to_string())?;
            let kept = before.and_then(|b| b.texture.clone());
            let texture = match &object.texture {
                Some(t) if kept.as_ref().is_some_and(|k| Arc::ptr_eq(k, t)) => kept,
                Some(t) => {
                    self.renderer.set_object_texture(&self.gpu, &object.name, t);
                    Some(t.clone())
                }
                None => kept,
            };
            self.shown.push(ShownObject {
                name: object.name.clone(),
                mesh: object.mesh.clone(),
                triangles: object.triangles.clone(),
                drawn_triangles,
                texture,
            });
        }
        self.renderer.set_markers(&self.gpu, markers_in_world);
        if let Some(face) = objects.first() {
            self.frame_on(&face.mesh);
        }
        self.dirty = true;
        Ok(())
    }

    /// The names of the objects the renderer draws now, sorted.
    pub fn drawn_object_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .renderer
            .object_names()
            .into_iter()
            .map(str::to_string)
            .collect();
        names.sort();
        names
    }

    /// The objects shown now (after [`Viewport::set_objects`]).
    pub fn shown_objects(&self) -> &[ShownObject] {
        &self.shown
    }

    fn frame_on(&mut self, mesh: &RenderMesh) {
        if !self.framed {
            let mut camera = OrbitCamera::framing_points(&mesh.positions_vec3());
            camera.yaw_rad = self.camera.yaw_rad;
            camera.pitch_rad = self.camera.pitch_rad;
            self.camera = camera;
            self.framed = true;
        }
    }

    /// Frames the next mesh again (a new image).
    pub fn reframe(&mut self) {
        self.framed = false;
    }

    /// Drops the objects' textures (a new image: its textures come with its
    /// first final fit).
    pub fn clear_textures(&mut self) {
        let blank = image::RgbaImage::from_pixel(1, 1, image::Rgba([200, 170, 150, 255]));
        for shown in &mut self.shown {
            if shown.texture.take().is_some() {
                self.renderer
                    .set_object_texture(&self.gpu, &shown.name, &blank);
            }
        }
        self.dirty = true;
    }

    pub fn texture_upload_count(&self) -> u64 {
        self.renderer.texture_upload_count()
    }

    pub fn vertex_upload_count(&self) -> u64 {
        self.renderer.vertex_upload_count()
    }

    /// How many times the pass was drawn.
    pub fn render_count(&self) -> u64 {
        self.renders
    }

    /// The viewport's rectangle on the last frame.
    pub fn rect(&self) -> Rect {
        self.last_rect
    }

    pub fn set_view(&mut self, view: ViewPreset) {
        self.camera.set_view(view);
        self.dirty = true;
    }

    /// The offscreen image as last drawn (blocks on the GPU; for tests and
    /// screenshots).
    pub fn read_back(&self) -> Option<image::RgbaImage> {
        self.target
            .as_ref()
            .and_then(|t| t.read_back(&self.gpu).ok())
    }

    /// The buttons above the viewport.
    pub fn toolbar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            for (label, view) in [
                ("Front", ViewPreset::Front),
                ("Side", ViewPreset::Side),
                ("Three-quarter", ViewPreset::ThreeQuarter),
            ] {
                if ui.button(label).clicked() {
                    self.set_view(view);
                }
            }
            ui.separator();
            for (label, mode) in [
                ("Shaded", ShadingMode::Shaded),
                ("Textured", ShadingMode::Textured),
                ("Wireframe", ShadingMode::Wireframe),
            ] {
                if ui.selectable_label(self.mode == mode, label).clicked() {
                    self.mode = mode;
                    self.dirty = true;
                }
            }
        });
    }

    /// The 3D view in all the space `ui` gives: left drag orbits, right or
    /// middle drag pans, the wheel zooms.
    pub fn viewport_ui(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        self.last_rect = rect;
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            if d != Vec2::ZERO {
                self.camera.orbit(d.x, d.y);
                self.dirty = true;
            }
        }
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
        {
            let d = response.drag_delta();
            if d != Vec2::ZERO {
                self.camera.pan(d.x, d.y, rect.height());
                self.dirty = true;
            }
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta().y);
            if scroll != 0.0 {
                self.camera.zoom(scroll / 50.0);
                self.dirty = true;
            }
        }
        let pixels_per_point = ui.ctx().pixels_per_point();
        let size_px = [
            (rect.width() * pixels_per_point).round().max(1.0) as u32,
            (rect.height() * pixels_per_point).round().max(1.0) as u32,
        ];
        if self.target.as_ref().map(OffscreenTarget::size_px) != Some(size_px) {
            let target = OffscreenTarget::new(&self.gpu, size_px);
            let mut egui_renderer = self.egui_renderer.write();
            match self.texture_id {
                Some(id) => egui_renderer.update_egui_texture_from_wgpu_texture(
                    &self.gpu.device,
                    target.display_view(),
                    wgpu::FilterMode::Linear,
                    id,
                ),
                None => {
                    self.texture_id = Some(egui_renderer.register_native_texture(
                        &self.gpu.device,
                        target.display_view(),
                        wgpu::FilterMode::Linear,
                    ))
                }
            }
            self.target = Some(target);
            self.dirty = true;
        }
        if self.dirty
            && let Some(target) = &self.target
        {
            self.renderer
                .render(&self.gpu, target, &self.camera, self.mode);
            self.renders += 1;
            self.dirty = false;
        }
        if let Some(id) = self.texture_id {
            ui.painter_at(rect).image(
                id,
                rect,
                Rect::from_min_max(egui::Pos2::ZERO, egui::Pos2::new(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        if !self.renderer.has_mesh() {
            ui.painter_at(rect).text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "loading the face model…",
                egui::FontId::proportional(15.0),
                Color32::GRAY,
            );
        }
    }
}

impl Drop for Viewport {
    fn drop(&mut self) {
        if let Some(id) = self.texture_id.take() {
            self.egui_renderer.write().free_texture(&id);
        }
    }
}
