//! The rigid plant through the simulation loop: the flagship, command shaping, the multi-rate
//! loop, an anchored station, and the shipped model's autopilot promise.

use shoal::core::ViolationKind;
use shoal::core::{Quat, Vec3, YawMode};
use shoal::plant::{Environment, RigidPlant, VehicleSetup};
use shoal::sim::summary::ContactKind;
use shoal::{RunOptions, Scenario};

use crate::util::{edited, root, scenario, temp_dir};

#[test]
fn flagship_gathers_without_vehicle_contacts_deterministically() {
    let s = scenario("fleet-5-bluerov2.toml");
    let (d1, d2) = (temp_dir("flagship-1"), temp_dir("flagship-2"));
    let r = shoal::run(&s, RunOptions { out_dir: Some(d1.clone()), ..Default::default() }).expect("run");
    assert!(r.consensus.spread_m <= s.consensus.tolerance, "spread {}", r.consensus.spread_m);
    assert!(r.stop_reason.starts_with("consensus"), "{}", r.stop_reason);
    let rigid = r.rigid.as_ref().expect("rigid figures");
    assert!(rigid.contacts.iter().all(|c| c.kind != ContactKind::VehicleVehicle), "{:?}", rigid.contacts);
    assert!(r.violations.iter().all(|v| v.kind != ViolationKind::Contact));
    // Reference points never enter a collision zone (the law's guarantee survives the plant)…
    assert!(r.obstacles.iter().all(|o| o.penetrations == 0));
    // …and the speed limit is what bounds the speed.
    let limit = s.rigid.speed_limit.expect("limit");
    assert!(rigid.max_speed.iter().all(|v| v.max_speed_m_s <= limit * 1.05), "{:?}", rigid.max_speed);
    assert!(rigid.law_saturation_fraction > 0.1);
    shoal::run(&s, RunOptions { out_dir: Some(d2.clone()), ..Default::default() }).expect("run");
    let a = std::fs::read(d1.join("trajectory.csv")).expect("a");
    let b = std::fs::read(d2.join("trajectory.csv")).expect("b");
    assert!(a.len() > 10_000 && a == b, "two runs of the flagship differ");
}

#[test]
fn without_a_speed_limit_the_thrusters_saturate_instead() {
    let s = edited("fleet-5-bluerov2.toml", |t| {
        t.replace("speed-limit-m-s = 0.6\n", "").replace("duration-s = 240.0", "duration-s = 20.0")
    });
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    let rigid = r.rigid.expect("rigid");
    assert_eq!(rigid.speed_limit_m_s, None);
    assert_eq!(rigid.law_saturation_fraction, 0.0);
    assert!(rigid.thruster_saturation_fraction > 0.3, "{}", rigid.thruster_saturation_fraction);
    assert_eq!(r.saturation_fraction, rigid.thruster_saturation_fraction);
    assert!(r.max_command_m_s > 15.0, "the law asks for ~18 m/s at first: {}", r.max_command_m_s);
    assert!(rigid.max_speed.iter().all(|v| v.max_speed_m_s < 1.2), "{:?}", rigid.max_speed);
}

#[test]
fn commands_are_held_between_control_ticks() {
    let s = edited("fleet-5-bluerov2.toml", |t| {
        t.replace("[output]\nrate-hz = 10.0\n", "[output]\nrate-hz = 200.0\n")
            .replace("duration-s = 240.0", "duration-s = 2.0")
    });
    assert_eq!((s.output_rate_hz, s.rigid.control_rate_hz), (200.0, 10.0));
    let dir = temp_dir("held");
    shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    let mut rdr = csv::Reader::from_path(dir.join("trajectory.csv")).expect("csv");
    let mut changes = std::collections::BTreeSet::new();
    let mut last: std::collections::HashMap<String, [String; 3]> = Default::default();
    for r in rdr.records() {
        let r = r.expect("row");
        let u = [r[12].to_string(), r[13].to_string(), r[14].to_string()];
        if last.insert(r[1].to_string(), u.clone()).is_some_and(|prev| prev != u) {
            changes.insert(r[0].to_string());
        }
    }
    // 10 Hz control: the command changes only at t = 0.1, 0.2, … (rows are written after the
    // step that ends there, whose command was set at its start: t = k·0.1 + 0.005).
    assert!(changes.len() >= 15, "{changes:?}");
    for t in &changes {
        let t: f64 = t.parse().expect("t");
        let phase = ((t - 0.005) / 0.1).round() * 0.1 + 0.005 - t;
        assert!(phase.abs() < 1e-9, "command changed at t = {t}");
    }
}

