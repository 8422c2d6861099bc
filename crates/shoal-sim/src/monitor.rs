//! Running figures of a run: clearances, zone crossings, violations, spread, h.

use shoal_core::{Obstacle, Quat, Vec3};
use shoal_law::CostTerms;
use shoal_safety::{Judge, JudgeConfig, Other};
use shoal_scenario::{Integrator, Scenario};

use crate::summary::{ObstacleSummary, SafetyCounters, Violation, ZoneEvent};

const MAX_EVENTS: usize = 10_000;

/// Accumulates what the summary reports: shoal-safety's judge for clearances, zone crossings and
/// violations, and here the spread and h.
#[derive(Debug, Clone)]
pub(crate) struct Monitor {
    n: usize,
    obstacles: Vec<Obstacle>,
    ids: Vec<String>,
    judge: Judge,
    /// Index in `violations` of each judge finding, by its serial.
    finding_index: Vec<usize>,
    /// Current attitudes (level on the ideal plant; the rigid loop keeps them current).
    pub attitudes: Vec<Quat>,
    offsets: Vec<Vec3>,
    pub events: Vec<ZoneEvent>,
    pub events_dropped: u64,
    pub violations: Vec<Violation>,
    pub h_min: (f64, f64, usize),
    pub tolerance: f64,
    /// Time since which the spread has been under the tolerance.
    pub gathered_since: Option<f64>,
}

impl Monitor {
    pub fn new(s: &Scenario) -> Self {
        let hulls: Vec<_> = s.vehicles.iter().map(|v| v.model.hull.clone()).collect();
        // dopri5 locates zone crossings on its dense output; fixed-step schemes and the rigid
        // plant move in straight lines over a step, which the judge checks.
        let continuous =
            s.plant == shoal_scenario::PlantKind::Rigid || !matches!(s.integrator, Integrator::Dopri5 { .. });
        let cfg = JudgeConfig { min_separation: s.min_separation, continuous, ..JudgeConfig::default() };
        Self {
            n: s.vehicles.len(),
            obstacles: s.obstacles.clone(),
            ids: s.vehicles.iter().map(|v| v.id.to_string()).collect(),
            judge: Judge::new(&s.obstacles, &hulls, cfg),
            finding_index: Vec::new(),
            attitudes: s.vehicles.iter().map(|v| Quat::from_euler_angles(0.0, 0.0, v.heading)).collect(),
            offsets: s.offsets(),
            events: Vec::new(),
            events_dropped: 0,
            violations: Vec::new(),
            h_min: (f64::INFINITY, 0.0, 0),
            tolerance: s.consensus.tolerance,
            gathered_since: None,
        }
    }

    /// Spread of x − δ about its mean, and the mean.
    pub fn spread(&self, x: &[Vec3]) -> (f64, Vec3) {
        spread(x, &self.offsets)
    }

    /// Updates clearance minima and hull entries at an intermediate sample `t` (dopri5's dense
    /// output between located events).
    pub fn clearance(&mut self, t: f64, x: &[Vec3]) {
        self.judge.sample(t, x, &self.attitudes);
        self.drain();
    }

    /// Moves the judge's findings into the summary's lists.
    fn drain(&mut self) {
        for f in self.judge.take_findings() {
            let k = f.serial as usize;
            if self.finding_index.len() <= k {
                self.finding_index.resize(k + 1, usize::MAX);
            }
            self.finding_index[k] = self.violations.len();
            let other = match f.other {
                Other::Obstacle(j) => self.obstacles[j].id.to_string(),
                Other::Vehicle(b) => self.ids[b].clone(),
            };
            self.violations.push(Violation {
                t: f.t,
                vehicle: self.ids[f.vehicle].clone(),
                other,
                kind: f.kind,
                depth_m: f.depth,
                between_samples: f.between_samples,
            });
        }
        for (serial, depth) in self.judge.take_deeper() {
            if let Some(v) = self.finding_index.get(serial as usize).and_then(|&k| self.violations.get_mut(k)) {
                v.depth_m = depth;
            }
        }
        for c in self.judge.take_crossings() {
            if self.events.len() < MAX_EVENTS {
                self.events.push(ZoneEvent {
                    t: c.t,
                    vehicle: self.ids[c.vehicle].clone(),
                    obstacle: self.obstacles[c.obstacle].id.to_string(),
                    event: c.crossing.as_str().to_string(),
                });
            } else {
                self.events_dropped += 1;
            }
        }
    }

    /// Observes the fleet at time `t`: clearances, zone crossings (with a violation on entering a
    /// collision zone, at the sample or during the motion since the last one), separation, h.
    /// Returns true if some vehicle is inside a collision zone.
    pub fn observe(&mut self, t: f64, x: &[Vec3], terms: Option<&CostTerms>) -> bool {
        let inside = self.judge.observe(t, x, &self.attitudes);
        self.drain();
        let (spread, _) = self.spread(x);
        if spread <= self.tolerance {
            self.gathered_since.get_or_insert(t);
        } else {
            self.gathered_since = None;
        }
        if let Some(terms) = terms.filter(|tm| tm.h < self.h_min.0) {
            self.h_min = (terms.h, t, terms.h_min_vehicle.0);
        }
        inside
    }

