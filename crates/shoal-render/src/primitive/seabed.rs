//! The seabed: one quad at a depth fixed at the start, under everything seen so far, with a grid
//! and a tint for its depth drawn by the shader (its colour and spacing are in the globals).

use wgpu::util::DeviceExt;

use crate::context::{Context, Pass, PipelineSpec};
use crate::palette::{linear, seabed_colour};
use crate::scene::Scene;

/// The seabed's quad and pipeline.
pub(crate) struct Seabed {
    pipeline: wgpu::RenderPipeline,
    quad: wgpu::Buffer,
    /// Its colour (sRGB).
    colour: [f32; 3],
    /// Its grid spacing, m.
    grid: f64,
}

impl Seabed {
    pub fn new(ctx: &Context, scene: &Scene) -> Self {
        let (o, radius0) = (scene.origin, scene.radius0);
        let h = scene.floor_z as f32 - o.z as f32;
        let e = (4.0 * radius0) as f32;
        let quad: [[f32; 3]; 6] = [[-e, -e, h], [e, -e, h], [e, e, h], [-e, -e, h], [e, e, h], [-e, e, h]];
        let quad = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("seabed"),
            contents: bytemuck::cast_slice(&quad),
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3];
        let buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &attributes,
        })];
        let pipeline = ctx.pipeline(&PipelineSpec {
            label: "seabed",
            vs: "vs_floor",
            fs: "fs_floor",
            buffers: &buffers,
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull: None,
            blend: false,
            pass: Pass::Scene { depth_write: true },
        });
        Self { pipeline, quad, colour: seabed_colour(-scene.floor_z), grid: nice(radius0 / 5.0) }
    }

    /// Its shading for the globals: linear colour and grid spacing, m.
    pub fn shading(&self) -> [f32; 4] {
        let c = linear(self.colour);
        [c[0], c[1], c[2], self.grid as f32]
    }

    /// The quad under everything seen so far (its depth fixed, its extent following the framing).
    pub fn update(&self, ctx: &Context, scene: &Scene) {
        let o = scene.origin;
        let (c, e) = (scene.framing.centre() - o, 4.0 * scene.framing.radius().max(scene.radius0));
        let h = (scene.floor_z - o.z) as f32;
        let (x0, x1, y0, y1) = ((c.x - e) as f32, (c.x + e) as f32, (c.y - e) as f32, (c.y + e) as f32);
        let quad: [[f32; 3]; 6] = [[x0, y0, h], [x1, y0, h], [x1, y1, h], [x0, y0, h], [x1, y1, h], [x0, y1, h]];
        ctx.queue.write_buffer(&self.quad, 0, bytemuck::cast_slice(&quad));
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_vertex_buffer(0, self.quad.slice(..));
        pass.draw(0..6, 0..1);
    }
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
}
