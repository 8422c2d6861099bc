//! The water's motion as the plant applies it: a uniform part, an optional depth profile, and an
//! optional slow Gauss–Markov wander of the uniform part, advanced once per physics step.

use rand::RngExt;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use shoal_core::Vec3;

/// A current that varies with depth (depth = −z, z up), piecewise linear between its points and
/// constant beyond the first and the last.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CurrentProfile {
    points: Vec<(f64, Vec3)>,
}

impl CurrentProfile {
    /// A profile through `points` (depth m, velocity m/s), sorted by depth here; `None` if empty
    /// or a depth is repeated or not finite.
    pub fn new(mut points: Vec<(f64, Vec3)>) -> Option<Self> {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let ok = !points.is_empty()
            && points.iter().all(|p| p.0.is_finite() && p.1.iter().all(|c| c.is_finite()))
            && points.windows(2).all(|w| w[0].0 < w[1].0);
        ok.then_some(Self { points })
    }

    /// The current at world position `p`, m/s.
    pub fn at(&self, p: &Vec3) -> Vec3 {
        let depth = -p.z;
        let pts = &self.points;
        let k = pts.partition_point(|q| q.0 <= depth);
        match k {
            0 => pts[0].1,
            k if k == pts.len() => pts[k - 1].1,
            k => {
                let ((d0, v0), (d1, v1)) = (pts[k - 1], pts[k]);
                v0 + (v1 - v0) * ((depth - d0) / (d1 - d0))
            }
        }
    }
}

/// The slowly varying part of the current: a first-order Gauss–Markov process per axis, exact
/// over a step (e^{−dt/τ} decay, matching variance), clamped to ±max, drawn from its own stream.
pub struct GaussMarkov {
    decay: f64,
    kick: f64,
    max: f64,
    deviation: Vec3,
    rng: Pcg64Mcg,
}

impl GaussMarkov {
    /// A wander of stationary standard deviation `sigma` (m/s) and correlation time
    /// `time_constant` (s), clamped to ±`max_deviation`, sampled every `dt` seconds from `rng`.
    pub fn new(time_constant: f64, sigma: f64, max_deviation: f64, dt: f64, rng: Pcg64Mcg) -> Self {
        let decay = (-dt / time_constant).exp();
        Self { decay, kick: sigma * (1.0 - decay * decay).sqrt(), max: max_deviation, deviation: Vec3::zeros(), rng }
    }

    /// Advances one step and returns the deviation, m/s.
    pub fn step(&mut self) -> Vec3 {
        for k in 0..3 {
            let w: f64 = self.rng.sample(StandardNormal);
            self.deviation[k] = (self.decay * self.deviation[k] + self.kick * w).clamp(-self.max, self.max);
        }
        self.deviation
    }
}

/// The current of a plant: uniform (with its wander) plus the depth profile at a vehicle.
pub(crate) struct Current {
    uniform: Vec3,
    profile: Option<CurrentProfile>,
    wander: Option<GaussMarkov>,
    /// The uniform part this step (with the wander's deviation).
    now: Vec3,
}

impl Current {
    pub fn uniform(uniform: Vec3) -> Self {
        Self { uniform, profile: None, wander: None, now: uniform }
    }

    pub fn set_uniform(&mut self, uniform: Vec3) {
        self.uniform = uniform;
        self.now = uniform;
    }

    pub fn set_profile(&mut self, profile: Option<CurrentProfile>) {
        self.profile = profile;
    }

    pub fn set_wander(&mut self, wander: Option<GaussMarkov>) {
        self.wander = wander;
    }

    /// The start of a physics step: the wander moves on.
    #[inline]
    pub fn advance(&mut self) {
        if let Some(g) = self.wander.as_mut() {
            self.now = self.uniform + g.step();
        }
    }

    /// The current at world position `p` this step, m/s.
    #[inline]
    pub fn at(&self, p: &Vec3) -> Vec3 {
        match &self.profile {
            Some(profile) => self.now + profile.at(p),
            None => self.now,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gauss_markov_wander_has_its_variance_correlation_time_and_bound() {
        let (dt, tau, sigma): (f64, f64, f64) = (0.01, 5.0, 0.05);
        let rng = || Pcg64Mcg::new(0x5eed_0000_0000_0000_0000_0000_0000_0011);
        let mut g = GaussMarkov::new(tau, sigma, 10.0, dt, rng());
        let xs: Vec<f64> = (0..400_000).map(|_| g.step().x).collect();
        let n = xs.len() as f64;
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n;
        assert!((var.sqrt() - sigma).abs() < 0.1 * sigma, "stationary σ {}", var.sqrt());
        // Autocorrelation at one time constant: e^{−1}.
        let lag = (tau / dt) as usize;
        let r = xs.iter().zip(&xs[lag..]).map(|(a, b)| a * b).sum::<f64>() / (n - lag as f64) / var;
        assert!((r - (-1.0f64).exp()).abs() < 0.1, "ρ(τ) = {r}");
        // Clamped to its bound.
        let mut g = GaussMarkov::new(tau, sigma, 0.5 * sigma, dt, rng());
        assert!((0..100_000).all(|_| g.step().amax() <= 0.5 * sigma));
    }

    #[test]
    fn the_current_at_a_vehicle_is_the_uniform_part_with_its_wander_plus_the_profile() {
        let mut c = Current::uniform(Vec3::new(0.1, 0.0, 0.0));
        let p = Vec3::new(0.0, 0.0, -10.0);
        assert_eq!(c.at(&p), Vec3::new(0.1, 0.0, 0.0));
        c.set_profile(CurrentProfile::new(vec![(0.0, Vec3::zeros()), (20.0, Vec3::new(0.0, 0.2, 0.0))]));
        assert!((c.at(&p) - Vec3::new(0.1, 0.1, 0.0)).norm() < 1e-15);
        let profile_here = c.at(&p) - Vec3::new(0.1, 0.0, 0.0);
        c.set_wander(Some(GaussMarkov::new(5.0, 0.05, 1.0, 0.01, Pcg64Mcg::new(7))));
        let mut twin = GaussMarkov::new(5.0, 0.05, 1.0, 0.01, Pcg64Mcg::new(7));
        for _ in 0..10 {
            c.advance();
            let want = Vec3::new(0.1, 0.0, 0.0) + twin.step();
            assert!((c.at(&p) - (want + profile_here)).norm() < 1e-15);
        }
        assert!(twin.step().norm() > 0.0, "the wander moves");
    }
}
