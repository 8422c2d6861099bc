//! Rigid-body vehicle model data (what a model file's `[rigid-body]`, `[[thrusters]]` and
//! `[autopilot]` tables become). Body frame: x forward, y left, z up (FLU), origin at the
//! centre of gravity. Fossen's coefficients are stored as positive magnitudes.

use crate::Vec3;

/// Mass, inertia, added mass, damping and buoyancy of a vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct HydroModel {
    /// Dry mass m, kg.
    pub mass: f64,
    /// Principal moments of inertia about the CG (I_xx, I_yy, I_zz), kg·m².
    pub inertia: Vec3,
    /// Added mass, diagonal (X_u̇, Y_v̇, Z_ẇ in kg; K_ṗ, M_q̇, N_ṙ in kg·m²), as positive values.
    pub added_mass: [f64; 6],
    /// Linear damping, diagonal (N·s/m for surge/sway/heave; N·m·s for roll/pitch/yaw).
    pub linear_damping: [f64; 6],
    /// Quadratic damping, diagonal (N·s²/m²; N·m·s²).
    pub quadratic_damping: [f64; 6],
    /// Displaced volume ∇, m³.
    pub displaced_volume: f64,
    /// Centre of buoyancy relative to the CG, body frame, m.
    pub centre_of_buoyancy: Vec3,
}

/// The axes of a body wrench, in order (surge, sway, heave force; roll, pitch, yaw moment).
pub const AXES: [&str; 6] = ["surge", "sway", "heave", "roll", "pitch", "yaw"];

impl HydroModel {
    /// The natural frequency of the restoring moment about `axis` (3 roll, 4 pitch), rad/s:
    /// ω = √(ρ g ∇ · z_B / (I + added inertia)) for small angles, with the centre of buoyancy z_B
    /// above the CG; `None` when nothing restores the axis (z_B ≤ 0, no displaced volume, or
    /// another axis).
    pub fn restoring_frequency(&self, axis: usize, water_density: f64, gravity: f64) -> Option<f64> {
        let inertia = match axis {
            3 => self.inertia.x,
            4 => self.inertia.y,
            _ => return None,
        };
        let stiffness = water_density * gravity * self.displaced_volume * self.centre_of_buoyancy.z;
        (stiffness > 0.0).then(|| (stiffness / (inertia + self.added_mass[axis])).sqrt())
    }
}

/// The thruster matrix B (6×k): the body wrench is B · forces.
pub fn thruster_matrix(specs: &[ThrusterSpec]) -> nalgebra::DMatrix<f64> {
    let mut b = nalgebra::DMatrix::zeros(6, specs.len());
    for (i, s) in specs.iter().enumerate() {
        let torque = s.position.cross(&s.direction);
        for r in 0..3 {
            b[(r, i)] = s.direction[r];
            b[(r + 3, i)] = torque[r];
        }
    }
    b
}

/// The wrench the thrusters produce when asked for the unit wrench along each axis: column k is
/// B B⁺ e_k, the part of that axis the thrusters reach (all zeros without thrusters).
pub fn reached_wrenches(specs: &[ThrusterSpec]) -> [[f64; 6]; 6] {
    if specs.is_empty() {
        return [[0.0; 6]; 6];
    }
    let b = thruster_matrix(specs);
    let Ok(pinv) = b.clone().pseudo_inverse(1e-10) else { return [[0.0; 6]; 6] };
    let projector = &b * pinv;
    std::array::from_fn(|k| std::array::from_fn(|r| projector[(r, k)]))
}

/// For each axis of a body wrench ([`AXES`]): whether the thrusters can produce it alone (the
/// unit wrench along it is in the range of B, to 1e-9).
pub fn actuated_axes(specs: &[ThrusterSpec]) -> [bool; 6] {
    let reached = reached_wrenches(specs);
    std::array::from_fn(|k| (0..6).all(|r| (reached[k][r] - if r == k { 1.0 } else { 0.0 }).abs() < 1e-9))
}

/// One thruster, fixed to the body.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrusterSpec {
    /// Its name in the model file, for reports (None: known by its index).
    pub name: Option<String>,
    /// Where it acts, body frame, m.
    pub position: Vec3,
    /// Unit direction of positive thrust, body frame.
    pub direction: Vec3,
    /// Largest forward thrust, N (> 0).
    pub max_forward: f64,
    /// Largest reverse thrust magnitude, N (> 0).
    pub max_reverse: f64,
    /// First-order time constant of the thrust response, s (0 = instantaneous).
    pub time_constant: f64,
    /// Propeller disc diameter, m, for the ideal actuator-disc power estimate (None: unknown).
    pub disc_diameter: Option<f64>,
}

