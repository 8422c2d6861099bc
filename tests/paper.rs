//! The paper's simulations reproduced, and the ideal plant's invariants along real runs.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use shoal::core::{Vec3, ViolationKind};
use shoal::law::{ConsensusLaw, ObstacleField};
use shoal::{RunOptions, Scenario, Verdict};

use crate::util::{root, scenario, temp_dir};

fn with_text(s: &Scenario, edit: impl Fn(String) -> String) -> Scenario {
    let text = std::fs::read_to_string(&s.source).expect("read");
    Scenario::from_toml_str(&edit(text), &s.source).expect("edited scenario validates")
}

#[test]
fn paper_5_1_reproduces_its_consensus_point_to_2_cm() {
    let s = scenario("paper-5-1.toml");
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    assert_eq!(r.verdict, Verdict::Pass);
    let paper = [15.59, 18.8, 15.59];
    for k in 0..3 {
        assert!((r.consensus.point[k] - paper[k]).abs() <= 0.02, "axis {k}: {:?} vs {paper:?}", r.consensus.point);
    }
    assert!(r.consensus.spread_m < 1e-6, "gathered: spread {}", r.consensus.spread_m);
    // No vehicle comes near the obstacle, so h = 0 and J = V(X0) with J1 = J2 (LQR equality).
    let c = r.certificate.expect("certificate");
    assert_eq!(c.j3, 0.0);
    assert!(c.gap_rel.expect("defined") < 1e-8, "certificate gap {:?}", c.gap_rel);
    assert!((c.j1 - c.j2).abs() < 1e-6 * c.j1);
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    // The first command of AUV 2 is the largest: |(−11.4, −8.8, −11.4)| = 18.37 m/s.
    assert!((r.max_command_m_s - 337.36f64.sqrt()).abs() < 1e-9, "{}", r.max_command_m_s);
    assert!(r.obstacles[0].min_point_clearance_m.expect("present") > 1.0);
}

#[test]
fn paper_5_2_avoids_every_obstacle_and_certifies_j_equals_v0() {
    let s = scenario("paper-5-2.toml");
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    assert_eq!(r.verdict, Verdict::Pass, "{:?}", r.violations);
    // Obstacles 1 and 3 lie on the trajectories of AUV 2 and AUV 1: their reaction zones are
    // entered and left, never the collision zones.
    for j in [0, 2] {
        let o = &r.obstacles[j];
        assert!(o.reaction_entries >= 1, "{} entered", o.id);
        assert_eq!(o.penetrations, 0);
        let c = o.min_point_clearance_m.expect("present");
        assert!(c > 0.0 && c < o_diag(&s, j) - s.obstacles[j].collision_radius, "{}: {c}", o.id);
    }
    assert!(r.consensus.spread_m < 1e-6);
    let c = r.certificate.expect("certificate");
    assert!(c.gap_rel.expect("defined") < 1e-8, "J = {} vs V0 = {}: gap {:?}", c.j, c.v0, c.gap_rel);
    // J1 = J / 2 exactly: U = −∇V/(2 w_c²) makes w_c²|U|² half of the running cost.
    assert!((c.j1 - 0.5 * c.j).abs() < 1e-8 * c.j);
    // At the paper's weights h goes negative (Remark 3's condition fails) — see EXPERIMENTS.md.
    assert!(!c.h_nonnegative && c.h_min < 0.0);
    assert!(c.j3 < 0.0);
}

fn o_diag(s: &Scenario, j: usize) -> f64 {
    s.obstacles[j].diagnostic_radius
}

#[test]
fn every_shipped_scenario_validates_and_runs() {
    let mut n = 0;
    let mut entries: Vec<_> =
        std::fs::read_dir(root().join("scenarios")).expect("dir").flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let s = Scenario::from_file(p).unwrap_or_else(|e| panic!("{e}"));
        let r = shoal::run(&s, RunOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_ne!(r.verdict, Verdict::Interrupted, "{}", p.display());
        assert!(r.duration_s > 0.0);
        n += 1;
    }
    assert!(n >= 2);
}

