//! Headless rendering of shoal runs with wgpu: a seabed grid tinted by its depth, each obstacle's
//! collision zone as a solid sphere inside its reaction zone's translucent shell, each vehicle's
//! hull in its attitude with its own colour and a white heading mark, fading trails, formation
//! targets, depth drop lines and a time/vehicle legend. It sees snapshots only (poses and
//! shapes), never a physics engine, so it renders a run live or from its recording.
//!
//! [`Renderer`] draws frames and reads them back (a ring of staging buffers keeps the GPU a frame
//! ahead of the read-back); [`video`] runs it on its own thread beside an encoder thread (PNG
//! files, or H.264 through an `ffmpeg` child process) and [`FrameClock`] picks the frames on
//! simulated time.

use std::collections::VecDeque;
use std::sync::mpsc;

use bytemuck::{Pod, Zeroable};
use nalgebra::{Matrix4, Translation3, UnitQuaternion};
use shoal_core::{HullShape, Quat, Vec3};

pub mod camera;
mod clock;
mod mesh;
mod text;
pub mod video;

pub use camera::{Camera, Pose, View};
pub use clock::FrameClock;

/// Why a frame could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU and no software adapter.
    #[error(
        "no GPU or software graphics adapter ({0}); on Debian/Ubuntu install the software Vulkan driver: apt-get install mesa-vulkan-drivers"
    )]
    NoAdapter(String),
    /// The adapter refused the device or a resource.
    #[error("the graphics device failed: {0}")]
    Device(String),
    /// The settings cannot be rendered.
    #[error("{0}")]
    Settings(String),
    /// `ffmpeg` is missing or failed.
    #[error("{0}")]
    Encoder(String),
    /// Writing a frame or the video failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// A vehicle as drawn.
#[derive(Debug, Clone)]
pub struct VehicleLook {
    /// Its id (the legend).
    pub name: String,
    /// Its hull, body frame (x forward).
    pub hull: HullShape,
    /// Its formation offset δ_i, m: its target is the fleet's consensus point plus this.
    pub offset: Vec3,
    /// Draw it facing where it goes, not in its attitude (a plant without attitudes, such as the
    /// ideal one; point vehicles always face their motion).
    pub face_motion: bool,
}

/// An obstacle as drawn.
#[derive(Debug, Clone, Copy)]
pub struct ObstacleLook {
    /// Centre, m.
    pub centre: Vec3,
    /// Collision-zone radius r, m (a solid sphere).
    pub collision_radius: f64,
    /// Reaction-zone radius R, m (a translucent shell).
    pub reaction_radius: f64,
    /// Simulated time it appears, s.
    pub appear_at: f64,
}

/// What a scene holds, fixed for a run.
#[derive(Debug, Clone)]
pub struct Look {
    /// The legend's first line (e.g. the scenario's name and plant).
    pub title: String,
    /// Vehicles in scenario order.
    pub vehicles: Vec<VehicleLook>,
    /// Obstacles.
    pub obstacles: Vec<ObstacleLook>,
    /// Where the vehicles start, m (frames the first view and places the seabed).
    pub start: Vec<Vec3>,
}

/// How frames are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// The camera.
    pub camera: Camera,
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    /// Trail length, s of simulated time (0: no trails).
    pub trail_s: f64,
    /// How edges are smoothed.
    pub antialias: Antialias,
}

/// How edges are smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Antialias {
    /// Four samples per pixel (none where the adapter cannot). On lavapipe it makes a frame
    /// about 3.4× slower than `Off` (BENCHMARKS.md).
    Msaa4,
    /// One sample per pixel.
    Off,
}

impl Antialias {
    /// Its name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Antialias::Msaa4 => "4x MSAA",
            Antialias::Off => "no anti-aliasing",
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            camera: Camera::Orbit { period_s: 120.0 },
            fov_deg: 50.0,
            trail_s: 30.0,
            antialias: Antialias::Msaa4,
        }
    }
}

/// The fleet at one simulated time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time, s.
    pub t: f64,
    /// Reference-point positions, m, in scenario order.
    pub positions: Vec<Vec3>,
    /// Attitudes, body to world.
    pub attitudes: Vec<Quat>,
}

/// One read-back frame: RGBA, 8 bits per channel, sRGB, rows top to bottom, no padding.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Frame number, from 0, in drawing order.
    pub index: u64,
    /// Simulated time shown, s.
    pub t: f64,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The pixels.
    pub rgba: Vec<u8>,
}

impl Frame {
    /// The RGBA value at pixel (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let k = 4 * (y as usize * self.width as usize + x as usize);
        [self.rgba[k], self.rgba[k + 1], self.rgba[k + 2], self.rgba[k + 3]]
    }
}

/// Colour of vehicle `i` (sRGB): ten distinct hues, then golden-ratio steps round the wheel.
pub fn vehicle_colour(i: usize) -> [f32; 3] {
    const TEN: [[f32; 3]; 10] = [
        [0.98, 0.75, 0.18],
        [0.95, 0.35, 0.55],
        [0.40, 0.85, 0.35],
        [0.70, 0.50, 0.98],
        [0.99, 0.55, 0.25],
        [0.35, 0.90, 0.90],
        [0.95, 0.95, 0.45],
        [0.85, 0.45, 0.85],
        [0.60, 0.95, 0.65],
        [0.98, 0.65, 0.65],
    ];
    if i < TEN.len() {
        return TEN[i];
    }
    let h = (i as f32 * 0.618_034).fract() * 6.0;
    let (s, v) = (0.65, 0.95);
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [r + v - c, g + v - c, b + v - c]
}