    /// The smallest hull-to-hull distance seen: (distance m, t s, vehicle a, vehicle b).
    pub fn closest_pair(&self) -> Option<(f64, f64, usize, usize)> {
        self.judge.closest_pair()
    }

    /// The judge's counters.
    pub fn counters(&self) -> SafetyCounters {
        let c = self.judge.counters();
        SafetyCounters {
            observations: c.observations,
            too_close_samples: c.too_close_samples,
            inside_collision_samples: c.inside_collision_samples,
            collision_entries: c.collision_entries,
            between_samples_entries: c.between_samples_entries,
            reaction_entries: c.reaction_entries,
            broad_phase_rebuilds: c.rebuilds,
            actuator_limit_steps: 0,
            speed_limited_ticks: 0,
        }
    }

    /// Signed boundary functions of every (vehicle, present obstacle) pair at `x`: d² − R² and
    /// d² − r², in a fixed order (for event location).
    pub fn boundary_values(&self, t: f64, x: &[Vec3], out: &mut Vec<f64>) {
        out.clear();
        for o in &self.obstacles {
            let present = o.is_present(t);
            let (r2, big_r2) = (o.collision_radius.powi(2), o.diagnostic_radius.powi(2));
            for xi in x {
                let d2 = (xi - o.centre).norm_squared();
                if present {
                    out.push(d2 - big_r2);
                    out.push(d2 - r2);
                } else {
                    out.push(1.0);
                    out.push(1.0);
                }
            }
        }
        let (spread, _) = self.spread(x);
        out.push(spread - self.tolerance);
    }

    /// Component `c` of [`Self::boundary_values`] alone.
    pub fn boundary_value(&self, c: usize, t: f64, x: &[Vec3]) -> f64 {
        let per_obstacle = 2 * self.n;
        let j = c / per_obstacle;
        if j >= self.obstacles.len() {
            return self.spread(x).0 - self.tolerance;
        }
        let o = &self.obstacles[j];
        if !o.is_present(t) {
            return 1.0;
        }
        let (i, collision) = ((c % per_obstacle) / 2, c % 2 == 1);
        let d2 = (x[i] - o.centre).norm_squared();
        d2 - if collision { o.collision_radius.powi(2) } else { o.diagnostic_radius.powi(2) }
    }

    /// Whether some vehicle may come within a present obstacle's diagnostic zone during a step
    /// from `x0` to `x1` in which no vehicle moves further than `reach`.
    pub fn near_any_zone(&self, t: f64, x0: &[Vec3], x1: &[Vec3], reach: f64) -> bool {
        self.obstacles.iter().filter(|o| o.is_present(t)).any(|o| {
            let lim = o.diagnostic_radius + reach;
            x0.iter().chain(x1).any(|x| (x - o.centre).norm_squared() <= lim * lim)
        })
    }

    pub fn vehicle_id(&self, i: usize) -> &str {
        &self.ids[i]
    }

    pub fn obstacle_summaries(&self) -> Vec<ObstacleSummary> {
        self.obstacles
            .iter()
            .zip(self.judge.figures())
            .map(|(o, f)| ObstacleSummary {
                id: o.id.to_string(),
                appear_at_s: o.appear_at,
                min_point_clearance_m: f.min_point.map(|m| m.0),
                min_point_clearance_t_s: f.min_point.map(|m| m.1),
                min_point_clearance_vehicle: f.min_point.map(|m| self.ids[m.2].clone()),
                min_hull_clearance_m: f.min_hull.map(|m| m.0),
                min_hull_clearance_t_s: f.min_hull.map(|m| m.1),
                min_hull_clearance_vehicle: f.min_hull.map(|m| self.ids[m.2].clone()),
                penetrations: f.point_entries,
                reaction_entries: f.reaction_entries,
            })
            .collect()
    }
}

/// The fleet's spread: max_i |(x_i − δ_i) − mean|, and the mean of x − δ (the consensus point).
pub fn spread(x: &[Vec3], offsets: &[Vec3]) -> (f64, Vec3) {
    let mean = x.iter().zip(offsets).map(|(x, d)| x - d).sum::<Vec3>() / x.len() as f64;
    let spread = x.iter().zip(offsets).map(|(x, d)| (x - d - mean).norm()).fold(0.0, f64::max);
    (spread, mean)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_boundary_value_matches_the_vector() {
        let text = std::fs::read_to_string("../../scenarios/paper-5-2.toml").unwrap();
        let mut text = text.replace("diagnostic-radius-m = 2.5", "diagnostic-radius-m = 2.5\nappear-at-s = 3.0");
        text.push('\n');
        let s = Scenario::from_toml_str(&text, "../../scenarios/x.toml".as_ref()).unwrap();
        let m = Monitor::new(&s);
        let x: Vec<Vec3> = (0..5).map(|i| Vec3::new(7.0 + i as f64, 7.5, 23.0 - i as f64)).collect();
        for t in [0.0, 5.0] {
            let mut all = Vec::new();
            m.boundary_values(t, &x, &mut all);
            assert_eq!(all.len(), 2 * 5 * 3 + 1);
            for (c, v) in all.iter().enumerate() {
                assert_eq!(m.boundary_value(c, t, &x), *v, "component {c} at t = {t}");
            }
        }
    }
}
