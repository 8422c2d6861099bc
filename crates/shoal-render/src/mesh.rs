//! Triangle meshes, in metres and body axes (x forward): hulls with their heading mark, and the
//! unit sphere of the obstacles.

use bytemuck::{Pod, Zeroable};
use shoal_core::HullShape;

/// One mesh vertex.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct Vertex {
    pub pos: [f32; 3],
    pub normal: [f32; 3],
    /// 1: drawn in the instance's colour; 0: white (the heading mark).
    pub tint: f32,
}

/// Vertices and triangle indices.
#[derive(Debug, Default, Clone)]
pub(crate) struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

impl Mesh {
    fn base(&self) -> u32 {
        self.vertices.len() as u32
    }

    /// A flat-shaded triangle (its own three vertices, normal from the winding, counter-clockwise
    /// seen from outside).
    fn flat_triangle(&mut self, a: [f32; 3], b: [f32; 3], c: [f32; 3], tint: f32) {
        let n = normal(a, b, c);
        let base = self.base();
        for pos in [a, b, c] {
            self.vertices.push(Vertex { pos, normal: n, tint });
        }
        self.indices.extend([base, base + 1, base + 2]);
    }

    /// A surface of revolution about the x axis: `profile` gives (x, radius) from the back pole to
    /// the front pole; normals come from the profile's slope.
    fn revolve(&mut self, profile: &[(f32, f32, [f32; 2])], segments: u32, tint: f32) {
        let base = self.base();
        for &(x, r, [nx, nr]) in profile {
            for s in 0..=segments {
                let a = s as f32 / segments as f32 * std::f32::consts::TAU;
                let (sin, cos) = a.sin_cos();
                self.vertices.push(Vertex { pos: [x, r * cos, r * sin], normal: [nx, nr * cos, nr * sin], tint });
            }
        }
        let ring = segments + 1;
        for k in 0..profile.len() as u32 - 1 {
            for s in 0..segments {
                let (i0, i1) = (base + k * ring + s, base + (k + 1) * ring + s);
                // Winding chosen so that the outward side is the front face.
                self.indices.extend([i0, i0 + 1, i1, i1, i0 + 1, i1 + 1]);
            }
        }
    }
}

fn normal(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [f32; 3] {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-20);
    [n[0] / l, n[1] / l, n[2] / l]
}

/// Rings per hemisphere and segments per ring of the round shapes.
const RINGS: u32 = 12;
const SEGMENTS: u32 = 32;

/// A sphere (or a capsule when `length > 0`: a cylinder of that length along x between two
/// hemispheres).
fn capsule(mesh: &mut Mesh, radius: f32, length: f32, tint: f32) {
    round(mesh, radius, length, tint, RINGS, SEGMENTS);
}

fn round(mesh: &mut Mesh, radius: f32, length: f32, tint: f32, rings: u32, segments: u32) {
    let half = 0.5 * length;
    let mut profile = Vec::with_capacity(2 * rings as usize + 2);
    for k in 0..=rings {
        // From the back pole (angle π) to the equator (π/2).
        let a = std::f32::consts::PI - k as f32 / rings as f32 * std::f32::consts::FRAC_PI_2;
        profile.push((-half + radius * a.cos(), radius * a.sin(), [a.cos(), a.sin()]));
    }
    for k in 0..=rings {
        let a = std::f32::consts::FRAC_PI_2 - k as f32 / rings as f32 * std::f32::consts::FRAC_PI_2;
        profile.push((half + radius * a.cos(), radius * a.sin(), [a.cos(), a.sin()]));
    }
    mesh.revolve(&profile, segments, tint);
}

/// The unit sphere of the obstacles (scaled by the instance): 1600 triangles, or 240 for
/// `coarse` (for spheres a few pixels across, where the software rasteriser's cost is per
/// triangle).
pub(crate) fn unit_sphere(coarse: bool) -> Mesh {
    let mut m = Mesh::default();
    if coarse {
        round(&mut m, 1.0, 0.0, 1.0, 4, 12)
    } else {
        capsule(&mut m, 1.0, 0.0, 1.0)
    }
    m
}

fn cuboid(mesh: &mut Mesh, h: [f32; 3], tint: f32) {
    let c = |sx: f32, sy: f32, sz: f32| [sx * h[0], sy * h[1], sz * h[2]];
    // Each face as two counter-clockwise triangles seen from outside.
    let faces = [
        [c(1., -1., -1.), c(1., 1., -1.), c(1., 1., 1.), c(1., -1., 1.)],
        [c(-1., 1., -1.), c(-1., -1., -1.), c(-1., -1., 1.), c(-1., 1., 1.)],
        [c(1., 1., -1.), c(-1., 1., -1.), c(-1., 1., 1.), c(1., 1., 1.)],
        [c(-1., -1., -1.), c(1., -1., -1.), c(1., -1., 1.), c(-1., -1., 1.)],
        [c(-1., -1., 1.), c(1., -1., 1.), c(1., 1., 1.), c(-1., 1., 1.)],
        [c(-1., 1., -1.), c(1., 1., -1.), c(1., -1., -1.), c(-1., -1., -1.)],
    ];
    for [a, b, cc, d] in faces {
        mesh.flat_triangle(a, b, cc, tint);
        mesh.flat_triangle(a, cc, d, tint);
    }
}

fn convex(mesh: &mut Mesh, points: &[[f64; 3]], tint: f32) {
    let pts: Vec<parry3d_f64::math::Vector> =
        points.iter().map(|p| parry3d_f64::math::Vector::new(p[0], p[1], p[2])).collect();
    let (vertices, triangles) = parry3d_f64::transformation::convex_hull(&pts);
    let v = |i: u32| {
        let p = vertices[i as usize];
        [p.x as f32, p.y as f32, p.z as f32]
    };
    for [a, b, c] in triangles {
        mesh.flat_triangle(v(a), v(b), v(c), tint);
    }
}

