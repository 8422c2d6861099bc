//! Verdicts that say what happened: a non-finite number is never a pass, and never reaches a
//! file.

use shoal::core::ViolationKind;
use shoal::sim::summary::Verdict;
use shoal::{RunOptions, Scenario};

use crate::util::{scenario, temp_dir};

/// The flagship's fleet, 20 s, with every vehicle's model changed by `edit` after validation
/// (what a numeric range now refuses in a file, built here to reach the loop's own guard).
fn flagship_with(edit: impl Fn(&mut shoal::core::RigidModel)) -> Scenario {
    let mut s = scenario("fleet-5-bluerov2-hull-aware.toml");
    s.duration = 20.0;
    for v in &mut s.vehicles {
        edit(v.model.rigid.as_mut().expect("a rigid model"));
    }
    s
}

fn assert_diverged(s: &Scenario, name: &str) {
    let dir = temp_dir(name);
    let r = shoal::run(s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    assert_eq!(r.verdict, Verdict::Fail, "{}", r.stop_reason);
    let d = r.violations.iter().find(|v| v.kind == ViolationKind::Diverged).expect("a diverged violation");
    assert!(!d.vehicle.is_empty() && d.t > 0.0 && d.t < 1.0, "{d:?}");
    assert!(r.stop_reason.starts_with("diverged: the ") && r.stop_reason.contains(&d.vehicle), "{}", r.stop_reason);
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    assert!(csv.lines().count() > 5, "the finite rows before it are kept");
    assert!(!csv.to_lowercase().contains("nan") && !csv.contains("inf"), "a non-finite number reached trajectory.csv");
    let summary = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    assert!(summary.contains("\"verdict\": \"fail\"") && summary.contains("\"diverged\""), "{summary}");
}

#[test]
fn a_mass_of_1e308_is_a_diverged_failure_not_a_pass() {
    // On a0dfcbd: NaN in every thrust_n cell after t = 0, verdict pass. (An autopilot gain of
    // 1e308 did the same there; since the priority allocator it saturates the thrusters instead,
    // and the file's range refuses it.)
    assert_diverged(&flagship_with(|m| m.hydro.mass = 1e308), "diverged-mass");
}

#[test]
fn an_ideal_run_whose_integrator_cannot_advance_fails() {
    // On a0dfcbd, `law.w-p = 1e308` ended "dopri5 step size underflow at t = 0 s", 0 steps,
    // inf/NaN in trajectory.csv, verdict pass.
    let mut s = scenario("paper-5-2.toml");
    s.law.w_p = 1e308;
    let dir = temp_dir("diverged-ideal");
    let r = shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    assert_eq!(r.verdict, Verdict::Fail, "{}", r.stop_reason);
    assert!(r.violations.iter().any(|v| v.kind == ViolationKind::Diverged), "{:?}", r.violations);
    assert!(r.stop_reason.starts_with("diverged: "), "{}", r.stop_reason);
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    assert!(!csv.to_lowercase().contains("nan") && !csv.contains("inf"), "{csv}");
}
