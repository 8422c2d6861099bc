//! A torpedo's actuators as forces: the propeller's thrust and shaft torque from its rpm and the
//! advance ratio, each fin's lift and drag from its local angle of attack (deflection plus the
//! flow angle the body's motion makes at the fin) with a stall, and the hull's cross-flow drag by
//! strip theory. The servos (fins and motor) follow their commands within angle, rpm and rate
//! limits. The rest of the body — rigid and added mass, Coriolis and Munk, the diagonal damping,
//! weight and buoyancy — is the same [`crate::Hydro`] the fully actuated vehicles use.

use shoal_core::{CrossFlowSpec, FinSpec, PropellerSpec, TorpedoSpec, Vec3};

use crate::Six;

/// Strips of the cross-flow integral (midpoint rule).
const CROSS_FLOW_STRIPS: usize = 24;

/// The propeller's thrust on the hull (after thrust deduction) and the roll moment its torque puts
/// on the hull, for `rpm` at surge speed through the water `u`, in water of density `rho`.
pub fn propeller(spec: &PropellerSpec, rpm: f64, u: f64, rho: f64) -> (f64, f64) {
    let n = rpm / 60.0;
    let d = spec.diameter;
    let va = (1.0 - spec.wake_fraction) * u;
    // K_T n|n| + K_T' (V_a / D) |n|: the linear-in-J curve times n|n| (J = V_a / (n D)), which
    // stays finite through n = 0. Astern (n < 0) only the bollard coefficient applies, as in
    // Fossen's remus100 model: the curve is fitted for J >= 0.
    let (kt_term, kq_term) = if n > 0.0 {
        (spec.kt0 * n * n + spec.kt_slope * (va / d) * n, spec.kq0 * n * n + spec.kq_slope * (va / d) * n)
    } else {
        (-spec.kt0 * n * n, -spec.kq0 * n * n)
    };
    // Past the curve's zero-thrust advance ratio the fit would push backwards: no thrust then.
    let kt_term = if n > 0.0 { kt_term.max(0.0) } else { kt_term };
    let kq_term = if n > 0.0 { kq_term.max(0.0) } else { kq_term };
    let thrust = rho * d.powi(4) * kt_term;
    let torque = rho * d.powi(5) * kq_term;
    ((1.0 - spec.thrust_deduction) * thrust, torque)
}

/// The steady rpm at which the propeller holds surge speed `u` against the axial drag `drag`
/// (N): the positive root of (1 − t) ρ D⁴ (K_T0 n² + K_T' (1 − w) u n / D) = drag.
pub fn rpm_for_thrust(spec: &PropellerSpec, u: f64, drag: f64, rho: f64) -> f64 {
    if drag <= 0.0 {
        return 0.0;
    }
    let d = spec.diameter;
    let scale = (1.0 - spec.thrust_deduction) * rho * d.powi(4);
    let (a, b, c) = (spec.kt0, spec.kt_slope * (1.0 - spec.wake_fraction) * u / d, -drag / scale);
    let n = (-b + (b * b - 4.0 * a * c).max(0.0).sqrt()) / (2.0 * a);
    60.0 * n.max(0.0)
}

/// The steady surge speed at `rpm` in still water with the fins centred: the positive root of
/// (1 − t) ρ D⁴ (K_T0 n² + K_T' (1 − w) u n / D) = X_u u + X_u|u| u², from the model's surge
/// damping `linear` and `quadratic`.
pub fn steady_speed(spec: &PropellerSpec, linear: f64, quadratic: f64, rpm: f64, rho: f64) -> f64 {
    let n = rpm / 60.0;
    let k = (1.0 - spec.thrust_deduction) * rho * spec.diameter.powi(4);
    let b = linear - k * spec.kt_slope * (1.0 - spec.wake_fraction) * n / spec.diameter;
    let c = -k * spec.kt0 * n * n;
    if quadratic > 0.0 { (-b + (b * b - 4.0 * quadratic * c).sqrt()) / (2.0 * quadratic) } else { -c / b }
}

