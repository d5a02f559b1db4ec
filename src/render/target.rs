//! The offscreen target: a multisampled colour buffer and depth buffer, and a
//! single-sample texture they resolve into. The resolve texture is
//! `Rgba8UnormSrgb` (the shaders write linear colour) with an `Rgba8Unorm`
//! view of the same bytes for egui, which samples gamma-space textures.

use std::sync::mpsc;

use super::{GpuContext, RenderError};

pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Samples per pixel of the colour and depth buffers.
pub const SAMPLE_COUNT: u32 = 4;

pub struct OffscreenTarget {
    size_px: [u32; 2],
    _msaa_colour: wgpu::Texture,
    msaa_colour_view: wgpu::TextureView,
    _depth: wgpu::Texture,
    depth_view: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    display_view: wgpu::TextureView,
}

impl OffscreenTarget {
    /// A target of `size_px` (each side clamped to 1..=8192).
    pub fn new(gpu: &GpuContext, size_px: [u32; 2]) -> Self {
        let size_px = [size_px[0].clamp(1, 8192), size_px[1].clamp(1, 8192)];
        let extent = wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        };
        let texture = |label, format, samples, usage, view_formats: &[wgpu::TextureFormat]| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats,
            })
        };
        let msaa_colour = texture(
            "viewport msaa colour",
            COLOUR_FORMAT,
            SAMPLE_COUNT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            &[],
        );
        let depth = texture(
            "viewport depth",
            DEPTH_FORMAT,
            SAMPLE_COUNT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            &[],
        );
        let resolve = texture(
            "viewport resolve",
            COLOUR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            &[DISPLAY_FORMAT],
        );
        let msaa_colour_view = msaa_colour.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());
        let resolve_view = resolve.create_view(&Default::default());
        let display_view = resolve.create_view(&wgpu::TextureViewDescriptor {
            label: Some("viewport display view"),
            format: Some(DISPLAY_FORMAT),
            ..Default::default()
        });
        Self {
            size_px,
            _msaa_colour: msaa_colour,
            msaa_colour_view,
            _depth: depth,
            depth_view,
            resolve,
            resolve_view,
            display_view,
        }
    }

    pub fn size_px(&self) -> [u32; 2] {
        self.size_px
    }

    pub fn aspect(&self) -> f32 {
        self.size_px[0] as f32 / self.size_px[1] as f32
    }

    pub(crate) fn msaa_colour_view(&self) -> &wgpu::TextureView {
        &self.msaa_colour_view
    }

    pub(crate) fn depth_view(&self) -> &wgpu::TextureView {
        &self.depth_view
    }

    pub(crate) fn resolve_view(&self) -> &wgpu::TextureView {
        &self.resolve_view
    }

    /// The resolved image as an `Rgba8Unorm` view (what egui samples).
    pub fn display_view(&self) -> &wgpu::TextureView {
        &self.display_view
    }

    /// Copies the resolved image to the CPU (blocks until the GPU is done).
    pub fn read_back(&self, gpu: &GpuContext) -> Result<image::RgbaImage, RenderError> {
        let [width, height] = self.size_px;
        let unpadded = width * 4;
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded = unpadded.div_ceil(align) * align;
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport read-back"),
            size: u64::from(padded) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("viewport read-back"),
            });
        encoder.copy_texture_to_buffer(
            self.resolve.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        let submission = gpu.queue.submit(std::iter::once(encoder.finish()));
        let slice = buffer.slice(..);
        let (sender, receiver) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = sender.send(r);
        });
        gpu.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: Some(std::time::Duration::from_secs(30)),
            })
            .map_err(|e| RenderError::ReadBack(e.to_string()))?;
        receiver
            .recv()
            .map_err(|e| RenderError::ReadBack(e.to_string()))?
            .map_err(|e| RenderError::ReadBack(e.to_string()))?;
        let mapped = slice
            .get_mapped_range()
            .map_err(|e| RenderError::ReadBack(e.to_string()))?;
        let mut pixels = Vec::with_capacity((unpadded * height) as usize);
        for row in mapped.chunks(padded as usize).take(height as usize) {
            pixels.extend_from_slice(&row[..unpadded as usize]);
        }
        drop(mapped);
        buffer.unmap();
        image::RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| RenderError::ReadBack("buffer size mismatch".into()))
    }
}
