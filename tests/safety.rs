//! The judge inside real runs: clearances against closed forms, and entries that happen between
//! two samples.

use shoal::{RunOptions, Scenario, Verdict};

use crate::util::root;

/// Two point vehicles on a line graph, 20 m apart along x, and one obstacle 3 m off their
/// path: the law is pure consensus (the obstacle's reaction zone is never reached), so
/// y₁ − y₂ = e₀ e^{−2kt} with k = w_p / w_c, and the mean stays put.
fn two_on_a_line(integrator: &str) -> Scenario {
    let text = format!(
        r#"
name = "two-on-a-line"
duration-s = 6.0
plant = "ideal"
[ideal]
{integrator}
[law]
w-p = 0.8
w-c = 4.0
[graph]
topology = "line"
[[vehicles]]
id = "a"
position-m = [0.0, 0.0, 0.0]
[[vehicles]]
id = "b"
position-m = [20.0, 0.0, 0.0]
[[obstacles]]
id = "rock"
centre-m = [5.0, 3.0, 0.0]
collision-radius-m = 0.5
diagnostic-radius-m = 1.0
[consensus]
tolerance-m = 0.001
stop = false
[output]
rate-hz = 10.0
"#
    );
    Scenario::from_toml_str(&text, &root().join("scenarios/two-on-a-line.toml")).expect("valid")
}

fn clearance_of_a(x: f64) -> f64 {
    ((x - 5.0).powi(2) + 9.0).sqrt() - 0.5
}

#[test]
fn on_the_ideal_plant_point_clearance_equals_the_analytic_distance_to_1e_9() {
    let k = 0.8 / 4.0;
    // dopri5 against the exact solution x_a(t) = 10 − 10 e^{−2kt}.
    let s = two_on_a_line("integrator = \"dopri5\"\nrtol = 1e-12\natol = 1e-12");
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    assert_eq!(r.verdict, Verdict::Pass, "{:?}", r.violations);
    let o = &r.obstacles[0];
    let (c, t) = (o.min_point_clearance_m.expect("present"), o.min_point_clearance_t_s.expect("present"));
    assert_eq!(o.min_point_clearance_vehicle.as_deref(), Some("a"));
    let analytic = clearance_of_a(10.0 - 10.0 * (-2.0 * k * t).exp());
    assert!((c - analytic).abs() <= 1e-9, "sampled {c} at {t} s vs analytic {analytic}");
    // The minimum is the closest sample to the true closest approach (2.5 m at t = ln 2 / 2k).
    let t_star = std::f64::consts::LN_2 / (2.0 * k);
    assert!((2.5 - 1e-9..2.5 + 1e-3).contains(&c) && (t - t_star).abs() < 0.2, "{c} at {t} s (closest {t_star} s)");
    assert_eq!(o.min_hull_clearance_m, Some(c), "a point's hull clearance is its point clearance");

    // Euler's discrete solution is known exactly too: e_k = e₀ (1 − 2kh)^k.
    let h = 0.05;
    let s = two_on_a_line(&format!("integrator = \"euler\"\nstep-s = {h}"));
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    let o = &r.obstacles[0];
    let (c, t) = (o.min_point_clearance_m.expect("present"), o.min_point_clearance_t_s.expect("present"));
    let step = (t / h).round() as i32;
    assert!((t - step as f64 * h).abs() < 1e-9, "a sample time: {t}");
    let analytic = clearance_of_a(10.0 - 10.0 * (1.0 - 2.0 * k * h).powi(step));
    assert!((c - analytic).abs() <= 1e-9, "step {step}: {c} vs {analytic}");
    // …and it is the smallest over every step.
    let best = (0..=120).map(|n| clearance_of_a(10.0 - 10.0 * (1.0 - 2.0 * k * h).powi(n))).fold(f64::MAX, f64::min);
    assert!((c - best).abs() <= 1e-9, "{c} vs the best step's {best}");
}

