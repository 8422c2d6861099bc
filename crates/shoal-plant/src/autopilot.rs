//! The low-level controller: PD on the world-frame velocity command (with feed-forward of the
//! modelled drag and restoring forces), roll and pitch held level, yaw held or steered toward
//! the direction of travel. It outputs a desired body wrench for the allocator.

use shoal_core::{AutopilotGains, Quat, Vec3, YawMode};

use crate::{Frame, Hydro, Six};

/// One vehicle's autopilot state.
#[derive(Debug, Clone, PartialEq)]
pub struct Autopilot {
    gains: AutopilotGains,
    yaw_mode: YawMode,
    heading: f64,
    target: Quat,
    last_velocity: Option<Vec3>,
}

/// Speed below which `toward-travel` keeps the last heading, m/s.
const TRAVEL_MIN_SPEED: f64 = 0.05;

fn yaw_of(q: &Quat) -> f64 {
    q.euler_angles().2
}

impl Autopilot {
    /// An autopilot holding the heading of `q` at start.
    pub fn new(gains: AutopilotGains, yaw_mode: YawMode, q: &Quat) -> Self {
        let heading = yaw_of(q);
        Self { gains, yaw_mode, heading, target: Quat::from_euler_angles(0.0, 0.0, heading), last_velocity: None }
    }

    /// The desired body wrench to track `command` (world frame, m/s, over ground) from body
    /// velocity `nu` at attitude `q`, one physics step `dt` after the previous call.
    pub fn wrench(&mut self, hydro: &Hydro, q: &Quat, nu: &Six, command: &Vec3, current_world: &Vec3, dt: f64) -> Six {
        self.wrench_in(hydro, &hydro.frame(q, current_world), nu, command, dt)
    }

    /// [`Self::wrench`] with the attitude-dependent terms already computed.
    pub fn wrench_in(&mut self, hydro: &Hydro, frame: &Frame, nu: &Six, command: &Vec3, dt: f64) -> Six {
        let q = &frame.q;
        let g = &self.gains;
        let mass = hydro.effective_mass();
        let cmd_body = q.inverse_transform_vector(command);
        let error = cmd_body - nu.lin;
        // Derivative on the measurement (the body acceleration), so a command step gives no kick.
        let accel = self.last_velocity.map_or(Vec3::zeros(), |v| (nu.lin - v) / dt.max(f64::MIN_POSITIVE));
        self.last_velocity = Some(nu.lin);
        let desired = g.velocity_p * error - g.velocity_d * accel;
        // Feed-forward: the drag at the commanded velocity through the water, and what weight
        // and buoyancy do at this attitude.
        let drag = hydro.damping(&Six::new(cmd_body - frame.current_body, nu.ang));
        let restoring = frame.restoring;

        if self.yaw_mode == YawMode::TowardTravel && command.xy().norm() > TRAVEL_MIN_SPEED {
            let heading = command.y.atan2(command.x);
            if heading != self.heading {
                self.heading = heading;
                self.target = Quat::from_euler_angles(0.0, 0.0, heading);
            }
        }
        let target = self.target;
        // Rotation from the body to the target as a body-frame error vector: twice the vector
        // part of the error quaternion on the short way round (= the rotation vector to first
        // order, and smooth through 180°, unlike the exact axis-angle).
        let e = (q.inverse() * target).into_inner();
        let err_rot = 2.0 * e.w.signum() * e.imag();
        let ang_desired = g.attitude_p * err_rot - g.attitude_d * nu.ang;

        Six::new(
            Vec3::new(mass[0] * desired.x, mass[1] * desired.y, mass[2] * desired.z) + drag.lin - restoring.lin,
            Vec3::new(mass[3] * ang_desired.x, mass[4] * ang_desired.y, mass[5] * ang_desired.z) + drag.ang
                - restoring.ang,
        )
    }
}
