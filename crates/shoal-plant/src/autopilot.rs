//! The low-level controller: PID on the world-frame velocity command, roll and pitch held level,
//! yaw held or steered toward the direction of travel, with feed-forward of what the model knows
//! (drag at the commanded velocity through the water, Coriolis and added-mass terms — the Munk
//! moment among them — and the restoring forces). The command is first clipped to what the
//! vehicle can reach, so no feed-forward is ever formed at a speed the thrusters cannot give; the
//! integrators are clamped and frozen on the axes the allocator could not serve (anti-windup). It
//! outputs a desired body wrench for the allocator.

use shoal_core::{AutopilotGains, Quat, Vec3, YawMode};

use crate::characterise::terminal_speed;
use crate::{Allocator, Frame, Hydro, Six};

/// Speed below which `toward-travel` keeps the last heading, m/s.
const TRAVEL_MIN_SPEED: f64 = 0.05;

/// The speeds through the water a vehicle can reach along its body axes in level flight, m/s:
/// the terminal speed of each direction of surge, sway and heave from the allocator's largest
/// force against the damping (heave with the net buoyancy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// Forward, left, up.
    pub positive: [f64; 3],
    /// Backward, right, down (magnitudes).
    pub negative: [f64; 3],
    /// The thrusters' largest time constant, s: how far ahead the feed-forward looks.
    pub thrust_lag_s: f64,
}

impl Reach {
    /// The reach of a vehicle with `hydro` and `allocator`.
    pub fn of(hydro: &Hydro, allocator: &Allocator) -> Self {
        let m = &hydro.model;
        let net = hydro.buoyancy - hydro.weight;
        let produced = |k: usize, sign: f64| {
            let mut demand = [0.0; 6];
            demand[k] = sign * 1e9;
            let w = allocator.wrench(&allocator.allocate(&Six::from_array(demand)).forces).to_array();
            (sign * w[k]).max(0.0)
        };
        let speed = |k: usize, sign: f64| {
            let extra = if k == 2 { sign * net } else { 0.0 };
            terminal_speed(produced(k, sign) + extra, m.linear_damping[k], m.quadratic_damping[k])
        };
        Self {
            positive: std::array::from_fn(|k| speed(k, 1.0)),
            negative: std::array::from_fn(|k| speed(k, -1.0)),
            thrust_lag_s: allocator.specs().iter().map(|s| s.time_constant).fold(0.0, f64::max),
        }
    }

    /// `v` (body frame, through the water) within reach, as ArduSub's and PX4's velocity
    /// controllers limit a setpoint: the horizontal part scaled down as a whole (its direction
    /// kept) until surge and sway are each within reach, the vertical part clamped on its own.
    pub fn clip(&self, v: &Vec3) -> Vec3 {
        let limit = |k: usize| if v[k] >= 0.0 { self.positive[k] } else { self.negative[k] };
        let mut scale: f64 = 1.0;
        for k in 0..2 {
            if v[k].abs() > limit(k) {
                scale = scale.min(limit(k) / v[k].abs());
            }
        }
        Vec3::new(scale * v.x, scale * v.y, v.z.clamp(-self.negative[2], self.positive[2]))
    }
}

/// One vehicle's autopilot state.
#[derive(Debug, Clone, PartialEq)]
pub struct Autopilot {
    gains: AutopilotGains,
    yaw_mode: YawMode,
    heading: f64,
    target: Quat,
    last_velocity: Option<Vec3>,
    last_rate: Option<Vec3>,
    /// The velocity loop's integral, as a desired body acceleration, m/s².
    integral_lin: Vec3,
    /// The attitude loop's integral, as a desired angular acceleration, rad/s².
    integral_ang: Vec3,
}

fn yaw_of(q: &Quat) -> f64 {
    q.euler_angles().2
}

/// The allocator's priority group of each wrench axis (surge, sway, heave, roll, pitch, yaw):
/// an axis whose group lost authority keeps its integrator frozen.
const GROUP_OF_AXIS: [usize; 6] = [3, 3, 2, 0, 0, 1];

impl Autopilot {
    /// An autopilot holding the heading of `q` at start.
    pub fn new(gains: AutopilotGains, yaw_mode: YawMode, q: &Quat) -> Self {
        let heading = yaw_of(q);
        Self {
            gains,
            yaw_mode,
            heading,
            target: Quat::from_euler_angles(0.0, 0.0, heading),
            last_velocity: None,
            last_rate: None,
            integral_lin: Vec3::zeros(),
            integral_ang: Vec3::zeros(),
        }
    }

