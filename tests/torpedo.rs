//! The torpedo plant (the shipped REMUS 100) against references written here, not taken from the
//! plant: the propeller/drag balance in closed form, the roll the propeller's torque holds
//! against the righting moment, and a turning circle integrated from the planar manoeuvring
//! equations (Fossen 2021, §6–8) by this file's own RK4. And a torpedo told to hover or to
//! sidestep says it could not.

use shoal::core::{Quat, TorpedoSpec, Vec3, YawMode};
use shoal::plant::{Environment, RigidPlant, VehicleSetup};

use crate::util::root;

const DT: f64 = 1.0 / 200.0;

fn remus() -> shoal::scenario::VehicleModel {
    shoal::scenario::load_model(&root().join("models/remus100.toml")).expect("remus100 model")
}

fn plant() -> RigidPlant {
    let m = remus();
    let setup = VehicleSetup {
        hull: m.hull.clone(),
        model: m.rigid.clone(),
        anchored: false,
        position: Vec3::zeros(),
        attitude: Quat::identity(),
        yaw_mode: YawMode::Hold,
    };
    RigidPlant::new(std::slice::from_ref(&setup), &[], Environment::default(), DT).expect("plant")
}

fn spec() -> (TorpedoSpec, shoal::core::HydroModel) {
    let r = remus().rigid.expect("rigid");
    (r.torpedo.expect("a torpedo"), r.hydro)
}

/// Steady surge speed at `rpm` from (1 − t) ρ D⁴ (K_T0 n² + K_T' (1 − w) u n / D) = X_u|u| u².
fn closed_form_speed(rpm: f64) -> f64 {
    let (t, h) = spec();
    let p = &t.propeller;
    let (rho, n) = (1025.0, rpm / 60.0);
    let k = (1.0 - p.thrust_deduction) * rho * p.diameter.powi(4);
    // X_uu u² − k K_T' (1 − w) n / D · u − k K_T0 n² = 0.
    let (a, b, c) =
        (h.quadratic_damping[0], -k * p.kt_slope * (1.0 - p.wake_fraction) * n / p.diameter, -k * p.kt0 * n * n);
    (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)
}

#[test]
fn straight_line_speed_and_roll_meet_the_propeller_closed_forms() {
    let (t, h) = spec();
    for rpm in [1525.0, 1000.0] {
        let mut p = plant();
        assert!(p.hold_actuators(0, Some((rpm, vec![0.0; t.fins.len()]))));
        for _ in 0..(60.0 / DT) as usize {
            p.step(&[Vec3::zeros()]);
        }
        let s = p.state(0);
        let u = closed_form_speed(rpm);
        let speed = s.velocity.norm();
        assert!((speed - u).abs() < 2e-3 * u, "{rpm} rpm: {speed} m/s, closed form {u} m/s");
        if rpm == 1525.0 {
            assert!((u - 2.5).abs() < 0.1, "the published top speed is 2.5 m/s at 1525 rpm: {u}");
        }
        // The shaft torque rolls the hull until the righting moment W·BG·sin φ holds it.
        let pr = &t.propeller;
        let n = rpm / 60.0;
        let va = (1.0 - pr.wake_fraction) * u;
        let q = 1025.0 * pr.diameter.powi(5) * (pr.kq0 * n * n + pr.kq_slope * (va / pr.diameter) * n);
        let righting = h.mass * 9.81 * h.centre_of_buoyancy.z;
        let phi = (q / righting).asin();
        let (roll, pitch, _) = s.attitude.euler_angles();
        assert!(
            (roll - phi).abs() < 0.02 * phi,
            "{rpm} rpm: roll {}°, closed form {}°",
            roll.to_degrees(),
            phi.to_degrees()
        );
        assert!(
            pitch.abs() < 0.01f64.to_radians() && s.position.z.abs() < 0.05,
            "level: {pitch} rad, z {}",
            s.position.z
        );
        assert!(p.stalled_fins(0) == 0);
    }
}

