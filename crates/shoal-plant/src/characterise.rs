//! What a vehicle model can do, from its numbers and from the plant: the axes its thrusters
//! actuate, the largest force and moment per axis its allocator produces within the thruster
//! limits, net buoyancy, restoring frequencies, terminal speeds in level flight (closed form), and
//! simulated step responses of the autopilot (`shoal model FILE`).

use serde::Serialize;
use shoal_core::{AXES, HullShape, Quat, RigidModel, Vec3, YawMode, actuated_axes, reached_wrenches};

use crate::{Allocator, Environment, RigidPlant, Six, VehicleSetup};

/// The physics rate of the simulated step responses, Hz (the scenarios' default).
const STEP_RATE_HZ: f64 = 200.0;
/// How long a simulated step response runs, s.
const STEP_DURATION_S: f64 = 20.0;
/// The settling band of a step response, as a fraction of the step.
const SETTLING_BAND: f64 = 0.02;
/// The initial tilt of the roll and pitch responses, rad (15°).
const TILT_RAD: f64 = 0.2617993877991494;

/// The largest force (N) or moment (N·m) along one axis, in each direction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisLimit {
    /// The axis ([`AXES`]).
    pub axis: &'static str,
    /// Whether the thrusters produce it alone.
    pub actuated: bool,
    /// The other axes that come with it when the thrusters are asked for it alone (e.g. a pitch
    /// moment with surge when the horizontal thrusters sit below the CG and nothing cancels it).
    pub coupled: Vec<&'static str>,
    /// Largest positive value the allocator produces, N or N·m.
    pub positive: f64,
    /// Largest negative value (a magnitude), N or N·m.
    pub negative: f64,
}

/// Terminal speed along a body axis in level flight, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TerminalSpeed {
    /// surge, sway or heave.
    pub axis: &'static str,
    /// Forward / left / up, m/s.
    pub positive: f64,
    /// Backward / right / down (a magnitude), m/s.
    pub negative: f64,
}

/// A simulated step response of the autopilot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepResponse {
    /// The axis stepped ([`AXES`]).
    pub axis: &'static str,
    /// What was asked: a velocity step (m/s) for surge, sway and heave; the return from a 15°
    /// tilt for roll and pitch (rad); a 90° turn toward travel for yaw (rad).
    pub step: f64,
    /// When the response last left the 2 % band around its target, s (None: never settled in
    /// the 20 s simulated).
    pub settling_s: Option<f64>,
    /// Largest excursion past the target, as a fraction of the step.
    pub overshoot: f64,
    /// Largest |roll| during the response, degrees.
    pub max_roll_deg: f64,
    /// Largest |pitch| during the response, degrees.
    pub max_pitch_deg: f64,
}

/// What `shoal model` reports of a vehicle model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReport {
    /// Number of thrusters.
    pub thrusters: usize,
    /// Rank of the thruster matrix.
    pub rank: usize,
    /// Per axis: what the thrusters can produce.
    pub limits: Vec<AxisLimit>,
    /// Buoyancy minus weight, N (positive: it floats up).
    pub net_buoyancy_n: f64,
    /// Natural frequency of the restoring moment in roll, rad/s (None: nothing restores roll).
    pub roll_restoring_rad_s: Option<f64>,
    /// The same in pitch.
    pub pitch_restoring_rad_s: Option<f64>,
    /// Terminal speeds along the body axes in level flight (heave with the net buoyancy).
    pub terminal_speeds: Vec<TerminalSpeed>,
    /// Simulated step responses, one per axis.
    pub steps: Vec<StepResponse>,
}

/// The speed at which drag d_l·U + d_q·U² equals `force` (closed form of the quadratic).
pub fn terminal_speed(force: f64, linear: f64, quadratic: f64) -> f64 {
    if force <= 0.0 {
        0.0
    } else if quadratic > 0.0 {
        (-linear + (linear * linear + 4.0 * quadratic * force).sqrt()) / (2.0 * quadratic)
    } else if linear > 0.0 {
        force / linear
    } else {
        f64::INFINITY
    }
}

/// The largest value of each wrench axis, each direction, the allocator produces for a pure
/// demand along it (far beyond what the thrusters can give).
fn axis_limits(model: &RigidModel) -> Vec<AxisLimit> {
    let allocator = Allocator::new(&model.thrusters, None, model.allocation);
    let actuated = actuated_axes(&model.thrusters);
    let reached = reached_wrenches(&model.thrusters);
    (0..6)
        .map(|k| {
            let produced = |sign: f64| {
                let mut demand = [0.0; 6];
                demand[k] = sign * 1e9;
                let w = allocator.wrench(&allocator.allocate(&Six::from_array(demand)).forces).to_array();
                (sign * w[k]).max(0.0)
            };
            let coupled = (0..6).filter(|&r| r != k && reached[k][r].abs() > 1e-6).map(|r| AXES[r]).collect();
            AxisLimit {
                axis: AXES[k],
                actuated: actuated[k],
                coupled,
                positive: produced(1.0),
                negative: produced(-1.0),
            }
        })
        .collect()
}

