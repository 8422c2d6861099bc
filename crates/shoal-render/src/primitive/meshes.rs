//! Solid meshes: each vehicle's hull in its attitude (with its white heading mark), drawn
//! instanced in groups that share a hull, and the obstacles' collision spheres (fine meshes
//! first, then coarse). Also the mesh geometry the reaction shells share.

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use shoal_core::{HullShape, Quat};
use wgpu::util::DeviceExt;

use crate::context::{Context, Dynamic, Pass, PipelineSpec};
use crate::mesh;
use crate::palette::{FLASH_OBSTACLE, FLASH_VEHICLE, OBSTACLE_COLOUR, linear_opaque};
use crate::scene::Scene;
use crate::{ObstacleLook, Snapshot};

/// On-screen radius, pixels, from which a sphere gets the fine mesh.
const FINE_SPHERE_PX: f64 = 24.0;

/// One drawn mesh: its model matrix (GPU coordinates) and colour (linear).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct Instance {
    pub model: [[f32; 4]; 4],
    pub colour: [f32; 4],
}

const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32];
const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 5] =
    wgpu::vertex_attr_array![3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4, 7 => Float32x4];

/// Mesh vertices (slot 0) and instances (slot 1): the layout of `vs_mesh`.
pub(crate) const MESH_BUFFERS: [Option<wgpu::VertexBufferLayout<'static>>; 2] = [
    Some(wgpu::VertexBufferLayout {
        array_stride: size_of::<mesh::Vertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &VERTEX_ATTRIBUTES,
    }),
    Some(wgpu::VertexBufferLayout {
        array_stride: size_of::<Instance>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &INSTANCE_ATTRIBUTES,
    }),
];

/// Where one mesh sits in the shared vertex and index buffers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MeshRange {
    first_index: u32,
    count: u32,
    base_vertex: i32,
}

impl MeshRange {
    /// Draws `instances` of this mesh.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, instances: Range<u32>) {
        pass.draw_indexed(self.first_index..self.first_index + self.count, self.base_vertex, instances);
    }
}

/// Every mesh of the scene in one vertex and one index buffer: one per distinct hull, then the
/// unit sphere.
#[derive(Clone)]
pub(crate) struct Geometry {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    hulls: Vec<MeshRange>,
    /// The unit sphere, fine and coarse.
    pub sphere: [MeshRange; 2],
}

