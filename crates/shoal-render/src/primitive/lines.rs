//! Lines: each vehicle's trail (fading with age), its drop line to the seabed with a cross where
//! it lands, and each formation target (a three-axis cross), in one blended line list.

use std::collections::VecDeque;

use bytemuck::{Pod, Zeroable};
use shoal_core::Vec3;

use crate::context::{Context, Dynamic, Pass, PipelineSpec};
use crate::scene::Scene;
use crate::{Settings, Snapshot};

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct LineVertex {
    pos: [f32; 3],
    colour: [f32; 4],
}

/// Points kept per trail over its length: 150, fewer in a large fleet (the software
/// rasteriser's cost is per segment), never under 16.
fn trail_points(vehicles: usize) -> f64 {
    (40_000.0 / vehicles.max(1) as f64).clamp(16.0, 150.0)
}

/// The trails, drop lines and targets.
pub(crate) struct Lines {
    pipeline: wgpu::RenderPipeline,
    buffer: Dynamic,
    /// Each vehicle's trail: (time, position), oldest first.
    trails: Vec<VecDeque<(f64, Vec3)>>,
    /// This frame's vertices, in pairs.
    scratch: Vec<LineVertex>,
}

impl Lines {
    pub fn new(ctx: &Context, scene: &Scene) -> Self {
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &attributes,
        })];
        let pipeline = ctx.pipeline(&PipelineSpec {
            label: "lines",
            vs: "vs_line",
            fs: "fs_line",
            buffers: &buffers,
            topology: wgpu::PrimitiveTopology::LineList,
            cull: None,
            blend: true,
            pass: Pass::Scene { depth_write: false },
        });
        Self {
            pipeline,
            buffer: Dynamic::new(&ctx.device, "lines", 1 << 16),
            trails: vec![VecDeque::new(); scene.look.vehicles.len()],
            scratch: Vec::new(),
        }
    }

    /// Extends the trails to `snap` (a point every trail length / `trail_points`) and drops what
    /// is older than the trail length; also for frames left out.
    pub fn record(&mut self, settings: &Settings, snap: &Snapshot) {
        let trail_s = settings.trail_s;
        let step = trail_s / trail_points(self.trails.len());
        for (trail, p) in self.trails.iter_mut().zip(&snap.positions) {
            if trail_s > 0.0 && trail.back().is_none_or(|(t, _)| snap.t - t >= step) {
                trail.push_back((snap.t, *p));
            }
            while trail.front().is_some_and(|(t, _)| snap.t - t > trail_s) {
                trail.pop_front();
            }
        }
    }

    /// This frame's lines: per vehicle its trail and drop line, then every target.
    pub fn update(&mut self, ctx: &Context, scene: &Scene, snap: &Snapshot) {
        self.scratch.clear();
        for i in 0..snap.positions.len() {
            self.trail(scene, snap, i);
            self.drop_line(scene, snap, i);
        }
        self.targets(scene, snap);
        self.buffer.write(ctx, bytemuck::cast_slice(&self.scratch));
    }

    /// Vehicle `i`'s trail up to where it is now, fading with age.
    fn trail(&mut self, scene: &Scene, snap: &Snapshot, i: usize) {
        let trail = scene.settings.trail_s;
        if trail <= 0.0 {
            return;
        }
        let [r, g, b, _] = scene.colours[i];
        let a = |t: f64| (0.9 * (1.0 - (snap.t - t) / trail)).clamp(0.0, 0.9) as f32;
        let mut prev: Option<(f64, Vec3)> = None;
        for &(t, p) in self.trails[i].iter().chain(std::iter::once(&(snap.t, snap.positions[i]))) {
            if let Some((t0, p0)) = prev {
                self.scratch.push(LineVertex { pos: scene.gpu(&p0), colour: [r, g, b, a(t0)] });
                self.scratch.push(LineVertex { pos: scene.gpu(&p), colour: [r, g, b, a(t)] });
            }
            prev = Some((t, p));
        }
    }

    /// Down from vehicle `i` to the seabed, with a cross where it lands.
    fn drop_line(&mut self, scene: &Scene, snap: &Snapshot, i: usize) {
        let [r, g, b, _] = scene.colours[i];
        let now = snap.positions[i];
        let foot = Vec3::new(now.x, now.y, scene.floor_z);
        let dim = [r, g, b, 0.35];
        self.scratch.push(LineVertex { pos: scene.gpu(&now), colour: dim });
        self.scratch.push(LineVertex { pos: scene.gpu(&foot), colour: dim });
        self.cross(scene, &foot, 1.5 * scene.sizes[i], &[Vec3::x(), Vec3::y()], [r, g, b, 0.8]);
    }

    /// Formation targets: the consensus point (mean of x_j − δ_j) plus each δ_i.
    fn targets(&mut self, scene: &Scene, snap: &Snapshot) {
        let n = snap.positions.len();
        if n == 0 {
            return;
        }
        let vehicles = &scene.look.vehicles;
        let centre = snap.positions.iter().zip(vehicles).map(|(p, v)| p - v.offset).sum::<Vec3>() / n as f64;
        for (i, v) in vehicles.iter().enumerate() {
            let [r, g, b, _] = scene.colours[i];
            let target = centre + v.offset;
            self.cross(scene, &target, 1.4 * scene.sizes[i], &[Vec3::x(), Vec3::y(), Vec3::z()], [r, g, b, 0.95]);
        }
    }

    /// A cross at `at`, `s` m each way along each of `axes`.
    fn cross(&mut self, scene: &Scene, at: &Vec3, s: f64, axes: &[Vec3], colour: [f32; 4]) {
        for d in axes {
            self.scratch.push(LineVertex { pos: scene.gpu(&(at - s * d)), colour });
            self.scratch.push(LineVertex { pos: scene.gpu(&(at + s * d)), colour });
        }
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if self.scratch.is_empty() {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_vertex_buffer(0, self.buffer.slice());
        pass.draw(0..self.scratch.len() as u32, 0..1);
    }
}