#[test]
fn an_anchored_station_never_moves_and_still_gathers_the_fleet() {
    let s = edited("fleet-5-bluerov2.toml", |t| {
        t.replacen("model = \"../models/bluerov2-heavy.toml\"", "model = \"../models/station.toml\"", 1)
            .replace("duration-s = 240.0", "duration-s = 30.0")
    });
    assert!(s.vehicles[0].model.anchored);
    let dir = temp_dir("station");
    shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let start = s.vehicles[0].position;
    let mut rows = 0;
    for line in text.lines().filter(|l| l.contains(",auv1,")) {
        let p: Vec<f64> = line.split(',').skip(2).take(3).map(|v| v.parse().expect("number")).collect();
        assert_eq!(Vec3::new(p[0], p[1], p[2]), start, "{line}");
        rows += 1;
    }
    assert!(rows > 200);
    // The others head toward it: auv2 starts 40 m away and closes in.
    let first = text.lines().find(|l| l.contains(",auv2,")).expect("row");
    let last = text.lines().rev().find(|l| l.contains(",auv2,")).expect("row");
    let d = |l: &str| {
        let p: Vec<f64> = l.split(',').skip(2).take(3).map(|v| v.parse().expect("number")).collect();
        (Vec3::new(p[0], p[1], p[2]) - start).norm()
    };
    assert!(d(last) < d(first) - 10.0, "{} → {}", d(first), d(last));
}

#[test]
fn the_shipped_bluerov2_keeps_its_autopilot_promise() {
    let m = shoal::scenario::load_model(&root().join("models/bluerov2-heavy.toml")).expect("model");
    let rigid = m.rigid.clone().expect("rigid body");
    let promise = rigid.autopilot.clone();
    let setup = VehicleSetup {
        hull: m.hull.clone(),
        model: Some(rigid),
        anchored: false,
        position: Vec3::zeros(),
        attitude: Quat::identity(),
        yaw_mode: YawMode::Hold,
    };
    let dt = 1.0 / 200.0;
    for cmd in
        [Vec3::new(0.4, 0.0, 0.0), Vec3::new(0.0, -0.3, 0.0), Vec3::new(0.0, 0.0, 0.25), Vec3::new(0.3, 0.3, -0.1)]
    {
        let mut plant = RigidPlant::new(std::slice::from_ref(&setup), &[], Environment::default(), dt).expect("plant");
        let mut peak: f64 = 0.0;
        let mut last_outside = 0.0;
        for k in 1..=2000 {
            plant.step(&[cmd]);
            let v = plant.state(0).velocity;
            let along = v.dot(&cmd) / cmd.norm();
            peak = peak.max(along);
            if (v - cmd).norm() > 0.02 * cmd.norm() {
                last_outside = k as f64 * dt;
            }
        }
        assert!(last_outside <= promise.promised_settling_s, "{cmd:?}: settles at {last_outside} s");
        let overshoot = (peak - cmd.norm()) / cmd.norm();
        assert!(overshoot <= promise.promised_overshoot, "{cmd:?}: overshoot {overshoot}");
    }
}

#[test]
fn a_convex_hull_mesh_from_models_becomes_the_collider() {
    let dir = temp_dir("mesh-model");
    let text = std::fs::read_to_string(root().join("models/bluerov2-heavy.toml")).expect("model");
    let start = text.find("[hull]").expect("hull table");
    let end = text[start..].find("[rigid-body]").expect("next table") + start;
    let mesh = root().join("models/meshes/bluerov2-heavy-hull.obj");
    let edited =
        format!("{}[hull]\nshape = \"convex-hull\"\nmesh = \"{}\"\n\n{}", &text[..start], mesh.display(), &text[end..]);
    std::fs::write(dir.join("mesh.toml"), edited).expect("write");
    let m = shoal::scenario::load_model(&dir.join("mesh.toml")).expect("mesh model loads");
    let shoal::core::HullShape::ConvexHull { points } = &m.hull else { panic!("{:?}", m.hull) };
    assert_eq!(points.len(), 16);
    // Chamfered corners: the bounding radius is below the box's 0.389 m.
    let r = m.hull.bounding_radius();
    assert!(r > 0.3 && r < 0.389, "{r}");
    let setup = VehicleSetup {
        hull: m.hull.clone(),
        model: m.rigid.clone(),
        anchored: false,
        position: Vec3::zeros(),
        attitude: Quat::identity(),
        yaw_mode: YawMode::Hold,
    };
    // Two such vehicles driven into each other touch: the mesh collider is live.
    let mut other = setup.clone();
    other.position = Vec3::new(1.0, 0.0, 0.0);
    let mut plant = RigidPlant::new(&[setup, other], &[], Environment::default(), 0.005).expect("plant");
    let mut contacts = 0;
    for _ in 0..1000 {
        contacts += plant.step(&[Vec3::new(0.4, 0.0, 0.0), Vec3::new(-0.4, 0.0, 0.0)]).contacts.len();
    }
    assert!(contacts >= 1, "no contact between two hulls driven together");
}