#[test]
fn v_decreases_along_the_ideal_trajectory() {
    let s = scenario("paper-5-2.toml");
    let dir = temp_dir("v-decreases");
    shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    let law = ConsensusLaw::new(s.law, s.graph.clone(), Some(s.offsets()));
    let field = ObstacleField::active_at(&s.obstacles, 0.0);
    let mut rdr = csv::Reader::from_path(dir.join("trajectory.csv")).expect("csv");
    let n = s.vehicles.len();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.expect("row")).collect();
    assert_eq!(rows.len() % n, 0);
    let mut last = f64::INFINITY;
    let mut checked = 0;
    for chunk in rows.chunks(n) {
        let x: Vec<Vec3> = chunk
            .iter()
            .map(|r| Vec3::new(r[2].parse().expect("x"), r[3].parse().expect("y"), r[4].parse().expect("z")))
            .collect();
        let v = law.cost_terms(&x, &field).expect("outside collision zones").v;
        assert!(v <= last * (1.0 + 1e-12) + 1e-12, "V rose from {last} to {v} at t = {}", &chunk[0][0]);
        last = v;
        checked += 1;
    }
    assert!(checked > 700, "checked {checked} samples");
}

#[test]
fn consensus_point_is_stable_to_a_micrometre_under_tighter_tolerances() {
    let s = scenario("paper-5-2.toml");
    let tight = with_text(&s, |t| t.replace("rtol = 1e-10", "rtol = 1e-12").replace("atol = 1e-10", "atol = 1e-12"));
    let a = shoal::run(&s, RunOptions::default()).expect("run");
    let b = shoal::run(&tight, RunOptions::default()).expect("run");
    for k in 0..3 {
        let d = (a.consensus.point[k] - b.consensus.point[k]).abs();
        assert!(d < 1e-6, "axis {k} moved {d} m between rtol 1e-10 and 1e-12");
    }
}

#[test]
fn same_scenario_and_seed_give_byte_identical_trajectories() {
    let s = scenario("paper-5-2.toml");
    let (d1, d2) = (temp_dir("det-1"), temp_dir("det-2"));
    for d in [&d1, &d2] {
        shoal::run(&s, RunOptions { out_dir: Some(d.clone()), seed: Some(7), ..Default::default() }).expect("run");
    }
    let a = std::fs::read(d1.join("trajectory.csv")).expect("a");
    let b = std::fs::read(d2.join("trajectory.csv")).expect("b");
    assert!(a.len() > 10_000);
    assert!(a == b, "trajectory.csv differs between two identical runs");
}

#[test]
fn a_coarse_euler_step_that_lands_in_a_zone_is_a_violation_not_a_crash() {
    let s = scenario("paper-5-2.toml");
    let coarse = with_text(&s, |t| {
        t.replace("integrator = \"dopri5\"\nrtol = 1e-10\natol = 1e-10", "integrator = \"euler\"\nstep-s = 0.1")
    });
    let r = shoal::run(&coarse, RunOptions::default()).expect("run");
    assert_eq!(r.integrator, "euler");
    assert_eq!(r.verdict, Verdict::Fail, "a 0.1 s Euler step jumps the barrier: {}", r.stop_reason);
    let v = &r.violations[0];
    assert!(v.depth_m > 0.0 && v.depth_m.is_finite());
    assert!(v.t > 0.0 && v.t < 2.0, "{v:?}");
    assert_eq!(v.kind, ViolationKind::Point);
    assert!(r.warnings.iter().any(|w| w.contains("jump over a collision zone")), "{:?}", r.warnings);
    let c = r.certificate.as_ref().expect("certificate");
    assert_eq!(c.v_end, None, "V is undefined inside a collision zone");
    assert_eq!(c.gap_rel, None);
    // A fine Euler step does not.
    let fine = with_text(&s, |t| {
        t.replace("integrator = \"dopri5\"\nrtol = 1e-10\natol = 1e-10", "integrator = \"euler\"\nstep-s = 0.001")
    });
    assert_eq!(shoal::run(&fine, RunOptions::default()).expect("run").verdict, Verdict::Pass);
}

