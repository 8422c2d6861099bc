//! Camera placement and projection (right-handed, z up, wgpu's 0..1 depth), in f64; the GPU gets
//! the matrix relative to the scene origin in f32.

use nalgebra::{Matrix4, Point3};
use shoal_core::Vec3;

/// How the camera moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Camera {
    /// Circles the fleet once per `period_s` of simulated time at 30° elevation, framed on the
    /// box the scene gives it (the fleet now and the obstacles near it).
    Orbit {
        /// Seconds per turn.
        period_s: f64,
    },
    /// Rides behind and above vehicle index `vehicle`, looking along its heading.
    Follow {
        /// The vehicle.
        vehicle: usize,
    },
    /// Stands at `eye` looking at `target` (None: the centre of the fleet now, with the obstacles
    /// near it).
    Fixed {
        /// Eye, m.
        eye: Vec3,
        /// Look-at point, m.
        target: Option<Vec3>,
    },
}

/// Orbit elevation, radians.
const ELEVATION: f64 = 30.0 * std::f64::consts::PI / 180.0;

/// Where the camera is and what it looks at, m, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// The eye.
    pub eye: Vec3,
    /// The look-at point.
    pub target: Vec3,
}

/// A camera's full mapping from the world to pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// The pose.
    pub pose: Pose,
    /// Vertical field of view, radians.
    pub fov_y: f64,
    /// Frame size, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Near and far clip distances, m.
    pub near: f64,
    /// Far clip distance, m.
    pub far: f64,
}

impl View {
    /// World → clip, for points given relative to `origin` (the GPU's coordinates).
    pub fn view_proj(&self, origin: &Vec3) -> Matrix4<f64> {
        let eye = Point3::from(self.pose.eye - origin);
        let target = Point3::from(self.pose.target - origin);
        let mut up = Vec3::z();
        let look = self.pose.target - self.pose.eye;
        if look.cross(&up).norm() < 1e-3 * look.norm() {
            // Looking (almost) straight up or down: screen up is world +y.
            up = Vec3::y();
        }
        let view = Matrix4::look_at_rh(&eye, &target, &up);
        perspective_zo(self.fov_y, self.width as f64 / self.height as f64, self.near, self.far) * view
    }

    /// The pixel (x right, y down, pixel centres at +0.5) where world point `p` lands, or None
    /// behind the eye.
    pub fn project(&self, p: &Vec3) -> Option<[f64; 2]> {
        let c = self.view_proj(&Vec3::zeros()) * p.push(1.0);
        if c.w <= 0.0 {
            return None;
        }
        let (x, y) = (c.x / c.w, c.y / c.w);
        Some([(x + 1.0) * 0.5 * self.width as f64, (1.0 - y) * 0.5 * self.height as f64])
    }
}

/// A right-handed perspective projection onto wgpu's clip space (depth 0 at `near`, 1 at `far`).
pub fn perspective_zo(fov_y: f64, aspect: f64, near: f64, far: f64) -> Matrix4<f64> {
    let f = 1.0 / (0.5 * fov_y).tan();
    let mut m = Matrix4::zeros();
    m[(0, 0)] = f / aspect;
    m[(1, 1)] = f;
    m[(2, 2)] = far / (near - far);
    m[(2, 3)] = near * far / (near - far);
    m[(3, 2)] = -1.0;
    m
}

/// The bounding box of what the camera frames: grows, never shrinks, so the framing is steady.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Framing {
    pub min: Vec3,
    pub max: Vec3,
}

impl Framing {
    pub fn empty() -> Self {
        Self { min: Vec3::repeat(f64::INFINITY), max: Vec3::repeat(f64::NEG_INFINITY) }
    }

    pub fn add(&mut self, p: &Vec3, r: f64) {
        self.min = self.min.inf(&(p - Vec3::repeat(r)));
        self.max = self.max.sup(&(p + Vec3::repeat(r)));
    }

