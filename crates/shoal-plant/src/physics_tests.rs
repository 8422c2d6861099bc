//! The plant against closed forms and independent integrations — never against itself.

use shoal_core::{AutopilotGains, HullShape, HydroModel, Quat, RigidModel, ThrusterSpec, Vec3, YawMode};

use crate::hydro::tests::bluerov2;
use crate::thrusters::tests::heavy as heavy_thrusters;
use crate::{Environment, RigidPlant, Six, VehicleSetup};

/// The same, neutrally buoyant in `env` (B = W), so heave stays still.
fn neutral(env: &Environment) -> HydroModel {
    let mut h = bluerov2();
    h.displaced_volume = h.mass / env.water_density;
    h
}

fn setup_of(hydro: HydroModel, thrusters: Vec<ThrusterSpec>) -> VehicleSetup {
    VehicleSetup {
        hull: HullShape::Cuboid { half_extents: [0.2285, 0.2875, 0.127] },
        model: Some(RigidModel {
            hydro,
            thrusters,
            autopilot: AutopilotGains::default(),
            allocation: Default::default(),
            torpedo: None,
        }),
        anchored: false,
        position: Vec3::zeros(),
        attitude: Quat::identity(),
        yaw_mode: YawMode::Hold,
    }
}

fn one(hydro: HydroModel, thrusters: Vec<ThrusterSpec>, attitude: Quat, env: Environment, dt: f64) -> RigidPlant {
    let setup = VehicleSetup { attitude, ..setup_of(hydro, thrusters) };
    RigidPlant::new(&[setup], &[], env, dt).unwrap()
}

fn surge_force(f: f64) -> Vec<Six> {
    vec![Six::new(Vec3::new(f, 0.0, 0.0), Vec3::zeros())]
}

