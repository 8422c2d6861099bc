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

/// The flagship (which fails with two hull entries on obstacles, no vehicle contact) with
/// `[assert]` lines added.
fn flagship_asserting(lines: &str) -> Scenario {
    let path = crate::util::root().join("scenarios/fleet-5-bluerov2.toml");
    let text = std::fs::read_to_string(&path)
        .expect("read")
        .replace("[consensus]", &format!("[assert]\n{lines}\n\n[consensus]"));
    Scenario::from_toml_str(&text, &path).expect("validates")
}

#[test]
fn no_contacts_counts_hulls_touching_obstacles_and_no_vehicle_contacts_counts_pairs_only() {
    // On a0dfcbd `no-contacts = true` passed this run, which printed hull contacts: it counted
    // vehicle–vehicle contacts only.
    let s = flagship_asserting("no-contacts = true\nno-vehicle-contacts = true");
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    let hull_entries = r.violations.iter().filter(|v| v.kind == ViolationKind::Hull).count();
    assert!(hull_entries >= 2, "{:?}", r.violations);
    let get = |name: &str| r.assertions.iter().find(|a| a.name == name).expect(name).clone();
    let any = get("no-contacts");
    assert_eq!((any.pass, any.measured), (false, Some(hull_entries as f64)), "{any:?}");
    let pairs = get("no-vehicle-contacts");
    assert_eq!((pairs.pass, pairs.measured), (true, Some(0.0)), "{pairs:?}");
    assert!(r.verdict_reason().contains("assert no-contacts failed: measured 2, bound 0"), "{}", r.verdict_reason());
}

#[test]
fn the_closest_pair_is_reported_without_a_minimum_separation() {
    // On a0dfcbd `separation` was null unless `[safety] min-separation-m` was set.
    let s = scenario("fleet-5-bluerov2-hull-aware.toml");
    assert!(s.min_separation.is_none());
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    let sep = &r.separation;
    let d = sep.closest_m.expect("a closest pair");
    // The same pass as with `min-separation-m = 0.05` (tests/rigid.rs): auv1 and auv5, ~17 cm.
    assert!(d > 0.05 && d < 0.2, "{sep:?}");
    assert_eq!(sep.closest_pair.as_ref().map(|p| [p[0].as_str(), p[1].as_str()]), Some(["auv1", "auv5"]));
    assert!(sep.min_separation_m.is_none());
}

#[test]
fn the_closest_pair_is_exact_however_far_apart_the_vehicles_stay() {
    // Two point vehicles that never come within the judge's watch distance of each other: the
    // closest pair is still their true distance at its smallest (here at t = 0).
    let text = r#"
name = "far-apart"
plant = "ideal"
duration-s = 1.0
[law]
w-p = 0.001
w-c = 1000.0
[graph]
topology = "line"
[[vehicles]]
id = "a"
position-m = [0.0, 0.0, 0.0]
[[vehicles]]
id = "b"
position-m = [300.0, 400.0, 0.0]
"#;
    let s = Scenario::from_toml_str(text, "far.toml".as_ref()).expect("validates");
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    let d = r.separation.closest_m.expect("closest pair");
    assert!(d < 500.0 && d > 499.0, "{d}");
}
