//! Write your own `#[test]`s against shoal: load or build a scenario, run it headless, and assert
//! on the verdict and the figures. Every assertion panics with a message that says what failed,
//! where and when — the run's violations, failed `[assert]` bounds and the figure asked about.
//!
//! ```
//! use shoal::testing::Trial;
//!
//! let trial = Trial::from_file("scenarios/paper-5-1.toml");
//! trial
//!     .assert_pass()
//!     .assert_gathered_within(30.0)
//!     .assert_min_point_clearance(1.0);
//! assert!(trial.summary.consensus.spread_m < 1e-6);
//! ```

use std::path::Path;

use crate::sim::summary::ObstacleSummary;
use crate::{RunOptions, Scenario, Summary, Verdict};

/// A scenario that has been run, with its summary.
#[derive(Debug, Clone)]
pub struct Trial {
    /// Everything summary.json holds.
    pub summary: Summary,
}

impl Trial {
    /// Loads and runs a scenario file (relative paths are taken from the current directory,
    /// which is the package root under `cargo test`). Panics with the validation messages on bad
    /// input.
    pub fn from_file(path: impl AsRef<Path>) -> Self {
        let path = path.as_ref();
        let s = Scenario::from_file(path)
            .unwrap_or_else(|e| panic!("shoal: {} is not a valid scenario:\n{e}", path.display()));
        Self::run(&s)
    }

    /// Validates and runs scenario text (`origin` anchors relative model paths).
    pub fn from_toml(text: &str, origin: impl AsRef<Path>) -> Self {
        let s = Scenario::from_toml_str(text, origin.as_ref())
            .unwrap_or_else(|e| panic!("shoal: the scenario is not valid:\n{e}"));
        Self::run(&s)
    }

    /// Runs a validated scenario headless (no run directory).
    pub fn run(s: &Scenario) -> Self {
        let summary = crate::run(s, RunOptions::default())
            .unwrap_or_else(|e| panic!("shoal: running {} failed: {e}", s.source.display()));
        Self { summary }
    }

    fn what_went_wrong(&self) -> String {
        let s = &self.summary;
        let mut lines = vec![format!(
            "scenario {} ({} plant): verdict {} — {}",
            s.scenario,
            s.plant,
            s.verdict.as_str(),
            s.stop_reason
        )];
        lines.extend(s.violations.iter().map(|v| {
            format!(
                "  violation at t = {:.4} s: {} in {} ({}), depth {:.4} m",
                v.t, v.vehicle, v.other, v.kind, v.depth_m
            )
        }));
        lines.extend(s.assertions.iter().filter(|a| !a.pass).map(|a| {
            format!(
                "  assert {} failed: measured {}, bound {}",
                a.name,
                a.measured.map_or("nothing".into(), |m| m.to_string()),
                a.bound
            )
        }));
        lines.join("\n")
    }

    /// The run passed: no violation, every `[assert]` bound held, not interrupted.
    #[track_caller]
    pub fn assert_pass(&self) -> &Self {
        assert!(self.summary.verdict == Verdict::Pass, "{}", self.what_went_wrong());
        self
    }

    /// The run failed (a scenario that must fail, e.g. a regression guard for a known hazard).
    #[track_caller]
    pub fn assert_fail(&self) -> &Self {
        assert!(self.summary.verdict == Verdict::Fail, "expected a failing run, got:\n{}", self.what_went_wrong());
        self
    }

    /// The fleet was gathered (spread under the scenario's tolerance to the end) by `t` seconds.
    #[track_caller]
    pub fn assert_gathered_within(&self, t: f64) -> &Self {
        let c = &self.summary.consensus;
        match c.time_to_consensus_s {
            Some(tc) => assert!(tc <= t, "gathered at {tc:.3} s, later than {t} s\n{}", self.what_went_wrong()),
            None => panic!(
                "never gathered (final spread {:.4} m > {} m)\n{}",
                c.spread_m,
                c.tolerance_m,
                self.what_went_wrong()
            ),
        }
        self
    }

    /// Every obstacle's smallest point clearance was at least `m` metres.
    #[track_caller]
    pub fn assert_min_point_clearance(&self, m: f64) -> &Self {
        self.assert_clearance("point", m, |o| o.min_point_clearance_m)
    }

    /// Every obstacle's smallest hull clearance was at least `m` metres.
    #[track_caller]
    pub fn assert_min_hull_clearance(&self, m: f64) -> &Self {
        self.assert_clearance("hull", m, |o| o.min_hull_clearance_m)
    }

    #[track_caller]
    fn assert_clearance(&self, what: &str, m: f64, get: fn(&ObstacleSummary) -> Option<f64>) -> &Self {
        for o in &self.summary.obstacles {
            if let Some(c) = get(o) {
                assert!(
                    c >= m,
                    "{what} clearance to {} fell to {c:.4} m < {m} m (closest point: vehicle {}, t = {:.3} s)\n{}",
                    o.id,
                    o.min_point_clearance_vehicle.as_deref().unwrap_or("?"),
                    o.min_point_clearance_t_s.unwrap_or(f64::NAN),
                    self.what_went_wrong()
                );
            }
        }
        self
    }
}
