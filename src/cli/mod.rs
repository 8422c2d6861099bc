//! The commands. Each module is one command (or the shared parts of several); the root crate's
//! library does the work, so these only read flags, print and choose the exit code.

use std::path::Path;

use shoal::{Scenario, Verdict};

pub mod args;
pub mod bridge;
pub mod check;
pub mod cluster;
pub mod compare;
pub mod files;
pub mod maneuver;
pub mod model;
pub mod progress;
pub mod run;
pub mod sweep;
pub mod video;

/// Exit code of a run that passed.
pub const EXIT_PASS: u8 = 0;
/// Exit code of a violation or a failed assertion.
pub const EXIT_FAIL: u8 = 1;
/// Exit code of bad input (a scenario, model or argument that was rejected).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run interrupted by Ctrl-C (128 + SIGINT, as shells report it).
pub const EXIT_INTERRUPTED: u8 = 130;

/// The exit code of a verdict.
pub fn exit_for(v: Verdict) -> u8 {
    match v {
        Verdict::Pass => EXIT_PASS,
        Verdict::Fail => EXIT_FAIL,
        Verdict::Interrupted => EXIT_INTERRUPTED,
    }
}

/// Prints a bad input's message and gives its exit code.
pub fn bad_input(e: impl std::fmt::Display) -> u8 {
    eprintln!("{e}");
    EXIT_BAD_INPUT
}

/// An error and its causes in one line, "what: why: why", each said once: shoal's errors keep
/// their cause as a source *and* say it in their own message, so a cause already said is
/// skipped.
pub fn chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let said = cause.to_string();
        if out.contains(&said) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&said);
    }
    out
}

/// The scenario at `path`, or the built-in flagship.
pub fn load(path: Option<&Path>) -> Result<Scenario, shoal::ScenarioError> {
    match path {
        // Absolute, so that the run directory's summary names a file that `shoal plot` and
        // `shoal render` find from anywhere.
        Some(p) => Scenario::from_file(&std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())),
        None => shoal::builtin_scenario(),
    }
}

#[cfg(test)]
mod tests {
    use shoal::plant::PlantError;
    use shoal::sim::SimError;

    #[test]
    fn a_cause_already_said_is_not_said_again() {
        let e = anyhow::Error::new(SimError::Plant(PlantError::NoModel(1))).context("running x.toml");
        let line = super::chain(&e);
        let cause = PlantError::NoModel(1).to_string();
        assert_eq!(line, format!("running x.toml: cannot build the rigid plant: {cause}"));
        let plain = anyhow::anyhow!("no such file").context("writing out.csv");
        assert_eq!(super::chain(&plain), "writing out.csv: no such file");
    }
}
