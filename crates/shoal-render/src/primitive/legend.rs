//! The legend, drawn over the resolved frame: top left the title and the simulated time, top
//! right each vehicle's colour swatch and id (nine and "+ N more" past ten), on dark panels, as
//! quads textured from the glyph atlas.

use crate::Snapshot;
use crate::context::{Context, Dynamic, Pass, PipelineSpec};
use crate::palette::{linear, vehicle_colour};
use crate::scene::Scene;
use crate::text::{Atlas, FontError, TextVertex};

const WHITE: [f32; 4] = [0.95, 0.95, 0.95, 1.0];
const PANEL: [f32; 4] = [0.0, 0.0, 0.0, 0.45];
/// Rows of the vehicle list at most.
const ROWS: usize = 10;

/// The legend: its glyphs on the GPU and this frame's quads.
pub(crate) struct Legend {
    pipeline: wgpu::RenderPipeline,
    atlas: Atlas,
    atlas_view: wgpu::TextureView,
    sampler: wgpu::Sampler,
    font_px: f32,
    buffer: Dynamic,
    scratch: Vec<TextVertex>,
}

impl Legend {
    /// Rasterises the glyphs for a frame `height` pixels high and uploads them.
    pub fn new(ctx: &Context, height: u32) -> Result<Self, FontError> {
        let font_px = (18.0 * height as f32 / 720.0).max(10.0);
        let atlas = Atlas::new(font_px)?;
        let atlas_view = upload(ctx, &atlas);
        let sampler = ctx.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("glyphs"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Float32x4];
        let buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<TextVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &attributes,
        })];
        let pipeline = ctx.pipeline(&PipelineSpec {
            label: "legend",
            vs: "vs_text",
            fs: "fs_text",
            buffers: &buffers,
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull: None,
            blend: true,
            pass: Pass::Overlay,
        });
        let buffer = Dynamic::new(&ctx.device, "legend", 1 << 14);
        Ok(Self { pipeline, atlas, atlas_view, sampler, font_px, buffer, scratch: Vec::new() })
    }

    /// The atlas and its sampler, for the globals' bind group.
    pub fn glyphs(&self) -> (&wgpu::TextureView, &wgpu::Sampler) {
        (&self.atlas_view, &self.sampler)
    }

    /// This frame's quads.
    pub fn update(&mut self, ctx: &Context, scene: &Scene, snap: &Snapshot) {
        self.scratch.clear();
        self.clock(scene, snap);
        self.vehicles(scene);
        self.buffer.write(ctx, bytemuck::cast_slice(&self.scratch));
    }

    /// The panels' margin, pixels.
    fn pad(&self) -> f32 {
        (0.5 * self.font_px).round()
    }

    /// Top left: the title and the simulated time.
    fn clock(&mut self, scene: &Scene, snap: &Snapshot) {
        let pad = self.pad();
        let (a, out) = (&self.atlas, &mut self.scratch);
        let title = &scene.look.title;
        let clock = format!("t = {:.2} s", snap.t);
        let w = a.width_of(title).max(a.width_of(&clock));
        a.rect(out, [pad * 0.5, pad * 0.5, pad * 1.5 + w, pad * 1.5 + 2.0 * a.line], PANEL);
        a.text(out, pad, pad, title, WHITE);
        a.text(out, pad, pad + a.line, &clock, WHITE);
    }

    /// Top right: each vehicle's colour and id.
    fn vehicles(&mut self, scene: &Scene) {
        let pad = self.pad();
        let (a, out) = (&self.atlas, &mut self.scratch);
        let names = &scene.look.vehicles;
        let n = names.len();
        let shown = if n > ROWS { ROWS - 1 } else { n };
        let mut rows: Vec<(Option<usize>, String)> = (0..shown).map(|i| (Some(i), names[i].name.clone())).collect();
        if n > shown {
            rows.push((None, format!("+ {} more", n - shown)));
        }
        if rows.is_empty() {
            return;
        }
        let swatch = 0.7 * a.line;
        let w = rows.iter().map(|(_, s)| a.width_of(s)).fold(0.0, f32::max) + swatch + pad;
        let right = scene.settings.width as f32;
        let x0 = right - pad - w;
        a.rect(out, [x0 - 0.5 * pad, pad * 0.5, right - pad * 0.5, pad * 1.5 + rows.len() as f32 * a.line], PANEL);
        for (k, (i, name)) in rows.iter().enumerate() {
            let y = pad + k as f32 * a.line;
            if let Some(i) = i {
                // The target encodes linear colours to sRGB, so the swatch is given in linear.
                let [r, g, b] = linear(vehicle_colour(*i));
                let top = y + 0.5 * (a.line - swatch);
                a.rect(out, [x0, top, x0 + swatch, top + swatch], [r, g, b, 1.0]);
            }
            a.text(out, x0 + swatch + 0.5 * pad, y, name, WHITE);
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

/// The atlas as an 8-bit texture.
fn upload(ctx: &Context, atlas: &Atlas) -> wgpu::TextureView {
    let size = wgpu::Extent3d { width: atlas.width, height: atlas.height, depth_or_array_layers: 1 };
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("glyphs"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    ctx.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        &atlas.pixels,
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(atlas.width), rows_per_image: None },
        size,
    );
    texture.create_view(&Default::default())
}
