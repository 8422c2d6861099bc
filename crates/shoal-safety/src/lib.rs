//! The independent judge: clearances between hulls, points and obstacles' collision spheres,
//! computed with parry3d (the version rapier uses) from shapes and poses only — no rapier world,
//! no plant. Discrete checks at a pose and continuous checks over the motion between two poses,
//! so a penetration that starts and ends between two samples is still found.
//!
//! ```
//! use shoal_core::{HullShape, Obstacle, ObstacleId, Quat, Vec3};
//! use shoal_safety::{Hull, hull_clearance, point_clearance};
//! let rock = Obstacle::new(ObstacleId::new("rock"), Vec3::zeros(), 1.0, 3.0);
//! let hull = Hull::new(&HullShape::Capsule { radius: 0.2, length: 1.0 }).unwrap();
//! // A capsule along x, centred 2 m away on x: its tip (0.5 + 0.2 m) is 0.3 m from the sphere.
//! let at = Vec3::new(2.0, 0.0, 0.0);
//! assert!((hull_clearance(&hull, &at, &Quat::identity(), &rock) - 0.3).abs() < 1e-9);
//! assert!((point_clearance(&at, &rock) - 1.0).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::{self, NonlinearRigidMotion};
use parry3d_f64::shape::{Ball, Capsule, Cuboid, SharedShape};
use shoal_core::{HullShape, Obstacle, Quat, Vec3};

mod judge;
pub use judge::{
    Closest, Counters, Crossing, Finding, Judge, JudgeConfig, ObstacleFigures, Other, RELEASE_M, TOUCH_TOLERANCE_M,
    ZoneCrossing,
};
/// The kind of a finding (the judge finds point, hull, separation and contact violations).
pub use shoal_core::ViolationKind;

fn dv(v: &Vec3) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn pose(p: &Vec3, q: &Quat) -> Pose {
    let c = q.quaternion();
    Pose::from_parts(dv(p), parry3d_f64::math::Rotation::from_xyzw(c.i, c.j, c.k, c.w))
}

/// A hull shape ready for queries.
#[derive(Clone)]
pub struct Hull {
    shape: SharedShape,
    bounding_radius: f64,
}

impl std::fmt::Debug for Hull {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hull").field("bounding_radius", &self.bounding_radius).finish()
    }
}

impl Hull {
    /// The query shape of `hull`; `None` for a point (use the point functions) or a degenerate
    /// convex hull.
    pub fn new(hull: &HullShape) -> Option<Self> {
        let shape = match hull {
            HullShape::Point => return None,
            HullShape::Sphere { radius } => SharedShape::new(Ball::new(*radius)),
            HullShape::Capsule { radius, length } => SharedShape::new(Capsule::new_x(0.5 * length, *radius)),
            HullShape::Cuboid { half_extents: [a, b, c] } => SharedShape::new(Cuboid::new(Vector::new(*a, *b, *c))),
            HullShape::ConvexHull { points } => {
                let pts: Vec<Vector> = points.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
                SharedShape::convex_hull(&pts)?
            }
        };
        Some(Self { shape, bounding_radius: hull.bounding_radius() })
    }

    /// Radius of the smallest sphere about the reference point containing the hull, m.
    pub fn bounding_radius(&self) -> f64 {
        self.bounding_radius
    }
}

/// ‖x − O‖ − r: the paper's clearance of a reference point, negative inside the collision zone.
pub fn point_clearance(x: &Vec3, o: &Obstacle) -> f64 {
    o.point_clearance(x)
}

/// Signed distance from `hull` at pose (`x`, `q`) to the collision sphere of `o`, m: positive
/// when clear, negative = penetration depth.
pub fn hull_clearance(hull: &Hull, x: &Vec3, q: &Quat, o: &Obstacle) -> f64 {
    let ball = Ball::new(o.collision_radius);
    signed_distance(&pose(x, q), &*hull.shape, &Pose::from_translation(dv(&o.centre)), &ball)
}