/// A cone along +x from `x0` (base, radius `r`) to `x1` (tip): the heading mark.
fn cone(mesh: &mut Mesh, x0: f32, x1: f32, r: f32) {
    let n = 12;
    let tip = [x1, 0.0, 0.0];
    for s in 0..n {
        let a0 = s as f32 / n as f32 * std::f32::consts::TAU;
        let a1 = (s + 1) as f32 / n as f32 * std::f32::consts::TAU;
        let p0 = [x0, r * a0.cos(), r * a0.sin()];
        let p1 = [x0, r * a1.cos(), r * a1.sin()];
        mesh.flat_triangle(p0, p1, tip, 0.0);
        mesh.flat_triangle(p1, p0, [x0, 0.0, 0.0], 0.0);
    }
}

/// How far the hull reaches forward (+x) and sideways (the smaller of y and z).
fn reach(shape: &HullShape, point_radius: f32) -> (f32, f32) {
    match shape {
        HullShape::Point => (point_radius, point_radius),
        HullShape::Sphere { radius } => (*radius as f32, *radius as f32),
        HullShape::Capsule { radius, length } => ((radius + 0.5 * length) as f32, *radius as f32),
        HullShape::Cuboid { half_extents: [a, b, c] } => (*a as f32, b.min(*c) as f32),
        HullShape::ConvexHull { points } => {
            let front = points.iter().map(|p| p[0]).fold(0.0, f64::max);
            let side = points.iter().map(|p| p[1].abs().min(p[2].abs())).fold(0.0, f64::max);
            (front as f32, side.max(0.2 * front) as f32)
        }
    }
}

/// The hull in body axes with a white heading cone at its nose. A point vehicle is drawn as a
/// sphere of `point_radius` (a size for the eye, not a shape the judge knows).
pub(crate) fn hull(shape: &HullShape, point_radius: f32) -> Mesh {
    let mut m = Mesh::default();
    match shape {
        HullShape::Point => capsule(&mut m, point_radius, 0.0, 1.0),
        HullShape::Sphere { radius } => capsule(&mut m, *radius as f32, 0.0, 1.0),
        HullShape::Capsule { radius, length } => capsule(&mut m, *radius as f32, *length as f32, 1.0),
        HullShape::Cuboid { half_extents } => cuboid(&mut m, half_extents.map(|h| h as f32), 1.0),
        HullShape::ConvexHull { points } => convex(&mut m, points, 1.0),
    }
    let (front, side) = reach(shape, point_radius);
    cone(&mut m, 0.6 * front, front + 0.9 * side, 0.45 * side);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle of a closed convex mesh about the origin faces away from it.
    fn outward(m: &Mesh) -> bool {
        m.indices.chunks(3).all(|t| {
            let [a, b, c] = [0, 1, 2].map(|k| m.vertices[t[k] as usize].pos);
            let n = normal(a, b, c);
            let centre = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0, (a[2] + b[2] + c[2]) / 3.0];
            // Degenerate triangles at the poles have no direction to check.
            let area2 = {
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let x = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
                x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
            };
            area2 < 1e-12 || n[0] * centre[0] + n[1] * centre[1] + n[2] * centre[2] > 0.0
        })
    }

    #[test]
    fn shapes_face_outward_and_keep_their_size() {
        for coarse in [false, true] {
            let s = unit_sphere(coarse);
            assert!(outward(&s));
            for v in &s.vertices {
                let r = (v.pos[0].powi(2) + v.pos[1].powi(2) + v.pos[2].powi(2)).sqrt();
                assert!((r - 1.0).abs() < 1e-5, "vertex at radius {r}");
            }
        }
        assert!(unit_sphere(true).indices.len() * 5 < unit_sphere(false).indices.len());
        let mut b = Mesh::default();
        cuboid(&mut b, [0.2285, 0.2875, 0.127], 1.0);
        assert!(outward(&b));
        let max = |k: usize| b.vertices.iter().map(|v| v.pos[k]).fold(f32::MIN, f32::max);
        assert_eq!([max(0), max(1), max(2)], [0.2285, 0.2875, 0.127]);
        let mut c = Mesh::default();
        capsule(&mut c, 0.1, 1.0, 1.0);
        assert!(outward(&c));
        let front = c.vertices.iter().map(|v| v.pos[0]).fold(f32::MIN, f32::max);
        assert!((front - 0.6).abs() < 1e-6);
        let pts: std::sync::Arc<[[f64; 3]]> =
            vec![[1.0, 0.0, 0.0], [-1.0, 0.5, 0.0], [-1.0, -0.5, 0.0], [-1.0, 0.0, 0.5], [-1.0, 0.0, -0.5]].into();
        let mut h = Mesh::default();
        convex(&mut h, &pts, 1.0);
        assert!(outward(&h) && !h.indices.is_empty());
    }

    #[test]
    fn the_heading_mark_points_forward_and_is_white() {
        let m = hull(&HullShape::Cuboid { half_extents: [0.2285, 0.2875, 0.127] }, 0.1);
        let white: Vec<_> = m.vertices.iter().filter(|v| v.tint == 0.0).collect();
        assert!(!white.is_empty());
        let tip = white.iter().map(|v| v.pos[0]).fold(f32::MIN, f32::max);
        assert!(tip > 0.2285, "the mark sticks out of the nose ({tip} m)");
        assert!(white.iter().all(|v| v.pos[0] > 0.0), "the mark is at the front");
    }
}