/// The planar (surge, sway, yaw) manoeuvring model of a torpedo, written out here: rigid and
/// added mass with the Coriolis and Munk terms, the diagonal damping, the hull's cross-flow drag
/// by a fine strip sum, the rudders' lift and drag at their local angle of attack, the propeller.
struct Planar {
    t: TorpedoSpec,
    h: shoal::core::HydroModel,
    rpm: f64,
    rudder: f64,
}

impl Planar {
    /// (u̇, v̇, ṙ) at (u, v, r).
    fn rates(&self, u: f64, v: f64, r: f64) -> [f64; 3] {
        let (h, t, rho) = (&self.h, &self.t, 1025.0);
        let (m, xa, ya, iz, na) = (h.mass, h.added_mass[0], h.added_mass[1], h.inertia.z, h.added_mass[5]);
        // Propeller.
        let p = &t.propeller;
        let n = self.rpm / 60.0;
        let thrust = (1.0 - p.thrust_deduction)
            * rho
            * p.diameter.powi(4)
            * (p.kt0 * n * n + p.kt_slope * ((1.0 - p.wake_fraction) * u / p.diameter) * n);
        let mut x = thrust - h.quadratic_damping[0] * u * u.abs() - h.linear_damping[0] * u;
        let mut y = -h.linear_damping[1] * v;
        let mut nz = -h.linear_damping[5] * r;
        // Cross-flow: ∫ −½ ρ C_D D |v + r ξ| (v + r ξ) dξ over the hull, and its moment.
        let cf = &t.cross_flow;
        let strips = 400;
        let dxi = cf.length / strips as f64;
        for k in 0..strips {
            let xi = -0.5 * cf.length + (k as f64 + 0.5) * dxi;
            let vn = v + r * xi;
            let f = -0.5 * rho * cf.drag_coefficient * cf.diameter * vn.abs() * vn * dxi;
            y += f;
            nz += xi * f;
        }
        // Rudders: lift ½ ρ A V² C_L(α) across the local flow, drag along it.
        for fin in t.fins.iter().filter(|f| f.lift_axis.y.abs() > 0.5) {
            let (uf, vf) = (u, v + r * fin.position.x);
            let speed2 = uf * uf + vf * vf;
            let alpha = self.rudder - vf.atan2(uf);
            let cl = fin.lift_slope * alpha;
            assert!(alpha.abs() < fin.stall_angle, "the reference stays below the stall");
            let cd = fin.drag_zero + fin.induced_drag * cl * cl;
            let qa = 0.5 * rho * speed2 * fin.area;
            let vmag = speed2.sqrt();
            let (fx, fy) = (qa * (cl * (-vf) - cd * uf) / vmag, qa * (cl * uf - cd * vf) / vmag);
            x += fx;
            y += fy;
            nz += fin.position.x * fy;
        }
        // Fossen's planar equations (positive added-mass magnitudes, origin at the CG).
        [(x + (m + ya) * v * r) / (m + xa), (y - (m + xa) * u * r) / (m + ya), (nz - (ya - xa) * u * v) / (iz + na)]
    }