/// Regression: the rigid loop recorded a point violation twice (monitor, then the failing law at
/// the next control tick) and ran on inside the zone (found in review).
#[test]
fn a_rigid_vehicle_inside_a_zone_is_one_violation_and_ends_the_run() {
    let s = edited("fleet-5-bluerov2.toml", |t| {
        t.replace(
            "[[obstacles]]\nid = \"obstacle-2\"\ncentre-m = [14.0, 17.0, 20.0]",
            "[[obstacles]]\nid = \"obstacle-2\"\ncentre-m = [30.0, 18.2, 20.0]\nappear-at-s = 0.5",
        )
    });
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    let points: Vec<_> = r.violations.iter().filter(|v| v.kind == ViolationKind::Point).collect();
    assert_eq!(points.len(), 1, "{:?}", r.violations);
    assert_eq!((points[0].vehicle.as_str(), points[0].other.as_str()), ("auv5", "obstacle-2"));
    assert!((points[0].t - 0.5).abs() <= 0.005 + 1e-12, "{}", points[0].t);
    assert!(r.duration_s < 1.0, "the run ends there: {}", r.duration_s);
}

#[test]
fn the_point_protecting_law_lets_hulls_touch_and_the_hull_aware_twin_does_not() {
    let point = shoal::run(&scenario("fleet-5-bluerov2.toml"), RunOptions::default()).expect("run");
    let hull = shoal::run(&scenario("fleet-5-bluerov2-hull-aware.toml"), RunOptions::default()).expect("run");
    // Point-protecting: every reference point stays clear, yet a hull touches an obstacle.
    assert!(point.obstacles.iter().all(|o| o.min_point_clearance_m.expect("present") > 0.0));
    let touched: Vec<_> = point.violations.iter().filter(|v| v.kind == ViolationKind::Hull).collect();
    assert!(!touched.is_empty(), "{:?}", point.violations);
    // Where and when (± one 5 ms physics step): as EXPERIMENTS.md §6 reports them.
    let when = |a: &str, o: &str| touched.iter().find(|v| v.vehicle == a && v.other == o).map(|v| v.t);
    assert!(
        (when("auv1", "obstacle-3").expect("auv1 touches obstacle 3") - 12.69).abs() <= 0.005 + 1e-9,
        "{touched:?}"
    );
    assert!(
        (when("auv2", "obstacle-1").expect("auv2 touches obstacle 1") - 19.45).abs() <= 0.005 + 1e-9,
        "{touched:?}"
    );
    assert_eq!(point.verdict, shoal::Verdict::Fail);
    // Hull-aware: the barrier sits 0.389 m further out, so the hulls stay clear too.
    assert_eq!(hull.verdict, shoal::Verdict::Pass, "{:?}", hull.violations);
    for o in &hull.obstacles {
        assert!(o.min_hull_clearance_m.expect("present") > 0.0, "{}: {:?}", o.id, o.min_hull_clearance_m);
    }
    assert!(hull.consensus.spread_m <= 0.05);
}

#[test]
fn the_testing_api_says_what_failed_where() {
    let trial = shoal::testing::Trial::from_file(root().join("scenarios/fleet-5-bluerov2.toml"));
    let err = std::panic::catch_unwind(|| {
        trial.assert_pass();
    })
    .expect_err("the flagship's hulls touch");
    let msg = err.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(msg.contains("verdict fail") && msg.contains("violation at t =") && msg.contains("(hull)"), "{msg}");
    assert!(msg.contains("auv1 in obstacle-3"), "{msg}");
    trial.assert_fail().assert_gathered_within(60.0);
}

