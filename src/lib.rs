//! shoal: a co-simulator for fleets of AUVs running the distributed consensus law with
//! inverse-optimal obstacle avoidance. This crate is the CLI and a thin facade over the crates
//! under `crates/`; see ARCHITECTURE.md.
//!
//! ```
//! let s = shoal::builtin_scenario().unwrap();
//! assert_eq!(s.name, "paper-5-2");
//! ```
#![warn(missing_docs)]

pub use shoal_core as core;
pub use shoal_law as law;
pub use shoal_scenario as scenario;
pub use shoal_sim as sim;

pub use shoal_scenario::{Scenario, ScenarioError};
pub use shoal_sim::{RunOptions, Summary, Verdict, run};

/// The scenario `shoal run` uses when given none: the paper's section 5.2.
pub const BUILTIN_SCENARIO_TOML: &str = include_str!("../scenarios/paper-5-2.toml");
/// The name the built-in scenario is reported under.
pub const BUILTIN_SCENARIO_ORIGIN: &str = "<built-in>/scenarios/paper-5-2.toml";

/// The built-in scenario, validated.
pub fn builtin_scenario() -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_str(BUILTIN_SCENARIO_TOML, BUILTIN_SCENARIO_ORIGIN.as_ref())
}
