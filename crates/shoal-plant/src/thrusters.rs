//! Thruster allocation (weighted pseudo-inverse of the 6×k thruster matrix) under the thrusters'
//! limits — by priority (attitude first) or keeping the wrench's direction — and first-order
//! thrust dynamics.

use nalgebra::{DMatrix, DVector};
use shoal_core::{AllocationPolicy, ThrusterSpec, thruster_matrix};

use crate::Six;

/// The axis groups of [`AllocationPolicy::Priority`], most important first (indices into a body
/// wrench: surge, sway, heave, roll, pitch, yaw).
pub const PRIORITY_GROUPS: [&[usize]; 4] = [&[3, 4], &[5], &[2], &[0, 1]];

/// The names of [`PRIORITY_GROUPS`].
pub const PRIORITY_GROUP_NAMES: [&str; 4] = ["roll-pitch", "yaw", "heave", "horizontal"];

/// Maps a desired body wrench to thruster forces within each thruster's forward and reverse
/// limits, by one of two policies ([`AllocationPolicy`]):
///
/// - **priority**: roll and pitch are allocated first, then yaw, then heave, then surge and
///   sway; each group gets the largest share α ≤ 1 of its demand that the headroom the groups
///   before it left on every thruster allows (the spirit of ArduSub's 6-DOF mixer and PX4's
///   desaturation: a vehicle keeps its attitude and gives up translation first).
/// - **direction-keeping**: if any thruster's share exceeds its limit, the whole force vector is
///   scaled by the largest factor s ≤ 1 that brings every thruster within its limit; the
///   produced wrench is then s·(the allocated wrench) — its direction is kept and its magnitude
///   shrinks.
#[derive(Debug, Clone)]
pub struct Allocator {
    policy: AllocationPolicy,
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
    /// The share of each priority group's demand that was produced ([`PRIORITY_GROUPS`]; 1 =
    /// all of it). Direction-keeping gives every group the one common factor.
    pub authority: [f64; 4],
}

impl Allocation {
    /// The smallest share of a demand produced (1 = not saturated).
    pub fn scale(&self) -> f64 {
        self.authority.iter().copied().fold(1.0, f64::min)
    }

    /// Whether a limit was hit.
    pub fn saturated(&self) -> bool {
        self.scale() < 1.0
    }
}

