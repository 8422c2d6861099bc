//! The overlay, drawn over the resolved frame as quads textured from the glyph atlas, on dark
//! panels: top left the title, the simulated time and the speed, the verdict and the violations
//! so far; top right each vehicle's colour swatch and id (past twenty, one row per colour
//! group); each vehicle's id beside it; bottom left a scale bar.

use shoal_core::palette::{group_count, group_members};

use crate::Snapshot;
use crate::context::{Context, Dynamic, Pass, PipelineSpec};
use crate::palette::{linear, vehicle_colour};
use crate::scene::Scene;
use crate::text::{Atlas, FontError, TextVertex};

const WHITE: [f32; 4] = [0.95, 0.95, 0.95, 1.0];
const PANEL: [f32; 4] = [0.0, 0.0, 0.0, 0.45];
const LABEL: [f32; 4] = [0.0, 0.0, 0.0, 0.35];
/// A violation (linear RGB of a light red).
const ALERT: [f32; 4] = [1.0, 0.12, 0.08, 1.0];
/// No violation (linear RGB of a light green).
const GOOD: [f32; 4] = [0.25, 0.85, 0.3, 1.0];

/// A number without trailing zeros: 10, 2.5, 0.01.
fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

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
        self.labels(scene, snap);
        self.clock(scene, snap);
        self.vehicles(scene);
        self.scale_bar(scene);
        self.buffer.write(ctx, bytemuck::cast_slice(&self.scratch));
    }

    /// The panels' margin, pixels.
    fn pad(&self) -> f32 {
        (0.5 * self.font_px).round()
    }

    /// Top left: the title, the simulated time and the speed, the verdict (a recorded run's)
    /// and the violations so far, the latest named (red while it flashes).
    fn clock(&mut self, scene: &Scene, snap: &Snapshot) {
        let pad = self.pad();
        let (a, out) = (&self.atlas, &mut self.scratch);
        let speed = scene.settings.speed;
        let mut lines: Vec<(String, [f32; 4])> = vec![(scene.look.title.clone(), WHITE)];
        let pace = if (speed - 1.0).abs() < 1e-9 { "real time".to_string() } else { format!("speed x{}", trim(speed)) };
        lines.push((format!("t = {:.2} s   ({pace})", snap.t), WHITE));
        let events = &scene.look.events;
        if let Some(v) = &scene.look.verdict {
            let n = events.len();
            let colour = if v == "pass" { GOOD } else { ALERT };
            lines.push((
                format!("run verdict: {} ({n} violation{})", v.to_uppercase(), if n == 1 { "" } else { "s" }),
                colour,
            ));
        }
        let k = scene.events_so_far;
        if k > 0 {
            let e = &events[k - 1];
            let lit = scene.flash_vehicles.iter().any(|f| *f) || scene.flash_obstacles.iter().any(|f| *f);
            lines.push((
                format!("violation {k}/{}: {} at {:.1} s", events.len(), e.label, e.t),
                if lit { ALERT } else { WHITE },
            ));
        } else if !events.is_empty() || scene.look.verdict.is_some() {
            lines.push(("no violation so far".into(), GOOD));
        }
        let w = lines.iter().map(|(l, _)| a.width_of(l)).fold(0.0, f32::max);
        a.rect(out, [pad * 0.5, pad * 0.5, pad * 1.5 + w, pad * 1.5 + lines.len() as f32 * a.line], PANEL);
        for (k, (l, c)) in lines.iter().enumerate() {
            a.text(out, pad, pad + k as f32 * a.line, l, *c);
        }
    }

    /// Bottom left: a bar of a round length (1, 2 or 5 × 10^k m) at the camera's target.
    fn scale_bar(&mut self, scene: &Scene) {
        let pad = self.pad();
        let (a, out) = (&self.atlas, &mut self.scratch);
        let m_per_px = scene.metres_per_px();
        if !(m_per_px.is_finite() && m_per_px > 0.0) {
            return;
        }
        let most = 0.2 * scene.settings.width as f64 * m_per_px;
        let decade = 10f64.powf(most.log10().floor());
        let len = [5.0, 2.0, 1.0].into_iter().map(|k| k * decade).find(|l| *l <= most).unwrap_or(decade);
        let px = (len / m_per_px) as f32;
        let label = format!("{} m at the centre", trim(len));
        let h = scene.settings.height as f32;
        let (x0, y1) = (pad, h - pad);
        let w = px.max(a.width_of(&label));
        a.rect(out, [x0 - 0.5 * pad, y1 - a.line - 1.2 * pad, x0 + w + 0.5 * pad, y1 + 0.5 * pad], PANEL);
        a.rect(out, [x0, y1 - 0.4 * pad, x0 + px, y1], WHITE);
        for x in [x0, x0 + px - 2.0] {
            a.rect(out, [x, y1 - 0.9 * pad, x + 2.0, y1], WHITE);
        }
        a.text(out, x0, y1 - a.line - pad, &label, WHITE);
    }

    /// Each vehicle's id beside it on screen (up to forty vehicles; beyond, the legend's groups).
    fn labels(&mut self, scene: &Scene, snap: &Snapshot) {
        const MOST: usize = 40;
        let names = &scene.look.vehicles;
        if names.len() > MOST {
            return;
        }
        let (a, out) = (&self.atlas, &mut self.scratch);
        let (w, h) = (scene.settings.width as f64, scene.settings.height as f64);
        let off = (0.4 * a.line) as f64;
        for (i, p) in snap.positions.iter().enumerate() {
            let Some([x, y]) = scene.view.project(p) else { continue };
            if !(0.0..w).contains(&x) || !(0.0..h).contains(&y) {
                continue;
            }
            let (x, y) = ((x + off) as f32, (y - off) as f32 - a.line);
            let name = &names[i].name;
            let colour = if scene.flash_vehicles[i] { ALERT } else { WHITE };
            a.rect(out, [x - 2.0, y, x + a.width_of(name) + 2.0, y + a.line], LABEL);
            a.text(out, x, y, name, colour);
        }
    }

    /// Top right: each vehicle's colour and id, or past twenty vehicles each colour group's
    /// first and last id (shoal-core's palette groups), so every vehicle is in the legend.
    fn vehicles(&mut self, scene: &Scene) {
        let pad = self.pad();
        let (a, out) = (&self.atlas, &mut self.scratch);
        let names = &scene.look.vehicles;
        let n = names.len();
        let rows: Vec<(usize, String)> = (0..group_count(n))
            .map(|g| {
                let m = group_members(g, n);
                let label = match m.len() {
                    1 => names[m.start].name.clone(),
                    k => format!("{}-{} ({k})", names[m.start].name, names[m.end - 1].name),
                };
                (m.start, label)
            })
            .collect();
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
            // The target encodes linear colours to sRGB, so the swatch is given in linear.
            let [r, g, b] = linear(vehicle_colour(*i, n));
            let top = y + 0.5 * (a.line - swatch);
            a.rect(out, [x0, top, x0 + swatch, top + swatch], [r, g, b, 1.0]);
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