/// Characterises `model` in water `env`: its numbers, then one simulated step per axis.
pub fn characterise(model: &RigidModel, hull: &HullShape, env: &Environment) -> ModelReport {
    let h = &model.hydro;
    let limits = axis_limits(model);
    let net = env.water_density * env.gravity * h.displaced_volume - h.mass * env.gravity;
    let terminal = |k: usize, extra: f64| TerminalSpeed {
        axis: AXES[k],
        positive: terminal_speed(limits[k].positive + extra, h.linear_damping[k], h.quadratic_damping[k]),
        negative: terminal_speed(limits[k].negative - extra, h.linear_damping[k], h.quadratic_damping[k]),
    };
    let terminal_speeds = vec![terminal(0, 0.0), terminal(1, 0.0), terminal(2, net)];
    let steps = (0..6).filter_map(|k| step_response(model, hull, env, k, &terminal_speeds)).collect();
    ModelReport {
        thrusters: model.thrusters.len(),
        // (nalgebra's SVD panics on a 6×0 matrix: no thrusters, rank 0.)
        rank: if model.thrusters.is_empty() { 0 } else { shoal_core::thruster_matrix(&model.thrusters).rank(1e-9) },
        limits,
        net_buoyancy_n: net,
        roll_restoring_rad_s: h.restoring_frequency(3, env.water_density, env.gravity),
        pitch_restoring_rad_s: h.restoring_frequency(4, env.water_density, env.gravity),
        terminal_speeds,
        steps,
    }
}

/// Roll, pitch and yaw of `q`, rad.
fn angles(q: &Quat) -> (f64, f64, f64) {
    q.euler_angles()
}

