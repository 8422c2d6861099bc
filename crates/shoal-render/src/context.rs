//! What every primitive builds with: the device and queue, the globals' bind group layout, the
//! formats and sample count of the frame, the one shader module, and a pipeline builder.

use std::sync::{Arc, Mutex};

use crate::Antialias;

/// The frame's colour format (its samples are resolved into a texture of the same format).
pub(crate) const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The scene pass's depth format.
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The shared state of one renderer.
pub(crate) struct Context {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// Group 0 of every pipeline: the globals (binding 0) and the glyph atlas (1, 2).
    pub globals_layout: wgpu::BindGroupLayout,
    /// Samples per pixel of the scene pass (the overlay pass has one).
    pub samples: u32,
    pipeline_layout: wgpu::PipelineLayout,
    shader: wgpu::ShaderModule,
    /// The first error wgpu reported on its own since the last frame.
    error: Arc<Mutex<Option<wgpu::Error>>>,
}

/// Which pass a pipeline draws in.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Pass {
    /// The scene: depth-tested (writing depth or not), `samples` per pixel.
    Scene { depth_write: bool },
    /// The overlay on the resolved frame: one sample, no depth.
    Overlay,
}

/// One pipeline: its shader entry points, vertex layout and fixed state.
pub(crate) struct PipelineSpec<'a> {
    pub label: &'static str,
    pub vs: &'static str,
    pub fs: &'static str,
    pub buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    pub topology: wgpu::PrimitiveTopology,
    pub cull: Option<wgpu::Face>,
    /// Alpha blending (otherwise the colour replaces what is there).
    pub blend: bool,
    pub pass: Pass,
}

impl Context {
    pub fn new(device: wgpu::Device, queue: wgpu::Queue, antialias: Antialias) -> Self {
        // wgpu reports validation errors to this handler (by default it panics); the next frame
        // returns the first one as an error.
        let error = Arc::new(Mutex::new(None::<wgpu::Error>));
        let slot = error.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut s) = slot.lock() {
                s.get_or_insert(e);
            }
        }));
        let globals_layout = globals_layout(&device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shoal-render"),
            bind_group_layouts: &[Some(&globals_layout)],
            immediate_size: 0,
        });
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shoal-render"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let samples = if antialias == Antialias::Msaa4 { 4 } else { 1 };
        Self { device, queue, globals_layout, samples, pipeline_layout, shader, error }
    }

    /// A render pipeline on the shared layout and shader.
    pub fn pipeline(&self, s: &PipelineSpec<'_>) -> wgpu::RenderPipeline {
        let (depth_stencil, samples) = match s.pass {
            Pass::Scene { depth_write } => (
                Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                self.samples,
            ),
            Pass::Overlay => (None, 1),
        };
        self.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(s.label),
            layout: Some(&self.pipeline_layout),
            vertex: wgpu::VertexState {
                module: &self.shader,
                entry_point: Some(s.vs),
                compilation_options: Default::default(),
                buffers: s.buffers,
            },
            primitive: wgpu::PrimitiveState { topology: s.topology, cull_mode: s.cull, ..Default::default() },
            depth_stencil,
            multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
            fragment: Some(wgpu::FragmentState {
                module: &self.shader,
                entry_point: Some(s.fs),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOUR_FORMAT,
                    blend: s.blend.then_some(wgpu::BlendState::ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// The first error wgpu reported since the last call, if any.
    pub fn take_error(&self) -> Option<wgpu::Error> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }
}

fn globals_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("globals"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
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
    })
}

/// A growable GPU vertex buffer, rewritten each frame.
pub(crate) struct Dynamic {
    buffer: wgpu::Buffer,
    capacity: u64,
    label: &'static str,
}

impl Dynamic {
    pub fn new(device: &wgpu::Device, label: &'static str, capacity: u64) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: capacity,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { buffer, capacity, label }
    }

    /// Writes `data` from the start (into a new buffer of the next power of two when it does not fit).
    pub fn write(&mut self, ctx: &Context, data: &[u8]) {
        let need = (data.len() as u64).max(4);
        if need > self.capacity {
            *self = Self::new(&ctx.device, self.label, need.next_power_of_two());
        }
        if !data.is_empty() {
            ctx.queue.write_buffer(&self.buffer, 0, data);
        }
    }

    /// The whole buffer.
    pub fn slice(&self) -> wgpu::BufferSlice<'_> {
        self.buffer.slice(..)
    }
}
