//! Fossen's 6-DOF model in the body frame (FLU, origin at the CG):
//! (M_RB + M_A) ν̇ + C_RB(ν)ν + C_A(ν_r)ν_r + D(ν_r)ν_r + g(η) = τ, with ν_r = ν − ν_c.

use shoal_core::{HydroModel, Quat, Vec3};

/// Linear and angular parts of a body-frame 6-vector (a twist or a wrench).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Six {
    /// Linear part (m/s, m/s², N).
    pub lin: Vec3,
    /// Angular part (rad/s, rad/s², N·m).
    pub ang: Vec3,
}

impl Six {
    /// Both parts.
    pub fn new(lin: Vec3, ang: Vec3) -> Self {
        Self { lin, ang }
    }

    /// Component k (0..3 linear, 3..6 angular).
    pub fn get(&self, k: usize) -> f64 {
        if k < 3 { self.lin[k] } else { self.ang[k - 3] }
    }

    /// As an array (surge, sway, heave, roll, pitch, yaw).
    pub fn to_array(&self) -> [f64; 6] {
        [self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z]
    }

    /// From an array.
    pub fn from_array(a: [f64; 6]) -> Self {
        Self { lin: Vec3::new(a[0], a[1], a[2]), ang: Vec3::new(a[3], a[4], a[5]) }
    }
}

impl std::ops::Add for Six {
    type Output = Six;
    fn add(self, o: Six) -> Six {
        Six::new(self.lin + o.lin, self.ang + o.ang)
    }
}

/// Water and gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Water density, kg/m³ (sea water ≈ 1025).
    pub water_density: f64,
    /// Gravitational acceleration, m/s².
    pub gravity: f64,
    /// Uniform current velocity, world frame, m/s (irrotational; the plant adds its depth
    /// profile, if any, and the loop may change it between steps).
    pub current: Vec3,
}

impl Default for Environment {
    fn default() -> Self {
        Self { water_density: 1025.0, gravity: 9.81, current: Vec3::zeros() }
    }
}

/// A vehicle's hydrodynamic model, ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct Hydro {
    /// The model.
    pub model: HydroModel,
    /// Weight W = m g, N.
    pub weight: f64,
    /// Buoyancy B = ρ g ∇, N.
    pub buoyancy: f64,
    effective_mass: [f64; 6],
}

/// What a vehicle's attitude fixes for one step, computed once and shared by the autopilot's
/// feed-forward and the equations of motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Attitude, body to world.
    pub q: Quat,
    /// The current in the body frame, m/s.
    pub current_body: Vec3,
    /// Restoring forces g(η) at this attitude, body frame.
    pub restoring: Six,
}

impl Hydro {
    /// The model in `env`.
    pub fn new(model: HydroModel, env: &Environment) -> Self {
        let weight = model.mass * env.gravity;
        let buoyancy = env.water_density * env.gravity * model.displaced_volume;
        let rb = [model.mass, model.mass, model.mass, model.inertia.x, model.inertia.y, model.inertia.z];
        let effective_mass = std::array::from_fn(|k| rb[k] + model.added_mass[k]);
        Self { model, weight, buoyancy, effective_mass }
    }

    /// Rigid-body plus added mass, diagonal: (m + X_u̇, …, I_zz + N_ṙ).
    pub fn effective_mass(&self) -> [f64; 6] {
        self.effective_mass
    }

    /// The attitude-dependent quantities of a step at attitude `q` in `current_world`.
    pub fn frame(&self, q: &Quat, current_world: &Vec3) -> Frame {
        Frame { q: *q, current_body: q.inverse_transform_vector(current_world), restoring: self.restoring(q) }
    }

    /// Restoring forces g(η) as a force on the vehicle (weight at the CG, buoyancy at the CB),
    /// body frame, for attitude `q` (body to world, z up).
    pub fn restoring(&self, q: &Quat) -> Six {
        let down_body = q.inverse_transform_vector(&Vec3::new(0.0, 0.0, -1.0));
        let f_w = self.weight * down_body;
        let f_b = -self.buoyancy * down_body;
        Six::new(f_w + f_b, self.model.centre_of_buoyancy.cross(&f_b))
    }

    /// D(ν_r)ν_r as a force opposing the motion (returned positive, to be subtracted).
    pub fn damping(&self, nu_r: &Six) -> Six {
        let m = &self.model;
        Six::from_array(std::array::from_fn(|k| {
            let v = nu_r.get(k);
            (m.linear_damping[k] + m.quadratic_damping[k] * v.abs()) * v
        }))
    }

    /// ∂(D(ν)ν)/∂ν, diagonal: d_lin + 2 d_quad |ν|.
    fn damping_slope(&self, nu_r: &Six) -> [f64; 6] {
        let m = &self.model;
        std::array::from_fn(|k| m.linear_damping[k] + 2.0 * m.quadratic_damping[k] * nu_r.get(k).abs())
    }

    /// The body acceleration ν̇ under the applied wrench `tau` (thrust, body frame), at attitude
    /// `q`, body velocity `nu`, with the current `current_world`. Damping is taken implicitly
    /// over `dt` (linearised backward Euler: (M + dt ∂D/∂ν) ν̇ = rhs), so the result is stable
    /// for any step and any mass; `dt = 0` gives the exact instantaneous acceleration.
    pub fn acceleration(&self, q: &Quat, nu: &Six, current_world: &Vec3, tau: &Six, dt: f64) -> Six {
        self.acceleration_in(&self.frame(q, current_world), nu, tau, dt)
    }

