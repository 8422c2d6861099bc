//! The obstacles' reaction shells: translucent unit spheres scaled to each reaction radius,
//! denser towards the silhouette, drawn one at a time from far to near (no depth writes) so the
//! blending is in order.

use shoal_core::Quat;

use super::meshes::{Geometry, Instance, MESH_BUFFERS, fine};
use crate::context::{Context, Dynamic, Pass, PipelineSpec};
use crate::palette::{SHELL_ALPHA, SHELL_COLOUR, linear};
use crate::scene::Scene;
use crate::{ObstacleLook, Snapshot};

/// The reaction shells.
pub(crate) struct Shells {
    pipeline: wgpu::RenderPipeline,
    /// The meshes' buffers (the unit sphere).
    geometry: Geometry,
    instances: Dynamic,
    /// This frame's shells, far to near: whether each gets the fine sphere.
    fine: Vec<bool>,
    scratch: Vec<Instance>,
}

impl Shells {
    pub fn new(ctx: &Context, scene: &Scene, geometry: &Geometry) -> Self {
        let pipeline = ctx.pipeline(&PipelineSpec {
            label: "reaction shells",
            vs: "vs_mesh",
            fs: "fs_shell",
            buffers: &MESH_BUFFERS,
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull: Some(wgpu::Face::Back),
            blend: true,
            pass: Pass::Scene { depth_write: false },
        });
        let size = size_of::<Instance>() as u64 * scene.look.obstacles.len().max(1) as u64;
        Self {
            pipeline,
            geometry: geometry.clone(),
            instances: Dynamic::new(&ctx.device, "reaction shells", size),
            fine: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// This frame's shells: the obstacles present now, far to near.
    pub fn update(&mut self, ctx: &Context, scene: &Scene, snap: &Snapshot) {
        let eye = scene.view.pose.eye;
        let mut order: Vec<(f64, &ObstacleLook)> =
            scene.present(snap.t).map(|ob| ((ob.centre - eye).norm(), ob)).collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        self.fine.clear();
        self.fine.extend(order.iter().map(|(d, ob)| fine(scene, ob.reaction_radius, *d)));
        let [r, g, b] = linear(SHELL_COLOUR);
        self.scratch.clear();
        for (_, ob) in &order {
            let model = scene.model(&ob.centre, &Quat::identity(), ob.reaction_radius);
            self.scratch.push(Instance { model, colour: [r, g, b, SHELL_ALPHA] });
        }
        self.instances.write(ctx, bytemuck::cast_slice(&self.scratch));
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if self.fine.is_empty() {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        self.geometry.bind(pass);
        pass.set_vertex_buffer(1, self.instances.slice());
        let [fine, coarse] = self.geometry.sphere;
        // One instance at a time keeps the far-to-near order exact.
        for (k, f) in self.fine.iter().enumerate() {
            let k = k as u32;
            if *f { fine } else { coarse }.draw(pass, k..k + 1);
        }
    }
}