/// Signed distance between two hulls at their poses, m (negative = penetration depth).
pub fn hull_separation(a: &Hull, xa: &Vec3, qa: &Quat, b: &Hull, xb: &Vec3, qb: &Quat) -> f64 {
    signed_distance(&pose(xa, qa), &*a.shape, &pose(xb, qb), &*b.shape)
}

fn signed_distance(
    p1: &Pose,
    g1: &dyn parry3d_f64::shape::Shape,
    p2: &Pose,
    g2: &dyn parry3d_f64::shape::Shape,
) -> f64 {
    match query::distance(p1, g1, p2, g2) {
        Ok(d) if d.distance > 0.0 => d.distance,
        // Touching or overlapping: the contact query gives the penetration depth.
        _ => query::contact(p1, g1, p2, g2, 0.0).ok().flatten().map_or(0.0, |c| c.dist.min(0.0)),
    }
}

/// The first time in [0, 1] (as a fraction of the interval) at which the segment from `x0` to
/// `x1` enters the collision sphere of `o`, solved exactly; `None` if it never does.
pub fn point_sweep(x0: &Vec3, x1: &Vec3, o: &Obstacle) -> Option<f64> {
    let d = x1 - x0;
    let f = x0 - o.centre;
    let r = o.collision_radius;
    let c = f.norm_squared() - r * r;
    if c <= 0.0 {
        return Some(0.0);
    }
    let a = d.norm_squared();
    let b = 2.0 * f.dot(&d);
    let disc = b * b - 4.0 * a * c;
    if a == 0.0 || disc < 0.0 || b >= 0.0 {
        return None;
    }
    // The smaller root, in the cancellation-free form 2c / (−b + √disc).
    let s = 2.0 * c / (-b + disc.sqrt());
    (s <= 1.0).then_some(s)
}

/// The first time in [0, 1] (fraction of the interval) at which `hull`, moving from pose
/// (`x0`, `q0`) to (`x1`, `q1`) with constant linear and angular velocity, touches the collision
/// sphere of `o`; `None` if it stays clear over the whole motion.
pub fn hull_sweep(hull: &Hull, x0: &Vec3, q0: &Quat, x1: &Vec3, q1: &Quat, o: &Obstacle) -> Option<f64> {
    let rot = q0.rotation_to(q1).scaled_axis();
    let moving = NonlinearRigidMotion::new(pose(x0, q0), Vector::ZERO, dv(&(x1 - x0)), dv(&rot));
    let fixed =
        NonlinearRigidMotion::new(Pose::from_translation(dv(&o.centre)), Vector::ZERO, Vector::ZERO, Vector::ZERO);
    let ball = Ball::new(o.collision_radius);
    query::cast_shapes_nonlinear(&moving, &*hull.shape, &fixed, &ball, 0.0, 1.0, true)
        .ok()
        .flatten()
        .map(|hit| hit.time_of_impact)
}

/// Fleets up to this size are paired by checking every pair (cheaper than hashing a grid).
const ALL_PAIRS_UP_TO: usize = 48;

/// A multiply-rotate hasher for grid cells (the std SipHash was a sixth of a small fleet's run).
#[derive(Default)]
pub(crate) struct CellHasher(u64);

/// A map keyed by grid cells, hashed by [`CellHasher`] (nothing iterates it: order is moot).
pub(crate) type CellMap<K, V> = std::collections::HashMap<K, V, std::hash::BuildHasherDefault<CellHasher>>;

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }
    fn write_i64(&mut self, i: i64) {
        self.write_u64(i as u64);
    }
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