impl ThrusterSpec {
    /// The thrust limit in the direction of `f`'s sign.
    pub fn limit_for(&self, f: f64) -> f64 {
        if f >= 0.0 { self.max_forward } else { self.max_reverse }
    }
}

/// How the thruster allocator meets the thrusters' limits (crates/shoal-plant/src/thrusters.rs
/// has the details).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AllocationPolicy {
    /// Roll and pitch first, then yaw, then heave, then horizontal translation, each group given
    /// the share of its demand the thrusters' remaining headroom allows.
    #[default]
    Priority,
    /// One factor for the whole force vector: the wrench keeps its direction and shrinks.
    DirectionKeeping,
}

impl AllocationPolicy {
    /// The name in model files.
    pub fn as_str(self) -> &'static str {
        match self {
            AllocationPolicy::Priority => "priority",
            AllocationPolicy::DirectionKeeping => "direction-keeping",
        }
    }
}

/// How the autopilot steers yaw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YawMode {
    /// Hold the initial heading.
    Hold,
    /// Turn toward the horizontal direction of the commanded velocity.
    TowardTravel,
}

/// Gains of the PD velocity / attitude autopilot, normalised by the effective inertia so the
/// same numbers suit vehicles of different size.
#[derive(Debug, Clone, PartialEq)]
pub struct AutopilotGains {
    /// Velocity loop proportional gain, 1/s (desired acceleration per m/s of error).
    pub velocity_p: f64,
    /// Velocity loop derivative gain, s (on the measured acceleration, so a command step gives
    /// no kick), dimensionless seconds.
    pub velocity_d: f64,
    /// Attitude proportional gain, 1/s² (desired angular acceleration per rad of error).
    pub attitude_p: f64,
    /// Attitude derivative gain, 1/s (per rad/s of body rate).
    pub attitude_d: f64,
    /// Velocity loop integral gain, 1/s² (desired acceleration per m of accumulated error).
    pub velocity_i: f64,
    /// Attitude loop integral gain, 1/s³ (desired angular acceleration per rad·s of error).
    pub attitude_i: f64,
    /// Largest |integral| of the velocity loop, as a desired acceleration, m/s².
    pub integral_limit_lin: f64,
    /// Largest |integral| of the attitude loop, as a desired angular acceleration, rad/s².
    pub integral_limit_ang: f64,
    /// Settling time (2 %) of a velocity step the model promises, s.
    pub promised_settling_s: f64,
    /// Overshoot of a velocity step the model promises not to exceed, fraction.
    pub promised_overshoot: f64,
}

impl Default for AutopilotGains {
    fn default() -> Self {
        Self {
            velocity_p: 2.0,
            velocity_d: 0.05,
            attitude_p: 16.0,
            attitude_d: 8.0,
            velocity_i: 0.3,
            attitude_i: 8.0,
            integral_limit_lin: 0.3,
            integral_limit_ang: 2.0,
            promised_settling_s: 3.0,
            promised_overshoot: 0.02,
        }
    }
}

/// Everything the rigid plant needs of a vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidModel {
    /// Mass, inertia, hydrodynamics.
    pub hydro: HydroModel,
    /// Thrusters (none: a station that never moves by command).
    pub thrusters: Vec<ThrusterSpec>,
    /// Autopilot gains.
    pub autopilot: AutopilotGains,
    /// How the allocator meets the thrusters' limits.
    pub allocation: AllocationPolicy,
    /// A torpedo's propeller, fins and guidance (then `thrusters` is empty and the autopilot's
    /// gains are unused).
    pub torpedo: Option<TorpedoSpec>,
}

/// What a fin steers (the guidance drives each role from its own loop).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FinRole {
    /// A rudder: yaw.
    Rudder,
    /// A stern plane: pitch.
    SternPlane,
    /// A bow plane: pitch too (ahead of the CG, so it deflects the other way for the same moment).
    BowPlane,
}

impl FinRole {
    /// The name in model files.
    pub fn as_str(self) -> &'static str {
        match self {
            FinRole::Rudder => "rudder",
            FinRole::SternPlane => "stern-plane",
            FinRole::BowPlane => "bow-plane",
        }
    }
}

