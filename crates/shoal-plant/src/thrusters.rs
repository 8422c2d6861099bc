//! Thruster allocation (weighted pseudo-inverse of the 6×k thruster matrix), saturation that
//! keeps the wrench's direction, and first-order thrust dynamics.

use nalgebra::{DMatrix, DVector};
use shoal_core::ThrusterSpec;

use crate::Six;

/// Maps a desired body wrench to thruster forces.
///
/// Saturation policy: if any thruster's share exceeds its limit (forward or reverse), the whole
/// force vector is scaled by the largest factor s ≤ 1 that brings every thruster within its
/// limit. The produced wrench is then s·(the allocated wrench): its direction is kept and its
/// magnitude shrinks — the vehicle does less of what was asked, never something else.
#[derive(Debug, Clone)]
pub struct Allocator {
    specs: Vec<ThrusterSpec>,
    b: DMatrix<f64>,
    /// Columns of the pseudo-inverse (6 of length k) and of B (k of length 6), for the step loop.
    pinv_cols: Vec<Vec<f64>>,
    b_cols: Vec<[f64; 6]>,
}

/// The result of one allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    /// Force per thruster, N (positive = along its direction).
    pub forces: Vec<f64>,
    /// The factor applied to keep every thruster within its limits (1 = not saturated).
    pub scale: f64,
}

impl Allocation {
    /// Whether a limit was hit.
    pub fn saturated(&self) -> bool {
        self.scale < 1.0
    }
}

impl Allocator {
    /// The allocator of `specs`, with per-thruster weights `weights` (larger = used less;
    /// `None` = all 1). A weighted pseudo-inverse B⁺_W = W^{-1/2} (B W^{-1/2})⁺ via SVD, so a
    /// rank-deficient layout allocates the reachable part of a wrench.
    pub fn new(specs: &[ThrusterSpec], weights: Option<&[f64]>) -> Self {
        let k = specs.len();
        let mut b = DMatrix::zeros(6, k);
        for (i, s) in specs.iter().enumerate() {
            let torque = s.position.cross(&s.direction);
            for r in 0..3 {
                b[(r, i)] = s.direction[r];
                b[(r + 3, i)] = torque[r];
            }
        }
        let pinv = if k == 0 {
            DMatrix::zeros(0, 6)
        } else {
            let w_inv_sqrt = DVector::from_iterator(k, (0..k).map(|i| 1.0 / weights.map_or(1.0, |w| w[i]).sqrt()));
            let bw = &b * DMatrix::from_diagonal(&w_inv_sqrt);
            let p = bw.pseudo_inverse(1e-10).unwrap_or_else(|_| DMatrix::zeros(k, 6));
            DMatrix::from_diagonal(&w_inv_sqrt) * p
        };
        let pinv_cols = (0..6).map(|r| (0..k).map(|i| pinv[(i, r)]).collect()).collect();
        let b_cols = (0..k).map(|i| std::array::from_fn(|r| b[(r, i)])).collect();
        Self { specs: specs.to_vec(), b, pinv_cols, b_cols }
    }

    /// Number of thrusters.
    pub fn len(&self) -> usize {
        self.specs.len()
    }

