//! The frame's render targets and its two passes: the scene (cleared to the water, depth-tested,
//! multisampled where anti-aliased and resolved into the frame) and the overlay on the resolved
//! one-sample frame.

use crate::context::{COLOUR_FORMAT, Context, DEPTH_FORMAT};
use crate::palette::WATER;

/// The frame's textures.
pub(crate) struct Target {
    /// The one-sample frame, read back.
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    /// The 4-sample target (MSAA).
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
}

impl Target {
    pub fn new(ctx: &Context, width: u32, height: u32) -> Self {
        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |label, samples, format, usage| {
            ctx.device.create_texture(&wgpu::TextureDescriptor {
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
            texture("frame", 1, COLOUR_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let resolve_view = resolve.create_view(&Default::default());
        let msaa_view = (ctx.samples > 1).then(|| {
            texture("frame (4 samples)", 4, COLOUR_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT)
                .create_view(&Default::default())
        });
        let depth_view = texture("depth", ctx.samples, DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT)
            .create_view(&Default::default());
        Self { resolve, resolve_view, msaa_view, depth_view }
    }

    /// The resolved frame.
    pub fn frame(&self) -> &wgpu::Texture {
        &self.resolve
    }

    /// The scene pass: cleared to the water, depth cleared and discarded after.
    pub fn scene_pass<'e>(&self, enc: &'e mut wgpu::CommandEncoder) -> wgpu::RenderPass<'e> {
        let (view, resolve_target) = match &self.msaa_view {
            Some(v) => (v, Some(&self.resolve_view)),
            None => (&self.resolve_view, None),
        };
        let water = wgpu::Color { r: WATER[0] as f64, g: WATER[1] as f64, b: WATER[2] as f64, a: 1.0 };
        enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(water), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }

    /// The overlay pass, on the one-sample frame (the legend's glyphs carry their own coverage).
    pub fn overlay_pass<'e>(&self, enc: &'e mut wgpu::CommandEncoder) -> wgpu::RenderPass<'e> {
        enc.begin_render_pass(&wgpu::RenderPassDescriptor {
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
        })
    }
}
