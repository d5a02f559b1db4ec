//! Pipelines and GPU buffers for the head's meshes. Pipelines are created
//! once. The scene is a list of named objects (the face, and parts such as
//! eyeballs or teeth), each with its own triangle and edge index buffers
//! (made when its topology changes), vertex buffer (uploaded only when
//! [`MeshRenderer::set_object_vertices`] is called with a new mesh) and
//! texture (bound in its own bind group).

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::render_mesh::{RenderMesh, ShadingMode};
use super::surface_texture::{surface_bind_group, upload_texture};
use super::target::{COLOUR_FORMAT, DEPTH_FORMAT, SAMPLE_COUNT};
use super::{GpuContext, OffscreenTarget, OrbitCamera, RenderError};

/// The WGSL sources (also validated by the tests).
pub const MESH_SHADER: &str = include_str!("../../shaders/mesh.wgsl");
pub const MARKER_SHADER: &str = include_str!("../../shaders/markers.wgsl");

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuVertex {
    position_in_world: [f32; 3],
    normal_in_world: [f32; 3],
    uv: [f32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    clip_from_world: [[f32; 4]; 4],
    eye_in_world: [f32; 4],
    light_dir_in_world: [f32; 4],
    params: [f32; 4],
}

/// Radius of a landmark marker in pixels.
pub const MARKER_RADIUS_PX: f32 = 4.0;

/// The object the single-mesh calls ([`MeshRenderer::set_topology`],
/// [`MeshRenderer::set_vertices`], [`MeshRenderer::set_texture`]) address.
pub const DEFAULT_OBJECT: &str = "face";

/// One named object on the GPU: its index buffers, vertices and texture.
struct GpuObject {
    name: String,
    triangle_indices: Option<(wgpu::Buffer, u32)>,
    edge_indices: Option<(wgpu::Buffer, u32)>,
    vertices: Option<(wgpu::Buffer, usize)>,
    /// Globals, this object's texture and the sampler.
    bind_group: wgpu::BindGroup,
}

pub struct MeshRenderer {
    surface_pipeline: wgpu::RenderPipeline,
    wire_fill_pipeline: wgpu::RenderPipeline,
    edge_pipeline: wgpu::RenderPipeline,
    marker_pipeline: wgpu::RenderPipeline,
    surface_layout: wgpu::BindGroupLayout,
    marker_bind_group: wgpu::BindGroup,
    globals: wgpu::Buffer,
    sampler: wgpu::Sampler,
    /// The texture of an object that has none of its own yet.
    blank_texture_view: wgpu::TextureView,
    /// Drawn in this order.
    objects: Vec<GpuObject>,
    markers: Option<(wgpu::Buffer, u32)>,
    vertex_uploads: u64,
    texture_uploads: u64,
    /// Background colour (linear RGB).
    pub background: [f64; 3],
}

impl MeshRenderer {
    pub fn new(gpu: &GpuContext) -> Self {
        let device = &gpu.device;
        let mesh_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mesh.wgsl"),
            source: wgpu::ShaderSource::Wgsl(MESH_SHADER.into()),
        });
        let marker_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("markers.wgsl"),
            source: wgpu::ShaderSource::Wgsl(MARKER_SHADER.into()),
        });
        let globals_entry = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let surface_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mesh globals + texture"),
            entries: &[
                globals_entry,
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let marker_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("marker globals"),
            entries: &[globals_entry],
        });
        let surface_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("mesh"),
                bind_group_layouts: &[Some(&surface_layout)],
                immediate_size: 0,
            });
        let marker_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("markers"),
                bind_group_layouts: &[Some(&marker_layout)],
                immediate_size: 0,
            });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
        };
        let marker_layout_buffer = wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
        };
        let depth = |compare, bias: wgpu::DepthBiasState| {
            Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(compare),
                stencil: wgpu::StencilState::default(),
                bias,
            })
        };
        let colour_target = [Some(wgpu::ColorTargetState {
            format: COLOUR_FORMAT,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let multisample = wgpu::MultisampleState {
            count: SAMPLE_COUNT,
            mask: !0,
            alpha_to_coverage_enabled: false,
        };
        let pipeline = |label,
                        layout: &wgpu::PipelineLayout,
                        module: &wgpu::ShaderModule,
                        (vs, fs): (&str, &str),
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology,
                        depth_stencil| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil,
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &colour_target,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let surface_pipeline = pipeline(
            "mesh surface",
            &surface_pipeline_layout,
            &mesh_module,
            ("vs_surface", "fs_surface"),
            &[Some(vertex_layout.clone())],
            wgpu::PrimitiveTopology::TriangleList,
            depth(wgpu::CompareFunction::Less, Default::default()),
        );
        // Pushed back so that the edges drawn over it pass the depth test.
        let wire_fill_pipeline = pipeline(
            "mesh wireframe fill",
            &surface_pipeline_layout,
            &mesh_module,
            ("vs_surface", "fs_surface"),
            &[Some(vertex_layout.clone())],
            wgpu::PrimitiveTopology::TriangleList,
            depth(
                wgpu::CompareFunction::Less,
                wgpu::DepthBiasState {
                    constant: 4,
                    slope_scale: 1.5,
                    clamp: 0.0,
                },
            ),
        );
        let edge_pipeline = pipeline(
            "mesh edges",
            &surface_pipeline_layout,
            &mesh_module,
            ("vs_edge", "fs_edge"),
            &[Some(vertex_layout.clone())],
            wgpu::PrimitiveTopology::LineList,
            depth(wgpu::CompareFunction::LessEqual, Default::default()),
        );
        let marker_pipeline = pipeline(
            "landmark markers",
            &marker_pipeline_layout,
            &marker_module,
            ("vs_marker", "fs_marker"),
            &[Some(marker_layout_buffer.clone())],
            wgpu::PrimitiveTopology::TriangleList,
            depth(wgpu::CompareFunction::Less, Default::default()),
        );
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mesh globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("caricature sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            // The unwraps wrap around in u: a seam's copies lie past 1.
            address_mode_u: wgpu::AddressMode::Repeat,
            ..Default::default()
        });
        let blank = image::RgbaImage::from_pixel(1, 1, image::Rgba([200, 170, 150, 255]));
        let blank_texture_view = upload_texture(gpu, &blank);
        let marker_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("marker globals"),
            layout: &marker_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        Self {
            surface_pipeline,
            wire_fill_pipeline,
            edge_pipeline,
            marker_pipeline,
            surface_layout,
            marker_bind_group,
            globals,
            sampler,
            blank_texture_view,
            objects: Vec::new(),
            markers: None,
            vertex_uploads: 0,
            texture_uploads: 0,
            background: [0.045, 0.05, 0.06],
        }
    }

    /// Sets the default object's triangles (and the unique edges for the
    /// wireframe).
    pub fn set_topology(&mut self, gpu: &GpuContext, triangles: &[[u32; 3]]) {
        self.set_object_topology(gpu, DEFAULT_OBJECT, triangles);
    }

    /// Uploads the default object's vertices.
    pub fn set_vertices(&mut self, gpu: &GpuContext, mesh: &RenderMesh) -> Result<(), RenderError> {
        self.set_object_vertices(gpu, DEFAULT_OBJECT, mesh)
    }

    /// The default object's texture (sRGB RGBA8).
    pub fn set_texture(&mut self, gpu: &GpuContext, image: &image::RgbaImage) {
        self.set_object_texture(gpu, DEFAULT_OBJECT, image);
    }

    /// The object named `name`, made (with no mesh and a blank texture) if
    /// it does not exist yet.
    fn object_mut(&mut self, gpu: &GpuContext, name: &str) -> &mut GpuObject {
        let k = match self.objects.iter().position(|o| o.name == name) {
            Some(k) => k,
            None => {
                let bind_group = surface_bind_group(
                    &gpu.device,
                    &self.surface_layout,
                    &self.globals,
                    &self.blank_texture_view,
                    &self.sampler,
                );
                self.objects.push(GpuObject {
                    name: name.to_string(),
                    triangle_indices: None,
                    edge_indices: None,
                    vertices: None,
                    bind_group,
                });
                self.objects.len() - 1
            }
        };
        &mut self.objects[k]
    }

    /// Sets the triangles of the object `name` (and its wireframe edges).
    pub fn set_object_topology(&mut self, gpu: &GpuContext, name: &str, triangles: &[[u32; 3]]) {
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let mut edges: Vec<[u32; 2]> = triangles
            .iter()
            .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
            .map(|[a, b]| [a.min(b), a.max(b)])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let flat_edges: Vec<u32> = edges.iter().flatten().copied().collect();
        let buffer = |label, data: &[u32]| {
            gpu.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytemuck::cast_slice(data),
                    usage: wgpu::BufferUsages::INDEX,
                })
        };
        let triangle_indices = (buffer("triangles", &flat), flat.len() as u32);
        let edge_indices = (buffer("edges", &flat_edges), flat_edges.len() as u32);
        let object = self.object_mut(gpu, name);
        object.triangle_indices = Some(triangle_indices);
        object.edge_indices = Some(edge_indices);
    }

    /// Uploads the vertices of the object `name` (the only per-mesh
    /// upload). The vertex count must stay the one its topology indexes.
    pub fn set_object_vertices(
        &mut self,
        gpu: &GpuContext,
        name: &str,
        mesh: &RenderMesh,
    ) -> Result<(), RenderError> {
        let n = mesh.vertex_count();
        if mesh.normals_in_world.len() != n || mesh.uv.len() != n {
            return Err(RenderError::InvalidMesh(format!(
                "{name}: {n} positions, {} normals, {} texture coordinates",
                mesh.normals_in_world.len(),
                mesh.uv.len()
            )));
        }
        let vertices: Vec<GpuVertex> = (0..n)
            .map(|i| GpuVertex {
                position_in_world: mesh.positions_in_world[i],
                normal_in_world: mesh.normals_in_world[i],
                uv: mesh.uv[i],
            })
            .collect();
        let bytes: &[u8] = bytemuck::cast_slice(&vertices);
        let object = self.object_mut(gpu, name);
        match &object.vertices {
            Some((buffer, count)) if *count == n => gpu.queue.write_buffer(buffer, 0, bytes),
            _ => {
                let buffer = gpu
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("mesh vertices"),
                        contents: bytes,
                        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    });
                object.vertices = Some((buffer, n));
            }
        }
        self.vertex_uploads += 1;
        Ok(())
    }

    /// The texture of the object `name` (sRGB RGBA8), sampled in the
    /// textured mode where its vertices have coordinates.
    pub fn set_object_texture(&mut self, gpu: &GpuContext, name: &str, image: &image::RgbaImage) {
        let view = upload_texture(gpu, image);
        let bind_group = surface_bind_group(
            &gpu.device,
            &self.surface_layout,
            &self.globals,
            &view,
            &self.sampler,
        );
        self.object_mut(gpu, name).bind_group = bind_group;
        self.texture_uploads += 1;
    }

    /// Removes the object `name` (nothing if there is none).
    pub fn remove_object(&mut self, name: &str) {
        self.objects.retain(|o| o.name != name);
    }

    /// The objects' names, in drawing order.
    pub fn object_names(&self) -> Vec<&str> {
        self.objects.iter().map(|o| o.name.as_str()).collect()
    }

    /// How many times vertex data was uploaded.
    pub fn vertex_upload_count(&self) -> u64 {
        self.vertex_uploads
    }

    /// How many times a texture was uploaded.
    pub fn texture_upload_count(&self) -> u64 {
        self.texture_uploads
    }

    /// The points to mark (the landmark vertices), in world space.
    pub fn set_markers(&mut self, gpu: &GpuContext, markers_in_world: &[[f32; 3]]) {
        if markers_in_world.is_empty() {
            self.markers = None;
            return;
        }
        let buffer = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("landmark markers"),
                contents: bytemuck::cast_slice(markers_in_world),
                usage: wgpu::BufferUsages::VERTEX,
            });
        self.markers = Some((buffer, markers_in_world.len() as u32));
    }

    /// Whether some object has triangles and vertices to draw.
    pub fn has_mesh(&self) -> bool {
        self.objects
            .iter()
            .any(|o| o.vertices.is_some() && o.triangle_indices.is_some())
    }

    /// Draws into `target` and submits the work.
    pub fn render(
        &self,
        gpu: &GpuContext,
        target: &OffscreenTarget,
        camera: &OrbitCamera,
        mode: ShadingMode,
    ) {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("viewport"),
            });
        self.encode(gpu, &mut encoder, target, camera, mode);
        gpu.queue.submit(std::iter::once(encoder.finish()));
    }

    /// Records the render pass into `encoder` (the uniforms are written
    /// through the queue, so submit before drawing with another camera).
    pub fn encode(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        target: &OffscreenTarget,
        camera: &OrbitCamera,
        mode: ShadingMode,
    ) {
        let [width, height] = target.size_px();
        let eye = camera.eye_in_world();
        // Key light above and to the viewer's left of the camera.
        let view = camera.view_from_world();
        let right = Vec3::new(view.x_axis.x, view.y_axis.x, view.z_axis.x);
        let up = Vec3::new(view.x_axis.y, view.y_axis.y, view.z_axis.y);
        let to_eye = (eye - camera.target_in_world).normalize_or(Vec3::Z);
        let light = (to_eye + 0.6 * up - 0.5 * right).normalize();
        let globals = Globals {
            clip_from_world: camera.clip_from_world(target.aspect()).to_cols_array_2d(),
            eye_in_world: eye.extend(1.0).to_array(),
            light_dir_in_world: light.extend(0.0).to_array(),
            params: [
                mode.shader_value(),
                MARKER_RADIUS_PX,
                width as f32,
                height as f32,
            ],
        };
        gpu.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let [r, g, b] = self.background;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewport"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target.msaa_colour_view(),
                depth_slice: None,
                resolve_target: Some(target.resolve_view()),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Discard,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: target.depth_view(),
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        for object in &self.objects {
            let (Some((vertices, _)), Some((triangles, triangle_count))) =
                (&object.vertices, &object.triangle_indices)
            else {
                continue;
            };
            pass.set_vertex_buffer(0, vertices.slice(..));
            pass.set_bind_group(0, &object.bind_group, &[]);
            if mode == ShadingMode::Wireframe {
                pass.set_pipeline(&self.wire_fill_pipeline);
            } else {
                pass.set_pipeline(&self.surface_pipeline);
            }
            pass.set_index_buffer(triangles.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..*triangle_count, 0, 0..1);
            if mode == ShadingMode::Wireframe
                && let Some((edges, edge_count)) = &object.edge_indices
            {
                pass.set_pipeline(&self.edge_pipeline);
                pass.set_index_buffer(edges.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..*edge_count, 0, 0..1);
            }
        }
        if let Some((markers, marker_count)) = &self.markers {
            pass.set_pipeline(&self.marker_pipeline);
            pass.set_bind_group(0, &self.marker_bind_group, &[]);
            pass.set_vertex_buffer(0, markers.slice(..));
            pass.draw(0..6, 0..*marker_count);
        }
    }
}