/// A fin's lift coefficient at angle of attack `alpha` (rad): the lift slope up to the stall,
/// then falling, as a cosine taper, to zero broadside. Periodic in π, so flow from behind is
/// treated as flow from ahead on the other face.
pub fn lift_coefficient(fin: &FinSpec, alpha: f64) -> f64 {
    let a = wrap_half_turn(alpha);
    if a.abs() <= fin.stall_angle {
        fin.lift_slope * a
    } else {
        let at_stall = fin.lift_slope * fin.stall_angle;
        let past = (a.abs() - fin.stall_angle) / (std::f64::consts::FRAC_PI_2 - fin.stall_angle);
        a.signum() * at_stall * (past * std::f64::consts::FRAC_PI_2).cos()
    }
}

/// A fin's drag coefficient at `alpha`: C_D0 + k C_L² up to the stall, then rising as a flat
/// plate's 2 sin²α (continuous at the stall).
pub fn drag_coefficient(fin: &FinSpec, alpha: f64) -> f64 {
    let a = wrap_half_turn(alpha);
    if a.abs() <= fin.stall_angle {
        fin.drag_zero + fin.induced_drag * (fin.lift_slope * a).powi(2)
    } else {
        let s = fin.stall_angle;
        fin.drag_zero + fin.induced_drag * (fin.lift_slope * s).powi(2) + 2.0 * (a.sin().powi(2) - s.sin().powi(2))
    }
}

/// `a` in (−π/2, π/2]: a fin looks the same from either end.
fn wrap_half_turn(a: f64) -> f64 {
    let r = a.rem_euclid(std::f64::consts::PI);
    if r > std::f64::consts::FRAC_PI_2 { r - std::f64::consts::PI } else { r }
}

/// What one fin does at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinForce {
    /// Force on the body, body frame, N.
    pub force: Vec3,
    /// Its moment about the CG, N·m.
    pub moment: Vec3,
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Past the stall.
    pub stalled: bool,
}

/// Fin `fin` at deflection `delta` (rad) moving through the water at `v_fin` (body frame, the
/// fin's own velocity: the body's through the water plus ω × r), in water of density `rho`.
pub fn fin_force(fin: &FinSpec, delta: f64, v_fin: &Vec3, rho: f64) -> FinForce {
    let n = fin.lift_axis;
    let (u, w) = (v_fin.x, v_fin.dot(&n));
    let speed2 = u * u + w * w;
    if speed2 < 1e-18 {
        return FinForce { force: Vec3::zeros(), moment: Vec3::zeros(), alpha: delta, stalled: false };
    }
    let speed = speed2.sqrt();
    let alpha = delta - w.atan2(u);
    let q = 0.5 * rho * speed2 * fin.area;
    let x = Vec3::x();
    // Lift perpendicular to the fin's motion in its plane (along n when the flow comes from
    // ahead), drag against that motion.
    let lift_dir = (u * n - w * x) / speed;
    let drag_dir = -(u * x + w * n) / speed;
    let force = q * (lift_coefficient(fin, alpha) * lift_dir + drag_coefficient(fin, alpha) * drag_dir);
    FinForce {
        force,
        moment: fin.position.cross(&force),
        alpha,
        stalled: wrap_half_turn(alpha).abs() > fin.stall_angle,
    }
}

/// The hull's cross-flow drag (sway and heave force, pitch and yaw moment) at body velocity
/// through the water `nu_r`, in water of density `rho`.
pub fn cross_flow(spec: &CrossFlowSpec, nu_r: &Six, rho: f64) -> Six {
    let dx = spec.length / CROSS_FLOW_STRIPS as f64;
    let k = 0.5 * rho * spec.drag_coefficient * spec.diameter * dx;
    let (v, w) = (nu_r.lin.y, nu_r.lin.z);
    let (q, r) = (nu_r.ang.y, nu_r.ang.z);
    let mut out = Six::default();
    for s in 0..CROSS_FLOW_STRIPS {
        let x = -0.5 * spec.length + (s as f64 + 0.5) * dx;
        // The strip's velocity normal to the axis: (v + r x, w − q x).
        let (vn, wn) = (v + r * x, w - q * x);
        let mag = (vn * vn + wn * wn).sqrt();
        let (fy, fz) = (-k * mag * vn, -k * mag * wn);
        out.lin.y += fy;
        out.lin.z += fz;
        out.ang.y -= x * fz;
        out.ang.z += x * fy;
    }
    out
}