#[test]
fn the_must_fail_scenarios_fail_as_described_and_their_twins_pass() {
    let check = |name: &str| shoal::run(&scenario(name), RunOptions::default()).expect("run");
    // A coarse Euler step jumps into obstacle 3's zone at its 6th step; dopri5 never does.
    let coarse = check("must-fail-coarse-euler.toml");
    let v = &coarse.violations[0];
    assert_eq!((v.kind.as_str(), v.vehicle.as_str(), v.other.as_str()), ("point", "auv1", "obstacle-3"));
    assert!((v.t - 0.6).abs() <= 0.1 + 1e-9, "{}", v.t);
    assert_eq!(check("paper-5-2.toml").verdict, shoal::Verdict::Pass);
    // Without a speed limit the thrusters saturate (each axis gets what it can, attitude first)
    // and two hulls touch; the ideal plant flies the same law cleanly, and the speed-limited
    // twin passes.
    let sat = check("must-fail-saturated-thrusters.toml");
    let c = sat.violations.iter().find(|v| v.kind == ViolationKind::Contact).expect("a hull–hull contact");
    assert_eq!((c.vehicle.as_str(), c.other.as_str()), ("auv3", "auv4"));
    assert!((c.t - 27.395).abs() <= 0.005 + 1e-9, "{}", c.t);
    // Resting against each other, the two hulls are one contact, not one per bounce.
    assert_eq!(sat.violations.iter().filter(|v| v.kind == ViolationKind::Contact).count(), 1, "{:?}", sat.violations);
    // The plant's own account agrees: rapier reports the pair a few steps earlier (its contacts
    // start when rapier begins to apply impulses, the judge's at a 2 mm gap).
    let rapier = sat.rigid.as_ref().expect("rigid").contacts.first().expect("rapier saw it");
    assert_eq!((rapier.a.as_str(), rapier.b.as_str()), ("auv3", "auv4"));
    assert!(rapier.t <= c.t && c.t - rapier.t < 0.05, "rapier {} s, judge {} s", rapier.t, c.t);
    assert!(sat.saturation_fraction > 0.5);
    let ideal = shoal::run(
        &scenario("must-fail-saturated-thrusters.toml").with_plant(shoal::scenario::PlantKind::Ideal).expect("ideal"),
        RunOptions::default(),
    )
    .expect("run");
    assert_eq!(ideal.verdict, shoal::Verdict::Pass, "{:?}", ideal.violations);
    assert_eq!(check("fleet-5-bluerov2-hull-aware.toml").verdict, shoal::Verdict::Pass);
    // A current stronger than the thrusters carries a vehicle past a rock and away from its
    // station; the ideal plant flies the law and gathers, and a gentler current is held on the
    // rigid plant.
    let set = check("must-fail-strong-current.toml");
    assert_eq!(set.verdict, shoal::Verdict::Fail);
    assert!(set.violations.is_empty(), "{:?}", set.violations);
    let a = set.assertions.iter().find(|a| !a.pass).expect("a failed bound");
    assert_eq!((a.name.as_str(), a.measured), ("max-time-to-consensus-s", None), "never gathers");
    let rock = set.obstacles[0].min_hull_clearance_m.expect("present");
    assert!(rock > 0.0 && rock < 0.2, "a near miss, not a contact: {rock} m");
    assert!(set.saturation_fraction > 0.95, "{}", set.saturation_fraction);
    assert!(set.counters.actuator_limit_steps > 20_000, "{:?}", set.counters);
    let ideal = shoal::run(
        &scenario("must-fail-strong-current.toml").with_plant(shoal::scenario::PlantKind::Ideal).expect("ideal"),
        RunOptions::default(),
    )
    .expect("run");
    assert_eq!(ideal.verdict, shoal::Verdict::Pass, "{:?} {:?}", ideal.violations, ideal.assertions);
    // A current within the vehicle's sway reach (0.61 m/s: `shoal model`) is held.
    let gentle = edited("must-fail-strong-current.toml", |t| t.replace("[0.0, 1.2, 0.0]", "[0.0, 0.4, 0.0]"));
    let gentle = shoal::run(&gentle, RunOptions::default()).expect("run");
    assert_eq!(gentle.verdict, shoal::Verdict::Pass, "{:?}", gentle.violations);
    assert!(gentle.consensus.time_to_consensus_s.is_some());
}