/// AUV a at 16 m/s: its first 0.1 s Euler step is a straight 1.6 m line that passes 5 cm from a
/// 0.1 m zone ("needle") and 0.3 m from another ("pin"). Both samples are clear of both.
fn fast_crossing(hull: bool) -> Scenario {
    let model = if hull { "model = \"../models/sphere-0.3m.toml\"\n" } else { "" };
    let text = format!(
        r#"
name = "fast-crossing"
duration-s = 1.0
plant = "ideal"
[ideal]
integrator = "euler"
step-s = 0.1
[law]
w-p = 4.0
w-c = 4.0
[graph]
topology = "line"
[[vehicles]]
id = "a"
{model}position-m = [0.0, 0.0, 0.0]
offset-m = [-2.0, 0.0, 0.0]
[[vehicles]]
id = "b"
{model}position-m = [20.0, 0.0, 0.0]
offset-m = [2.0, 0.0, 0.0]
[[obstacles]]
id = "needle"
centre-m = [0.6, 0.05, 0.0]
collision-radius-m = 0.1
diagnostic-radius-m = 0.15
[[obstacles]]
id = "pin"
centre-m = [1.2, 0.3, 0.0]
collision-radius-m = 0.1
diagnostic-radius-m = 0.15
[consensus]
tolerance-m = 0.01
[output]
rate-hz = 10.0
"#
    );
    Scenario::from_toml_str(&text, &root().join("scenarios/fast-crossing.toml")).expect("valid")
}

#[test]
fn a_fast_crossing_of_thin_zones_between_samples_is_caught_with_its_contact_time() {
    let h = 0.1;
    // a moves from x = 0 to x = 1.6 along y = z = 0 in the first step, at 16 m/s.
    let speed = 16.0;
    // Point vehicles: the needle is entered when a is √(0.1² − 0.05²) before its centre.
    let r = shoal::run(&fast_crossing(false), RunOptions::default()).expect("run");
    let needle: Vec<_> = r.violations.iter().filter(|v| v.other == "needle").collect();
    assert_eq!(needle.len(), 1, "{:?}", r.violations);
    let v = needle[0];
    assert_eq!((v.kind.as_str(), v.vehicle.as_str(), v.between_samples), ("point", "a", true));
    let analytic = (0.6 - (0.01f64 - 0.0025).sqrt()) / speed;
    assert!((v.t - analytic).abs() <= h, "{} vs {analytic}", v.t);
    // An Euler step is exactly that straight line, so the time is exact, not just within a step.
    assert!((v.t - analytic).abs() <= 1e-9, "{} vs {analytic}", v.t);
    assert!((v.depth_m - 0.05).abs() <= 1e-9, "5 cm deep at its closest: {}", v.depth_m);
    // The pin is 0.3 m off the path: a point passes it clear.
    assert!(r.violations.iter().all(|v| v.other != "pin"), "{:?}", r.violations);
    assert_eq!(r.verdict, Verdict::Fail);
    assert_eq!(r.counters.between_samples_entries, 1);
    assert_eq!(r.obstacles[0].penetrations, 1);
    // No sample was inside: the run went on to its end (the law is defined at every sample).
    assert!((r.duration_s - 1.0).abs() < 1e-9, "{}", r.duration_s);

    // 0.3 m spheres: the pin's zone is touched by the hull, 0.4 m from its centre.
    let r = shoal::run(&fast_crossing(true), RunOptions::default()).expect("run");
    let pin: Vec<_> = r.violations.iter().filter(|v| v.other == "pin").collect();
    assert_eq!(pin.len(), 1, "{:?}", r.violations);
    let v = pin[0];
    assert_eq!((v.kind.as_str(), v.vehicle.as_str(), v.between_samples), ("hull", "a", true));
    let analytic = (1.2 - (0.16f64 - 0.09).sqrt()) / speed;
    assert!((v.t - analytic).abs() <= h, "{} vs {analytic}", v.t);
    assert!((v.t - analytic).abs() <= 1e-3 * h, "parry's cast to its tolerance: {} vs {analytic}", v.t);
    assert!((v.depth_m - 0.1).abs() <= 1e-6, "0.4 m reach, 0.3 m pass: {}", v.depth_m);
    let pin = &r.obstacles[1];
    assert!((pin.min_hull_clearance_m.expect("present") + 0.1).abs() <= 1e-6, "{:?}", pin.min_hull_clearance_m);
    assert!(pin.min_point_clearance_m.expect("present") > 0.1, "the point never came near");
}