    pub fn centre(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Half the diagonal (at least 1 m).
    pub fn radius(&self) -> f64 {
        (0.5 * (self.max - self.min).norm()).max(1.0)
    }
}

/// The camera's pose at time `t`.
pub(crate) fn place(
    camera: &Camera,
    t: f64,
    framing: &Framing,
    fov_y: f64,
    aspect: f64,
    follow: Option<(Vec3, Vec3, f64)>,
) -> Pose {
    match *camera {
        Camera::Orbit { period_s } => {
            let c = framing.centre();
            let az = -std::f64::consts::FRAC_PI_2 + std::f64::consts::TAU * t / period_s;
            let dir = Vec3::new(ELEVATION.cos() * az.cos(), ELEVATION.cos() * az.sin(), ELEVATION.sin());
            // The nearest eye on this ray that sees all eight corners of the box, plus a margin.
            let f = -dir;
            let right = f.cross(&Vec3::z()).normalize();
            let up = right.cross(&f);
            let (tx, ty) = ((0.5 * fov_y).tan() * aspect, (0.5 * fov_y).tan());
            let mut d: f64 = 0.0;
            for k in 0..8 {
                let p = Vec3::new(
                    if k & 1 == 0 { framing.min.x } else { framing.max.x },
                    if k & 2 == 0 { framing.min.y } else { framing.max.y },
                    if k & 4 == 0 { framing.min.z } else { framing.max.z },
                ) - c;
                let (x, y, z) = (p.dot(&right), p.dot(&up), p.dot(&f));
                d = d.max(x.abs() / tx - z).max(y.abs() / ty - z);
            }
            let d = (1.06 * d).max(0.5 * framing.radius());
            Pose { eye: c + d * dir, target: c }
        }
        Camera::Follow { .. } => {
            // `h`: the vehicle's horizontal heading (unit), kept by the caller through moments
            // when it points up or down.
            let (p, h, size) = follow.unwrap_or((framing.centre(), Vec3::x(), 1.0));
            let l = size.max(0.3);
            Pose { eye: p - 9.0 * l * h + 3.5 * l * Vec3::z(), target: p + 3.0 * l * h }
        }
        Camera::Fixed { eye, target } => {
            let target = target.unwrap_or_else(|| framing.centre());
            // An eye at the (moving) scene centre would look nowhere: look along +y instead.
            let target = if (target - eye).norm() < 1e-6 { eye + Vec3::y() } else { target };
            Pose { eye, target }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_lands_in_the_middle_and_depth_is_zero_to_one() {
        let v = View {
            pose: Pose { eye: Vec3::new(10.0, -20.0, 5.0), target: Vec3::new(1.0, 2.0, -3.0) },
            fov_y: 0.9,
            width: 1280,
            height: 720,
            near: 0.5,
            far: 500.0,
        };
        let c = v.project(&v.pose.target).expect("in front");
        assert!((c[0] - 640.0).abs() < 1e-9 && (c[1] - 360.0).abs() < 1e-9, "{c:?}");
        // A point above the target is higher on the screen (smaller y).
        let up = v.project(&(v.pose.target + Vec3::z())).expect("in front");
        assert!(up[1] < 360.0);
        let vp = v.view_proj(&Vec3::zeros());
        let dir = (v.pose.target - v.pose.eye).normalize();
        for (d, want) in [(0.5, 0.0), (500.0, 1.0)] {
            let c = vp * (v.pose.eye + d * dir).push(1.0);
            assert!((c.z / c.w - want).abs() < 1e-9, "depth at {d} m is {}", c.z / c.w);
        }
        assert!(v.project(&(v.pose.eye - dir)).is_none(), "behind the eye");
    }

    #[test]
    fn the_orbit_frames_the_box_tightly() {
        let mut f = Framing::empty();
        f.add(&Vec3::new(-10.0, 0.0, 0.0), 1.0);
        f.add(&Vec3::new(30.0, 20.0, -8.0), 1.0);
        for t in [0.0, 17.0, 60.0] {
            let pose = place(&Camera::Orbit { period_s: 120.0 }, t, &f, 0.87, 16.0 / 9.0, None);
            let v = View { pose, fov_y: 0.87, width: 1280, height: 720, near: 0.1, far: 1e4 };
            let mut edge = f64::INFINITY;
            for corner in 0..8 {
                let p = Vec3::new(
                    if corner & 1 == 0 { f.min.x } else { f.max.x },
                    if corner & 2 == 0 { f.min.y } else { f.max.y },
                    if corner & 4 == 0 { f.min.z } else { f.max.z },
                );
                let [x, y] = v.project(&p).expect("in front");
                assert!((0.0..=1280.0).contains(&x) && (0.0..=720.0).contains(&y), "t = {t}: {p:?} at {x}, {y}");
                // ... and the box fills the frame: some corner is near an edge.
                edge = edge.min(x.min(1280.0 - x) / 1280.0).min(y.min(720.0 - y) / 720.0);
            }
            assert!(edge < 0.06, "t = {t}: the nearest corner is {edge} of the frame from its edge");
        }
    }
}