/// Colour of the obstacles' collision spheres (sRGB).
pub const OBSTACLE_COLOUR: [f32; 3] = [0.85, 0.22, 0.16];
/// Colour of the reaction shells (sRGB) and their opacity.
const SHELL_COLOUR: [f32; 3] = [0.95, 0.55, 0.30];
const SHELL_ALPHA: f32 = 0.3;
/// Water: the background and the fog (linear RGB).
const WATER: [f32; 3] = [0.012, 0.06, 0.11];

fn linear(c: [f32; 3]) -> [f32; 3] {
    c.map(|v| if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) })
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
    water: [f32; 4],
    floor: [f32; 4],
    screen: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Instance {
    model: [[f32; 4]; 4],
    colour: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct LineVertex {
    pos: [f32; 3],
    colour: [f32; 4],
}

/// Where one mesh sits in the shared vertex and index buffers.
#[derive(Debug, Clone, Copy)]
struct MeshRange {
    first_index: u32,
    count: u32,
    base_vertex: i32,
}

struct InFlight {
    slot: usize,
    index: u64,
    t: f64,
    submission: wgpu::SubmissionIndex,
    mapped: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

/// A growable GPU vertex buffer.
struct Dynamic {
    buffer: wgpu::Buffer,
    capacity: u64,
    label: &'static str,
}

impl Dynamic {
    fn new(device: &wgpu::Device, label: &'static str, capacity: u64) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: capacity,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { buffer, capacity, label }
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[u8]) {
        let need = (data.len() as u64).max(4);
        if need > self.capacity {
            *self = Self::new(device, self.label, need.next_power_of_two());
        }
        if !data.is_empty() {
            queue.write_buffer(&self.buffer, 0, data);
        }
    }
}

/// Frames in flight between drawing and read-back.
const RING: usize = 3;
/// Points kept per trail over its length: 150, fewer in a large fleet (the software
/// rasteriser's cost is per segment), never under 16.
fn trail_points(vehicles: usize) -> f64 {
    (40_000.0 / vehicles.max(1) as f64).clamp(16.0, 150.0)
}

/// On-screen radius, pixels, from which a sphere gets the fine mesh.
const FINE_SPHERE_PX: f64 = 24.0;

/// The offscreen renderer of one scene.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: String,
    settings: Settings,
    /// What the adapter allowed.
    antialias: Antialias,
    bind_group: wgpu::BindGroup,
    uniforms: wgpu::Buffer,
    floor_pipeline: wgpu::RenderPipeline,
    mesh_pipeline: wgpu::RenderPipeline,
    shell_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    text_pipeline: wgpu::RenderPipeline,
    /// The 4-sample target (MSAA).
    msaa_view: Option<wgpu::TextureView>,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    mesh_vertices: wgpu::Buffer,
    mesh_indices: wgpu::Buffer,
    meshes: Vec<MeshRange>,
    /// The unit sphere, fine and coarse.
    sphere: [MeshRange; 2],
    /// Vehicles drawn in groups sharing a mesh: (mesh, vehicle indices).
    groups: Vec<(usize, Vec<usize>)>,
    vehicle_instances: Dynamic,
    sphere_instances: Dynamic,
    shell_instances: Dynamic,
    lines: Dynamic,
    text: Dynamic,
    floor: wgpu::Buffer,
    atlas: text::Atlas,
    font_px: f32,
    // Scene state.
    look: Look,
    colours: Vec<[f32; 4]>,
    sizes: Vec<f64>,
    origin: Vec3,
    radius0: f64,
    floor_z: f64,
    floor_colour: [f32; 3],
    grid: f64,
    framing: camera::Framing,
    trails: Vec<VecDeque<(f64, Vec3)>>,
    headings: Vec<Quat>,
    /// The followed vehicle's last horizontal heading (kept while it points up or down).
    follow_heading: Vec3,
    gpu_error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    /// The previous frame's positions (empty before the first).
    last_positions: Vec<Vec3>,
    view: View,
    next_index: u64,
    // Read-back.
    row_bytes: u32,
    slots: Vec<wgpu::Buffer>,
    in_flight: VecDeque<InFlight>,
    // Scratch.
    scratch_lines: Vec<LineVertex>,
    scratch_text: Vec<text::TextVertex>,
    scratch_instances: Vec<Instance>,
}

fn model(p: &Vec3, q: &Quat, scale: f64, origin: &Vec3) -> [[f32; 4]; 4] {
    let m: Matrix4<f64> =
        Translation3::from(p - origin).to_homogeneous() * q.to_homogeneous() * Matrix4::new_scaling(scale);
    m.cast::<f32>().into()
}

fn f32x3(v: &Vec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// A round grid spacing near `x`: 1, 2 or 5 × 10^k m.
fn nice(x: f64) -> f64 {
    let p = 10f64.powf(x.max(1e-3).log10().floor());
    let m = x / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

/// The seabed's colour for its depth (sRGB): sand near the surface to dark blue-grey at 500 m.
fn seabed_colour(depth: f64) -> [f32; 3] {
    let s = ((1.0 + depth.max(0.0)).ln() / (501.0f64).ln()).clamp(0.0, 1.0) as f32;
    let (shallow, deep) = ([0.62, 0.58, 0.42], [0.16, 0.22, 0.30]);
    [0, 1, 2].map(|k| shallow[k] + (deep[k] - shallow[k]) * s)
}

impl Renderer {
    /// Opens the adapter (a GPU, or lavapipe on a machine without one) and builds the scene.
    pub fn new(look: Look, settings: Settings) -> Result<Self, RenderError> {
        check_settings(&look, &settings)?;
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::PRIMARY,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let adapter_name = format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type);
        let limits = wgpu::Limits::default().using_resolution(adapter.limits());
        if settings.width.max(settings.height) > limits.max_texture_dimension_2d {
            return Err(RenderError::Settings(format!(
                "a {}×{} frame is larger than the adapter's {} px limit",
                settings.width, settings.height, limits.max_texture_dimension_2d
            )));
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("shoal-render"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let format = wgpu::TextureFormat::Rgba8UnormSrgb;
        let msaa_ok = adapter.get_texture_format_features(format).flags.sample_count_supported(4)
            && adapter.get_texture_format_features(wgpu::TextureFormat::Depth32Float).flags.sample_count_supported(4);
        let antialias = if msaa_ok { settings.antialias } else { Antialias::Off };
        Self::build(device, queue, adapter_name, look, settings, antialias)
    }

    fn build(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter: String,
        mut look: Look,
        settings: Settings,
        antialias: Antialias,
    ) -> Result<Self, RenderError> {
        // A point has no attitude to show: it faces where it goes.
        for v in look.vehicles.iter_mut().filter(|v| v.hull == HullShape::Point) {
            v.face_motion = true;
        }
        let msaa = if antialias == Antialias::Msaa4 { 4 } else { 1 };
        let format = wgpu::TextureFormat::Rgba8UnormSrgb;
        let depth_format = wgpu::TextureFormat::Depth32Float;
        let size = wgpu::Extent3d { width: settings.width, height: settings.height, depth_or_array_layers: 1 };
        let target = |label, samples, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let resolve =
            target("frame", 1, format, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let resolve_view = resolve.create_view(&Default::default());
        let msaa_view = (msaa > 1).then(|| {
            target("frame (4 samples)", 4, format, wgpu::TextureUsages::RENDER_ATTACHMENT)
                .create_view(&Default::default())
        });
        let depth_view = target("depth", msaa, depth_format, wgpu::TextureUsages::RENDER_ATTACHMENT)
            .create_view(&Default::default());

        // Scene scale: the starting fleet and every obstacle.
        let mut framing = camera::Framing::empty();
        let sizes: Vec<f64> = look.vehicles.iter().map(|v| v.hull.bounding_radius()).collect();
        for (p, r) in look.start.iter().zip(&sizes) {
            framing.add(p, *r);
        }
        for o in &look.obstacles {
            framing.add(&o.centre, o.reaction_radius);
        }
        if look.start.is_empty() && look.obstacles.is_empty() {
            framing.add(&Vec3::zeros(), 1.0);
        }
        let origin = framing.centre();
        let radius0 = framing.radius();
        let point_radius = 0.012 * radius0;
        let sizes: Vec<f64> = sizes.iter().map(|&r| if r > 0.0 { r } else { point_radius }).collect();
        let floor_z = framing.min.z - (0.1 * radius0).max(0.5);
        let grid = nice(radius0 / 5.0);

        // Meshes: one per distinct hull, then the unit sphere.
        let mut hulls: Vec<&HullShape> = Vec::new();
        let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
        for (i, v) in look.vehicles.iter().enumerate() {
            let k = match hulls.iter().position(|h| **h == v.hull) {
                Some(k) => k,
                None => {
                    hulls.push(&v.hull);
                    groups.push((hulls.len() - 1, Vec::new()));
                    hulls.len() - 1
                }
            };
            groups[k].1.push(i);
        }
        let mut all = mesh::Mesh::default();
        let mut meshes = Vec::new();
        let mut add = |m: mesh::Mesh| {
            let r = MeshRange {
                first_index: all.indices.len() as u32,
                count: m.indices.len() as u32,
                base_vertex: all.vertices.len() as i32,
            };
            all.vertices.extend(m.vertices);
            all.indices.extend(m.indices);
            r
        };
        for h in &hulls {
            meshes.push(add(mesh::hull(h, point_radius as f32)));
        }
        let sphere = [add(mesh::unit_sphere(false)), add(mesh::unit_sphere(true))];
        let buffer = |label, contents: &[u8], usage| {
            use wgpu::util::DeviceExt;
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let mesh_vertices = buffer("mesh vertices", bytemuck::cast_slice(&all.vertices), wgpu::BufferUsages::VERTEX);
        let mesh_indices = buffer("mesh indices", bytemuck::cast_slice(&all.indices), wgpu::BufferUsages::INDEX);
        let h = floor_z as f32 - origin.z as f32;
        let e = (4.0 * radius0) as f32;
        let floor_quad: [[f32; 3]; 6] = [[-e, -e, h], [e, -e, h], [e, e, h], [-e, -e, h], [e, e, h], [-e, e, h]];
        let floor = buffer(
            "seabed",
            bytemuck::cast_slice(&floor_quad),
            wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        );
        // wgpu reports validation errors to this handler (by default it panics); the next frame
        // returns the first one as an error.
        let gpu_error = std::sync::Arc::new(std::sync::Mutex::new(None::<String>));
        {
            let slot = gpu_error.clone();
            device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
                if let Ok(mut s) = slot.lock() {
                    s.get_or_insert_with(|| e.to_string());
                }
            }));
        }

        // The legend's atlas.
        let font_px = (18.0 * settings.height as f32 / 720.0).max(10.0);
        let atlas = text::Atlas::new(font_px).map_err(RenderError::Settings)?;
        let atlas_texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("glyphs"),
            size: wgpu::Extent3d { width: atlas.width, height: atlas.height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &atlas_texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &atlas.pixels,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(atlas.width), rows_per_image: None },
            wgpu::Extent3d { width: atlas.width, height: atlas.height, depth_or_array_layers: 1 },
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("glyphs"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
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
        });
        let atlas_view = atlas_texture.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&atlas_view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&sampler) },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shoal-render"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shoal-render"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });

        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32];
        let instance_attrs =
            wgpu::vertex_attr_array![3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4, 7 => Float32x4];
        let mesh_buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: size_of::<mesh::Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &mesh_attrs,
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: size_of::<Instance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &instance_attrs,
            }),
        ];
        let floor_attrs = wgpu::vertex_attr_array![0 => Float32x3];
        let floor_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &floor_attrs,
        })];
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let line_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attrs,
        })];
        let text_attrs = wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Float32x4];
        let text_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<text::TextVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &text_attrs,
        })];
        struct Spec<'a> {
            label: &'static str,
            vs: &'static str,
            fs: &'static str,
            buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
            topology: wgpu::PrimitiveTopology,
            cull: Option<wgpu::Face>,
            blend: bool,
            depth_write: bool,
            depth_test: bool,
            /// Drawn in the scene pass (depth, samples) or in the overlay pass after it.
            overlay: bool,
        }
        let make = |s: Spec<'_>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(s.label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(s.vs),
                    compilation_options: Default::default(),
                    buffers: s.buffers,
                },
                primitive: wgpu::PrimitiveState { topology: s.topology, cull_mode: s.cull, ..Default::default() },
                depth_stencil: (!s.overlay).then(|| wgpu::DepthStencilState {
                    format: depth_format,
                    depth_write_enabled: Some(s.depth_write),
                    depth_compare: Some(if s.depth_test {
                        wgpu::CompareFunction::Less
                    } else {
                        wgpu::CompareFunction::Always
                    }),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: if s.overlay { 1 } else { msaa }, ..Default::default() },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(s.fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: s.blend.then_some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let tri = wgpu::PrimitiveTopology::TriangleList;
        let floor_pipeline = make(Spec {
            label: "seabed",
            vs: "vs_floor",
            fs: "fs_floor",
            buffers: &floor_buffers,
            topology: tri,
            cull: None,
            blend: false,
            depth_write: true,
            depth_test: true,
            overlay: false,
        });
        let mesh_pipeline = make(Spec {
            label: "hulls and spheres",
            vs: "vs_mesh",
            fs: "fs_mesh",
            buffers: &mesh_buffers,
            topology: tri,
            cull: Some(wgpu::Face::Back),
            blend: false,
            depth_write: true,
            depth_test: true,
            overlay: false,
        });
        let shell_pipeline = make(Spec {
            label: "reaction shells",
            vs: "vs_mesh",
            fs: "fs_shell",
            buffers: &mesh_buffers,
            topology: tri,
            cull: Some(wgpu::Face::Back),
            blend: true,
            depth_write: false,
            depth_test: true,
            overlay: false,
        });
        let line_pipeline = make(Spec {
            label: "lines",
            vs: "vs_line",
            fs: "fs_line",
            buffers: &line_buffers,
            topology: wgpu::PrimitiveTopology::LineList,
            cull: None,
            blend: true,
            depth_write: false,
            depth_test: true,
            overlay: false,
        });
        let text_pipeline = make(Spec {
            label: "legend",
            vs: "vs_text",
            fs: "fs_text",
            buffers: &text_buffers,
            topology: tri,
            cull: None,
            blend: true,
            depth_write: false,
            depth_test: false,
            overlay: true,
        });

        let row_bytes =
            (4 * settings.width).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let slots = (0..RING)
            .map(|_| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("read-back"),
                    size: row_bytes as u64 * settings.height as u64,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                })
            })
            .collect();
        let n = look.vehicles.len();
        let m = look.obstacles.len();
        let inst = size_of::<Instance>() as u64;
        let vehicle_instances = Dynamic::new(&device, "vehicle instances", inst * n.max(1) as u64);
        let sphere_instances = Dynamic::new(&device, "collision spheres", inst * m.max(1) as u64);
        let shell_instances = Dynamic::new(&device, "reaction shells", inst * m.max(1) as u64);
        let lines = Dynamic::new(&device, "lines", 1 << 16);
        let text = Dynamic::new(&device, "legend", 1 << 14);
        let colours = (0..n)
            .map(|i| {
                let c = linear(vehicle_colour(i));
                [c[0], c[1], c[2], 1.0]
            })
            .collect();
        let view = View {
            pose: Pose { eye: origin + Vec3::new(0.0, -3.0 * radius0, radius0), target: origin },
            fov_y: settings.fov_deg.to_radians(),
            width: settings.width,
            height: settings.height,
            near: 0.01,
            far: 1e4,
        };
        let headings = look.vehicles.iter().map(|_| Quat::identity()).collect();
        Ok(Self {
            device,
            queue,
            adapter,
            settings,
            antialias,
            bind_group,
            uniforms,
            floor_pipeline,
            mesh_pipeline,
            shell_pipeline,
            line_pipeline,
            text_pipeline,
            msaa_view,
            resolve,
            resolve_view,
            depth_view,
            mesh_vertices,
            mesh_indices,
            meshes,
            sphere,
            groups,
            vehicle_instances,
            sphere_instances,
            shell_instances,
            lines,
            text,
            floor,
            atlas,
            font_px,
            colours,
            sizes,
            origin,
            radius0,
            floor_z,
            floor_colour: seabed_colour(-floor_z),
            grid,
            framing,
            trails: vec![VecDeque::new(); n],
            headings,
            follow_heading: Vec3::x(),
            gpu_error,
            last_positions: Vec::new(),
            view,
            next_index: 0,
            row_bytes,
            slots,
            in_flight: VecDeque::new(),
            scratch_lines: Vec::new(),
            scratch_text: Vec::new(),
            scratch_instances: Vec::new(),
            look,
        })
    }

    /// The adapter in use, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)".
    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    /// The anti-aliasing in use.
    pub fn antialias(&self) -> Antialias {
        self.antialias
    }

    /// The camera of the last frame drawn.
    pub fn view(&self) -> View {
        self.view
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Draws `snap` and queues its read-back; returns the oldest frame when the ring was full.
    /// Frames come back in drawing order.
    pub fn draw(&mut self, snap: &Snapshot) -> Result<Option<Frame>, RenderError> {
        let ready = if self.in_flight.len() == RING { Some(self.take_oldest()?) } else { None };
        let busy: Vec<usize> = self.in_flight.iter().map(|f| f.slot).collect();
        let slot = (0..RING).find(|s| !busy.contains(s)).unwrap_or(0);
        let index = self.next_index;
        let submission = self.encode(snap, Some(slot))?;
        let (tx, rx) = mpsc::channel();
        self.slots[slot].slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.in_flight.push_back(InFlight { slot, index, t: snap.t, submission, mapped: rx });
        Ok(ready)
    }

    /// Every frame still in flight, in order.
    pub fn finish(&mut self) -> Result<Vec<Frame>, RenderError> {
        let mut out = Vec::with_capacity(self.in_flight.len());
        while !self.in_flight.is_empty() {
            out.push(self.take_oldest()?);
        }
        Ok(out)
    }

    /// Draws `snap` and waits for it, without reading it back (the render-only benchmark).
    pub fn draw_only(&mut self, snap: &Snapshot) -> Result<(), RenderError> {
        let s = self.encode(snap, None)?;
        self.wait(s)
    }

    /// Advances the scene to `snap` (trails, framing, camera) without drawing it: a frame left out.
    pub fn skip(&mut self, snap: &Snapshot) -> Result<(), RenderError> {
        self.advance(snap)
    }

    /// Draws `snap` and returns its frame (waits for everything in flight).
    pub fn capture(&mut self, snap: &Snapshot) -> Result<Frame, RenderError> {
        let mut frames = self.finish()?;
        frames.extend(self.draw(snap)?);
        frames.extend(self.finish()?);
        frames.pop().ok_or_else(|| RenderError::Device("no frame came back".into()))
    }

    fn wait(&self, s: wgpu::SubmissionIndex) -> Result<(), RenderError> {
        self.device
            .poll(wgpu::PollType::Wait { submission_index: Some(s), timeout: None })
            .map(|_| ())
            .map_err(|e| RenderError::Device(e.to_string()))
    }

    fn take_oldest(&mut self) -> Result<Frame, RenderError> {
        let f = self.in_flight.pop_front().ok_or_else(|| RenderError::Device("no frame in flight".into()))?;
        self.wait(f.submission.clone())?;
        f.mapped
            .recv()
            .map_err(|_| RenderError::Device("the read-back was dropped".into()))?
            .map_err(|e| RenderError::Device(format!("read-back: {e}")))?;
        let (w, h) = (self.settings.width as usize, self.settings.height as usize);
        let mut rgba = Vec::with_capacity(4 * w * h);
        {
            let buffer = &self.slots[f.slot];
            let view = buffer.slice(..).get_mapped_range().map_err(|e| RenderError::Device(e.to_string()))?;
            for row in view.chunks_exact(self.row_bytes as usize).take(h) {
                rgba.extend_from_slice(&row[..4 * w]);
            }
        }
        self.slots[f.slot].unmap();
        Ok(Frame { index: f.index, t: f.t, width: w as u32, height: h as u32, rgba })
    }

    /// Advances the scene state to `snap` (framing, trails, headings, camera).
    fn advance(&mut self, snap: &Snapshot) -> Result<(), RenderError> {
        let n = self.look.vehicles.len();
        if snap.positions.len() != n || snap.attitudes.len() != n {
            return Err(RenderError::Settings(format!(
                "a snapshot of {} positions and {} attitudes for a scene of {n} vehicles",
                snap.positions.len(),
                snap.attitudes.len()
            )));
        }
        if let Some(i) = (0..n).find(|&i| {
            !snap.positions[i].iter().all(|c| c.is_finite()) || !snap.attitudes[i].coords.iter().all(|c| c.is_finite())
        }) {
            return Err(RenderError::Settings(format!(
                "vehicle {} has a non-finite pose at t = {} s",
                self.look.vehicles[i].name, snap.t
            )));
        }
        for (i, p) in snap.positions.iter().enumerate() {
            self.framing.add(p, self.sizes[i]);
        }
        for o in self.look.obstacles.iter().filter(|o| snap.t >= o.appear_at) {
            self.framing.add(&o.centre, o.reaction_radius);
        }
        // Vehicles that face their motion (points, a plant without attitudes).
        let step = self.settings.trail_s / trail_points(n);
        for i in 0..n {
            let p = snap.positions[i];
            if self.look.vehicles[i].face_motion {
                if let Some(last) = self.last_positions.get(i) {
                    let d = p - last;
                    if d.norm() > 1e-9 {
                        let yaw = d.y.atan2(d.x);
                        let pitch = -(d.z / d.norm()).clamp(-1.0, 1.0).asin();
                        self.headings[i] = UnitQuaternion::from_euler_angles(0.0, pitch, yaw);
                    }
                }
            } else {
                self.headings[i] = snap.attitudes[i];
            }
            let trail = &mut self.trails[i];
            if self.settings.trail_s > 0.0 && trail.back().is_none_or(|(t, _)| snap.t - t >= step) {
                trail.push_back((snap.t, p));
            }
            while trail.front().is_some_and(|(t, _)| snap.t - t > self.settings.trail_s) {
                trail.pop_front();
            }
        }
        let aspect = self.settings.width as f64 / self.settings.height as f64;
        let fov_y = self.settings.fov_deg.to_radians();
        let follow = match self.settings.camera {
            Camera::Follow { vehicle } => {
                let fwd = self.headings[vehicle] * Vec3::x();
                let flat = Vec3::new(fwd.x, fwd.y, 0.0);
                if flat.norm() > 0.1 {
                    self.follow_heading = flat.normalize();
                }
                Some((snap.positions[vehicle], self.follow_heading, self.sizes[vehicle]))
            }
            _ => None,
        };
        let pose = camera::place(&self.settings.camera, snap.t, &self.framing, fov_y, aspect, follow);
        let reach = (pose.eye - self.framing.centre()).norm() + 6.0 * self.framing.radius().max(self.radius0);
        let d = (pose.target - pose.eye).norm();
        let far = reach.max(2.0 * d);
        let near = (0.01 * d).max(far * 2e-6).max(1e-4);
        self.view = View { pose, fov_y, width: self.settings.width, height: self.settings.height, near, far };
        self.last_positions.clear();
        self.last_positions.extend_from_slice(&snap.positions);
        Ok(())
    }

    /// Writes the per-frame buffers and submits the frame (and its copy into `slot`).
    fn encode(&mut self, snap: &Snapshot, slot: Option<usize>) -> Result<wgpu::SubmissionIndex, RenderError> {
        self.advance(snap)?;
        let o = self.origin;
        let vp = self.view.view_proj(&o);
        let eye = self.view.pose.eye - o;
        let light = Vec3::new(0.35, -0.45, 0.82).normalize();
        let globals = Globals {
            view_proj: vp.cast::<f32>().into(),
            eye: [eye.x as f32, eye.y as f32, eye.z as f32, 1.0],
            light: [light.x as f32, light.y as f32, light.z as f32, 0.35],
            water: [WATER[0], WATER[1], WATER[2], (0.08 / self.framing.radius()) as f32],
            floor: {
                let c = linear(self.floor_colour);
                [c[0], c[1], c[2], self.grid as f32]
            },
            screen: [self.settings.width as f32, self.settings.height as f32, 0.0, 0.0],
        };
        self.queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&globals));
        // The seabed under everything seen so far (its depth fixed at the start, its extent
        // following the framing).
        let (c, e) = (self.framing.centre() - o, 4.0 * self.framing.radius().max(self.radius0));
        let h = (self.floor_z - o.z) as f32;
        let (x0, x1, y0, y1) = ((c.x - e) as f32, (c.x + e) as f32, (c.y - e) as f32, (c.y + e) as f32);
        let quad: [[f32; 3]; 6] = [[x0, y0, h], [x1, y0, h], [x1, y1, h], [x0, y0, h], [x1, y1, h], [x0, y1, h]];
        self.queue.write_buffer(&self.floor, 0, bytemuck::cast_slice(&quad));

        // Vehicles, grouped by mesh.
        self.scratch_instances.clear();
        for (_, members) in &self.groups {
            for &i in members {
                let c = self.colours[i];
                let m = model(&snap.positions[i], &self.headings[i], 1.0, &o);
                self.scratch_instances.push(Instance { model: m, colour: c });
            }
        }
        self.vehicle_instances.write(&self.device, &self.queue, bytemuck::cast_slice(&self.scratch_instances));
        // Obstacles present now: solid spheres (fine ones first), and shells from far to near,
        // each with the mesh its size on screen asks for.
        let present: Vec<&ObstacleLook> = self.look.obstacles.iter().filter(|ob| snap.t >= ob.appear_at).collect();
        let px_per_rad = 0.5 * self.settings.height as f64 / (0.5 * self.view.fov_y).tan();
        let fine = |r: f64, d: f64| r / d.max(1e-9) * px_per_rad >= FINE_SPHERE_PX;
        let eye = self.view.pose.eye;
        let mut solids: Vec<(bool, &ObstacleLook)> =
            present.iter().map(|ob| (fine(ob.collision_radius, (ob.centre - eye).norm()), *ob)).collect();
        solids.sort_by_key(|(f, _)| !*f);
        let n_fine = solids.iter().filter(|(f, _)| *f).count() as u32;
        let oc = linear(OBSTACLE_COLOUR);
        self.scratch_instances.clear();
        for (_, ob) in &solids {
            let m = model(&ob.centre, &Quat::identity(), ob.collision_radius, &o);
            self.scratch_instances.push(Instance { model: m, colour: [oc[0], oc[1], oc[2], 1.0] });
        }
        self.sphere_instances.write(&self.device, &self.queue, bytemuck::cast_slice(&self.scratch_instances));
        let mut order: Vec<(f64, &ObstacleLook)> = present.iter().map(|ob| ((ob.centre - eye).norm(), *ob)).collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        let shell_fine: Vec<bool> = order.iter().map(|(d, ob)| fine(ob.reaction_radius, *d)).collect();
        let sc = linear(SHELL_COLOUR);
        self.scratch_instances.clear();
        for (_, ob) in &order {
            let m = model(&ob.centre, &Quat::identity(), ob.reaction_radius, &o);
            self.scratch_instances.push(Instance { model: m, colour: [sc[0], sc[1], sc[2], SHELL_ALPHA] });
        }
        self.shell_instances.write(&self.device, &self.queue, bytemuck::cast_slice(&self.scratch_instances));
        let n_obstacles = present.len() as u32;

        self.build_lines(snap);
        self.lines.write(&self.device, &self.queue, bytemuck::cast_slice(&self.scratch_lines));
        self.build_legend(snap);
        self.text.write(&self.device, &self.queue, bytemuck::cast_slice(&self.scratch_text));

        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        {
            let (view, resolve_target) = match &self.msaa_view {
                Some(v) => (v, Some(&self.resolve_view)),
                None => (&self.resolve_view, None),
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: WATER[0] as f64,
                            g: WATER[1] as f64,
                            b: WATER[2] as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_pipeline(&self.floor_pipeline);
            pass.set_vertex_buffer(0, self.floor.slice(..));
            pass.draw(0..6, 0..1);

            pass.set_pipeline(&self.mesh_pipeline);
            pass.set_vertex_buffer(0, self.mesh_vertices.slice(..));
            pass.set_index_buffer(self.mesh_indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.set_vertex_buffer(1, self.vehicle_instances.buffer.slice(..));
            let mut first = 0u32;
            for (k, members) in &self.groups {
                let r = self.meshes[*k];
                let count = members.len() as u32;
                pass.draw_indexed(r.first_index..r.first_index + r.count, r.base_vertex, first..first + count);
                first += count;
            }
            let [hi, lo] = self.sphere;
            if n_obstacles > 0 {
                pass.set_vertex_buffer(1, self.sphere_instances.buffer.slice(..));
                pass.draw_indexed(hi.first_index..hi.first_index + hi.count, hi.base_vertex, 0..n_fine);
                pass.draw_indexed(lo.first_index..lo.first_index + lo.count, lo.base_vertex, n_fine..n_obstacles);
            }
            if !self.scratch_lines.is_empty() {
                pass.set_pipeline(&self.line_pipeline);
                pass.set_vertex_buffer(0, self.lines.buffer.slice(..));
                pass.draw(0..self.scratch_lines.len() as u32, 0..1);
            }
            if n_obstacles > 0 {
                pass.set_pipeline(&self.shell_pipeline);
                pass.set_vertex_buffer(0, self.mesh_vertices.slice(..));
                pass.set_vertex_buffer(1, self.shell_instances.buffer.slice(..));
                // One instance at a time keeps the far-to-near order exact.
                for (k, f) in shell_fine.iter().enumerate() {
                    let s = if *f { hi } else { lo };
                    let k = k as u32;
                    pass.draw_indexed(s.first_index..s.first_index + s.count, s.base_vertex, k..k + 1);
                }
            }
        }
        {
            // The legend, on the one-sample frame (its glyphs carry their own coverage).
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("overlay"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.resolve_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            if !self.scratch_text.is_empty() {
                pass.set_pipeline(&self.text_pipeline);
                pass.set_vertex_buffer(0, self.text.buffer.slice(..));
                pass.draw(0..self.scratch_text.len() as u32, 0..1);
            }
        }
        if let Some(slot) = slot {
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.resolve,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.slots[slot],
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(self.row_bytes),
                        rows_per_image: Some(self.settings.height),
                    },
                },
                wgpu::Extent3d { width: self.settings.width, height: self.settings.height, depth_or_array_layers: 1 },
            );
        }
        self.next_index += 1;
        let submitted = self.queue.submit([enc.finish()]);
        if let Some(e) = self.gpu_error.lock().ok().and_then(|mut e| e.take()) {
            return Err(RenderError::Device(e));
        }
        Ok(submitted)
    }

    /// Trails (fading with age), formation targets (crosses) and depth drop lines.
    fn build_lines(&mut self, snap: &Snapshot) {
        let o = self.origin;
        let out = &mut self.scratch_lines;
        out.clear();
        let p32 = |p: &Vec3| f32x3(&(p - o));
        let n = snap.positions.len();
        let trail = self.settings.trail_s;
        for i in 0..n {
            let c = self.colours[i];
            let now = snap.positions[i];
            let pts = &self.trails[i];
            if trail > 0.0 {
                let mut prev: Option<(f64, Vec3)> = None;
                for &(t, p) in pts.iter().chain(std::iter::once(&(snap.t, now))) {
                    if let Some((t0, p0)) = prev {
                        let a = |t: f64| (0.9 * (1.0 - (snap.t - t) / trail)).clamp(0.0, 0.9) as f32;
                        out.push(LineVertex { pos: p32(&p0), colour: [c[0], c[1], c[2], a(t0)] });
                        out.push(LineVertex { pos: p32(&p), colour: [c[0], c[1], c[2], a(t)] });
                    }
                    prev = Some((t, p));
                }
            }
            // Down to the seabed, with a tick where it lands.
            let foot = Vec3::new(now.x, now.y, self.floor_z);
            let dim = [c[0], c[1], c[2], 0.35];
            out.push(LineVertex { pos: p32(&now), colour: dim });
            out.push(LineVertex { pos: p32(&foot), colour: dim });
            let s = 1.5 * self.sizes[i];
            for d in [Vec3::x(), Vec3::y()] {
                out.push(LineVertex { pos: p32(&(foot - s * d)), colour: [c[0], c[1], c[2], 0.8] });
                out.push(LineVertex { pos: p32(&(foot + s * d)), colour: [c[0], c[1], c[2], 0.8] });
            }
        }
        // Formation targets: the consensus point (mean of x_j − δ_j) plus each δ_i.
        if n > 0 {
            let centre =
                snap.positions.iter().zip(&self.look.vehicles).map(|(p, v)| p - v.offset).sum::<Vec3>() / n as f64;
            for i in 0..n {
                let c = self.colours[i];
                let target = centre + self.look.vehicles[i].offset;
                let s = 1.4 * self.sizes[i];
                for d in [Vec3::x(), Vec3::y(), Vec3::z()] {
                    out.push(LineVertex { pos: p32(&(target - s * d)), colour: [c[0], c[1], c[2], 0.95] });
                    out.push(LineVertex { pos: p32(&(target + s * d)), colour: [c[0], c[1], c[2], 0.95] });
                }
            }
        }
    }

    /// Top left: the title and the simulated time; top right: each vehicle's colour and id.
    fn build_legend(&mut self, snap: &Snapshot) {
        let a = &self.atlas;
        let out = &mut self.scratch_text;
        out.clear();
        let pad = (0.5 * self.font_px).round();
        let white = [0.95, 0.95, 0.95, 1.0];
        let panel = [0.0, 0.0, 0.0, 0.45];
        let clock = format!("t = {:.2} s", snap.t);
        let w = a.width_of(&self.look.title).max(a.width_of(&clock));
        a.rect(out, [pad * 0.5, pad * 0.5, pad * 1.5 + w, pad * 1.5 + 2.0 * a.line], panel);
        a.text(out, pad, pad, &self.look.title, white);
        a.text(out, pad, pad + a.line, &clock, white);
        const ROWS: usize = 10;
        let n = self.look.vehicles.len();
        let shown = if n > ROWS { ROWS - 1 } else { n };
        let mut rows: Vec<(Option<usize>, String)> =
            (0..shown).map(|i| (Some(i), self.look.vehicles[i].name.clone())).collect();
        if n > shown {
            rows.push((None, format!("+ {} more", n - shown)));
        }
        if rows.is_empty() {
            return;
        }
        let swatch = 0.7 * a.line;
        let w = rows.iter().map(|(_, s)| a.width_of(s)).fold(0.0, f32::max) + swatch + pad;
        let x0 = self.settings.width as f32 - pad - w;
        a.rect(
            out,
            [x0 - 0.5 * pad, pad * 0.5, self.settings.width as f32 - pad * 0.5, pad * 1.5 + rows.len() as f32 * a.line],
            panel,
        );
        for (k, (i, name)) in rows.iter().enumerate() {
            let y = pad + k as f32 * a.line;
            if let Some(i) = i {
                let c = vehicle_colour(*i);
                // The target encodes linear colours to sRGB, so the swatch is given in linear.
                let c = linear(c);
                let top = y + 0.5 * (a.line - swatch);
                a.rect(out, [x0, top, x0 + swatch, top + swatch], [c[0], c[1], c[2], 1.0]);
            }
            a.text(out, x0 + swatch + 0.5 * pad, y, name, white);
        }
    }
}