impl Geometry {
    fn new(ctx: &Context, hulls: &[&HullShape], point_radius: f32) -> Self {
        let mut all = mesh::Mesh::default();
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
        let hulls = hulls.iter().map(|h| add(mesh::hull(h, point_radius))).collect();
        let sphere = [add(mesh::unit_sphere(false)), add(mesh::unit_sphere(true))];
        let buffer = |label, contents: &[u8], usage| {
            ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let vertices = buffer("mesh vertices", bytemuck::cast_slice(&all.vertices), wgpu::BufferUsages::VERTEX);
        let indices = buffer("mesh indices", bytemuck::cast_slice(&all.indices), wgpu::BufferUsages::INDEX);
        Self { vertices, indices, hulls, sphere }
    }

    /// Binds the vertices (slot 0) and the indices.
    pub fn bind(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
    }
}

/// Whether a sphere of radius `r` at distance `d` is large enough on screen for the fine mesh.
pub(crate) fn fine(scene: &Scene, r: f64, d: f64) -> bool {
    r / d.max(1e-9) * scene.px_per_rad() >= FINE_SPHERE_PX
}

/// The hulls and the collision spheres.
pub(crate) struct Meshes {
    pipeline: wgpu::RenderPipeline,
    geometry: Geometry,
    /// Vehicles drawn in groups sharing a mesh: (mesh, vehicle indices).
    groups: Vec<(usize, Vec<usize>)>,
    vehicles: Dynamic,
    spheres: Dynamic,
    /// Spheres drawn this frame, and how many of them (the first) are fine.
    n_spheres: u32,
    n_fine: u32,
    scratch: Vec<Instance>,
}

impl Meshes {
    pub fn new(ctx: &Context, scene: &Scene) -> Self {
        let mut hulls: Vec<&HullShape> = Vec::new();
        let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
        for (i, v) in scene.look.vehicles.iter().enumerate() {
            let k = hulls.iter().position(|h| **h == v.hull).unwrap_or_else(|| {
                hulls.push(&v.hull);
                groups.push((hulls.len() - 1, Vec::new()));
                hulls.len() - 1
            });
            groups[k].1.push(i);
        }
        let geometry = Geometry::new(ctx, &hulls, scene.point_radius as f32);
        let pipeline = ctx.pipeline(&PipelineSpec {
            label: "hulls and spheres",
            vs: "vs_mesh",
            fs: "fs_mesh",
            buffers: &MESH_BUFFERS,
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull: Some(wgpu::Face::Back),
            blend: false,
            pass: Pass::Scene { depth_write: true },
        });
        let inst = size_of::<Instance>() as u64;
        let (n, m) = (scene.look.vehicles.len().max(1) as u64, scene.look.obstacles.len().max(1) as u64);
        Self {
            pipeline,
            geometry,
            groups,
            vehicles: Dynamic::new(&ctx.device, "vehicle instances", inst * n),
            spheres: Dynamic::new(&ctx.device, "collision spheres", inst * m),
            n_spheres: 0,
            n_fine: 0,
            scratch: Vec::new(),
        }
    }

    /// The meshes, for the shells.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// This frame's instances: vehicles grouped by mesh, then the obstacles present now (fine
    /// spheres first).
    pub fn update(&mut self, ctx: &Context, scene: &Scene, snap: &Snapshot) {
        self.scratch.clear();
        for (_, members) in &self.groups {
            for &i in members {
                let model = scene.model(&snap.positions[i], &scene.headings[i], 1.0);
                let colour = if scene.flash_vehicles[i] { linear_opaque(FLASH_VEHICLE) } else { scene.colours[i] };
                self.scratch.push(Instance { model, colour });
            }
        }
        self.vehicles.write(ctx, bytemuck::cast_slice(&self.scratch));
        let eye = scene.view.pose.eye;
        let mut solids: Vec<(bool, usize, &ObstacleLook)> = scene
            .look
            .obstacles
            .iter()
            .enumerate()
            .filter(|(_, ob)| snap.t >= ob.appear_at)
            .map(|(k, ob)| (fine(scene, ob.collision_radius, (ob.centre - eye).norm()), k, ob))
            .collect();
        solids.sort_by_key(|(f, _, _)| !*f);
        self.n_fine = solids.iter().filter(|(f, _, _)| *f).count() as u32;
        self.n_spheres = solids.len() as u32;
        self.scratch.clear();
        for (_, k, ob) in &solids {
            let model = scene.model(&ob.centre, &Quat::identity(), ob.collision_radius);
            let colour = linear_opaque(if scene.flash_obstacles[*k] { FLASH_OBSTACLE } else { OBSTACLE_COLOUR });
            self.scratch.push(Instance { model, colour });
        }
        self.spheres.write(ctx, bytemuck::cast_slice(&self.scratch));
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        self.geometry.bind(pass);
        pass.set_vertex_buffer(1, self.vehicles.slice());
        let mut first = 0u32;
        for (k, members) in &self.groups {
            let count = members.len() as u32;
            self.geometry.hulls[*k].draw(pass, first..first + count);
            first += count;
        }
        if self.n_spheres > 0 {
            let [fine, coarse] = self.geometry.sphere;
            pass.set_vertex_buffer(1, self.spheres.slice());
            fine.draw(pass, 0..self.n_fine);
            coarse.draw(pass, self.n_fine..self.n_spheres);
        }
    }
}