    /// The desired body wrench to track `command` (world frame, m/s, over ground) from body
    /// velocity `nu`, with the attitude-dependent terms of `frame`, the vehicle's `reach`, and
    /// the share of each priority group the allocator produced last step (`authority`), one
    /// physics step `dt` after the previous call.
    pub fn wrench_in(
        &mut self,
        hydro: &Hydro,
        frame: &Frame,
        nu: &Six,
        command: &Vec3,
        reach: &Reach,
        authority: &[f64; 4],
        dt: f64,
    ) -> Six {
        let q = &frame.q;
        let mass = hydro.effective_mass();
        // What the vehicle can reach: the command through the water, clipped to its reach.
        let through_water = reach.clip(&(q.inverse_transform_vector(command) - frame.current_body));
        let cmd_body = through_water + frame.current_body;
        let error = cmd_body - nu.lin;
        // Derivative on the measurement (the body acceleration), so a command step gives no kick.
        let accel = self.last_velocity.map_or(Vec3::zeros(), |v| (nu.lin - v) / dt.max(f64::MIN_POSITIVE));
        let angular_accel = self.last_rate.map_or(Vec3::zeros(), |w| (nu.ang - w) / dt.max(f64::MIN_POSITIVE));
        self.last_velocity = Some(nu.lin);
        self.last_rate = Some(nu.ang);
        self.steer(command);
        // Rotation from the body to the target as a body-frame error vector: twice the vector
        // part of the error quaternion on the short way round (= the rotation vector to first
        // order, and smooth through 180°, unlike the exact axis-angle).
        let e = (q.inverse() * self.target).into_inner();
        let err_rot = 2.0 * e.w.signum() * e.imag();
        self.integrate(&error, &err_rot, authority, dt);
        let g = &self.gains;
        let desired = g.velocity_p * error - g.velocity_d * accel + self.integral_lin;
        let ang_desired = g.attitude_p * err_rot - g.attitude_d * nu.ang + self.integral_ang;
        // Feed-forward: the drag at the (reachable) commanded velocity through the water, the
        // Coriolis and added-mass terms at the present motion (the Munk moment that would pitch
        // a cruising vehicle), and what weight and buoyancy do at this attitude.
        let drag = hydro.damping(&Six::new(through_water, nu.ang));
        // The thrust asked now arrives over the thrusters' lag: the Coriolis and Munk terms are
        // taken where the motion will be then (the measured accelerations held over the lag).
        let ahead = Six::new(nu.lin + reach.thrust_lag_s * accel, nu.ang + reach.thrust_lag_s * angular_accel);
        let (c_rb, c_a) = hydro.coriolis(&ahead, &Six::new(ahead.lin - frame.current_body, ahead.ang));
        let restoring = frame.restoring;
        Six::new(
            Vec3::new(mass[0] * desired.x, mass[1] * desired.y, mass[2] * desired.z) + drag.lin + c_rb.lin + c_a.lin
                - restoring.lin,
            Vec3::new(mass[3] * ang_desired.x, mass[4] * ang_desired.y, mass[5] * ang_desired.z)
                + drag.ang
                + c_rb.ang
                + c_a.ang
                - restoring.ang,
        )
    }

    /// The attitude it steers toward: level, at the held (or travel) heading.
    pub fn target(&self) -> Quat {
        self.target
    }

    /// `toward-travel`: the target heading follows the command's horizontal direction.
    fn steer(&mut self, command: &Vec3) {
        if self.yaw_mode == YawMode::TowardTravel && command.xy().norm() > TRAVEL_MIN_SPEED {
            let heading = command.y.atan2(command.x);
            if heading != self.heading {
                self.heading = heading;
                self.target = Quat::from_euler_angles(0.0, 0.0, heading);
            }
        }
    }

    /// The integrators move on, clamped, except on the axes the allocator could not serve.
    fn integrate(&mut self, error: &Vec3, err_rot: &Vec3, authority: &[f64; 4], dt: f64) {
        let g = &self.gains;
        for k in 0..3 {
            if authority[GROUP_OF_AXIS[k]] >= 1.0 {
                let i = self.integral_lin[k] + g.velocity_i * error[k] * dt;
                self.integral_lin[k] = i.clamp(-g.integral_limit_lin, g.integral_limit_lin);
            }
            if authority[GROUP_OF_AXIS[k + 3]] >= 1.0 {
                let i = self.integral_ang[k] + g.attitude_i * err_rot[k] * dt;
                self.integral_ang[k] = i.clamp(-g.integral_limit_ang, g.integral_limit_ang);
            }
        }
    }
}