/// One control fin: a low-aspect-ratio foil turning about its span, its lift and drag from the
/// local flow's angle of attack (deflection plus the flow angle the body's motion makes at the
/// fin) and speed.
#[derive(Debug, Clone, PartialEq)]
pub struct FinSpec {
    /// Its name in the model file, for reports.
    pub name: Option<String>,
    /// What it steers.
    pub role: FinRole,
    /// Centre of pressure, body frame, m.
    pub position: Vec3,
    /// Unit direction of its lift at zero flow angle for a positive deflection, body frame
    /// (perpendicular to body x: +y for a rudder, +z for a stern plane).
    pub lift_axis: Vec3,
    /// Planform area, m².
    pub area: f64,
    /// Lift slope dC_L/dα below the stall, 1/rad.
    pub lift_slope: f64,
    /// Angle of attack at which the fin stalls, rad: beyond it the lift falls (a cosine taper to
    /// zero broadside) and the drag rises as a flat plate's.
    pub stall_angle: f64,
    /// Drag coefficient at zero lift.
    pub drag_zero: f64,
    /// Induced-drag factor k in C_D = C_D0 + k C_L² (1 / (π e AR)).
    pub induced_drag: f64,
    /// Largest deflection, rad.
    pub max_angle: f64,
    /// Largest deflection rate, rad/s.
    pub max_rate: f64,
    /// First-order time constant of the servo, s (0 = follows within its rate).
    pub time_constant: f64,
}

/// The propeller: thrust and shaft torque from rpm with an open-water curve linear in the advance
/// ratio, K_T(J) = K_T0 + K_T' J and K_Q(J) = K_Q0 + K_Q' J, J = V_a / (n D), V_a = (1 − w) u.
#[derive(Debug, Clone, PartialEq)]
pub struct PropellerSpec {
    /// Diameter D, m.
    pub diameter: f64,
    /// Thrust coefficient at J = 0.
    pub kt0: f64,
    /// dK_T/dJ.
    pub kt_slope: f64,
    /// Torque coefficient at J = 0.
    pub kq0: f64,
    /// dK_Q/dJ.
    pub kq_slope: f64,
    /// Wake fraction w: the propeller sees (1 − w) of the surge speed through the water.
    pub wake_fraction: f64,
    /// Thrust deduction t: the hull feels (1 − t) of the thrust.
    pub thrust_deduction: f64,
    /// Largest rpm ahead.
    pub max_rpm: f64,
    /// Largest rpm astern (a positive number; 0: the propeller never reverses).
    pub max_reverse_rpm: f64,
    /// Largest rate of change, rpm/s.
    pub max_rate_rpm_s: f64,
    /// First-order time constant of the motor, s.
    pub time_constant: f64,
}

/// A slender hull's cross-flow drag by strip theory: each strip of the hull's length feels
/// ½ ρ C_D D |v_n| v_n dx against its local normal velocity (sway and heave plus the rotation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossFlowSpec {
    /// Hull length, m (centred on the CG).
    pub length: f64,
    /// Hull diameter, m.
    pub diameter: f64,
    /// 2-D drag coefficient of a cross-section.
    pub drag_coefficient: f64,
}

/// How a torpedo turns the law's velocity command into speed, heading and pitch, and what it does
/// when the command is slower than it can fly.
#[derive(Debug, Clone, PartialEq)]
pub struct GuidanceSpec {
    /// Slowest speed through the water the fins steer at, m/s: a command below it is flown at it.
    pub min_speed: f64,
    /// Fastest speed the guidance asks for, m/s.
    pub max_speed: f64,
    /// Largest flight-path (climb or dive) angle, rad.
    pub max_flight_path: f64,
    /// Largest pitch the pitch loop asks for, rad.
    pub max_pitch: f64,
    /// Radius of the loiter circle flown when the command is slower than `min_speed`, m.
    pub loiter_radius: f64,
    /// The tightest turn the heading loop asks for, m (the rate it asks is at most speed / it).
    pub turn_radius: f64,
    /// Heading loop: desired yaw rate per rad of heading error, 1/s.
    pub heading_p: f64,
    /// Yaw-rate loop: rudder moment as desired yaw acceleration per rad/s of rate error, 1/s.
    pub yaw_rate_p: f64,
    /// Yaw-rate loop integral, 1/s².
    pub yaw_rate_i: f64,
    /// Pitch loop: desired pitch acceleration per rad of pitch error, 1/s².
    pub pitch_p: f64,
    /// Pitch loop: per rad/s of pitch rate, 1/s.
    pub pitch_d: f64,
    /// Pitch loop integral, 1/s³.
    pub pitch_i: f64,
    /// Speed loop: rpm per m/s of speed error (on top of the steady-speed feed-forward).
    pub speed_p_rpm: f64,
    /// Speed loop integral, rpm per m of accumulated speed error.
    pub speed_i_rpm: f64,
}

/// A torpedo's actuation: one propeller on the axis, fins, cross-flow drag and its guidance.
#[derive(Debug, Clone, PartialEq)]
pub struct TorpedoSpec {
    /// The propeller.
    pub propeller: PropellerSpec,
    /// The fins.
    pub fins: Vec<FinSpec>,
    /// The hull's cross-flow drag.
    pub cross_flow: CrossFlowSpec,
    /// The guidance and its autopilots.
    pub guidance: GuidanceSpec,
}