    /// Whether there are none (a station).
    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// The thruster matrix B (6×k): wrench = B · forces.
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.b
    }

    /// Forces for the desired wrench, saturated by the policy above.
    pub fn allocate(&self, tau: &Six) -> Allocation {
        let mut forces = Vec::with_capacity(self.len());
        let scale = self.allocate_into(tau, &mut forces);
        Allocation { forces, scale }
    }

    /// [`Self::allocate`] into a reused buffer (no allocation); returns the saturation scale.
    pub fn allocate_into(&self, tau: &Six, forces: &mut Vec<f64>) -> f64 {
        let t = tau.to_array();
        forces.clear();
        forces.resize(self.specs.len(), 0.0);
        // Column by column: the inner loop runs over thrusters and vectorises.
        for (col, tr) in self.pinv_cols.iter().zip(&t) {
            for (f, p) in forces.iter_mut().zip(col) {
                *f += p * tr;
            }
        }
        let mut scale: f64 = 1.0;
        for (fi, s) in forces.iter().zip(&self.specs) {
            let lim = s.limit_for(*fi);
            if fi.abs() > lim {
                scale = scale.min(lim / fi.abs());
            }
        }
        if scale < 1.0 {
            forces.iter_mut().for_each(|f| *f *= scale);
        }
        scale
    }

    /// The body wrench produced by `forces`.
    pub fn wrench(&self, forces: &[f64]) -> Six {
        let mut w = [0.0; 6];
        for (col, f) in self.b_cols.iter().zip(forces) {
            for (wr, b) in w.iter_mut().zip(col) {
                *wr += b * f;
            }
        }
        Six::from_array(w)
    }

    /// The specs.
    pub fn specs(&self) -> &[ThrusterSpec] {
        &self.specs
    }
}

/// Thrust that follows its command with a first-order lag, integrated exactly over each step.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrusterBank {
    /// Current thrust of each thruster, N.
    pub thrust: Vec<f64>,
    decay: Vec<f64>,
    decay_dt: f64,
    disc: Vec<Option<f64>>,
    disc_density: f64,
}

impl ThrusterBank {
    /// All thrusters idle.
    pub fn new(k: usize) -> Self {
        Self { thrust: vec![0.0; k], decay: Vec::new(), decay_dt: f64::NAN, disc: Vec::new(), disc_density: f64::NAN }
    }

    /// Ideal actuator-disc power of the current thrust, W: Σ |T|^1.5 / sqrt(2 ρ A); `None` if a
    /// thruster's disc size is unknown.
    pub fn power(&mut self, specs: &[ThrusterSpec], water_density: f64) -> Option<f64> {
        if self.disc_density != water_density || self.disc.len() != specs.len() {
            // sqrt(2 ρ A) per thruster, once (None where the disc size is unknown).
            self.disc = specs
                .iter()
                .map(|s| s.disc_diameter.map(|d| (2.0 * water_density * (std::f64::consts::PI * 0.25 * d * d)).sqrt()))
                .collect();
            self.disc_density = water_density;
        }
        let mut p = 0.0;
        for (f, disc) in self.thrust.iter().zip(&self.disc) {
            p += f.abs() * f.abs().sqrt() / (*disc)?;
        }
        Some(p)
    }

