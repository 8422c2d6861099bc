//! The co-simulation loops. The ideal plant: exact single-integrator kinematics ẋ_i = u_i
//! under the continuous law, integrated by adaptive Dormand–Prince 5(4) with event location on
//! zone boundaries, or by fixed-step Euler (zero-order hold) / RK4, with the optimality
//! certificate J1, J2, J3 integrated alongside. The rigid plant (shoal-plant): the law at the
//! control rate, speed-limit shaping, the physics at its rate. Both watch clearances and zones
//! and write the run directory (`summary.json`, `trajectory.csv`) so that an interrupted run still
//! leaves a complete summary; `compare` runs a scenario on both.
//!
//! ```
//! let s = shoal_scenario::Scenario::from_file("../../scenarios/paper-5-1.toml".as_ref()).unwrap();
//! let summary = shoal_sim::run(&s, shoal_sim::RunOptions::default()).unwrap();
//! assert_eq!(summary.verdict, shoal_sim::Verdict::Pass);
//! // The centroid is conserved without active obstacles: (15.6, 18.8, 15.6).
//! assert!((summary.consensus.point[0] - 15.6).abs() < 1e-6);
//! ```
#![warn(missing_docs)]

pub mod comms;
mod compare;
pub mod dopri;
pub mod external;
pub mod mcap_log;
mod monitor;
mod record;
mod run;
mod streams;
pub mod summary;

pub use compare::{CompareError, Comparison, PlantFigures, compare};
pub use monitor::spread;
pub use record::{
    THRUSTER_COLUMNS, TRAJECTORY_COLUMNS, TrajectoryError, TrajectoryReader, TrajectoryRow, remove_if_there,
};
pub use run::{CHECKPOINT_EVERY, Observation, Observer, RunOptions, SimError, StepError, StepOptions, Stepper, run};
pub use summary::{Summary, Verdict};