#[test]
fn rk4_and_dopri5_agree_at_a_fine_step() {
    let s = scenario("paper-5-2.toml");
    let rk4 = with_text(&s, |t| {
        t.replace("integrator = \"dopri5\"\nrtol = 1e-10\natol = 1e-10", "integrator = \"rk4\"\nstep-s = 0.001")
    });
    let a = shoal::run(&s, RunOptions::default()).expect("run");
    let b = shoal::run(&rk4, RunOptions::default()).expect("run");
    for k in 0..3 {
        assert!(
            (a.consensus.point[k] - b.consensus.point[k]).abs() < 1e-5,
            "{:?} vs {:?}",
            a.consensus.point,
            b.consensus.point
        );
    }
}

#[test]
fn an_interrupted_run_leaves_a_complete_summary_saying_so() {
    let s = scenario("paper-5-2.toml");
    let dir = temp_dir("interrupt");
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    let mut cb = move |t: f64| {
        if t > 10.0 {
            f2.store(true, Ordering::Relaxed);
        }
    };
    let r = shoal::run(
        &s,
        RunOptions { out_dir: Some(dir.clone()), interrupt: Some(flag), progress: Some(&mut cb), ..Default::default() },
    )
    .expect("run");
    assert_eq!(r.verdict, Verdict::Interrupted);
    assert!(r.duration_s > 10.0 && r.duration_s < 80.0);
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary");
    let json: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    assert_eq!(json["verdict"], "interrupted");
    assert!(json["duration_s"].as_f64().expect("duration") > 10.0);
    assert!(!dir.join("summary.json.tmp").exists());
}

#[test]
fn an_obstacle_that_appears_later_is_ignored_until_then() {
    // Obstacle 3 lies on AUV 1's path near t ≈ 0.5 s; appearing at 5 s it is never met, so the
    // trajectory equals the one without it up to its appearance.
    let s = scenario("paper-5-2.toml");
    let late =
        with_text(&s, |t| t.replace("diagnostic-radius-m = 2.5", "diagnostic-radius-m = 2.5\nappear-at-s = 5.0"));
    let r = shoal::run(&late, RunOptions::default()).expect("run");
    let o3 = &r.obstacles[2];
    assert_eq!(o3.appear_at_s, 5.0);
    assert_eq!(o3.reaction_entries, 0, "AUV 1 has long passed (7,7,7) by t = 5 s");
    assert!(o3.min_point_clearance_t_s.expect("present") >= 5.0);
    let early = shoal::run(&s, RunOptions::default()).expect("run");
    assert!((r.consensus.point[0] - early.consensus.point[0]).abs() > 1e-3, "the appear time changes the outcome");
}

