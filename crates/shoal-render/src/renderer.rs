//! [`Renderer`]: opens the device, builds the shared context and one primitive each for the
//! seabed, the solid meshes, the lines, the reaction shells and the legend; per frame it advances
//! the scene, updates each primitive and records them in that order, then copies the frame into
//! the read-back ring.

use crate::camera::View;
use crate::context::{COLOUR_FORMAT, Context, DEPTH_FORMAT};
use crate::globals::GlobalsBinding;
use crate::primitive::{Legend, Lines, Meshes, Seabed, Shells};
use crate::readback::{Readback, wait};
use crate::scene::Scene;
use crate::target::Target;
use crate::types::check_settings;
use crate::{Antialias, Frame, GpuError, Look, RenderError, Settings, Snapshot};

/// The offscreen renderer of one scene.
pub struct Renderer {
    ctx: Context,
    adapter: String,
    /// What the adapter allowed.
    antialias: Antialias,
    scene: Scene,
    globals: GlobalsBinding,
    target: Target,
    seabed: Seabed,
    meshes: Meshes,
    lines: Lines,
    shells: Shells,
    legend: Legend,
    readback: Readback,
    next_index: u64,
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
        .map_err(RenderError::NoAdapter)?;
        let info = adapter.get_info();
        let adapter_name = format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type);
        let (device, queue) = open_device(&adapter, &settings)?;
        let msaa_ok = [COLOUR_FORMAT, DEPTH_FORMAT]
            .iter()
            .all(|f| adapter.get_texture_format_features(*f).flags.sample_count_supported(4));
        let antialias = if msaa_ok { settings.antialias } else { Antialias::Off };
        Self::build(Context::new(device, queue, antialias), adapter_name, look, settings, antialias)
    }

    fn build(
        ctx: Context,
        adapter: String,
        look: Look,
        settings: Settings,
        antialias: Antialias,
    ) -> Result<Self, RenderError> {
        let scene = Scene::new(look, settings);
        let legend = Legend::new(&ctx, settings.height)?;
        let globals = GlobalsBinding::new(&ctx, legend.glyphs());
        let meshes = Meshes::new(&ctx, &scene);
        Ok(Self {
            target: Target::new(&ctx, settings.width, settings.height),
            seabed: Seabed::new(&ctx, &scene),
            shells: Shells::new(&ctx, &scene, meshes.geometry()),
            lines: Lines::new(&ctx, &scene),
            readback: Readback::new(&ctx.device, settings.width, settings.height),
            meshes,
            legend,
            globals,
            scene,
            ctx,
            adapter,
            antialias,
            next_index: 0,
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
        self.scene.view
    }

    /// The settings.
    /// Adds an event to the scene (kept in time order): a live run's violation as it is found.
    pub fn add_event(&mut self, e: crate::Event) {
        let events = &mut self.scene.look.events;
        let k = events.partition_point(|x| x.t <= e.t);
        events.insert(k, e);
    }

    pub fn settings(&self) -> &Settings {
        &self.scene.settings
    }

    /// Draws `snap` and queues its read-back; returns the oldest frame when the ring was full.
    /// Frames come back in drawing order.
    pub fn draw(&mut self, snap: &Snapshot) -> Result<Option<Frame>, RenderError> {
        let ready = if self.readback.is_full() { self.readback.take_oldest(&self.ctx.device)? } else { None };
        let slot = self.readback.free_slot();
        let index = self.next_index;
        let submission = self.encode(snap, Some(slot))?;
        self.readback.map(slot, index, snap.t, submission);
        Ok(ready)
    }

    /// Every frame still in flight, in order.
    pub fn finish(&mut self) -> Result<Vec<Frame>, RenderError> {
        let mut out = Vec::new();
        while let Some(f) = self.readback.take_oldest(&self.ctx.device)? {
            out.push(f);
        }
        Ok(out)
    }

    /// Draws `snap` and waits for it, without reading it back (the render-only benchmark).
    pub fn draw_only(&mut self, snap: &Snapshot) -> Result<(), RenderError> {
        let s = self.encode(snap, None)?;
        wait(&self.ctx.device, s)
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

    /// Advances the scene state to `snap` (framing, headings, camera, trails).
    fn advance(&mut self, snap: &Snapshot) -> Result<(), RenderError> {
        self.scene.advance(snap)?;
        self.lines.record(&self.scene.settings, snap);
        Ok(())
    }

    /// Updates each primitive, records the frame (and its copy into `slot`) and submits it.
    fn encode(&mut self, snap: &Snapshot, slot: Option<usize>) -> Result<wgpu::SubmissionIndex, RenderError> {
        self.advance(snap)?;
        let (ctx, scene) = (&self.ctx, &self.scene);
        self.globals.write(ctx, scene, self.seabed.shading());
        self.seabed.update(ctx, scene);
        self.meshes.update(ctx, scene, snap);
        self.shells.update(ctx, scene, snap);
        self.lines.update(ctx, scene, snap);
        self.legend.update(ctx, scene, snap);
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        {
            let mut pass = self.target.scene_pass(&mut enc);
            pass.set_bind_group(0, self.globals.bind_group(), &[]);
            self.seabed.draw(&mut pass);
            self.meshes.draw(&mut pass);
            self.lines.draw(&mut pass);
            self.shells.draw(&mut pass);
        }
        {
            let mut pass = self.target.overlay_pass(&mut enc);
            pass.set_bind_group(0, self.globals.bind_group(), &[]);
            self.legend.draw(&mut pass);
        }
        if let Some(slot) = slot {
            self.readback.copy(&mut enc, self.target.frame(), slot);
        }
        self.next_index += 1;
        let submitted = ctx.queue.submit([enc.finish()]);
        if let Some(e) = ctx.take_error() {
            return Err(GpuError::Uncaptured(e).into());
        }
        Ok(submitted)
    }
}

/// The device, with limits for a frame of the settings' size.
fn open_device(adapter: &wgpu::Adapter, settings: &Settings) -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    let limits = wgpu::Limits::default().using_resolution(adapter.limits());
    if settings.width.max(settings.height) > limits.max_texture_dimension_2d {
        return Err(RenderError::Settings(format!(
            "a {}×{} frame is larger than the adapter's {} px limit",
            settings.width, settings.height, limits.max_texture_dimension_2d
        )));
    }
    let device = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("shoal-render"),
        required_features: wgpu::Features::empty(),
        required_limits: limits,
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }));
    device.map_err(|e| GpuError::RequestDevice(e).into())
}