/// Pairs `(i, j)`, `i < j`, of points at most `reach` apart, sorted: every pair for a small
/// fleet, else a uniform grid of cell `reach` so the cost grows with the number of points, not
/// their square (the same pairs either way).
pub fn close_pairs(points: &[Vec3], reach: f64) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    if !(reach > 0.0 && reach.is_finite()) || points.len() < 2 {
        return pairs;
    }
    if points.len() <= ALL_PAIRS_UP_TO {
        for (i, p) in points.iter().enumerate() {
            for (j, q) in points.iter().enumerate().skip(i + 1) {
                if (q - p).norm() <= reach {
                    pairs.push((i, j));
                }
            }
        }
        return pairs;
    }
    let cell = |p: &Vec3| ((p.x / reach).floor() as i64, (p.y / reach).floor() as i64, (p.z / reach).floor() as i64);
    let mut grid: CellMap<(i64, i64, i64), Vec<usize>> = CellMap::default();
    for (i, p) in points.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i);
    }
    for (i, p) in points.iter().enumerate() {
        let (cx, cy, cz) = cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(others) = grid.get(&(cx + dx, cy + dy, cz + dz)) else { continue };
                    for &j in others {
                        if j > i && (points[j] - p).norm() <= reach {
                            pairs.push((i, j));
                        }
                    }
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_core::ObstacleId;

    fn rock(r: f64) -> Obstacle {
        Obstacle::new(ObstacleId::new("rock"), Vec3::new(1.0, -2.0, 0.5), r, r + 2.0)
    }

    #[test]
    fn capsule_against_sphere_matches_the_closed_form() {
        let o = rock(0.8);
        let hull = Hull::new(&HullShape::Capsule { radius: 0.15, length: 1.2 }).unwrap();
        // Segment from −0.6 to +0.6 on body x. Rotated 90° about z it lies along world y.
        let q = Quat::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        for (offset, expected) in [
            // Beside the segment's middle: distance to the axis minus both radii.
            (Vec3::new(2.0, 0.0, 0.0), 2.0 - 0.15 - 0.8),
            // Beyond its end along its axis: distance to the end point minus radii.
            (Vec3::new(0.0, 3.0, 0.0), 3.0 - 0.6 - 0.15 - 0.8),
            // Off the end diagonally: from the end point (0, 0.6, 0) to (1, 1.6, 0).
            (Vec3::new(1.0, 1.6, 0.0), 2f64.sqrt() - 0.15 - 0.8),
            // Overlapping by 0.25 m: penetration depth reported negative.
            (Vec3::new(0.7, 0.0, 0.0), 0.7 - 0.15 - 0.8),
        ] {
            let x = o.centre + offset;
            let c = hull_clearance(&hull, &x, &q, &o);
            assert!((c - expected).abs() < 1e-6, "{offset:?}: {c} vs {expected}");
        }
    }

    #[test]
    fn cuboid_separation_matches_the_closed_form() {
        let box_hull = Hull::new(&HullShape::Cuboid { half_extents: [0.5, 0.3, 0.2] }).unwrap();
        let ball = Hull::new(&HullShape::Sphere { radius: 0.25 }).unwrap();
        let (qa, qb) = (Quat::identity(), Quat::identity());
        // Face to sphere along y: 1.0 − 0.3 − 0.25.
        let d = hull_separation(&box_hull, &Vec3::zeros(), &qa, &ball, &Vec3::new(0.0, 1.0, 0.0), &qb);
        assert!((d - 0.45).abs() < 1e-9, "{d}");
        // Corner to sphere: |(1.5, 1.3, 1.2) − (0.5, 0.3, 0.2)| − 0.25.
        let d = hull_separation(&box_hull, &Vec3::zeros(), &qa, &ball, &Vec3::new(1.5, 1.3, 1.2), &qb);
        assert!((d - (3f64.sqrt() - 0.25)).abs() < 1e-9, "{d}");
    }

    #[test]
    fn close_pairs_match_the_brute_force_answer() {
        let pts: Vec<Vec3> = (0..300)
            .map(|i| {
                let f = i as f64;
                Vec3::new((f * 0.618).fract() * 20.0 - 10.0, (f * 0.414).fract() * 20.0, (f * 0.732).fract() * 5.0)
            })
            .collect();
        let reach = 1.3;
        let mut brute = Vec::new();
        for i in 0..pts.len() {
            for j in i + 1..pts.len() {
                if (pts[i] - pts[j]).norm() <= reach {
                    brute.push((i, j));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(close_pairs(&pts, reach), brute);
        // A small fleet takes the all-pairs path: the same answer.
        let few = &pts[..40];
        let brute_few: Vec<(usize, usize)> = brute.iter().copied().filter(|&(_, j)| j < 40).collect();
        assert_eq!(close_pairs(few, reach), brute_few);
    }

    #[test]
    fn point_sweep_finds_the_exact_entry_time() {
        let o = rock(0.5);
        // Straight through the centre from 3 m away to 3 m beyond: enters at 2.5 m of 6 m.
        let (x0, x1) = (o.centre - Vec3::new(3.0, 0.0, 0.0), o.centre + Vec3::new(3.0, 0.0, 0.0));
        let s = point_sweep(&x0, &x1, &o).unwrap();
        assert!((s - 2.5 / 6.0).abs() < 1e-12, "{s}");
        // Both ends clear, the middle inside: sampled clearances miss it, the sweep does not.
        assert!(point_clearance(&x0, &o) > 0.0 && point_clearance(&x1, &o) > 0.0);
        // Passing 0.6 m from the centre never enters a 0.5 m zone.
        let side = Vec3::new(0.0, 0.6, 0.0);
        assert_eq!(point_sweep(&(x0 + side), &(x1 + side), &o), None);
        // Moving away does not enter.
        assert_eq!(point_sweep(&x1, &(x1 + Vec3::new(1.0, 0.0, 0.0)), &o), None);
    }

    #[test]
    fn a_fast_thin_crossing_between_samples_is_caught_with_its_contact_time() {
        // A 0.3 m sphere hull crosses a 0.1 m zone at 40 m/s; samples 0.1 s apart (4 m) are both
        // far outside, but the sweep finds the touch at the analytic time.
        let o = rock(0.1);
        let hull = Hull::new(&HullShape::Sphere { radius: 0.3 }).unwrap();
        let q = Quat::identity();
        let (x0, x1) = (o.centre - Vec3::new(2.0, 0.05, 0.0), o.centre + Vec3::new(2.0, -0.05, 0.0));
        assert!(hull_clearance(&hull, &x0, &q, &o) > 1.0 && hull_clearance(&hull, &x1, &q, &o) > 1.0);
        let s = hull_sweep(&hull, &x0, &q, &x1, &q, &o).expect("caught");
        // Touch when the centre is 0.4 m from the obstacle's: along x at |x| = √(0.4² − 0.05²).
        let analytic = (2.0 - (0.16f64 - 0.0025).sqrt()) / 4.0;
        let dt = 0.1;
        assert!((s - analytic).abs() * dt < 1e-3 * dt, "{s} vs {analytic}");
        // And a pass 0.5 m off the axis is clear all the way.
        let side = Vec3::new(0.0, 0.5, 0.0);
        assert_eq!(hull_sweep(&hull, &(x0 + side), &q, &(x1 + side), &q, &o), None);
    }

    #[test]
    fn a_rotating_capsule_sweep_catches_its_swinging_tip() {
        // A 2 m capsule turning 90° about z in place: its tip sweeps through a sphere that
        // neither end pose touches.
        let hull = Hull::new(&HullShape::Capsule { radius: 0.05, length: 2.0 }).unwrap();
        let o = Obstacle::new(ObstacleId::new("o"), Vec3::new(0.7, 0.7, 0.0), 0.1, 0.5);
        let (q0, q1) = (Quat::identity(), Quat::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        let x = Vec3::zeros();
        assert!(hull_clearance(&hull, &x, &q0, &o) > 0.5 && hull_clearance(&hull, &x, &q1, &o) > 0.5);
        let s = hull_sweep(&hull, &x, &q0, &x, &q1, &o).expect("the tip hits");
        assert!(s > 0.2 && s < 0.5, "{s}");
    }
}