#[test]
fn constant_surge_force_reaches_the_closed_form_terminal_speed_along_the_ode() {
    let env = Environment::default();
    let h = neutral(&env);
    let (f, dt) = (20.0, 0.005);
    let mut plant = one(h.clone(), Vec::new(), Quat::identity(), env, dt);
    let (dl, dq, m) = (h.linear_damping[0], h.quadratic_damping[0], h.mass + h.added_mass[0]);
    let terminal = (-dl + (dl * dl + 4.0 * dq * f).sqrt()) / (2.0 * dq);
    // Reference transient: m u̇ = F − d_l u − d_q u|u|, RK4 at 1e-4 s (independent of the plant).
    let rhs = |u: f64| (f - dl * u - dq * u * u.abs()) / m;
    let mut u_ref = 0.0;
    let mut worst: f64 = 0.0;
    let steps = (20.0 / dt) as usize;
    for k in 0..steps {
        plant.step_with(&[Vec3::zeros()], Some(&surge_force(f)));
        for _ in 0..50 {
            let hh = dt / 50.0;
            let (k1, k2) = (rhs(u_ref), rhs(u_ref + 0.5 * hh * rhs(u_ref)));
            let k3 = rhs(u_ref + 0.5 * hh * k2);
            let k4 = rhs(u_ref + hh * k3);
            u_ref += hh / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        let u = plant.state(0).velocity.x;
        if k > 10 {
            worst = worst.max((u - u_ref).abs() / u_ref);
        }
    }
    let u = plant.state(0).velocity.x;
    eprintln!("surge: terminal {u:.6} vs {terminal:.6} m/s, worst transient deviation {:.3} %", 100.0 * worst);
    assert!((u - terminal).abs() <= 0.01 * terminal, "terminal {u} vs closed form {terminal}");
    assert!(worst <= 0.02, "transient deviates by {:.2} % from the ODE", 100.0 * worst);
    assert!(plant.state(0).velocity.yz().norm() < 1e-9, "a pure surge force gives pure surge");
}

#[test]
fn added_mass_sets_the_initial_acceleration() {
    let env = Environment::default();
    let h = neutral(&env);
    let (f, dt) = (25.0, 1e-3);
    let mut plant = one(h.clone(), Vec::new(), Quat::identity(), env, dt);
    plant.step_with(&[Vec3::zeros()], Some(&surge_force(f)));
    let a = plant.state(0).velocity.x / dt;
    let expected = f / (h.mass + h.added_mass[0]);
    eprintln!("added mass: a(0+) = {a:.6} vs F/(m + m_A) = {expected:.6} m/s²");
    assert!((a - expected).abs() <= 0.01 * expected, "{a} vs F/(m + m_A) = {expected}");
    // And not F/m: the difference is large.
    assert!((a - f / h.mass).abs() > 0.2 * expected);
}

#[test]
fn a_roll_offset_oscillates_with_the_restoring_period() {
    let env = Environment::default();
    let h = neutral(&env);
    let dt = 0.002;
    let mut plant = one(h.clone(), Vec::new(), Quat::from_euler_angles(0.05, 0.0, 0.0), env, dt);
    // Small angle: (I_xx + K_ṗ) φ̈ = −W·BG·φ (B = W here).
    let w = h.mass * env.gravity;
    let bg = h.centre_of_buoyancy.z;
    let period = 2.0 * std::f64::consts::PI * ((h.inertia.x + h.added_mass[3]) / (w * bg)).sqrt();
    let mut crossings = Vec::new();
    let mut last = 0.05;
    for k in 0..((6.0 * period / dt) as usize) {
        plant.step_with(&[Vec3::zeros()], Some(&[Six::default()]));
        let roll = plant.state(0).attitude.euler_angles().0;
        if last > 0.0 && roll <= 0.0 {
            // Linear interpolation of the downward zero crossing.
            crossings.push((k as f64 + last / (last - roll)) * dt);
        }
        last = roll;
    }
    assert!(crossings.len() >= 4, "{crossings:?}");
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    eprintln!("roll: period {measured:.4} s vs {period:.4} s");
    assert!((measured - period).abs() <= 0.05 * period, "period {measured} s vs {period} s");
}

#[test]
fn an_idle_slightly_buoyant_vehicle_rises_at_its_heave_terminal_speed() {
    let env = Environment::default();
    let h = bluerov2();
    let mut plant = one(h.clone(), Vec::new(), Quat::identity(), env, 0.005);
    for _ in 0..4000 {
        plant.step_with(&[Vec3::zeros()], Some(&[Six::default()]));
    }
    let net = env.water_density * env.gravity * h.displaced_volume - h.mass * env.gravity;
    let (dl, dq) = (h.linear_damping[2], h.quadratic_damping[2]);
    let w = (-dl + (dl * dl + 4.0 * dq * net).sqrt()) / (2.0 * dq);
    let vz = plant.state(0).velocity.z;
    assert!(net > 0.0 && (vz - w).abs() <= 0.01 * w, "rises at {vz} m/s, closed form {w}");
}

#[test]
fn a_neutral_idle_vehicle_drifts_with_a_constant_current() {
    let current = Vec3::new(0.4, -0.2, 0.0);
    let env = Environment { current, ..Environment::default() };
    let mut plant = one(neutral(&env), Vec::new(), Quat::identity(), env, 0.005);
    for _ in 0..6000 {
        plant.step_with(&[Vec3::zeros()], Some(&[Six::default()]));
    }
    let v = plant.state(0).velocity;
    assert!((v - current).norm() <= 0.01 * current.norm(), "drifts at {v:?}, current {current:?}");
}

#[test]
fn a_depth_profile_is_piecewise_linear_and_an_idle_vehicle_drifts_at_its_depth_s_current() {
    let p = crate::CurrentProfile::new(vec![
        (100.0, Vec3::new(0.0, 0.2, 0.0)),
        (0.0, Vec3::new(0.6, 0.0, 0.0)),
        (300.0, Vec3::new(0.0, 0.0, 0.0)),
    ])
    .expect("profile");
    let at = |depth: f64| p.at(&Vec3::new(5.0, -3.0, -depth));
    assert_eq!(at(-10.0), Vec3::new(0.6, 0.0, 0.0), "above the first point: its value");
    assert!((at(25.0) - Vec3::new(0.45, 0.05, 0.0)).norm() < 1e-12, "{:?}", at(25.0));
    assert!((at(200.0) - Vec3::new(0.0, 0.1, 0.0)).norm() < 1e-12);
    assert_eq!(at(5000.0), Vec3::zeros(), "below the last point: its value");
    assert!(crate::CurrentProfile::new(vec![(10.0, Vec3::zeros()), (10.0, Vec3::zeros())]).is_none());
    // At 25 m depth a neutral idle vehicle takes on the profile's current there, plus the
    // uniform part the loop sets.
    let env = Environment::default();
    let setup = VehicleSetup { position: Vec3::new(0.0, 0.0, -25.0), ..setup_of(neutral(&env), Vec::new()) };
    let mut plant = RigidPlant::new(&[setup], &[], env, 0.005).unwrap();
    plant.set_current_profile(Some(p));
    plant.set_current(Vec3::new(0.0, -0.1, 0.0));
    for _ in 0..6000 {
        plant.step_with(&[Vec3::zeros()], Some(&[Six::default()]));
    }
    let v = plant.state(0).velocity;
    let expected = Vec3::new(0.45, -0.05, 0.0);
    assert!((v - expected).norm() <= 0.01 * expected.norm(), "drifts at {v:?}, expected {expected:?}");
}

#[test]
fn autopilot_step_response_settles_within_the_model_promise() {
    let env = Environment::default();
    let gains = AutopilotGains::default();
    let dt = 0.005;
    let mut plant = one(bluerov2(), heavy_thrusters(), Quat::identity(), env, dt);
    let cmd = Vec3::new(0.3, 0.0, 0.0);
    let mut peak: f64 = 0.0;
    let mut last_outside = 0.0;
    let mut saturated = 0;
    for k in 1..=((10.0 / dt) as usize) {
        let s = plant.step(&[cmd]);
        saturated += s.saturated;
        let v = plant.state(0).velocity;
        peak = peak.max(v.x);
        if (v.x - cmd.x).abs() > 0.02 * cmd.x {
            last_outside = k as f64 * dt;
        }
    }
    let st = plant.state(0);
    assert!(
        last_outside <= gains.promised_settling_s,
        "settles (2 %) at {last_outside} s > {} s",
        gains.promised_settling_s
    );
    let overshoot = (peak - cmd.x) / cmd.x;
    eprintln!("autopilot: 2 % settling {last_outside:.3} s, overshoot {:.3} %", 100.0 * overshoot);
    assert!(overshoot <= gains.promised_overshoot, "overshoot {:.2} %", 100.0 * overshoot);
    assert_eq!(saturated, 0, "a 0.3 m/s step is within the thrusters");
    // Depth and attitude held while it goes.
    assert!(st.position.z.abs() < 0.02, "depth drift {} m", st.position.z);
    let (r, p, y) = st.attitude.euler_angles();
    assert!(r.abs() < 0.01 && p.abs() < 0.01 && y.abs() < 0.01, "attitude {r} {p} {y}");
}

#[test]
fn a_huge_command_saturates_but_keeps_its_direction() {
    let env = Environment::default();
    let mut plant = one(bluerov2(), heavy_thrusters(), Quat::identity(), env, 0.005);
    let cmd = Vec3::new(12.0, 9.0, 0.0); // far beyond what eight T200 can push
    let mut saturated = 0;
    for _ in 0..2000 {
        saturated += plant.step(&[cmd]).saturated;
    }
    let v = plant.state(0).velocity;
    assert!(saturated > 1000);
    assert!(v.norm() < 2.5, "top speed {}", v.norm());
    let angle = (v.xy().normalize().dot(&cmd.xy().normalize())).acos();
    assert!(angle < 0.05, "travels {angle} rad off the commanded direction");
}

#[test]
fn toward_travel_turns_the_vehicle_to_its_course() {
    let env = Environment::default();
    let setup = VehicleSetup {
        hull: HullShape::Cuboid { half_extents: [0.2285, 0.2875, 0.127] },
        model: Some(RigidModel {
            hydro: bluerov2(),
            thrusters: heavy_thrusters(),
            autopilot: AutopilotGains::default(),
            allocation: Default::default(),
            torpedo: None,
        }),
        anchored: false,
        position: Vec3::zeros(),
        attitude: Quat::identity(),
        yaw_mode: YawMode::TowardTravel,
    };
    let mut plant = RigidPlant::new(&[setup], &[], env, 0.005).unwrap();
    // Sideways to port: the heading must swing from 0 to +90°.
    for _ in 0..2000 {
        plant.step(&[Vec3::new(0.0, 0.3, 0.0)]);
    }
    let yaw = plant.state(0).attitude.euler_angles().2;
    assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 0.02, "heading {yaw} rad");
    assert!((plant.state(0).velocity - Vec3::new(0.0, 0.3, 0.0)).norm() < 0.01);
}