/// The simulated response of axis `k` (None where the model cannot fly it: no thrusters).
fn step_response(
    model: &RigidModel,
    hull: &HullShape,
    env: &Environment,
    k: usize,
    terminal: &[TerminalSpeed],
) -> Option<StepResponse> {
    if model.thrusters.is_empty() {
        return None;
    }
    let dt = 1.0 / STEP_RATE_HZ;
    let (attitude, yaw_mode, command, step) = match k {
        0..=2 => {
            let speed = 0.5 * terminal[k].positive.min(terminal[k].negative).min(2.0);
            let mut c = Vec3::zeros();
            c[k] = speed;
            (Quat::identity(), YawMode::Hold, c, speed)
        }
        3 => (Quat::from_euler_angles(TILT_RAD, 0.0, 0.0), YawMode::Hold, Vec3::zeros(), TILT_RAD),
        4 => (Quat::from_euler_angles(0.0, TILT_RAD, 0.0), YawMode::Hold, Vec3::zeros(), TILT_RAD),
        _ => (Quat::identity(), YawMode::TowardTravel, Vec3::new(0.0, 0.1, 0.0), std::f64::consts::FRAC_PI_2),
    };
    let setup = VehicleSetup {
        hull: hull.clone(),
        model: Some(model.clone()),
        anchored: false,
        position: Vec3::zeros(),
        attitude,
        yaw_mode,
    };
    let mut plant = RigidPlant::new(&[setup], &[], *env, dt).ok()?;
    let steps = (STEP_DURATION_S * STEP_RATE_HZ) as usize;
    // The response as a value going from 0 (start) to 1 (target), and the attitude on the way.
    let mut progress = Vec::with_capacity(steps);
    let (mut max_roll, mut max_pitch) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        plant.step(&[command]);
        let st = plant.state(0);
        let (roll, pitch, yaw) = angles(&st.attitude);
        max_roll = max_roll.max(roll.abs());
        max_pitch = max_pitch.max(pitch.abs());
        let body = st.attitude.inverse_transform_vector(&st.velocity);
        progress.push(match k {
            0..=2 => body[k] / step,
            3 => 1.0 - roll / step,
            4 => 1.0 - pitch / step,
            _ => yaw / step,
        });
    }
    let last_out = progress.iter().rposition(|p| (p - 1.0).abs() > SETTLING_BAND);
    let settling_s = match last_out {
        None => Some(0.0),
        Some(i) if i + 1 < progress.len() => Some((i + 1) as f64 * dt),
        Some(_) => None,
    };
    let overshoot = progress.iter().map(|p| p - 1.0).fold(0.0, f64::max);
    Some(StepResponse {
        axis: AXES[k],
        step,
        settling_s,
        overshoot,
        max_roll_deg: max_roll.to_degrees(),
        max_pitch_deg: max_pitch.to_degrees(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hydro::tests::bluerov2;
    use crate::thrusters::tests::heavy;
    use shoal_core::{AllocationPolicy, AutopilotGains};

    fn heavy_model() -> RigidModel {
        RigidModel {
            hydro: bluerov2(),
            thrusters: heavy(),
            autopilot: AutopilotGains::default(),
            allocation: AllocationPolicy::Priority,
            torpedo: None,
        }
    }

    fn hull() -> HullShape {
        HullShape::Cuboid { half_extents: [0.2285, 0.2875, 0.127] }
    }

    #[test]
    fn terminal_speed_solves_the_drag_quadratic() {
        // F = d_l U + d_q U²: with X_u = 13.7, X_u|u| = 141 and F = 80.9 N, U ≈ 0.710 m/s.
        let u = terminal_speed(80.9, 13.7, 141.0);
        assert!((13.7 * u + 141.0 * u * u - 80.9).abs() < 1e-9, "{u}");
        assert!((u - 0.7103).abs() < 1e-3, "{u}");
        assert_eq!(terminal_speed(10.0, 2.0, 0.0), 5.0);
        assert_eq!(terminal_speed(-1.0, 2.0, 3.0), 0.0);
    }

    #[test]
    fn the_heavy_actuates_every_axis_and_its_limits_are_the_thrusters() {
        let r = characterise(&heavy_model(), &hull(), &Environment::default());
        assert_eq!((r.thrusters, r.rank), (8, 6));
        assert!(r.limits.iter().all(|l| l.actuated && l.coupled.is_empty()), "{:?}", r.limits);
        // Surge: four thrusters at 45°, the rear pair reverse-limited (28.6 N): 4·28.6·cos 45°.
        let surge = 4.0 * 28.6 * std::f64::consts::FRAC_1_SQRT_2;
        assert!((r.limits[0].positive - surge).abs() < 1e-6, "{:?}", r.limits[0]);
        // Heave: four vertical thrusters, up at 36.4 N each, down at 28.6 N.
        assert!((r.limits[2].positive - 4.0 * 36.4).abs() < 1e-6 && (r.limits[2].negative - 4.0 * 28.6).abs() < 1e-6);
        // Buoyancy ρ g ∇ − m g with ∇ = 0.0134 m³ and m = 13.5 kg in 1025 kg/m³ water.
        let net = 1025.0 * 9.81 * 0.0134 - 13.5 * 9.81;
        assert!((r.net_buoyancy_n - net).abs() < 1e-9);
        // Roll restoring: √(ρ g ∇ z_B / (I_x + K_ṗ)).
        let w = (1025.0 * 9.81 * 0.0134 * 0.01 / (0.26 + 0.189f64)).sqrt();
        assert!((r.roll_restoring_rad_s.expect("roll is restored") - w).abs() < 1e-12);
        let surge_speed = terminal_speed(surge, 13.7, 141.0);
        assert!((r.terminal_speeds[0].positive - surge_speed).abs() < 1e-12);
        assert_eq!(r.steps.len(), 6);
        let surge_step = &r.steps[0];
        assert!(surge_step.settling_s.is_some_and(|t| t < 3.0), "{surge_step:?}");
    }

    #[test]
    fn a_layout_without_pitch_authority_names_the_axis() {
        // The standard BlueROV2's six thrusters: four vectored horizontal, two vertical on the
        // sides at the CG's x — no pitch moment.
        let mut m = heavy_model();
        m.thrusters = heavy().into_iter().take(4).collect();
        for y in [-0.11, 0.11] {
            let mut v = heavy()[4].clone();
            v.position = Vec3::new(0.0, y, 0.0);
            m.thrusters.push(v);
        }
        let r = characterise(&m, &hull(), &Environment::default());
        // The horizontal thrusters sit 8.5 cm below the CG: surge comes with a pitch moment that
        // nothing cancels, and pitch cannot be asked for alone.
        let unactuated: Vec<&str> = r.limits.iter().filter(|l| !l.actuated).map(|l| l.axis).collect();
        assert_eq!(unactuated, vec!["surge", "pitch"]);
        assert_eq!((r.limits[0].coupled.clone(), r.limits[4].coupled.clone()), (vec!["pitch"], vec!["surge"]));
        assert!(r.limits[1].actuated && r.limits[3].actuated && r.limits[5].actuated, "sway, roll, yaw");
        assert_eq!(r.rank, 5);
        // Pitch is held by the restoring moment: the tilt decays without thrusters.
        assert!(r.pitch_restoring_rad_s.is_some());
        assert!(r.steps[4].max_pitch_deg <= 15.0 + 1e-6);
    }
}
