//! The uniform block every pipeline reads (camera, light, water, seabed shading, frame size) and
//! the one bind group that holds it beside the legend's glyph atlas.

use bytemuck::{Pod, Zeroable};
use shoal_core::Vec3;

use crate::context::Context;
use crate::palette::WATER;
use crate::scene::Scene;

/// The shader's `Globals`.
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

/// The globals' buffer and bind group (group 0).
pub(crate) struct GlobalsBinding {
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl GlobalsBinding {
    /// The bind group of the globals and the glyph atlas (`glyphs`: its view and sampler).
    pub fn new(ctx: &Context, (atlas, sampler): (&wgpu::TextureView, &wgpu::Sampler)) -> Self {
        let uniforms = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &ctx.globals_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(atlas) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(sampler) },
            ],
        });
        Self { uniforms, bind_group }
    }

    /// Writes this frame's globals; `floor`: the seabed's linear colour and grid spacing, m.
    pub fn write(&self, ctx: &Context, scene: &Scene, floor: [f32; 4]) {
        let o = scene.origin;
        let vp = scene.view.view_proj(&o);
        let eye = scene.view.pose.eye - o;
        let light = Vec3::new(0.35, -0.45, 0.82).normalize();
        let (width, height) = (scene.settings.width, scene.settings.height);
        let globals = Globals {
            view_proj: vp.cast::<f32>().into(),
            eye: [eye.x as f32, eye.y as f32, eye.z as f32, 1.0],
            light: [light.x as f32, light.y as f32, light.z as f32, 0.35],
            water: [WATER[0], WATER[1], WATER[2], (0.08 / scene.framing.radius()) as f32],
            floor,
            screen: [width as f32, height as f32, 0.0, 0.0],
        };
        ctx.queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&globals));
    }

    /// Group 0 of every pass.
    pub fn bind_group(&self) -> &wgpu::BindGroup {
        &self.bind_group
    }
}