#[test]
fn a_minimum_separation_is_judged_hull_to_hull_before_hulls_touch() {
    let with_sep = |name: &str, m: f64| {
        edited(name, |t| t.replace("[consensus]", &format!("[safety]\nmin-separation-m = {m}\n\n[consensus]")))
    };
    // The hull-aware fleet never touches, but auv1 and auv5 pass within ~17 cm of each other.
    let near = shoal::run(&with_sep("fleet-5-bluerov2-hull-aware.toml", 0.05), RunOptions::default()).expect("run");
    assert_eq!(near.verdict, shoal::Verdict::Pass, "{:?}", near.violations);
    let sep = &near.separation;
    let closest = sep.closest_m.expect("pairs were near");
    assert!(closest > 0.05 && closest < 0.2, "{sep:?}");
    assert_eq!(sep.closest_pair.as_ref().map(|p| [p[0].as_str(), p[1].as_str()]), Some(["auv1", "auv5"]));
    // Asking for 0.3 m makes that pass a violation, with no contact.
    let strict = edited("fleet-5-bluerov2-hull-aware.toml", |t| {
        t.replace(
            "[consensus]",
            "[safety]\nmin-separation-m = 0.3\n\n[assert]\nno-separation-violations = true\n\n[consensus]",
        )
    });
    let strict = shoal::run(&strict, RunOptions::default()).expect("run");
    assert_eq!(strict.verdict, shoal::Verdict::Fail);
    assert!(strict.violations.iter().all(|v| v.kind == ViolationKind::Separation), "{:?}", strict.violations);
    assert!(strict.separation.too_close_samples > 0);
    let a = &strict.assertions[0];
    assert_eq!((a.name.as_str(), a.pass), ("no-separation-violations", false));
    assert_eq!(a.measured, Some(strict.violations.len() as f64));
    // With saturated thrusters the separation is breached before the hulls touch.
    let bad = shoal::run(&with_sep("must-fail-saturated-thrusters.toml", 0.3), RunOptions::default()).expect("run");
    let contact = bad.violations.iter().find(|v| v.kind == ViolationKind::Contact).expect("a contact");
    let first = bad
        .violations
        .iter()
        .find(|v| v.kind == ViolationKind::Separation && (v.vehicle.as_str(), v.other.as_str()) == ("auv3", "auv4"))
        .expect("a separation violation of the pair that touches");
    assert_eq!((contact.vehicle.as_str(), contact.other.as_str()), ("auv3", "auv4"));
    assert!(first.t < contact.t, "closer than 0.3 m ({} s) before touching ({} s)", first.t, contact.t);
}

/// A controller in this process: a zero body wrench for auv1 (its autopilot and thrusters are
/// bypassed), and at tick 20 a wrench over the limit.
struct WrenchController;

impl shoal::sim::external::External for WrenchController {
    fn start(&mut self, _: &Scenario, _: &[bool]) -> Result<(), shoal::sim::external::Fault> {
        Ok(())
    }
    fn tick(
        &mut self,
        st: &shoal::sim::external::TickState<'_>,
    ) -> Result<shoal::sim::external::Answer, shoal::sim::external::Fault> {
        use shoal::plant::Six;
        let f = if st.tick == 20 { 5e3 } else { 0.0 };
        let w = Six::new(Vec3::new(f, 0.0, 0.0), Vec3::zeros());
        Ok(shoal::sim::external::Answer {
            commands: vec![(0, st.tick, shoal::sim::external::Command::Wrench(w))],
            unreadable: Vec::new(),
        })
    }
    fn end(&mut self, _: u64, _: f64) {}
    fn run_id(&self) -> String {
        "in-process".into()
    }
    fn mode(&self) -> String {
        "lockstep".into()
    }
}

#[test]
fn a_wrench_command_bypasses_autopilot_and_thrusters_and_an_oversized_one_is_refused() {
    let mut s = edited("fleet-5-bluerov2-hull-aware.toml", |t| t.replace("duration-s = 240.0", "duration-s = 5.0"));
    s.bridge.external = s.vehicles.iter().map(|v| v.id.as_str() == "auv1").collect();
    let dir = temp_dir("wrench");
    let mut ext = WrenchController;
    let r = shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), external: Some(&mut ext), ..Default::default() })
        .expect("run");
    let b = r.bridge.expect("bridge figures");
    assert_eq!(b.faults.len(), 1, "{:?}", b.faults);
    assert_eq!(
        (b.faults[0].tick, b.faults[0].kind.as_str(), b.faults[0].vehicle.as_deref()),
        (20, "invalid", Some("auv1"))
    );
    // auv1's thrusters idle under the wrench (thrust 0), except in the one tick the refused
    // command left to the hold policy, flown by its autopilot; auv2's push throughout.
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let thrust = |id: &str| -> Vec<f64> {
        text.lines()
            .filter(|l| l.split(',').nth(1) == Some(id))
            .map(|l| l.split(',').nth(15).unwrap_or("").parse().expect("thrust"))
            .collect()
    };
    let pushing = thrust("auv1").iter().filter(|t| **t != 0.0).count();
    assert_eq!(pushing, 1, "{:?}", thrust("auv1"));
    assert!(thrust("auv2").iter().any(|t| *t > 1.0));
}

