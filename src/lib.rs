//! shoal: a co-simulator for fleets of AUVs running the distributed consensus law with
//! inverse-optimal obstacle avoidance. This crate is the CLI and a thin facade over the crates
//! under `crates/`; see ARCHITECTURE.md.
//!
//! ```
//! let s = shoal::builtin_scenario().unwrap();
//! assert_eq!(s.name, "fleet-5-bluerov2-hull-aware");
//! assert_eq!(shoal::paper_5_2().unwrap().name, "paper-5-2");
//! ```
#![warn(missing_docs)]

pub use shoal_core as core;
pub use shoal_law as law;
pub use shoal_plant as plant;
pub use shoal_safety as safety;
pub use shoal_scenario as scenario;
pub use shoal_sim as sim;
pub use shoal_sweep as sweep;

pub mod junit;
pub mod plot;
pub mod testing;
#[cfg(feature = "render")]
pub mod video;

pub use shoal_scenario::{Scenario, ScenarioError};
pub use shoal_sim::{RunOptions, Summary, Verdict, run};

/// The scenario `shoal run` uses when given none: the flagship, five BlueROV2 Heavy in the paper's
/// section 5.2 geometry on the rigid plant with the hull-aware barrier (it passes; its
/// point-protecting twin, `scenarios/fleet-5-bluerov2.toml`, fails: two hulls touch obstacles
/// their reference points clear).
pub const BUILTIN_SCENARIO_TOML: &str = include_str!("../scenarios/fleet-5-bluerov2-hull-aware.toml");
/// The name the built-in scenario is reported under.
pub const BUILTIN_SCENARIO_ORIGIN: &str = "<built-in>/scenarios/fleet-5-bluerov2-hull-aware.toml";
/// The paper's section 5.2 (ideal plant), embedded.
pub const PAPER_5_2_TOML: &str = include_str!("../scenarios/paper-5-2.toml");

/// The built-in scenario, validated. Its model is shoal-scenario's built-in copy of
/// `models/bluerov2-heavy.toml` (found by name), so it runs wherever the binary is.
pub fn builtin_scenario() -> Result<Scenario, ScenarioError> {
    let text = BUILTIN_SCENARIO_TOML.replace("\"../models/bluerov2-heavy.toml\"", "\"bluerov2-heavy\"");
    Scenario::from_toml_str(&text, BUILTIN_SCENARIO_ORIGIN.as_ref())
}

/// The paper's section 5.2 on the ideal plant, validated.
pub fn paper_5_2() -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_str(PAPER_5_2_TOML, "<built-in>/scenarios/paper-5-2.toml".as_ref())
}

/// Why a run directory's scenario cannot be found again.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// summary.json cannot be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// summary.json is not JSON.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: serde_json::Error,
    },
    /// summary.json names no scenario file.
    #[error("{}: no scenario_file", .0.display())]
    NoScenario(std::path::PathBuf),
    /// The scenario it names does not validate (any more).
    #[error("the run's scenario {file}: {source}")]
    Scenario {
        /// The scenario file.
        file: String,
        /// Why.
        source: ScenarioError,
    },
    /// The scenario does not validate on the plant the run used.
    #[error("the run's scenario {file} on its plant: {source}")]
    Plant {
        /// The scenario file.
        file: String,
        /// Why.
        source: ScenarioError,
    },
}

/// A violation as summary.json lists it, read back (the figures mark it, the video flashes it).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedViolation {
    /// Simulated time, s.
    pub t: f64,
    /// The vehicle's id.
    pub vehicle: String,
    /// The obstacle's id, or the other vehicle's (`contact`, `separation`), or empty.
    pub other: String,
    /// Its kind as written ("hull", "point", "contact", …; "violation" where none is).
    pub kind: String,
}

/// The violations of a run's summary.json, in the order written (entries without a finite time
/// or a vehicle are left out).
pub fn recorded_violations(summary: &serde_json::Value) -> Vec<RecordedViolation> {
    let list = summary["violations"].as_array().map(Vec::as_slice).unwrap_or_default();
    list.iter()
        .filter_map(|v| {
            Some(RecordedViolation {
                t: v["t"].as_f64().filter(|t| t.is_finite())?,
                vehicle: v["vehicle"].as_str()?.to_string(),
                other: v["obstacle"].as_str().unwrap_or_default().to_string(),
                kind: v["kind"].as_str().unwrap_or("violation").to_string(),
            })
        })
        .collect()
}

/// The scenario a run directory was made from (its summary's `scenario_file`, or the built-in
/// scenario), on the plant the run used, with the summary itself.
pub fn scenario_of_run(dir: &std::path::Path) -> Result<(Scenario, serde_json::Value), RunDirError> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|source| RunDirError::Read { path: path.clone(), source })?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).map_err(|source| RunDirError::Json { path: path.clone(), source })?;
    let file = summary["scenario_file"].as_str().ok_or_else(|| RunDirError::NoScenario(path.clone()))?;
    let mut s = if file == BUILTIN_SCENARIO_ORIGIN {
        builtin_scenario()
    } else {
        Scenario::from_file(std::path::Path::new(file))
    }
    .map_err(|source| RunDirError::Scenario { file: file.to_string(), source })?;
    let plant = match summary["plant"].as_str() {
        Some("ideal") => Some(shoal_scenario::PlantKind::Ideal),
        Some("rigid") => Some(shoal_scenario::PlantKind::Rigid),
        _ => None,
    };
    if let Some(p) = plant.filter(|p| *p != s.plant) {
        s = s.with_plant(p).map_err(|source| RunDirError::Plant { file: file.to_string(), source })?;
    }
    Ok((s, summary))
}
