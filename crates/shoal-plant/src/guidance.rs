//! A torpedo's guidance: the law's velocity command (world frame, over ground) becomes a desired
//! speed, course and flight-path angle through the water; a heading loop (yaw rate, PI on the
//! rate, rudders), a pitch loop (PID, stern and bow planes, the restoring moment fed forward) and
//! a speed loop (steady-speed rpm fed forward, PI) turn those into fin angles and rpm. A command
//! slower than the vehicle's minimum speed is flown as a loiter: a circle of the model's loiter
//! radius at minimum speed around a centre that moves as the law's command would move the
//! vehicle. What the vehicle cannot follow is measured per step ([`Shortfall`]), not hidden.

use shoal_core::{FinRole, Quat, TorpedoSpec, Vec3};

use crate::torpedo::{Actuators, rpm_for_thrust};
use crate::{Frame, Hydro, Six};

/// The slowest fin flow the loops divide by when they turn a moment into an angle, m/s (below it
/// a fin is simply driven to its limit).
const MIN_CONTROL_FLOW: f64 = 0.3;
/// Speed at which a loiter ends: 1.25 × the minimum speed (hysteresis, so a command hovering at
/// the minimum does not toggle it every step).
const LOITER_EXIT: f64 = 1.25;
/// Gain of the flight-path correction: pitch asked per rad of flight-path error.
const FLIGHT_PATH_GAIN: f64 = 1.0;
/// Gain of the loiter circle's radial correction (per loiter radius of radial error).
const LOITER_RADIAL_GAIN: f64 = 2.0;
/// Depth held around the loiter centre: vertical speed per m of depth error, 1/s.
const LOITER_DEPTH_GAIN: f64 = 0.3;
/// How fast the pitch the loop steers to may move, rad/s (6°/s): a torpedo's Munk moment grows
/// with its angle of attack faster than the planes' moment, so a pitch asked all at once
/// overshoots (by 11° on a REMUS 100 asked to dive 30° at 1.5 m/s).
const PITCH_SLEW: f64 = 0.1;
/// The pitch integral's clamp, as an angular acceleration, rad/s².
const PITCH_INTEGRAL_LIMIT: f64 = 0.2;

/// What a torpedo could not do of what it was commanded, integrated over time: ∫|c − v| dt
/// against ∫max(|c|, |v|) dt (so 0 is a command followed exactly, and 1 a vehicle as far off as
/// its own speed — loitering at 0.5 m/s when told to stop), and the same shortfall split by cause.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shortfall {
    /// ∫max(|c|, |v|) dt, m: what the shortfall is a share of.
    pub reference: f64,
    /// ∫|c − v| dt, m, v the velocity over ground.
    pub unrealised: f64,
    /// The part of `unrealised` while loitering (the command slower than the minimum speed).
    pub below_min_speed: f64,
    /// The part while the turn asked was tighter than the turn radius allows, or the rudders
    /// were at their limit (a command sideways or behind is one).
    pub turn_limited: f64,
    /// The part while the flight-path angle was clipped or the planes were at their limit.
    pub climb_limited: f64,
    /// Seconds loitering.
    pub loiter_s: f64,
    /// Seconds turn-limited.
    pub turn_limited_s: f64,
    /// Seconds climb-limited.
    pub climb_limited_s: f64,
}

/// One torpedo's guidance state.
#[derive(Debug, Clone, PartialEq)]
pub struct Guidance {
    yaw_rate_integral: f64,
    pitch_integral: f64,
    speed_integral: f64,
    loiter: Option<Vec3>,
    deltas: Vec<f64>,
    rpm: f64,
    /// The pitch the loop steers to now (slewing toward the one asked), rad, nose up.
    pitch_ref: Option<f64>,
    /// The attitude the loops steer toward: level in roll, the pitch and course asked.
    target: Quat,
    /// What it could not follow so far.
    pub shortfall: Shortfall,
}

/// The desired motion through the water the loops fly.
struct Desired {
    speed: f64,
    course: f64,
    flight_path: f64,
    climb_clipped: bool,
}

fn wrap_pi(a: f64) -> f64 {
    let r = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if r == -std::f64::consts::PI { std::f64::consts::PI } else { r }
}