/// The servos: fin angles and propeller rpm, each following its command within its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuators {
    /// Propeller speed, rpm.
    pub rpm: f64,
    /// Fin deflections, rad, in the model's fin order.
    pub deltas: Vec<f64>,
}

/// One first-order servo step toward `command` (clamped to ±`limit`, or [−lo, hi]) with time
/// constant `tau` and rate limit `rate`.
fn servo(x: f64, command: f64, lo: f64, hi: f64, tau: f64, rate: f64, dt: f64) -> f64 {
    let target = command.clamp(-lo, hi);
    let step = if tau > 0.0 { (target - x) * (1.0 - (-dt / tau).exp()) } else { target - x };
    x + step.clamp(-rate * dt, rate * dt)
}

impl Actuators {
    /// Everything at rest.
    pub fn new(spec: &TorpedoSpec) -> Self {
        Self { rpm: 0.0, deltas: vec![0.0; spec.fins.len()] }
    }

    /// One servo step of `dt` toward `rpm` and `deltas`.
    pub fn advance(&mut self, spec: &TorpedoSpec, rpm: f64, deltas: &[f64], dt: f64) {
        let p = &spec.propeller;
        self.rpm = servo(self.rpm, rpm, p.max_reverse_rpm, p.max_rpm, p.time_constant, p.max_rate_rpm_s, dt);
        for ((d, fin), c) in self.deltas.iter_mut().zip(&spec.fins).zip(deltas) {
            *d = servo(*d, *c, fin.max_angle, fin.max_angle, fin.time_constant, fin.max_rate, dt);
        }
    }
}

/// What a torpedo's actuators and hull do to the body in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorpedoWrench {
    /// Propeller, fins and cross-flow together, body frame.
    pub wrench: Six,
    /// Fins past their stall.
    pub stalled: usize,
    /// The propeller's thrust on the hull, N.
    pub thrust: f64,
}

