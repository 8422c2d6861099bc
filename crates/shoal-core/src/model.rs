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
}