fn check_settings(look: &Look, s: &Settings) -> Result<(), RenderError> {
    if s.width < 16 || s.height < 16 || s.width > 8192 || s.height > 8192 {
        return Err(RenderError::Settings(format!("a {}×{} frame: each side must be 16..=8192 px", s.width, s.height)));
    }
    if !(s.fov_deg > 0.0 && s.fov_deg < 170.0) {
        return Err(RenderError::Settings(format!("field of view {} degrees: must be within (0, 170)", s.fov_deg)));
    }
    if !(s.trail_s >= 0.0 && s.trail_s.is_finite()) {
        return Err(RenderError::Settings(format!("trail {} s: must be >= 0", s.trail_s)));
    }
    if look.start.len() != look.vehicles.len() {
        return Err(RenderError::Settings("one start position per vehicle".into()));
    }
    match s.camera {
        Camera::Follow { vehicle } if vehicle >= look.vehicles.len() => {
            Err(RenderError::Settings(format!("the follow camera's vehicle {vehicle} does not exist")))
        }
        Camera::Orbit { period_s } if !(period_s > 0.0 && period_s.is_finite()) => {
            Err(RenderError::Settings(format!("orbit period {period_s} s: must be > 0")))
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_spacings_are_round() {
        assert_eq!(nice(0.9), 1.0);
        assert_eq!(nice(2.8), 2.0);
        assert_eq!(nice(40.0), 50.0);
        assert_eq!(nice(0.013), 0.01);
    }

    #[test]
    fn vehicle_colours_are_distinct_and_in_range() {
        let cs: Vec<[f32; 3]> = (0..1000).map(vehicle_colour).collect();
        assert!(cs.iter().flatten().all(|c| (0.0..=1.0).contains(c)));
        for i in 0..10 {
            for j in 0..i {
                let d: f32 = (0..3).map(|k| (cs[i][k] - cs[j][k]).abs()).sum();
                assert!(d > 0.2, "colours {i} and {j} look alike");
            }
        }
    }

    #[test]
    fn deeper_seabeds_are_darker() {
        let lum = |c: [f32; 3]| c[0] + c[1] + c[2];
        assert!(lum(seabed_colour(5.0)) > lum(seabed_colour(50.0)));
        assert!(lum(seabed_colour(50.0)) > lum(seabed_colour(400.0)));
    }
}