impl Allocator {
    /// The allocator of `specs`, with per-thruster weights `weights` (larger = used less;
    /// `None` = all 1). A weighted pseudo-inverse B⁺_W = W^{-1/2} (B W^{-1/2})⁺ via SVD, so a
    /// rank-deficient layout allocates the reachable part of a wrench.
    pub fn new(specs: &[ThrusterSpec], weights: Option<&[f64]>, policy: AllocationPolicy) -> Self {
        let k = specs.len();
        let b = thruster_matrix(specs);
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
        Self { policy, specs: specs.to_vec(), b, pinv_cols, b_cols }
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

    /// The policy under the limits.
    pub fn policy(&self) -> AllocationPolicy {
        self.policy
    }

    /// Forces for the desired wrench, within the limits by the allocator's policy.
    pub fn allocate(&self, tau: &Six) -> Allocation {
        let mut forces = Vec::with_capacity(self.len());
        let authority = self.allocate_into(tau, &mut forces);
        Allocation { forces, authority }
    }

    /// [`Self::allocate`] into a reused buffer (no heap traffic once it has grown); returns the
    /// share of each priority group's demand that was produced.
    pub fn allocate_into(&self, tau: &Six, forces: &mut Vec<f64>) -> [f64; 4] {
        match self.policy {
            AllocationPolicy::Priority => self.allocate_priority(tau, forces),
            AllocationPolicy::DirectionKeeping => [self.allocate_direction_keeping(tau, forces); 4],
        }
    }

    /// Direction-keeping: the pseudo-inverse's forces, all scaled by one factor.
    fn allocate_direction_keeping(&self, tau: &Six, forces: &mut Vec<f64>) -> f64 {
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

    /// Priority: each group in turn gets the largest share of its demand that fits in what the
    /// groups before it left of every thruster's range [−max reverse, max forward]. When the
    /// whole demand fits (the common case) that is the pseudo-inverse's answer, found in one pass.
    fn allocate_priority(&self, tau: &Six, forces: &mut Vec<f64>) -> [f64; 4] {
        let t = tau.to_array();
        let k = self.specs.len();
        forces.clear();
        forces.resize(k, 0.0);
        for (col, tr) in self.pinv_cols.iter().zip(&t) {
            for (f, p) in forces.iter_mut().zip(col) {
                *f += p * tr;
            }
        }
        if forces.iter().zip(&self.specs).all(|(f, s)| -s.max_reverse <= *f && *f <= s.max_forward) {
            return [1.0; 4];
        }
        // A group's share of each thruster, on the stack for any usual layout.
        let mut inline = [0.0; 16];
        let mut heap = Vec::new();
        let share: &mut [f64] = if k <= inline.len() {
            &mut inline[..k]
        } else {
            heap.resize(k, 0.0);
            &mut heap
        };
        forces.iter_mut().for_each(|f| *f = 0.0);
        let mut authority = [1.0; 4];
        for (g, axes) in PRIORITY_GROUPS.iter().enumerate() {
            share.iter_mut().for_each(|d| *d = 0.0);
            for &r in axes.iter() {
                for (d, p) in share.iter_mut().zip(&self.pinv_cols[r]) {
                    *d += p * t[r];
                }
            }
            let mut alpha: f64 = 1.0;
            for ((f, s), d) in forces.iter().zip(&self.specs).zip(share.iter()) {
                if *d > 0.0 {
                    alpha = alpha.min((s.max_forward - f) / d);
                } else if *d < 0.0 {
                    alpha = alpha.min((-s.max_reverse - f) / d);
                }
            }
            let alpha = alpha.clamp(0.0, 1.0);
            if alpha > 0.0 {
                for (f, d) in forces.iter_mut().zip(share.iter()) {
                    *f += alpha * d;
                }
            }
            authority[g] = alpha;
        }
        authority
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
            name: None,
            position: Vec3::new(x, y, -0.085),
            direction: Vec3::new(dx, dy, 0.0),
            max_forward: 36.4,
            max_reverse: 28.6,
            time_constant: 0.1,
            disc_diameter: Some(0.076),
        };
        let v = |x: f64, y: f64| ThrusterSpec {
            name: None,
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
        let a = Allocator::new(&heavy(), None, AllocationPolicy::DirectionKeeping);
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
        let a = Allocator::new(&specs, None, AllocationPolicy::DirectionKeeping);
        let tau = Six::new(Vec3::new(400.0, 150.0, -90.0), Vec3::new(2.0, 0.0, -3.0));
        let r = a.allocate(&tau);
        assert!(r.saturated() && r.scale() < 1.0);
        for (f, s) in r.forces.iter().zip(&specs) {
            assert!(*f <= s.max_forward * (1.0 + 1e-12) && -*f <= s.max_reverse * (1.0 + 1e-12), "{f}");
        }
        assert!(r.forces.iter().zip(&specs).any(|(f, s)| (f.abs() - s.limit_for(*f)).abs() < 1e-9), "one at its limit");
        let got = a.wrench(&r.forces).to_array();
        let want = tau.to_array();
        for k in 0..6 {
            assert!((got[k] - r.scale() * want[k]).abs() < 1e-9 * (1.0 + want[k].abs()), "dof {k}");
        }
    }

    #[test]
    fn asymmetric_limits_bind_in_the_reverse_direction() {
        let specs = heavy();
        let a = Allocator::new(&specs, None, AllocationPolicy::DirectionKeeping);
        // Straight down with vertical thrusters pointing up: each pushes in reverse (28.6 N).
        let r = a.allocate(&Six::new(Vec3::new(0.0, 0.0, -1000.0), Vec3::zeros()));
        let down = a.wrench(&r.forces).lin.z;
        assert!((down + 4.0 * 28.6).abs() < 1e-6, "{down}");
        let r = a.allocate(&Six::new(Vec3::new(0.0, 0.0, 1000.0), Vec3::zeros()));
        assert!((a.wrench(&r.forces).lin.z - 4.0 * 36.4).abs() < 1e-6);
    }

    #[test]
    fn no_thrusters_means_no_force() {
        let a = Allocator::new(&[], None, AllocationPolicy::Priority);
        let r = a.allocate(&Six::new(Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()));
        assert!(r.forces.is_empty() && !r.saturated());
        assert_eq!(a.wrench(&r.forces), Six::default());
    }

    /// Every thruster within its own forward and reverse limit (to rounding).
    fn within_limits(forces: &[f64], specs: &[ThrusterSpec]) -> bool {
        forces
            .iter()
            .zip(specs)
            .all(|(f, s)| *f <= s.max_forward * (1.0 + 1e-12) && -*f <= s.max_reverse * (1.0 + 1e-12))
    }

    #[test]
    fn without_saturation_both_policies_give_the_pseudo_inverse() {
        let specs = heavy();
        let tau = Six::new(Vec3::new(10.0, -5.0, 8.0), Vec3::new(0.3, -0.2, 0.5));
        let p = Allocator::new(&specs, None, AllocationPolicy::Priority).allocate(&tau);
        let d = Allocator::new(&specs, None, AllocationPolicy::DirectionKeeping).allocate(&tau);
        assert_eq!(p.authority, [1.0; 4]);
        assert!(p.forces.iter().zip(&d.forces).all(|(a, b)| (a - b).abs() < 1e-12), "{:?} {:?}", p.forces, d.forces);
    }

    #[test]
    fn priority_keeps_the_attitude_moments_and_gives_translation_what_is_left() {
        // The desired wrench of a BlueROV2 asked for 59 m/s (the drag feed-forward at the law's
        // unreachable command), with the pitch moment that would keep it level.
        let specs = heavy();
        let tau = Six::new(Vec3::new(2.8e4, 0.0, 5.4e5), Vec3::new(0.3, -5.9, 0.1));
        let a = Allocator::new(&specs, None, AllocationPolicy::Priority);
        let r = a.allocate(&tau);
        assert!(within_limits(&r.forces, &specs), "{:?}", r.forces);
        let got = a.wrench(&r.forces);
        // Roll, pitch and yaw exactly as asked.
        assert!((got.ang - tau.ang).norm() < 1e-9, "{:?}", got.ang);
        assert_eq!(&r.authority[..2], &[1.0, 1.0]);
        // Heave and surge get a share each, in the asked direction, and no sway appears.
        assert!(r.authority[2] > 0.0 && r.authority[2] < 1.0 && r.authority[3] > 0.0 && r.authority[3] < 1.0);
        assert!((got.lin.z - r.authority[2] * tau.lin.z).abs() < 1e-9 && got.lin.x > 0.0 && got.lin.y.abs() < 1e-9);
        // The old policy delivers a pitch moment thousands of times too small.
        let old = Allocator::new(&specs, None, AllocationPolicy::DirectionKeeping);
        let pitch = old.wrench(&old.allocate(&tau).forces).ang.y;
        assert!(pitch.abs() < 0.01 && pitch < 0.0, "direction-keeping pitch {pitch}");
    }

    #[test]
    fn the_largest_surge_is_the_reverse_limited_pair_s_closed_form() {
        // Surge alone: the pseudo-inverse asks the same force of all four horizontal thrusters at
        // 45°; the rear pair pushes in reverse, so it binds first at 28.6 N each:
        // F_x,max = 4 · 28.6 · cos 45°.
        let specs = heavy();
        let tau = Six::new(Vec3::new(1e4, 0.0, 0.0), Vec3::zeros());
        for policy in [AllocationPolicy::Priority, AllocationPolicy::DirectionKeeping] {
            let a = Allocator::new(&specs, None, policy);
            let got = a.wrench(&a.allocate(&tau).forces);
            let closed = 4.0 * 28.6 * std::f64::consts::FRAC_1_SQRT_2;
            assert!((got.lin.x - closed).abs() < 1e-9, "{policy:?}: {} vs {closed}", got.lin.x);
        }
    }

    #[test]
    fn each_group_gets_the_headroom_the_groups_before_it_left() {
        // A yaw demand too large for the horizontal thrusters, with a roll moment first and a
        // sway demand last: roll is met, yaw scaled to fit what roll left, sway gets nothing.
        let specs = heavy();
        let tau = Six::new(Vec3::new(0.0, 50.0, 0.0), Vec3::new(1.0, 0.0, 40.0));
        let a = Allocator::new(&specs, None, AllocationPolicy::Priority);
        let r = a.allocate(&tau);
        assert!(within_limits(&r.forces, &specs));
        let got = a.wrench(&r.forces);
        assert!((got.ang.x - 1.0).abs() < 1e-9, "roll {}", got.ang.x);
        assert!(r.authority[1] > 0.0 && r.authority[1] < 1.0, "{:?}", r.authority);
        assert!((got.ang.z - r.authority[1] * 40.0).abs() < 1e-9);
        // Yaw used a horizontal thruster to its limit: nothing is left for sway.
        assert!(r.forces[..4].iter().zip(&specs).any(|(f, s)| (f.abs() - s.limit_for(*f)).abs() < 1e-9));
        assert_eq!(r.authority[3], 0.0);
        assert!(got.lin.y.abs() < 1e-9);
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