    /// Advances by `dt` toward `command`: f ← c + (f − c)·exp(−dt/τ).
    pub fn advance(&mut self, specs: &[ThrusterSpec], command: &[f64], dt: f64) {
        if self.decay_dt != dt || self.decay.len() != specs.len() {
            self.decay = specs
                .iter()
                .map(|s| if s.time_constant <= 0.0 { 0.0 } else { (-dt / s.time_constant).exp() })
                .collect();
            self.decay_dt = dt;
        }
        for ((f, c), a) in self.thrust.iter_mut().zip(command).zip(&self.decay) {
            *f = c + (*f - c) * a;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use shoal_core::Vec3;

    /// The BlueROV2 Heavy layout (von Benzon et al. 2022, Table A1, converted to FLU).
    pub(crate) fn heavy() -> Vec<ThrusterSpec> {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let h = |x: f64, y: f64, dx: f64, dy: f64| ThrusterSpec {
            position: Vec3::new(x, y, -0.085),
            direction: Vec3::new(dx, dy, 0.0),
            max_forward: 36.4,
            max_reverse: 28.6,
            time_constant: 0.1,
            disc_diameter: Some(0.076),
        };
        let v = |x: f64, y: f64| ThrusterSpec {
            position: Vec3::new(x, y, 0.0),
            direction: Vec3::new(0.0, 0.0, 1.0),
            max_forward: 36.4,
            max_reverse: 28.6,
            time_constant: 0.1,
            disc_diameter: Some(0.076),
        };
        vec![
            h(0.156, -0.111, s, s),
            h(0.156, 0.111, s, -s),
            h(-0.156, -0.111, -s, s),
            h(-0.156, 0.111, -s, -s),
            v(0.12, -0.218),
            v(0.12, 0.218),
            v(-0.12, -0.218),
            v(-0.12, 0.218),
        ]
    }

    #[test]
    fn a_feasible_wrench_is_reproduced_exactly() {
        let a = Allocator::new(&heavy(), None);
        assert_eq!(a.matrix().rank(1e-9), 6, "the heavy layout actuates all 6 DOF");
        for tau in [
            Six::new(Vec3::new(10.0, -5.0, 8.0), Vec3::new(0.3, -0.2, 0.5)),
            Six::new(Vec3::new(0.0, 0.0, -20.0), Vec3::zeros()),
            Six::new(Vec3::zeros(), Vec3::new(0.0, 0.0, 1.0)),
        ] {
            let r = a.allocate(&tau);
            assert!(!r.saturated());
            let got = a.wrench(&r.forces);
            let err = (got.lin - tau.lin).norm() + (got.ang - tau.ang).norm();
            let size = tau.lin.norm() + tau.ang.norm();
            assert!(err <= 1e-6 * size, "{tau:?} → {got:?}");
        }
    }

    #[test]
    fn an_infeasible_wrench_keeps_its_direction_within_every_limit() {
        let specs = heavy();
        let a = Allocator::new(&specs, None);
        let tau = Six::new(Vec3::new(400.0, 150.0, -90.0), Vec3::new(2.0, 0.0, -3.0));
        let r = a.allocate(&tau);
        assert!(r.saturated() && r.scale < 1.0);
        for (f, s) in r.forces.iter().zip(&specs) {
            assert!(*f <= s.max_forward * (1.0 + 1e-12) && -*f <= s.max_reverse * (1.0 + 1e-12), "{f}");
        }
        assert!(r.forces.iter().zip(&specs).any(|(f, s)| (f.abs() - s.limit_for(*f)).abs() < 1e-9), "one at its limit");
        let got = a.wrench(&r.forces).to_array();
        let want = tau.to_array();
        for k in 0..6 {
            assert!((got[k] - r.scale * want[k]).abs() < 1e-9 * (1.0 + want[k].abs()), "dof {k}");
        }
    }

    #[test]
    fn asymmetric_limits_bind_in_the_reverse_direction() {
        let specs = heavy();
        let a = Allocator::new(&specs, None);
        // Straight down with vertical thrusters pointing up: each pushes in reverse (28.6 N).
        let r = a.allocate(&Six::new(Vec3::new(0.0, 0.0, -1000.0), Vec3::zeros()));
        let down = a.wrench(&r.forces).lin.z;
        assert!((down + 4.0 * 28.6).abs() < 1e-6, "{down}");
        let r = a.allocate(&Six::new(Vec3::new(0.0, 0.0, 1000.0), Vec3::zeros()));
        assert!((a.wrench(&r.forces).lin.z - 4.0 * 36.4).abs() < 1e-6);
    }

    #[test]
    fn no_thrusters_means_no_force() {
        let a = Allocator::new(&[], None);
        let r = a.allocate(&Six::new(Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()));
        assert!(r.forces.is_empty() && !r.saturated());
        assert_eq!(a.wrench(&r.forces), Six::default());
    }

    #[test]
    fn first_order_lag_is_exact() {
        let specs = heavy();
        let mut bank = ThrusterBank::new(8);
        let cmd = vec![10.0; 8];
        for _ in 0..20 {
            bank.advance(&specs, &cmd, 0.005);
        }
        // After 0.1 s = one time constant: 1 − e^{−1} of the step.
        assert!((bank.thrust[0] - 10.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    }
}