#[test]
fn formation_scenario_gathers_into_its_offsets_and_stops_at_consensus() {
    let s = scenario("formation-k-nearest.toml");
    let dir = temp_dir("formation");
    let r = shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    assert_eq!(r.verdict, Verdict::Pass, "{:?}", r.violations);
    assert!(r.stop_reason.starts_with("consensus"), "{}", r.stop_reason);
    let t_c = r.consensus.time_to_consensus_s.expect("gathered");
    // The run ends exactly hold-s after the located crossing of the tolerance.
    assert!((r.duration_s - (t_c + s.consensus.hold)).abs() < 1e-9, "{} vs {t_c}", r.duration_s);
    assert!(r.consensus.spread_m <= s.consensus.tolerance);
    // The last rows: each vehicle sits at point + δ_i, so the fleet forms the 3 m ring.
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let last: Vec<Vec<f64>> = text
        .lines()
        .rev()
        .take(8)
        .map(|l| l.split(',').skip(2).take(3).map(|v| v.parse().expect("number")).collect())
        .collect();
    for (row, v) in last.iter().rev().zip(&s.vehicles) {
        let p = Vec3::new(row[0], row[1], row[2]) - v.offset;
        let c = Vec3::from(r.consensus.point);
        assert!((p - c).norm() <= s.consensus.tolerance, "{}: {}", v.id, (p - c).norm());
    }
    // The hull is a 0.3 m sphere: hull clearance is point clearance less 0.3 m.
    for o in &r.obstacles {
        let (p, h) = (o.min_point_clearance_m.expect("present"), o.min_hull_clearance_m.expect("present"));
        assert!((p - h - 0.3).abs() < 1e-12, "{}: {p} vs {h}", o.id);
    }
    // The late buoy appears with auv5 inside its reaction zone: V jumps and the certificate
    // accounts for it.
    let late = &r.obstacles[1];
    assert_eq!(late.min_point_clearance_t_s, Some(2.0));
    let c = r.certificate.expect("certificate");
    assert!(c.v_jumps > 0.0);
    assert!(c.gap_rel.expect("defined") < 1e-8, "gap {:?}", c.gap_rel);
}

#[test]
fn an_obstacle_appearing_over_a_vehicle_is_a_violation() {
    let s = scenario("paper-5-1.toml");
    // Where AUV 1 is at t = 0.3 s, from a run that stops there; then drop an obstacle 0.2 m from
    // that point at that time.
    let dir = temp_dir("appear-over");
    let short = with_text(&s, |t| t.replace("duration-s = 80.0", "duration-s = 0.3"));
    let r = shoal::run(&short, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    assert_eq!(r.duration_s, 0.3);
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let row: Vec<f64> = text
        .lines()
        .rev()
        .find(|l| l.contains(",auv1,"))
        .expect("row")
        .split(',')
        .skip(2)
        .take(3)
        .map(|v| v.parse().expect("number"))
        .collect();
    let x = Vec3::new(row[0], row[1], row[2]);
    let over = with_text(&s, |t| {
        t.replace(
            "centre-m = [14.0, 17.0, 20.0]",
            &format!("centre-m = [{}, {}, {}]\nappear-at-s = 0.3", x.x, x.y, x.z + 0.2),
        )
    });
    let r = shoal::run(&over, RunOptions::default()).expect("run");
    assert_eq!(r.verdict, Verdict::Fail);
    let v = &r.violations[0];
    assert_eq!((v.vehicle.as_str(), v.other.as_str(), v.t), ("auv1", "obstacle-1", 0.3));
    assert!((v.depth_m - 0.3).abs() < 1e-6, "depth {}", v.depth_m);
}

fn v_along(s: &Scenario, dir: &Path) -> Vec<(f64, f64)> {
    let law = ConsensusLaw::new(s.law, s.graph.clone(), Some(s.offsets()));
    let field = ObstacleField::active_at(&s.obstacles, 0.0);
    let n = s.vehicles.len();
    let mut rdr = csv::Reader::from_path(dir.join("trajectory.csv")).expect("csv");
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.expect("row")).collect();
    rows.chunks(n)
        .map(|chunk| {
            let x: Vec<Vec3> = chunk
                .iter()
                .map(|r| Vec3::new(r[2].parse().expect("x"), r[3].parse().expect("y"), r[4].parse().expect("z")))
                .collect();
            (chunk[0][0].parse().expect("t"), law.cost_terms(&x, &field).expect("outside zones").v)
        })
        .collect()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 16, ..Default::default() })]

    /// V(X) is a Lyapunov function of the closed loop: along any ideal trajectory it never rises.
    #[test]
    fn v_never_rises_along_random_ideal_runs(
        pts in proptest::collection::vec((-20.0..20.0f64, -20.0..20.0f64, -20.0..20.0f64), 4..7),
        oc in (-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64),
        r in 0.3..1.5f64,
        w_p in 0.1..2.0f64,
    ) {
        let mut text = format!(
            "name = \"prop\"\nplant = \"ideal\"\nduration-s = 20.0\n[law]\nw-p = {w_p}\nw-c = 4.0\n[graph]\ntopology = \"ring\"\n\
             [[obstacles]]\nid = \"o\"\ncentre-m = [{}, {}, {}]\ncollision-radius-m = {r}\ndiagnostic-radius-m = {}\n",
            oc.0, oc.1, oc.2, 3.0 * r
        );
        for (i, p) in pts.iter().enumerate() {
            proptest::prop_assume!(((p.0 - oc.0).powi(2) + (p.1 - oc.1).powi(2) + (p.2 - oc.2).powi(2)).sqrt() > 1.2 * r);
            text += &format!("[[vehicles]]\nid = \"v{i}\"\nposition-m = [{}, {}, {}]\n", p.0, p.1, p.2);
        }
        let s = Scenario::from_toml_str(&text, "prop.toml".as_ref()).expect("valid");
        let dir = temp_dir("prop-v");
        let r = shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
        proptest::prop_assert_eq!(r.verdict, Verdict::Pass);
        let v = v_along(&s, &dir);
        for w in v.windows(2) {
            proptest::prop_assert!(w[1].1 <= w[0].1 * (1.0 + 1e-9) + 1e-9, "V rose from {} to {} at t = {}", w[0].1, w[1].1, w[1].0);
        }
        let c = r.certificate.expect("certificate");
        proptest::prop_assert!(c.gap_rel.expect("defined") < 1e-7, "certificate gap {:?}", c.gap_rel);
    }
}