    /// RK4 from straight flight at the closed-form speed, `seconds` with the rudder set: the
    /// final (u, v, r).
    fn turn(&self, seconds: f64) -> [f64; 3] {
        let mut s = [closed_form_speed(self.rpm), 0.0, 0.0];
        let add = |s: [f64; 3], k: [f64; 3], h: f64| [s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2]];
        for _ in 0..(seconds / DT) as usize {
            let k1 = self.rates(s[0], s[1], s[2]);
            let a = add(s, k1, 0.5 * DT);
            let k2 = self.rates(a[0], a[1], a[2]);
            let b = add(s, k2, 0.5 * DT);
            let k3 = self.rates(b[0], b[1], b[2]);
            let c = add(s, k3, DT);
            let k4 = self.rates(c[0], c[1], c[2]);
            s = std::array::from_fn(|i| s[i] + DT / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        s
    }
}

#[test]
fn the_turning_circle_matches_an_independent_integration_of_the_planar_equations() {
    let (t, h) = spec();
    for deg in [5.0f64, 10.0] {
        let rudder = deg.to_radians();
        let reference = Planar { t: t.clone(), h: h.clone(), rpm: 1525.0, rudder }.turn(60.0);
        let diameter_ref = 2.0 * (reference[0].hypot(reference[1])) / reference[2].abs();
        // The plant: straight at full rpm, then the rudders set (the planes left at zero).
        let mut p = plant();
        let angles = |d: f64| t.fins.iter().map(|f| if f.lift_axis.y.abs() > 0.5 { d } else { 0.0 }).collect();
        p.hold_actuators(0, Some((1525.0, angles(0.0))));
        for _ in 0..(60.0 / DT) as usize {
            p.step(&[Vec3::zeros()]);
        }
        p.hold_actuators(0, Some((1525.0, angles(rudder))));
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for k in 0..(90.0 / DT) as usize {
            p.step(&[Vec3::zeros()]);
            if k as f64 * DT > 45.0 {
                let s = p.state(0);
                xs.push(s.position.x);
                ys.push(s.position.y);
            }
        }
        let span = |v: &[f64]| v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min);
        let diameter = 0.5 * (span(&xs) + span(&ys));
        let s = p.state(0);
        let speed = s.velocity.norm();
        let speed_ref = reference[0].hypot(reference[1]);
        eprintln!(
            "{deg}° rudder: diameter {diameter:.3} m (reference {diameter_ref:.3} m), speed {speed:.4} m/s (reference {speed_ref:.4} m/s)"
        );
        assert!(
            (diameter - diameter_ref).abs() < 0.01 * diameter_ref,
            "{deg}° rudder: steady turning diameter {diameter:.3} m, reference {diameter_ref:.3} m"
        );
        assert!((speed - speed_ref).abs() < 2e-3 * speed_ref, "{deg}°: speed {speed} m/s, reference {speed_ref} m/s");
        // A positive rudder (lift to port at the stern) turns the nose to starboard, in the plant
        // as in the reference: the yaw rate is negative and the circle lies to starboard.
        let up = s.attitude.transform_vector(&Vec3::z()).dot(&Vec3::z());
        assert!(up > 0.99, "nearly level in the turn");
        assert!(reference[2] < 0.0, "the reference turns to starboard: {} rad/s", reference[2]);
        assert!(ys.iter().all(|y| *y < 0.0), "the plant's circle lies to starboard of the approach");
    }
}