impl Shortfall {
    /// `part` (one of the fields) as a share of the reference (0 before anything was flown).
    pub fn share(&self, part: f64) -> f64 {
        if self.reference > 0.0 { part / self.reference } else { 0.0 }
    }
}

impl Guidance {
    /// At rest, not loitering.
    pub fn new(spec: &TorpedoSpec) -> Self {
        Self {
            yaw_rate_integral: 0.0,
            pitch_integral: 0.0,
            speed_integral: 0.0,
            loiter: None,
            deltas: vec![0.0; spec.fins.len()],
            rpm: 0.0,
            pitch_ref: None,
            target: Quat::identity(),
            shortfall: Shortfall::default(),
        }
    }

    /// The loiter circle's centre, if it is loitering.
    pub fn loiter_centre(&self) -> Option<Vec3> {
        self.loiter
    }

    /// The attitude the loops steered toward in the last step: no roll, the pitch and the course
    /// asked (the course the heading loop turns to, not the heading it may reach this step).
    pub fn target(&self) -> Quat {
        self.target
    }

    /// The commanded rpm and fin angles of the last step.
    pub fn commands(&self) -> (f64, &[f64]) {
        (self.rpm, &self.deltas)
    }

    /// One step: from the command `command` (world, over ground), the vehicle at `position` with
    /// body velocity `nu`, the attitude terms of `frame`, its servos `act`, it sets the rpm and
    /// fin commands (read them with [`Self::commands`]) and adds to the shortfall.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        spec: &TorpedoSpec,
        hydro: &Hydro,
        frame: &Frame,
        nu: &Six,
        position: &Vec3,
        command: &Vec3,
        act: &Actuators,
        rho: f64,
        dt: f64,
    ) {
        let g = &spec.guidance;
        let q = &frame.q;
        let current_world = q.transform_vector(&frame.current_body);
        let velocity_world = q.transform_vector(&nu.lin);
        let through_water = command - current_world;
        // Loiter when the command is slower than the fins can steer at.
        let speed_cmd = through_water.norm();
        match self.loiter {
            None if speed_cmd < g.min_speed => {
                let heading = q.transform_vector(&Vec3::x());
                let left = Vec3::new(-heading.y, heading.x, 0.0).try_normalize(1e-9).unwrap_or(Vec3::y());
                self.loiter = Some(position + g.loiter_radius * left);
            }
            Some(_) if speed_cmd > LOITER_EXIT * g.min_speed => self.loiter = None,
            _ => {}
        }
        let forward = q.transform_vector(&Vec3::x());
        let heading = forward.y.atan2(forward.x);
        let want = match self.loiter.as_mut() {
            Some(centre) => {
                // The centre moves as the law's command would move the vehicle; the circle is
                // flown over ground around it, so through the water the command and the current
                // are taken out.
                // Over ground it circles at its minimum speed plus the current's, so that through
                // the water it never flies slower than its minimum.
                *centre += command * dt;
                let speed = g.min_speed + current_world.xy().norm();
                loiter_velocity(g.loiter_radius, speed, g.max_flight_path, centre, position) + command - current_world
            }
            None => through_water,
        };
        let desired = desire(&want, g.min_speed, g.max_speed, g.max_flight_path, heading);
        // On the loiter circle the turn is known: its rate is fed forward (counter-clockwise).
        let rate_ff =
            if self.loiter.is_some() { (g.min_speed + current_world.xy().norm()) / g.loiter_radius } else { 0.0 };

        // Heading: the rate toward the course, no tighter than the loiter circle at this speed.
        let u_r = nu.lin.x - frame.current_body.x;
        let e_heading = wrap_pi(desired.course - heading);
        let max_rate = u_r.max(g.min_speed) / g.turn_radius;
        let rate_asked = g.heading_p * e_heading + rate_ff;
        let rate_d = rate_asked.clamp(-max_rate, max_rate);
        let mass = hydro.effective_mass();
        let yaw_rate = q.transform_vector(&nu.ang).z;
        let n_desired = mass[5] * (g.yaw_rate_p * (rate_d - yaw_rate) + self.yaw_rate_integral);

        // Pitch: nose-up elevation toward the flight path (corrected by the flight-path error),
        // the restoring moment fed forward. Positive rotation about body y is nose down.
        let elevation = forward.z.clamp(-1.0, 1.0).asin();
        let v_w = velocity_world - current_world;
        let gamma = v_w.z.atan2(v_w.xy().norm());
        let pitch_asked = desired.flight_path + FLIGHT_PATH_GAIN * (desired.flight_path - gamma);
        let asked = pitch_asked.clamp(-g.max_pitch, g.max_pitch);
        let from = self.pitch_ref.unwrap_or(elevation);
        let pitch_d = from + (asked - from).clamp(-PITCH_SLEW * dt, PITCH_SLEW * dt);
        self.pitch_ref = Some(pitch_d);
        let e_pitch = pitch_d - elevation;
        // Positive rotation about body y is nose down.
        self.target = Quat::from_euler_angles(0.0, -pitch_d, desired.course);
        // Fed forward: the restoring moment and the Coriolis and Munk moments at this motion
        // (the Munk moment grows with the angle of attack and would pitch the nose further).
        let nu_r = Six::new(nu.lin - frame.current_body, nu.ang);
        let (c_rb, c_a) = hydro.coriolis(nu, &nu_r);
        let m_desired = -mass[4] * (g.pitch_p * e_pitch + g.pitch_d * nu.ang.y + self.pitch_integral)
            - frame.restoring.ang.y
            + c_rb.ang.y
            + c_a.ang.y;

        // Moments into fin angles: least squares over the fins of each loop, each fin's
        // effectiveness its lift slope at the present flow.
        let flow = u_r.max(MIN_CONTROL_FLOW);
        let effect = |fin: &shoal_core::FinSpec, axis: usize| {
            let per_rad = 0.5 * rho * flow * flow * fin.area * fin.lift_slope;
            fin.position.cross(&(per_rad * fin.lift_axis))[axis]
        };
        let (mut rudder_sat, mut plane_sat) = (false, false);
        for loop_axis in [2usize, 1] {
            let serves = |role: FinRole| match loop_axis {
                2 => role == FinRole::Rudder,
                _ => role != FinRole::Rudder,
            };
            let wanted = if loop_axis == 2 { n_desired } else { m_desired };
            let norm2: f64 = spec.fins.iter().filter(|f| serves(f.role)).map(|f| effect(f, loop_axis).powi(2)).sum();
            for (k, fin) in spec.fins.iter().enumerate() {
                if !serves(fin.role) {
                    continue;
                }
                let angle = if norm2 > 0.0 { wanted * effect(fin, loop_axis) / norm2 } else { 0.0 };
                let saturated = angle.abs() >= fin.max_angle || act.deltas[k].abs() >= fin.max_angle * 0.999;
                self.deltas[k] = angle.clamp(-fin.max_angle, fin.max_angle);
                if loop_axis == 2 {
                    rudder_sat |= saturated;
                } else {
                    plane_sat |= saturated;
                }
            }
        }

        // Speed: the rpm that holds the desired speed against the axial drag, and PI on the error.
        let p = &spec.propeller;
        let m = &hydro.model;
        let drag = m.linear_damping[0] * desired.speed + m.quadratic_damping[0] * desired.speed * desired.speed;
        let rpm_ff = rpm_for_thrust(p, desired.speed, drag, rho);
        let e_speed = desired.speed - u_r;
        let rpm = rpm_ff + g.speed_p_rpm * e_speed + self.speed_integral;
        self.rpm = rpm.clamp(-p.max_reverse_rpm, p.max_rpm);
        let rpm_sat = rpm != self.rpm;

        // Integrators, frozen while their actuators are at a limit (anti-windup).
        if !rudder_sat {
            self.yaw_rate_integral += g.yaw_rate_i * (rate_d - yaw_rate) * dt;
        }
        if !plane_sat {
            let i = self.pitch_integral + g.pitch_i * e_pitch * dt;
            self.pitch_integral = i.clamp(-PITCH_INTEGRAL_LIMIT, PITCH_INTEGRAL_LIMIT);
        }
        if !rpm_sat {
            self.speed_integral += g.speed_i_rpm * e_speed * dt;
        }

        // What it could not follow, and why.
        let s = &mut self.shortfall;
        let gap = (command - velocity_world).norm() * dt;
        s.reference += command.norm().max(velocity_world.norm()) * dt;
        s.unrealised += gap;
        let turn_limited = rate_asked.abs() > max_rate || rudder_sat;
        let climb_limited = desired.climb_clipped || pitch_asked.abs() > g.max_pitch || plane_sat;
        if self.loiter.is_some() {
            s.below_min_speed += gap;
            s.loiter_s += dt;
        } else if turn_limited {
            s.turn_limited += gap;
            s.turn_limited_s += dt;
        } else if climb_limited {
            s.climb_limited += gap;
            s.climb_limited_s += dt;
        }
    }
}