/// The wrench the propeller, fins and cross-flow put on the body at `actuators`, body velocity
/// `nu` and the current in the body frame `current_body`.
pub fn wrench(spec: &TorpedoSpec, act: &Actuators, nu: &Six, current_body: &Vec3, rho: f64) -> TorpedoWrench {
    let nu_r = Six::new(nu.lin - current_body, nu.ang);
    let (thrust, torque) = propeller(&spec.propeller, act.rpm, nu_r.lin.x, rho);
    let mut tau = Six::new(Vec3::new(thrust, 0.0, 0.0), Vec3::new(torque, 0.0, 0.0));
    tau = tau + cross_flow(&spec.cross_flow, &nu_r, rho);
    let mut stalled = 0;
    for (fin, delta) in spec.fins.iter().zip(&act.deltas) {
        let v_fin = nu_r.lin + nu_r.ang.cross(&fin.position);
        let f = fin_force(fin, *delta, &v_fin, rho);
        stalled += usize::from(f.stalled);
        tau = tau + Six::new(f.force, f.moment);
    }
    TorpedoWrench { wrench: tau, stalled, thrust }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use shoal_core::FinRole;

    pub(crate) fn rudder() -> FinSpec {
        FinSpec {
            name: None,
            role: FinRole::Rudder,
            position: Vec3::new(-0.8, 0.0, 0.0),
            lift_axis: Vec3::y(),
            area: 0.00665,
            lift_slope: 3.0,
            stall_angle: 20f64.to_radians(),
            drag_zero: 0.01,
            induced_drag: 0.15,
            max_angle: 15f64.to_radians(),
            max_rate: 1.0,
            time_constant: 0.1,
        }
    }

    #[test]
    fn fin_lift_is_half_rho_v2_area_slope_alpha_below_the_stall() {
        let fin = rudder();
        let (rho, v, delta) = (1025.0, 2.0, 0.1);
        let f = fin_force(&fin, delta, &Vec3::new(v, 0.0, 0.0), rho);
        // Flow from ahead: lift along the lift axis, drag against the motion.
        let q = 0.5 * rho * v * v * fin.area;
        assert!((f.force.y - q * 3.0 * 0.1).abs() < 1e-12, "{}", f.force.y);
        let cd = 0.01 + 0.15 * (3.0f64 * 0.1).powi(2);
        assert!((f.force.x + q * cd).abs() < 1e-12, "{}", f.force.x);
        // At the stern, a lift to port turns the nose to starboard.
        assert!((f.moment.z - (-0.8) * f.force.y).abs() < 1e-12 && f.moment.z < 0.0);
        assert!(!f.stalled);
    }

    #[test]
    fn a_sideslipping_fin_resists_the_sideslip_and_stalls_past_its_angle() {
        let fin = rudder();
        // Moving to port at 5° of sideslip with the rudder centred: the lift pushes to starboard.
        let v = Vec3::new(2.0 * 5f64.to_radians().cos(), 2.0 * 5f64.to_radians().sin(), 0.0);
        let f = fin_force(&fin, 0.0, &v, 1025.0);
        assert!((f.alpha + 5f64.to_radians()).abs() < 1e-12 && f.force.y < 0.0);
        // Lift falls past the stall, and is zero broadside.
        let cl = |deg: f64| lift_coefficient(&fin, deg.to_radians());
        assert!(cl(25.0) < cl(20.0) && cl(20.0) > cl(15.0));
        assert!(cl(90.0).abs() < 1e-12);
        assert!(
            (drag_coefficient(&fin, 90f64.to_radians())
                - drag_coefficient(&fin, 20f64.to_radians())
                - 2.0 * (1.0 - 20f64.to_radians().sin().powi(2)))
            .abs()
                < 1e-12
        );
    }

    #[test]
    fn cross_flow_drag_is_the_strip_integral() {
        let spec = CrossFlowSpec { length: 1.6, diameter: 0.19, drag_coefficient: 1.2 };
        let rho = 1025.0;
        // Pure sway: ½ ρ C_D D L v|v|, no moment.
        let f = cross_flow(&spec, &Six::new(Vec3::new(0.0, 0.5, 0.0), Vec3::zeros()), rho);
        assert!((f.lin.y + 0.5 * rho * 1.2 * 0.19 * 1.6 * 0.25).abs() < 1e-9, "{}", f.lin.y);
        assert!(f.ang.z.abs() < 1e-9);
        // Pure yaw rate: ∫ x·(−k |r x| r x) dx = −k |r| r L⁴ / 32 (k = ½ ρ C_D D), against r.
        let r = 0.3;
        let f = cross_flow(&spec, &Six::new(Vec3::zeros(), Vec3::new(0.0, 0.0, r)), rho);
        let exact = -0.5 * rho * 1.2 * 0.19 * r * r * 1.6f64.powi(4) / 32.0;
        // The midpoint rule on 24 strips is 0.35 % short of it here.
        assert!((f.ang.z - exact).abs() < 5e-3 * exact.abs(), "{} vs {exact}", f.ang.z);
        assert!(f.lin.y.abs() < 1e-9);
    }

    #[test]
    fn servos_keep_their_rate_and_angle_limits() {
        let mut x = 0.0;
        for _ in 0..10 {
            x = servo(x, 1.0, 0.25, 0.25, 0.0, 0.5, 0.1);
        }
        assert!((x - 0.25).abs() < 1e-12);
        let y = servo(0.0, 1.0, 1.0, 1.0, 0.0, 0.5, 0.1);
        assert!((y - 0.05).abs() < 1e-12);
    }
}
