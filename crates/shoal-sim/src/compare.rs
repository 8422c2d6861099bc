//! `shoal compare`: one scenario on both plants from the same initial state, and how far apart
//! the results are.

use std::collections::HashMap;
use std::path::Path;

use serde::Serialize;
use shoal_core::Vec3;
use shoal_scenario::{PlantKind, Scenario, ScenarioError};

use crate::record::{TrajectoryError, TrajectoryReader};
use crate::{RunOptions, SimError, Summary, run};

/// Why a comparison could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The scenario cannot run on the rigid plant.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A run failed to write its output.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A trajectory could not be read back.
    #[error("cannot read the trajectory back: {0}")]
    Read(#[from] TrajectoryError),
}

/// One plant's side of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PlantFigures {
    /// "ideal" or "rigid".
    pub plant: String,
    /// Its verdict.
    pub verdict: String,
    /// Consensus point, m.
    pub consensus_point: [f64; 3],
    /// Time to consensus, s (null if not reached).
    pub time_to_consensus_s: Option<f64>,
    /// Smallest point clearance over all obstacles, m.
    pub min_point_clearance_m: Option<f64>,
    /// Smallest hull clearance (bounding-sphere estimate) over all obstacles, m.
    pub min_hull_clearance_m: Option<f64>,
    /// Thruster-level saturation fraction.
    pub saturation_fraction: f64,
    /// Thruster energy, J (null on the ideal plant or when unknown).
    pub thruster_energy_j: Option<f64>,
    /// Simulated time, s.
    pub duration_s: f64,
}

/// `compare.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// Largest distance between a vehicle's rigid and ideal positions at a common sample time, m.
    pub max_deviation_m: f64,
    /// Vehicle and time of that largest distance.
    pub max_deviation_at: (String, f64),
    /// RMS of those distances over vehicles and common sample times, m.
    pub rms_deviation_m: f64,
    /// Common sample times compared.
    pub samples: usize,
    /// |consensus point (rigid) − consensus point (ideal)|, m.
    pub consensus_shift_m: f64,
    /// The ideal plant's figures.
    pub ideal: PlantFigures,
    /// The rigid plant's figures.
    pub rigid: PlantFigures,
}

fn figures(s: &Summary) -> PlantFigures {
    PlantFigures {
        plant: s.plant.clone(),
        verdict: s.verdict.as_str().to_string(),
        consensus_point: s.consensus.point,
        time_to_consensus_s: s.consensus.time_to_consensus_s,
        min_point_clearance_m: s.min_point_clearance(),
        min_hull_clearance_m: s.min_hull_clearance(),
        saturation_fraction: s.saturation_fraction,
        thruster_energy_j: s.rigid.as_ref().and_then(|r| r.thruster_energy_j),
        duration_s: s.duration_s,
    }
}

/// Rows keyed by (sample time in output periods, vehicle).
fn read_positions(path: &Path, rate_hz: f64) -> Result<HashMap<(u64, String), Vec3>, CompareError> {
    let mut out = HashMap::new();
    for row in TrajectoryReader::open(path)? {
        let row = row?;
        let k = (row.t * rate_hz).round();
        // Only rows on the sampling grid (the rigid plant writes at the step that reaches it).
        if (row.t * rate_hz - k).abs() < 0.05 {
            out.insert((k as u64, row.vehicle), row.position);
        }
    }
    Ok(out)
}

/// Runs `s` on the ideal and the rigid plant into `out/ideal` and `out/rigid`, writes
/// `out/compare.json` and returns it.
pub fn compare(s: &Scenario, out: &Path, seed: Option<u64>) -> Result<Comparison, CompareError> {
    let rigid_s = s.clone().with_plant(PlantKind::Rigid)?;
    let ideal_s = s.clone().with_plant(PlantKind::Ideal)?;
    let (di, dr) = (out.join("ideal"), out.join("rigid"));
    let ideal = run(&ideal_s, RunOptions { out_dir: Some(di.clone()), seed, ..Default::default() })?;
    let rigid = run(&rigid_s, RunOptions { out_dir: Some(dr.clone()), seed, ..Default::default() })?;
    let pi = read_positions(&di.join("trajectory.csv"), s.output_rate_hz)?;
    let pr = read_positions(&dr.join("trajectory.csv"), s.output_rate_hz)?;
    let mut keys: Vec<&(u64, String)> = pi.keys().filter(|k| pr.contains_key(*k)).collect();
    keys.sort();
    let (mut max, mut at, mut sum) = (0.0f64, (String::new(), 0.0), 0.0);
    for k in &keys {
        let d = (pi[*k] - pr[*k]).norm();
        sum += d * d;
        if d > max {
            max = d;
            at = (k.1.clone(), k.0 as f64 / s.output_rate_hz);
        }
    }
    let samples = keys.iter().map(|k| k.0).collect::<std::collections::BTreeSet<_>>().len();
    let shift = (Vec3::from(rigid.consensus.point) - Vec3::from(ideal.consensus.point)).norm();
    let c = Comparison {
        scenario: s.name.clone(),
        max_deviation_m: max,
        max_deviation_at: at,
        rms_deviation_m: (sum / keys.len().max(1) as f64).sqrt(),
        samples,
        consensus_shift_m: shift,
        ideal: figures(&ideal),
        rigid: figures(&rigid),
    };
    let path = out.join("compare.json");
    let text = serde_json::to_string_pretty(&c).unwrap_or_default() + "\n";
    std::fs::write(&path, text).map_err(|source| SimError::Output { path, source })?;
    Ok(c)
}