#[test]
fn a_torpedo_told_to_hover_loiters_and_one_told_to_sidestep_turns_and_both_say_so() {
    let (t, _) = spec();
    let g = &t.guidance;
    // Hover: commanded zero from the start. It cannot stop: it loiters at its minimum speed on a
    // circle of its loiter radius, and the whole of that is reported as shortfall.
    let mut p = plant();
    for _ in 0..(240.0 / DT) as usize {
        p.step(&[Vec3::zeros()]);
    }
    let s = p.state(0);
    let centre = p.loiter_centre(0).expect("loitering");
    let radius = (s.position - centre).xy().norm();
    assert!((radius - g.loiter_radius).abs() < 0.15 * g.loiter_radius, "on its circle: {radius} m from the centre");
    assert!((s.velocity.norm() - g.min_speed).abs() < 0.1 * g.min_speed, "at its minimum speed: {}", s.velocity.norm());
    let f = p.shortfall(0).expect("a torpedo");
    assert!(f.loiter_s > 239.0 && f.share(f.unrealised) > 0.9, "{f:?}");
    assert!((f.below_min_speed - f.unrealised).abs() < 1e-9, "all of it below the minimum speed: {f:?}");

    // In a 0.2 m/s current the circle is still flown over ground around a centre that stays put
    // (the command is zero), the current taken out through the water.
    let mut p = plant();
    p.set_current(Vec3::new(0.2, 0.0, 0.0));
    let mut worst: f64 = 0.0;
    for k in 0..(400.0 / DT) as usize {
        p.step(&[Vec3::zeros()]);
        if k as f64 * DT > 200.0 {
            let centre = p.loiter_centre(0).expect("loitering");
            worst = worst.max(((p.state(0).position - centre).xy().norm() - g.loiter_radius).abs());
        }
    }
    assert!(worst < 0.2 * g.loiter_radius, "on its circle in the current: {worst} m off");

    // Sidestep: cruising east at 1.5 m/s, then told to go north at 1.5 m/s. It
    // turns (the turn-limited time is said), never slides sideways, and then follows.
    let mut p = plant();
    let east = Vec3::new(1.5, 0.0, 0.0);
    for _ in 0..(60.0 / DT) as usize {
        p.step(&[east]);
    }
    let before = p.shortfall(0).expect("a torpedo");
    let north = Vec3::new(0.0, 1.5, 0.0);
    let mut max_slip: f64 = 0.0;
    for _ in 0..(60.0 / DT) as usize {
        p.step(&[north]);
        let s = p.state(0);
        let body = s.attitude.inverse_transform_vector(&s.velocity);
        max_slip = max_slip.max(body.y.abs() / body.norm().max(1e-9));
    }
    let after = p.shortfall(0).expect("a torpedo");
    assert!(after.turn_limited_s - before.turn_limited_s > 3.0, "the turn is reported: {after:?}");
    assert!(after.turn_limited > before.turn_limited);
    assert!(max_slip < 0.15, "it turned rather than slid: sideslip up to {max_slip}");
    let s = p.state(0);
    assert!((s.velocity - north).norm() < 0.05, "then it follows: {}", s.velocity);
}

#[test]
fn a_steep_dive_is_flown_at_the_flight_path_limit_without_pitching_past_it() {
    let (t, _) = spec();
    let g = &t.guidance;
    let mut p = plant();
    let cruise = Vec3::new(1.5, 0.0, 0.0);
    for _ in 0..(30.0 / DT) as usize {
        p.step(&[cruise]);
    }
    // Straight down at 1.5 m/s, then level again.
    let (mut max_pitch, mut min_vz): (f64, f64) = (0.0, 0.0);
    for (seconds, c) in [(40.0, Vec3::new(0.0, 0.0, -1.5)), (40.0, cruise)] {
        for _ in 0..(seconds / DT) as usize {
            p.step(&[c]);
            let s = p.state(0);
            let forward = s.attitude.transform_vector(&Vec3::x());
            max_pitch = max_pitch.max(forward.z.abs().asin());
            min_vz = min_vz.min(s.velocity.z);
            if std::env::var("DEBUG").is_ok() && p.shortfall(0).map_or(0, |f| (f.reference * 100.0) as i64) % 150 == 0 {
                let b = s.attitude.inverse_transform_vector(&s.velocity);
                let a = p.torpedo_actuators(0).expect("t");
                eprintln!(
                    "elev {:.1} aoa {:.1} planes {:.1} rpm {:.0} v {:.2}",
                    forward.z.asin().to_degrees(),
                    b.z.atan2(b.x).to_degrees(),
                    a.deltas[2].to_degrees(),
                    a.rpm,
                    s.velocity.norm()
                );
            }
        }
    }
    eprintln!("max pitch {}°, fastest descent {} m/s", max_pitch.to_degrees(), min_vz);
    assert!(max_pitch < g.max_pitch + 3f64.to_radians(), "pitched {}°", max_pitch.to_degrees());
    let s = p.state(0);
    let forward = s.attitude.transform_vector(&Vec3::x());
    assert!(
        forward.z.abs() < 2f64.to_radians().sin() && (s.velocity - cruise).norm() < 0.1,
        "level again: {}",
        s.velocity
    );
}

