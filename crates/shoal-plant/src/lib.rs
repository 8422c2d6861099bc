//! The rigid-body plant: vehicles as rapier3d bodies moved by Fossen's 6-DOF hydrodynamics
//! (added mass, linear + quadratic damping, weight and buoyancy, a current), thrusters with
//! limits and first-order lag under a weighted pseudo-inverse allocation, and a PID velocity
//! autopilot; or, for a torpedo, a propeller, fins and cross-flow drag under a guidance layer
//! (`torpedo.rs`, `guidance.rs`).
#![warn(missing_docs)]

mod autopilot;
pub mod characterise;
mod current;
mod guidance;
mod hydro;
pub mod maneuver;
mod plant;
mod thrusters;
pub mod torpedo;

#[cfg(test)]
mod physics_tests;

pub use autopilot::{Autopilot, Reach};
pub use current::{CurrentProfile, GaussMarkov};
pub use guidance::{Guidance, Shortfall};
pub use hydro::{Environment, Frame, Hydro, Six};
pub use plant::{Contact, PlantError, RigidPlant, StepStats, VehicleSetup};
pub use thrusters::{Allocation, Allocator, PRIORITY_GROUP_NAMES, PRIORITY_GROUPS, ThrusterBank};