/// The desired speed (within [min, max]), course and flight path (within ±max) of `want`
/// (through the water); a command with no horizontal part keeps the present `heading`.
fn desire(want: &Vec3, min_speed: f64, max_speed: f64, max_flight_path: f64, heading: f64) -> Desired {
    let horizontal = want.xy().norm();
    let gamma = want.z.atan2(horizontal);
    Desired {
        speed: want.norm().clamp(min_speed, max_speed),
        course: if horizontal > 1e-9 { want.y.atan2(want.x) } else { heading },
        flight_path: gamma.clamp(-max_flight_path, max_flight_path),
        climb_clipped: gamma.abs() > max_flight_path,
    }
}

/// The loiter circle's vector field at `position`: counter-clockwise seen from above at
/// `speed`, steering onto the circle of `radius` about `centre`, depth held at the centre's.
fn loiter_velocity(radius: f64, speed: f64, max_flight_path: f64, centre: &Vec3, position: &Vec3) -> Vec3 {
    let r = Vec3::new(position.x - centre.x, position.y - centre.y, 0.0);
    let d = r.norm();
    let radial = if d > 1e-9 { r / d } else { Vec3::x() };
    let tangent = Vec3::new(-radial.y, radial.x, 0.0);
    let dir = (tangent - LOITER_RADIAL_GAIN * ((d - radius) / radius).clamp(-2.0, 2.0) * radial)
        .try_normalize(1e-12)
        .unwrap_or(tangent);
    let climb = (LOITER_DEPTH_GAIN * (centre.z - position.z)).clamp(-1.0, 1.0) * speed * max_flight_path.sin();
    speed * dir + Vec3::new(0.0, 0.0, climb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loiter_field_circles_counter_clockwise_and_pulls_onto_the_circle() {
        let c = Vec3::zeros();
        // On the circle, east of the centre: heading north.
        let v = loiter_velocity(10.0, 1.0, 0.3, &c, &Vec3::new(10.0, 0.0, 0.0));
        assert!((v - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-12, "{v}");
        // Outside: inward; inside: outward.
        assert!(loiter_velocity(10.0, 1.0, 0.3, &c, &Vec3::new(20.0, 0.0, 0.0)).x < 0.0);
        assert!(loiter_velocity(10.0, 1.0, 0.3, &c, &Vec3::new(5.0, 0.0, 0.0)).x > 0.0);
        // Below the centre: climbing, no faster than the flight-path limit allows.
        let up = loiter_velocity(10.0, 1.0, 0.3, &c, &Vec3::new(10.0, 0.0, -50.0));
        assert!((up.z - 0.3f64.sin()).abs() < 1e-12);
    }

    #[test]
    fn a_command_beyond_the_flight_path_limit_is_clipped_and_said() {
        let d = desire(&Vec3::new(0.0, 0.0, 1.0), 0.5, 2.0, 0.5, 1.25);
        assert!(d.climb_clipped && (d.flight_path - 0.5).abs() < 1e-12 && (d.speed - 1.0).abs() < 1e-12);
        assert_eq!(d.course, 1.25, "straight up keeps the heading");
        let d = desire(&Vec3::new(0.1, 0.0, 0.0), 0.5, 2.0, 0.5, 1.25);
        assert!(!d.climb_clipped && (d.speed - 0.5).abs() < 1e-12);
    }
}