/// ∫|c − v| / ∫max(|c|, |v|) of one vehicle from trajectory.csv's rows (the output rate).
fn shortfall_from_rows(dir: &std::path::Path, vehicle: &str) -> f64 {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (id, v, u) = (col("vehicle"), col("vx_m_s"), col("ux_m_s"));
    let (mut gap, mut reference) = (0.0, 0.0);
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f[id] != vehicle {
            continue;
        }
        let num = |k: usize| f[k].parse::<f64>().expect("number");
        let vel = Vec3::new(num(v), num(v + 1), num(v + 2));
        let cmd = Vec3::new(num(u), num(u + 1), num(u + 2));
        gap += (cmd - vel).norm();
        reference += cmd.norm().max(vel.norm());
    }
    gap / reference
}

#[test]
fn the_remus_fleet_gathers_and_its_tight_reaction_twin_enters_the_barrier() {
    let dir = crate::util::temp_dir("remus-fleet");
    let s = crate::util::scenario("fleet-5-remus100.toml");
    let pass = shoal::run(&s, shoal::RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    assert_eq!(pass.verdict, shoal::Verdict::Pass, "{:?}", pass.violations);
    assert!(pass.consensus.time_to_consensus_s.is_some());
    let rigid = pass.rigid.as_ref().expect("rigid");
    assert_eq!(rigid.torpedoes.len(), 5);
    for t in &rigid.torpedoes {
        // The summary's share (every physics step) against the trajectory's rows (10 Hz).
        let rows = shortfall_from_rows(&dir, &t.vehicle);
        assert!(
            (t.unrealised_share - rows).abs() < 0.05,
            "{}: summary {} vs rows {rows}",
            t.vehicle,
            t.unrealised_share
        );
        let parts = t.below_min_speed_share + t.turn_limited_share + t.climb_limited_share;
        assert!(parts <= t.unrealised_share + 1e-9 && t.unrealised_share < 1.5, "{t:?}");
    }
    let a = rigid.attitude.iter().map(|a| a.max_pitch_deg).fold(0.0, f64::max);
    assert!(a < 31.0, "pitch within the guidance's 30°: {a}°");
    let fail =
        shoal::run(&crate::util::scenario("must-fail-remus100-tight-reaction.toml"), Default::default()).expect("run");
    assert_eq!(fail.verdict, shoal::Verdict::Fail);
    let v = &fail.violations[0];
    assert_eq!(
        (v.kind, v.vehicle.as_str(), v.other.as_str()),
        (shoal::core::ViolationKind::Margin, "auv1", "obstacle-3")
    );
    assert!((v.t - 57.0).abs() < 1.0, "{}", v.t);
    // The paper's zones ×10 (obstacle-3's band 15 m, wider than the turn) are not enough either:
    // the law turns a vehicle away only close to the collision radius.
    let paper = crate::util::edited("fleet-5-remus100.toml", |t| {
        t.replace(
            "collision-radius-m = 10.0\ndiagnostic-radius-m = 50.0",
            "collision-radius-m = 10.0\ndiagnostic-radius-m = 25.0",
        )
    });
    let paper = shoal::run(&paper, Default::default()).expect("run");
    assert_eq!(paper.violations.first().map(|v| v.kind), Some(shoal::core::ViolationKind::Margin));
    let mixed = shoal::run(&crate::util::scenario("fleet-mixed.toml"), Default::default()).expect("run");
    assert_eq!(mixed.verdict, shoal::Verdict::Pass, "{:?}", mixed.violations);
    assert_eq!(mixed.rigid.as_ref().expect("rigid").torpedoes.len(), 2);
}

#[test]
fn shoal_maneuver_writes_the_imo_terms_that_match_the_independent_turn() {
    let (t, h) = spec();
    let dir = crate::util::temp_dir("maneuver");
    let out = crate::util::shoal()
        .args(["maneuver", "remus100", "--kind", "turning-circle", "--rudder-deg", "10", "--out"])
        .arg(&dir)
        .output()
        .expect("shoal maneuver");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("maneuver.json")).expect("maneuver.json"))
            .expect("json");
    let terms = &json["terms"];
    let reference = Planar { t, h, rpm: 1525.0, rudder: 10f64.to_radians() }.turn(60.0);
    let diameter = 2.0 * reference[0].hypot(reference[1]) / reference[2].abs();
    let steady = terms["steady_diameter_m"].as_f64().expect("steady diameter");
    assert!((steady - diameter).abs() < 0.03 * diameter, "steady diameter {steady} m, reference {diameter} m");
    // IMO's ordering: the tactical diameter is about the steady one plus the drift at the start,
    // the advance a little more than half of it, the transfer a little less.
    let (advance, transfer, tactical) = (
        terms["advance_m"].as_f64().expect("advance"),
        terms["transfer_m"].as_f64().expect("transfer"),
        terms["tactical_diameter_m"].as_f64().expect("tactical"),
    );
    assert!(transfer < tactical && transfer > 0.3 * tactical && advance > 0.5 * steady, "{terms}");
    for f in ["maneuver.csv", "maneuver.svg", "maneuver.png"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // A fully actuated vehicle has no rudder to hold: refused, exit 2, saying why.
    let out = crate::util::shoal()
        .args(["maneuver", "bluerov2-heavy", "--kind", "turning-circle", "--out"])
        .arg(dir.join("rov"))
        .output()
        .expect("shoal maneuver");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no fins"), "{}", String::from_utf8_lossy(&out.stderr));
    // …but its speed run is flown.
    let out = crate::util::shoal()
        .args(["maneuver", "bluerov2-heavy", "--kind", "speed", "--speed-m-s", "0.5", "--json", "--out"])
        .arg(dir.join("rov"))
        .output()
        .expect("shoal maneuver");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let terms: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json terms on stdout");
    let v = terms["steady_speed_m_s"].as_f64().expect("steady");
    assert!((v - 0.5).abs() < 0.01, "{v}");
}

