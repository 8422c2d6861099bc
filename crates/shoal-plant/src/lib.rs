//! The rigid-body plant: vehicles as rapier3d bodies moved by Fossen's 6-DOF hydrodynamics
//! (added mass, linear + quadratic damping, weight and buoyancy, a current), thrusters with
//! limits and first-order lag under a weighted pseudo-inverse allocation, and a PD velocity
//! autopilot.
#![warn(missing_docs)]

mod autopilot;
pub mod characterise;
mod current;
mod hydro;
mod plant;
mod thrusters;

#[cfg(test)]
mod physics_tests;

pub use autopilot::{Autopilot, Reach};
pub use current::{CurrentProfile, GaussMarkov};
pub use hydro::{Environment, Frame, Hydro, Six};
pub use plant::{Contact, PlantError, RigidPlant, StepStats, VehicleSetup};
pub use thrusters::{Allocation, Allocator, PRIORITY_GROUP_NAMES, PRIORITY_GROUPS, ThrusterBank};