#[test]
fn thrusters_csv_has_each_thruster_s_command_and_thrust_and_adds_up_to_the_trajectory() {
    // Saturated on purpose (no speed limit), so some thrusters sit at their limits.
    let s = edited("fleet-5-bluerov2.toml", |t| {
        t.replace("speed-limit-m-s = 0.6\n", "")
            .replace("duration-s = 240.0", "duration-s = 10.0")
            .replace("[output]\n", "[output]\nthrusters = true\n")
    });
    assert!(s.output_thrusters);
    let dir = temp_dir("thrusters-csv");
    shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    let mut th = csv::Reader::from_path(dir.join("thrusters.csv")).expect("thrusters.csv");
    assert_eq!(th.headers().expect("header").iter().collect::<Vec<_>>(), shoal::sim::THRUSTER_COLUMNS.to_vec());
    let rows: Vec<csv::StringRecord> = th.records().map(|r| r.expect("row")).collect();
    let traj = shoal::sim::TrajectoryReader::open(&dir.join("trajectory.csv")).expect("open").read_all().expect("rows");
    // Eight thrusters per vehicle per sample, in the trajectory's order.
    assert_eq!(rows.len(), 8 * traj.len());
    let num = |r: &csv::StringRecord, k: usize| r[k].parse::<f64>().expect("number");
    let mut at_limit = 0;
    for (row, group) in traj.iter().zip(rows.chunks(8)) {
        assert!(group.iter().all(|g| num(g, 0) == row.t && g[1] == *row.vehicle));
        assert_eq!(group.iter().map(|g| &g[2]).collect::<Vec<_>>(), ["0", "1", "2", "3", "4", "5", "6", "7"]);
        assert_eq!(&group[0][3], "T1 front-starboard");
        // trajectory.csv's thrust is Σ|f| over these thrusters, summed in the same order.
        let total: f64 = group.iter().map(|g| num(g, 5).abs()).sum();
        assert_eq!(total, row.thrust, "t = {} {}", row.t, row.vehicle);
        // A thruster's command is within its limits (T200: 36.38 N forward, 28.64 N reverse).
        assert!(group.iter().all(|g| num(g, 4) <= 36.38 * (1.0 + 1e-12) && -num(g, 4) <= 28.64 * (1.0 + 1e-12)));
        let limited = group.iter().filter(|g| &g[6] == "1").count();
        // A saturated allocation has a thruster at its limit.
        if row.saturated {
            assert!(limited > 0, "t = {} {}: saturated with no thruster at a limit", row.t, row.vehicle);
        }
        at_limit += limited;
    }
    assert!(at_limit > 0, "a saturated run puts thrusters at their limits");
    // The ideal plant has no thrusters: no file.
    let ideal = s.with_plant(shoal::scenario::PlantKind::Ideal).expect("ideal");
    let dir = temp_dir("thrusters-csv-ideal");
    shoal::run(&ideal, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    assert!(!dir.join("thrusters.csv").exists());
}

#[test]
fn the_summary_s_attitude_and_lost_authority_agree_with_the_trajectory() {
    // Saturated (no speed limit): the horizontal group loses authority, attitude keeps it first.
    let s = edited("fleet-5-bluerov2.toml", |t| {
        t.replace("speed-limit-m-s = 0.6\n", "").replace("duration-s = 240.0", "duration-s = 10.0")
    });
    let dir = temp_dir("summary-attitude");
    let r = shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    let rigid = r.rigid.as_ref().expect("rigid figures");
    let traj = shoal::sim::TrajectoryReader::open(&dir.join("trajectory.csv")).expect("open").read_all().expect("rows");
    let steps = (s.duration * rigid.physics_rate_hz).round() as u64;
    assert_eq!(rigid.attitude.len(), s.vehicles.len());
    for (att, lost) in rigid.attitude.iter().zip(&rigid.authority_lost) {
        assert_eq!(att.vehicle, lost.vehicle);
        // Roll and pitch of the written quaternions (ZYX Euler angles, the closed form), degrees.
        let (mut roll, mut pitch) = (0.0f64, 0.0f64);
        for row in traj.iter().filter(|row| row.vehicle == att.vehicle) {
            let [w, x, y, z] = row.attitude;
            roll = roll.max((2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)).to_degrees().abs());
            pitch = pitch.max((2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin().to_degrees().abs());
        }
        // The summary sees every physics step, the file every output sample: never less, and
        // not far more.
        assert!(
            att.max_roll_deg >= roll - 1e-6 && att.max_roll_deg <= roll + 0.5,
            "{}: {att:?} vs {roll}",
            att.vehicle
        );
        assert!(
            att.max_pitch_deg >= pitch - 1e-6 && att.max_pitch_deg <= pitch + 0.5,
            "{}: {att:?} vs {pitch}",
            att.vehicle
        );
        assert!(lost.horizontal_steps > steps / 10 && lost.horizontal_steps <= steps, "{lost:?} of {steps} steps");
        assert!(lost.roll_pitch_steps < lost.horizontal_steps, "roll and pitch come first: {lost:?}");
    }
}

/// The shipped BlueROV2 Heavy alone in still water, flying `command` for `seconds`: its speeds
/// along the command, and its largest |roll| and |pitch| after `from` seconds, degrees.
fn fly(commands: &[(f64, Vec3)], from: f64) -> (Vec<f64>, f64, f64, Vec<Vec3>) {
    let m = shoal::scenario::load_model(&root().join("models/bluerov2-heavy.toml")).expect("model");
    let setup = VehicleSetup {
        hull: m.hull.clone(),
        model: m.rigid.clone(),
        anchored: false,
        position: Vec3::zeros(),
        attitude: Quat::identity(),
        yaw_mode: YawMode::Hold,
    };
    let dt = 1.0 / 200.0;
    let mut plant = RigidPlant::new(std::slice::from_ref(&setup), &[], Environment::default(), dt).expect("plant");
    let (mut along, mut velocities, mut roll, mut pitch) = (Vec::new(), Vec::new(), 0.0f64, 0.0f64);
    let mut t = 0.0;
    for &(seconds, cmd) in commands {
        for _ in 0..(seconds / dt).round() as usize {
            plant.step(&[cmd]);
            t += dt;
            let st = plant.state(0);
            along.push(st.velocity.dot(&cmd) / cmd.norm());
            velocities.push(st.velocity);
            let (r, p, _) = st.attitude.euler_angles();
            if t >= from {
                roll = roll.max(r.abs().to_degrees());
                pitch = pitch.max(p.abs().to_degrees());
            }
        }
    }
    (along, roll, pitch, velocities)
}

#[test]
fn at_full_surge_demand_the_vehicle_flies_level_at_its_closed_form_terminal_speed() {
    // Asked for 5 m/s forward (seven times what it can do). The thrust it has forward: the four
    // vectored thrusters at 45°, the rear pair reverse-limited at 28.64 N, F = 4·28.64·cos 45°;
    // level flight at the speed where X_u U + X_u|u| U² = F (X_u = 13.7, X_u|u| = 141):
    // U = (−X_u + √(X_u² + 4 X_u|u| F)) / (2 X_u|u|) ≈ 0.711 m/s.
    let f = 4.0 * 28.64 * std::f64::consts::FRAC_1_SQRT_2;
    let u = (-13.7 + (13.7f64 * 13.7 + 4.0 * 141.0 * f).sqrt()) / (2.0 * 141.0);
    let (along, roll, pitch, _) = fly(&[(30.0, Vec3::new(5.0, 0.0, 0.0))], 0.0);
    let end = along[along.len() - 1];
    assert!((end - u).abs() <= 0.01 * u, "terminal {end} m/s, closed form {u} m/s");
    assert!(roll <= 1.0 && pitch <= 1.0, "level: roll {roll}°, pitch {pitch}°");
}

#[test]
fn a_diagonal_cruise_and_a_fast_level_surge_keep_the_vehicle_level() {
    for cmd in [Vec3::new(0.42, 0.30, 0.30), Vec3::new(0.70, 0.0, 0.0), Vec3::new(-0.4, 0.4, -0.3)] {
        let (along, roll, pitch, _) = fly(&[(20.0, cmd)], 0.0);
        assert!(roll <= 3.0 && pitch <= 3.0, "{cmd:?}: roll {roll}°, pitch {pitch}°");
        let end = along[along.len() - 1];
        assert!((end - cmd.norm()).abs() <= 0.02 * cmd.norm(), "{cmd:?}: flies at {end} m/s");
    }
}

#[test]
fn a_saturated_demand_in_any_direction_keeps_the_attitude_within_5_degrees() {
    // The law's first command in the flagship without a speed limit is ~59 m/s.
    for dir in [
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(-1.0, 1.0, -1.0),
        Vec3::new(0.6, 0.8, 0.2),
    ] {
        let (_, roll, pitch, _) = fly(&[(30.0, 59.0 * dir.normalize())], 0.0);
        assert!(roll <= 5.0 && pitch <= 5.0, "{dir:?}: roll {roll}°, pitch {pitch}°");
    }
}

#[test]
fn after_saturation_ends_the_integrators_do_not_throw_the_vehicle_past_its_command() {
    // 15 s of a demand it cannot meet, then a cruise it can: the velocity loop's integrator was
    // frozen while the thrusters were saturated, so the cruise overshoots no more than the
    // model promises for a plain step (2 %).
    let m = shoal::scenario::load_model(&root().join("models/bluerov2-heavy.toml")).expect("model");
    let promise = m.rigid.expect("rigid").autopilot.promised_overshoot;
    let cruise = Vec3::new(0.3, 0.0, 0.0);
    let (along, _, _, v) = fly(&[(15.0, Vec3::new(5.0, 0.0, 3.0)), (20.0, cruise)], 0.0);
    let after = &v[3000..];
    // Coming down from ~0.7 m/s: the "overshoot" is how far below the cruise it dips.
    let lowest = after.iter().map(|v| v.x).fold(f64::INFINITY, f64::min);
    assert!(lowest >= cruise.x * (1.0 - promise), "dips to {lowest} m/s");
    assert!((along[along.len() - 1] - 0.3).abs() < 0.006, "settles on the cruise");
}

#[test]
fn a_vehicle_without_pitch_authority_flies_with_the_pitch_its_restoring_moment_gives() {
    // Six thrusters as on a standard BlueROV2: four vectored horizontal ones 1 cm below the CG,
    // two vertical ones on the sides at the CG's x. No pitch moment can be asked of them; the
    // vehicle holds pitch by its restoring moment alone (centre of buoyancy 1 cm above the CG).
    let m = shoal::scenario::load_model(&root().join("models/bluerov2-heavy.toml")).expect("model");
    let mut rigid = m.rigid.clone().expect("rigid");
    let z_t = -0.01;
    rigid.thrusters.truncate(4);
    for t in &mut rigid.thrusters {
        t.position.z = z_t;
    }
    let mut vertical = m.rigid.clone().expect("rigid").thrusters[4].clone();
    for y in [-0.218, 0.218] {
        vertical.position = Vec3::new(0.0, y, 0.0);
        rigid.thrusters.push(vertical.clone());
    }
    assert!(!shoal::core::actuated_axes(&rigid.thrusters)[4], "no pitch authority");
    let h = rigid.hydro.clone();
    let setup = VehicleSetup {
        hull: m.hull.clone(),
        model: Some(rigid),
        anchored: false,
        position: Vec3::zeros(),
        attitude: Quat::identity(),
        yaw_mode: YawMode::Hold,
    };
    let env = Environment::default();
    let dt = 1.0 / 200.0;
    let mut plant = RigidPlant::new(std::slice::from_ref(&setup), &[], env, dt).expect("plant");
    let speed = 0.2;
    let mut pitch = Vec::new();
    for k in 0..(60.0 / dt) as usize {
        plant.step(&[Vec3::new(speed, 0.0, 0.0)]);
        if k as f64 * dt >= 50.0 {
            pitch.push(plant.state(0).attitude.euler_angles().1);
        }
    }
    let flown = pitch.iter().sum::<f64>() / pitch.len() as f64;
    // The static balance of pitch moments at steady level-course speed U, pitch θ (body
    // velocity u = U cos θ, w = U sin θ; FLU, positive θ nose down): the horizontal thrust
    // F_x = (X_u + X_u|u| |u|) u − (W − B) sin θ acts z_t below the CG, the restoring moment is
    // −B z_B sin θ, and the Munk moment u w (Z_ẇ − X_u̇):
    //   z_t F_x − B z_B sin θ + u w (Z_ẇ − X_u̇) = 0, solved by bisection.
    let (w_n, b_n) = (h.mass * env.gravity, env.water_density * env.gravity * h.displaced_volume);
    let balance = |th: f64| {
        let (u, w) = (speed * th.cos(), speed * th.sin());
        let fx = (h.linear_damping[0] + h.quadratic_damping[0] * u.abs()) * u - (w_n - b_n) * th.sin();
        z_t * fx - b_n * h.centre_of_buoyancy.z * th.sin() + u * w * (h.added_mass[2] - h.added_mass[0])
    };
    let (mut lo, mut hi) = (-0.5, 0.5);
    assert!(balance(lo) * balance(hi) < 0.0, "a balance within ±29°");
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if balance(lo) * balance(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let theta = 0.5 * (lo + hi);
    assert!(theta.abs().to_degrees() > 2.0, "a visible pitch: {}°", theta.to_degrees());
    assert!(
        (flown - theta).abs().to_degrees() < 0.2,
        "flies at {:.3}°, the balance gives {:.3}°",
        flown.to_degrees(),
        theta.to_degrees()
    );
}