#[test]
fn the_foxglove_scene_draws_a_torpedo_as_its_capsule_in_its_attitude() {
    let s = crate::util::edited("fleet-5-remus100.toml", |t| {
        t.replace("[output]\nrate-hz = 10.0", "[output]\nrate-hz = 1.0\nmcap = true")
            .replace("duration-s = 900.0", "duration-s = 20.0")
    });
    let dir = crate::util::temp_dir("remus-mcap");
    shoal::run(&s, shoal::RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    let bytes = std::fs::read(dir.join("trajectory.mcap")).expect("mcap");
    let mut seen = 0;
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a message");
        if m.channel.topic != "/scene" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
        let auv = v["entities"].as_array().expect("entities").iter().find(|e| e["id"] == "auv1").expect("auv1").clone();
        // In auv1's own frame (its transform carries the attitude): a 1.41 m cylinder of 0.19 m
        // along body x (Foxglove's cylinders run along their z: turned +90° about y) and two end
        // spheres at ±0.705 m.
        let c = &auv["cylinders"][0];
        assert_eq!((c["size"]["x"].as_f64(), c["size"]["z"].as_f64()), (Some(0.19), Some(1.41)), "{c}");
        let o = &c["pose"]["orientation"];
        let half = std::f64::consts::FRAC_PI_4;
        assert!(
            (o["y"].as_f64().expect("y") - half.sin()).abs() < 1e-12
                && (o["w"].as_f64().expect("w") - half.cos()).abs() < 1e-12
        );
        let ends: Vec<f64> = auv["spheres"]
            .as_array()
            .expect("spheres")
            .iter()
            .map(|s| s["pose"]["position"]["x"].as_f64().expect("x"))
            .collect();
        assert_eq!(ends, vec![0.705, -0.705]);
        assert!(auv["cubes"].as_array().expect("cubes").is_empty());
        seen += 1;
    }
    assert!(seen >= 20, "{seen} scenes");
}