#[test]
fn mid_run_the_summary_on_disk_is_a_complete_checkpoint_marked_interrupted() {
    // What a crash or `kill -9` at t ≈ 41 s would leave behind.
    let s = scenario("paper-5-2.toml");
    let dir = temp_dir("checkpoint");
    let path = dir.join("summary.json");
    let mut seen: Option<serde_json::Value> = None;
    let mut cb = |t: f64| {
        if t > 41.0 && seen.is_none() {
            let text = std::fs::read_to_string(&path).expect("a summary exists during the run");
            seen = Some(serde_json::from_str(&text).expect("and it is complete JSON"));
        }
    };
    // Checkpoints come every 2 s of wall time by default (this run takes milliseconds, so it
    // would write none): here as often as the loop looks at the clock.
    let opts = RunOptions {
        out_dir: Some(dir.clone()),
        progress: Some(&mut cb),
        checkpoint_every: Some(std::time::Duration::ZERO),
        ..Default::default()
    };
    let r = shoal::run(&s, opts).expect("run");
    let mid = seen.expect("checked mid-run");
    assert_eq!(mid["verdict"], "interrupted");
    let t = mid["duration_s"].as_f64().expect("t");
    assert!((30.0..=41.5).contains(&t), "last checkpoint at {t} s, just before t = 41 s");
    assert!(mid["stop_reason"].as_str().expect("reason").contains("still running"));
    // And the final file carries the verdict.
    assert_eq!(r.verdict, Verdict::Pass);
    let end: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).expect("summary")).expect("json");
    assert_eq!(end["verdict"], "pass");
}

#[test]
fn a_run_shorter_than_the_checkpoint_interval_writes_its_summary_once_and_no_earlier_runs_meanwhile() {
    // Checkpoints come on wall time (every 2 s): a run of milliseconds writes none, and the
    // summary an earlier run left is removed at the start, so until the end there is none.
    let s = scenario("paper-5-2.toml");
    let dir = temp_dir("no-stale-summary");
    let path = dir.join("summary.json");
    std::fs::write(&path, "{\"verdict\": \"pass\"}").expect("an earlier run's summary");
    let mut present = Vec::new();
    let mut cb = |_t: f64| present.push(path.exists());
    let r = shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), progress: Some(&mut cb), ..Default::default() })
        .expect("run");
    assert!(!present.is_empty() && present.iter().all(|p| !p), "no summary on disk during the run");
    assert_eq!(r.verdict, Verdict::Pass);
    let end: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).expect("summary")).expect("json");
    assert_eq!(end["verdict"], "pass");
    assert!(end["stop_reason"].as_str().expect("reason").starts_with("reached duration-s"), "{end}");
}