    /// C_RB(ν)ν (origin at the CG) and C_A(ν_r)ν_r for a diagonal M_A, as forces to subtract
    /// (the Munk moment is in C_A's moment): the one Coriolis function the equations of motion
    /// and the autopilot's feed-forward share.
    pub fn coriolis(&self, nu: &Six, nu_r: &Six) -> (Six, Six) {
        let m = &self.model;
        let (v, w) = (nu.lin, nu.ang);
        let inertia_w = m.inertia.component_mul(&w);
        let av = Vec3::new(m.added_mass[0], m.added_mass[1], m.added_mass[2]);
        let aw = Vec3::new(m.added_mass[3], m.added_mass[4], m.added_mass[5]);
        let av_vr = av.component_mul(&nu_r.lin);
        let c_rb = Six::new(m.mass * w.cross(&v), w.cross(&inertia_w));
        let c_a = Six::new(w.cross(&av_vr), nu_r.lin.cross(&av_vr) + w.cross(&aw.component_mul(&w)));
        (c_rb, c_a)
    }

    /// [`Self::acceleration`] with the attitude-dependent terms already computed.
    pub fn acceleration_in(&self, frame: &Frame, nu: &Six, tau: &Six, dt: f64) -> Six {
        let m = &self.model;
        let (v, w) = (nu.lin, nu.ang);
        let vc = frame.current_body;
        let nu_r = Six::new(v - vc, w);
        let av = Vec3::new(m.added_mass[0], m.added_mass[1], m.added_mass[2]);
        let (c_rb, c_a) = self.coriolis(nu, &nu_r);
        // M_A ν̇_r = M_A ν̇ + [A_v (ω × v_c,b); 0]: the current seen from a turning body.
        let current_turn = av.component_mul(&w.cross(&vc));
        let d = self.damping(&nu_r);
        let g = frame.restoring;
        let slope = self.damping_slope(&nu_r);
        let mass = self.effective_mass;
        let rhs = |k: usize| {
            tau.get(k) + g.get(k) - c_rb.get(k) - c_a.get(k) - d.get(k) - if k < 3 { current_turn[k] } else { 0.0 }
        };
        Six::from_array(std::array::from_fn(|k| rhs(k) / (mass[k] + dt * slope[k])))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn bluerov2() -> HydroModel {
        HydroModel {
            mass: 13.5,
            inertia: Vec3::new(0.26, 0.23, 0.37),
            added_mass: [6.36, 7.12, 18.68, 0.189, 0.135, 0.222],
            linear_damping: [13.7, 0.0, 33.0, 0.0, 0.8, 0.0],
            quadratic_damping: [141.0, 217.0, 190.0, 1.19, 0.47, 1.5],
            displaced_volume: 0.0134,
            centre_of_buoyancy: Vec3::new(0.0, 0.0, 0.01),
        }
    }

    #[test]
    fn at_rest_level_only_net_buoyancy_acts() {
        let h = Hydro::new(bluerov2(), &Environment::default());
        let a = h.acceleration(&Quat::identity(), &Six::default(), &Vec3::zeros(), &Six::default(), 0.0);
        let net = h.buoyancy - h.weight;
        assert!(net > 0.0, "slightly buoyant: {net} N");
        assert!((a.lin.z - net / (13.5 + 18.68)).abs() < 1e-12);
        assert!(a.lin.xy().norm() < 1e-15 && a.ang.norm() < 1e-15);
    }

    #[test]
    fn a_rolled_vehicle_is_righted() {
        let h = Hydro::new(bluerov2(), &Environment::default());
        let q = Quat::from_euler_angles(0.2, 0.0, 0.0);
        let g = h.restoring(&q);
        // CB above CG: the moment rolls back, −B·BG·sin φ about x.
        assert!((g.ang.x + h.buoyancy * 0.01 * 0.2f64.sin()).abs() < 1e-12, "{}", g.ang.x);
    }

    #[test]
    fn implicit_damping_matches_explicit_at_dt_zero_and_stays_bounded_at_huge_dt() {
        let h = Hydro::new(bluerov2(), &Environment::default());
        let nu = Six::new(Vec3::new(1.5, -0.3, 0.2), Vec3::new(0.1, -0.2, 0.4));
        let tau = Six::new(Vec3::new(20.0, 5.0, -3.0), Vec3::new(0.1, 0.0, -0.2));
        let a0 = h.acceleration(&Quat::identity(), &nu, &Vec3::zeros(), &tau, 0.0);
        let mass = h.effective_mass();
        let g = h.restoring(&Quat::identity());
        let d = h.damping(&nu);
        // Surge by hand: (τ + g − C_RB − C_A − D) / (m + X_u̇).
        let w = nu.ang;
        let v = nu.lin;
        let av = Vec3::new(6.36, 7.12, 18.68);
        let c = 13.5 * w.cross(&v) + w.cross(&av.component_mul(&v));
        assert!((a0.lin.x - (tau.lin.x + g.lin.x - c.x - d.lin.x) / mass[0]).abs() < 1e-12);
        // A step of 10 s cannot reverse a surge velocity through damping alone (explicit Euler
        // would: 1.5 − 10·(13.7·1.5 + 141·1.5²)/19.86 < −170).
        let surge = Six::new(Vec3::new(1.5, 0.0, 0.0), Vec3::zeros());
        let big = h.acceleration(&Quat::identity(), &surge, &Vec3::zeros(), &Six::default(), 10.0);
        let after = 1.5 + 10.0 * big.lin.x;
        assert!((0.0..1.5).contains(&after), "{after}");
    }
}
