//! Small, boring types every shoal crate shares: ids, obstacles and zones, hull shapes, rigid
//! vehicle model data and fleet state snapshots. Units are SI throughout (metres, seconds, radians).
//!
//! ```
//! use shoal_core::{Obstacle, ObstacleId, Vec3, Zone};
//! let rock = Obstacle::new(ObstacleId::new("rock"), Vec3::new(0.0, 0.0, 0.0), 1.0, 2.5);
//! assert_eq!(rock.zone_of(&Vec3::new(2.0, 0.0, 0.0)), Zone::Reaction);
//! assert_eq!(rock.zone_of(&Vec3::new(0.5, 0.0, 0.0)), Zone::Collision);
//! assert!((rock.point_clearance(&Vec3::new(3.0, 0.0, 0.0)) - 2.0).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

use std::fmt;

use serde::{Deserialize, Serialize};

mod model;
pub mod palette;
mod violation;
pub use model::{
    AXES, AllocationPolicy, AutopilotGains, CrossFlowSpec, FinRole, FinSpec, GuidanceSpec, HydroModel, PropellerSpec,
    RigidModel, ThrusterSpec, TorpedoSpec, YawMode, actuated_axes, reached_wrenches, thruster_matrix,
};
pub use violation::ViolationKind;

/// A 3-vector of `f64` (positions in metres, velocities in m/s).
pub type Vec3 = nalgebra::Vector3<f64>;
/// A unit quaternion (attitude, body to world).
pub type Quat = nalgebra::UnitQuaternion<f64>;

macro_rules! string_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(String);

        impl $name {
            /// Wraps a name.
            pub fn new(name: impl Into<String>) -> Self {
                Self(name.into())
            }
            /// The name as written in the scenario.
            pub fn as_str(&self) -> &str {
                &self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0)
            }
        }
    };
}

string_id!(
    /// The name of a vehicle, unique within a scenario.
    VehicleId
);
string_id!(
    /// The name of an obstacle, unique within a scenario.
    ObstacleId
);

/// Where a point lies with respect to one obstacle (the paper's zones, section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Zone {
    /// Outside the diagnostic zone: ‖x − O‖ > R.
    Safe,
    /// The reaction zone Γ: r < ‖x − O‖ ≤ R.
    Reaction,
    /// The collision zone Λ: ‖x − O‖ ≤ r.
    Collision,
}

/// A spherical obstacle (assumption A1) with its collision radius r and diagnostic radius R.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Its name.
    pub id: ObstacleId,
    /// Centre O_j in metres, world frame.
    pub centre: Vec3,
    /// Collision-zone radius r_j in metres.
    pub collision_radius: f64,
    /// Diagnostic-zone radius R_j in metres (R_j > r_j).
    pub diagnostic_radius: f64,
    /// Simulated time in seconds at which the obstacle appears (0 = present from the start).
    pub appear_at: f64,
}

impl Obstacle {
    /// An obstacle present from t = 0.
    pub fn new(id: ObstacleId, centre: Vec3, collision_radius: f64, diagnostic_radius: f64) -> Self {
        Self { id, centre, collision_radius, diagnostic_radius, appear_at: 0.0 }
    }

    /// Whether the obstacle exists at simulated time `t`.
    pub fn is_present(&self, t: f64) -> bool {
        t >= self.appear_at
    }

    /// The zone that point `x` is in.
    pub fn zone_of(&self, x: &Vec3) -> Zone {
        let d2 = (x - self.centre).norm_squared();
        if d2 <= self.collision_radius * self.collision_radius {
            Zone::Collision
        } else if d2 <= self.diagnostic_radius * self.diagnostic_radius {
            Zone::Reaction
        } else {
            Zone::Safe
        }
    }

    /// ‖x − O‖ − r: distance from the point to the collision zone, negative inside it.
    pub fn point_clearance(&self, x: &Vec3) -> f64 {
        (x - self.centre).norm() - self.collision_radius
    }
}

/// A vehicle's hull, in its body frame (x forward), centred on its reference point.
#[derive(Debug, Clone, PartialEq)]
pub enum HullShape {
    /// A point: the paper's vehicle.
    Point,
    /// A sphere of the given radius.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A capsule along the body x axis: a cylinder of `length` between two hemispheres.
    Capsule {
        /// Radius, m.
        radius: f64,
        /// Length of the cylindrical part, m.
        length: f64,
    },
    /// A box with the given half extents along body x, y, z.
    Cuboid {
        /// Half extents, m.
        half_extents: [f64; 3],
    },
    /// The convex hull of a point set (a mesh's vertices), body frame, m.
    ConvexHull {
        /// The points (at least four, not coplanar).
        points: std::sync::Arc<[[f64; 3]]>,
    },
}

impl HullShape {
    /// Radius of the smallest sphere about the reference point that contains the hull.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            HullShape::Point => 0.0,
            HullShape::Sphere { radius } => radius,
            HullShape::Capsule { radius, length } => radius + 0.5 * length,
            HullShape::Cuboid { half_extents: [a, b, c] } => (a * a + b * b + c * c).sqrt(),
            HullShape::ConvexHull { ref points } => {
                points.iter().map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).fold(0.0, f64::max)
            }
        }
    }
}

/// One vehicle's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// Reference-point position, m, world frame.
    pub position: Vec3,
    /// Attitude, body to world.
    pub attitude: Quat,
    /// Linear velocity, m/s, world frame.
    pub velocity: Vec3,
    /// The velocity command the vehicle is tracking, m/s, world frame.
    pub command: Vec3,
}

impl VehicleState {
    /// A vehicle at rest at `position`, level, with no command.
    pub fn at_rest(position: Vec3) -> Self {
        Self { position, attitude: Quat::identity(), velocity: Vec3::zeros(), command: Vec3::zeros() }
    }
}

/// The whole fleet at one simulated time; `vehicles[i]` is vehicle index i of the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetState {
    /// Simulated time, s.
    pub t: f64,
    /// Per-vehicle state in scenario order.
    pub vehicles: Vec<VehicleState>,
}