/// Regression: a dopri5 step clipped to an appear time could land one ulp short of it, and the
/// obstacle was then left out of the law's field for the rest of the run (found in review).
#[test]
fn an_obstacle_always_joins_the_law_at_its_appear_time() {
    for k in 0..300 {
        let ta = 2.9 + 1e-3 * k as f64;
        let text = format!(
            "name = \"appear\"\nplant = \"ideal\"\nduration-s = {}\n[law]\nw-p = 0.8\nw-c = 4.0\n[graph]\ntopology = \"line\"\n\
             [[vehicles]]\nid = \"a\"\nposition-m = [0.0, 0.0, 0.0]\n[[vehicles]]\nid = \"b\"\nposition-m = [0.1, 0.0, 0.0]\n\
             [[obstacles]]\nid = \"o\"\ncentre-m = [1.5, 0.0, 0.0]\ncollision-radius-m = 0.5\ndiagnostic-radius-m = 3.0\nappear-at-s = {ta}\n",
            ta + 0.5
        );
        let s = Scenario::from_toml_str(&text, "appear.toml".as_ref()).expect("valid");
        let r = shoal::run(&s, RunOptions::default()).expect("run");
        let c = r.certificate.expect("certificate");
        assert!(c.v_jumps > 0.0, "appear at {ta} s: the obstacle never reached the law");
        assert!(c.gap_rel.expect("defined") < 1e-8, "appear at {ta} s: gap {:?}", c.gap_rel);
    }
}

#[test]
fn on_the_ideal_plant_a_hull_entering_a_zone_is_a_violation_and_inflation_prevents_it() {
    // Paper 5.2 flown by 0.3 m spheres: AUV 2's point clears obstacle 1 by 0.25 m, its hull does not.
    let s = scenario("paper-5-2.toml");
    let spheres =
        with_text(&s, |t| t.replace("position-m = [", "model = \"../models/sphere-0.3m.toml\"\nposition-m = ["));
    let r = shoal::run(&spheres, RunOptions::default()).expect("run");
    let hull: Vec<_> = r.violations.iter().filter(|v| v.kind == ViolationKind::Hull).collect();
    assert_eq!(hull.len(), 1, "{:?}", r.violations);
    assert_eq!((hull[0].vehicle.as_str(), hull[0].other.as_str()), ("auv2", "obstacle-1"));
    assert!(hull[0].depth_m > 0.0 && hull[0].depth_m < 0.06, "{}", hull[0].depth_m);
    assert!(r.violations.iter().all(|v| v.kind != ViolationKind::Point));
    assert_eq!(r.verdict, Verdict::Fail);
    // The same fleet with the hull-aware barrier keeps every hull out.
    let aware = with_text(&s, |t| {
        t.replace("position-m = [", "model = \"../models/sphere-0.3m.toml\"\nposition-m = [")
            .replace("w-c = 4.0\n", "w-c = 4.0\ninflate = \"hull\"\n")
    });
    assert_eq!(aware.law_inflation, 0.3);
    let r = shoal::run(&aware, RunOptions::default()).expect("run");
    assert!(r.violations.iter().all(|v| v.kind == ViolationKind::Contact), "{:?}", r.violations);
    assert!(r.obstacles.iter().all(|o| o.min_hull_clearance_m.expect("present") > 0.0));
    // The paper's fleet has no formation offsets: all five gather at one point, which 0.3 m
    // spheres cannot do without touching, and the judge says so, pair by pair.
    let mut pairs: Vec<_> = r.violations.iter().map(|v| (v.vehicle.clone(), v.other.clone())).collect();
    pairs.sort();
    pairs.dedup();
    assert_eq!(pairs.len(), 10, "{pairs:?}");
    assert_eq!(r.verdict, Verdict::Fail);
}
