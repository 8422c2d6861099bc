//! Running figures of a run: clearances, zone crossings, violations, spread, h.

use shoal_core::{Obstacle, Quat, Vec3, Zone};
use shoal_law::CostTerms;
use shoal_safety::{Hull, close_pairs, hull_clearance, hull_separation};
use shoal_scenario::Scenario;

use crate::summary::{ObstacleSummary, Violation, ZoneEvent};

const MAX_EVENTS: usize = 10_000;

#[derive(Debug, Clone, Copy)]
struct MinClear {
    value: f64,
    t: f64,
    vehicle: usize,
}

/// Accumulates what the summary reports.
#[derive(Debug, Clone)]
pub(crate) struct Monitor {
    n: usize,
    obstacles: Vec<Obstacle>,
    ids: Vec<String>,
    hull_radius: Vec<f64>,
    hulls: Vec<Option<Hull>>,
    /// Whether hull entries into collision zones are judged here (the ideal plant; on the rigid
    /// plant rapier's contacts report them).
    pub judge_hulls: bool,
    hull_inside: Vec<bool>,
    min_separation: Option<f64>,
    max_radius: f64,
    separated_pairs: std::collections::BTreeSet<(usize, usize)>,
    /// Smallest hull-to-hull distance seen: (distance m, t s, vehicle a, vehicle b).
    pub closest_pair: Option<(f64, f64, usize, usize)>,
    /// Vehicle-pair samples closer than the minimum separation (a Robotarium-style counter).
    pub too_close_samples: u64,
    /// Current attitudes (level on the ideal plant; the rigid loop keeps them current).
    pub attitudes: Vec<Quat>,
    offsets: Vec<Vec3>,
    zone: Vec<Zone>,
    min_clear: Vec<Option<MinClear>>,
    min_hull: Vec<Option<f64>>,
    penetrations: Vec<u32>,
    reaction_entries: Vec<u32>,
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
        let n = s.vehicles.len();
        let m = s.obstacles.len();
        Self {
            n,
            obstacles: s.obstacles.clone(),
            ids: s.vehicles.iter().map(|v| v.id.to_string()).collect(),
            hull_radius: s.vehicles.iter().map(|v| v.model.hull.bounding_radius()).collect(),
            hulls: s.vehicles.iter().map(|v| Hull::new(&v.model.hull)).collect(),
            judge_hulls: s.plant == shoal_scenario::PlantKind::Ideal,
            hull_inside: vec![false; n * m],
            min_separation: s.min_separation,
            max_radius: s.vehicles.iter().map(|v| v.model.hull.bounding_radius()).fold(0.0, f64::max),
            separated_pairs: Default::default(),
            closest_pair: None,
            too_close_samples: 0,
            attitudes: s.vehicles.iter().map(|v| Quat::from_euler_angles(0.0, 0.0, v.heading)).collect(),
            offsets: s.offsets(),
            zone: vec![Zone::Safe; n * m],
            min_clear: vec![None; m],
            min_hull: vec![None; m],
            penetrations: vec![0; m],
            reaction_entries: vec![0; m],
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
        let mean = x.iter().zip(&self.offsets).map(|(x, d)| x - d).sum::<Vec3>() / self.n as f64;
        let spread = x.iter().zip(&self.offsets).map(|(x, d)| (x - d - mean).norm()).fold(0.0, f64::max);
        (spread, mean)
    }

    /// Updates clearance minima (and, when the monitor judges hulls, hull entries) at `t`.
    pub fn clearance(&mut self, t: f64, x: &[Vec3]) {
        let m = self.obstacles.len();
        for (j, o) in self.obstacles.iter().enumerate() {
            if !o.is_present(t) {
                continue;
            }
            for (i, xi) in x.iter().enumerate() {
                let c = o.point_clearance(xi);
                if self.min_clear[j].is_none_or(|m| c < m.value) {
                    self.min_clear[j] = Some(MinClear { value: c, t, vehicle: i });
                }
                // The hull is at least (point clearance − bounding radius) away: ask parry only
                // when that bound could beat the minimum so far.
                let bound = c - self.hull_radius[i];
                let judge = self.judge_hulls && self.hulls[i].is_some() && (bound < 0.0 || self.hull_inside[i * m + j]);
                if judge || self.min_hull[j].is_none_or(|mh| bound < mh) {
                    let hc = match &self.hulls[i] {
                        Some(h) => hull_clearance(h, xi, &self.attitudes[i], o),
                        None => c,
                    };
                    if self.min_hull[j].is_none_or(|mh| hc < mh) {
                        self.min_hull[j] = Some(hc);
                    }
                    if judge {
                        let inside = hc < 0.0;
                        if inside && !self.hull_inside[i * m + j] && c > 0.0 {
                            // The hull entered the collision zone while the point is still out
                            // (a point entry is its own "point" violation).
                            self.violations.push(Violation {
                                t,
                                vehicle: self.ids[i].clone(),
                                obstacle: o.id.to_string(),
                                kind: "hull".into(),
                                depth_m: -hc,
                            });
                        }
                        self.hull_inside[i * m + j] = inside;
                    }
                }
            }
        }
    }

    fn push_event(&mut self, t: f64, i: usize, j: usize, what: &str) {
        if self.events.len() < MAX_EVENTS {
            self.events.push(ZoneEvent {
                t,
                vehicle: self.ids[i].clone(),
                obstacle: self.obstacles[j].id.to_string(),
                event: what.to_string(),
            });
        } else {
            self.events_dropped += 1;
        }
    }

    /// Hull-to-hull distances of vehicles that can be within the minimum separation (a grid
    /// broad phase, then parry), a "separation" violation on each pair's entry, and the closest
    /// pair. Only when `[safety] min-separation-m` is set.
    fn separation(&mut self, t: f64, x: &[Vec3]) {
        let Some(min_sep) = self.min_separation else { return };
        let reach = 2.0 * self.max_radius + min_sep;
        let mut now = std::collections::BTreeSet::new();
        for (a, b) in close_pairs(x, reach.max(1e-9)) {
            let d = match (&self.hulls[a], &self.hulls[b]) {
                (Some(ha), Some(hb)) => hull_separation(ha, &x[a], &self.attitudes[a], hb, &x[b], &self.attitudes[b]),
                _ => (x[a] - x[b]).norm() - self.hull_radius[a] - self.hull_radius[b],
            };
            if self.closest_pair.is_none_or(|c| d < c.0) {
                self.closest_pair = Some((d, t, a, b));
            }
            if d < min_sep {
                self.too_close_samples += 1;
                now.insert((a, b));
                if !self.separated_pairs.contains(&(a, b)) {
                    self.violations.push(Violation {
                        t,
                        vehicle: self.ids[a].clone(),
                        obstacle: self.ids[b].clone(),
                        kind: "separation".into(),
                        depth_m: min_sep - d,
                    });
                }
            }
        }
        self.separated_pairs = now;
    }

    /// Observes the fleet at time `t`: clearances, zone crossings (with a violation on entering a
    /// collision zone), h. Returns true if some vehicle is inside a collision zone.
    pub fn observe(&mut self, t: f64, x: &[Vec3], terms: Option<&CostTerms>) -> bool {
        self.clearance(t, x);
        self.separation(t, x);
        let m = self.obstacles.len();
        let mut inside = false;
        for j in 0..m {
            let present = self.obstacles[j].is_present(t);
            for i in 0..self.n {
                let z = if present { self.obstacles[j].zone_of(&x[i]) } else { Zone::Safe };
                let k = i * m + j;
                let before = self.zone[k];
                if z != before {
                    match (before, z) {
                        (Zone::Safe, Zone::Reaction) => {
                            self.reaction_entries[j] += 1;
                            self.push_event(t, i, j, "enter-reaction");
                        }
                        (Zone::Reaction, Zone::Safe) => self.push_event(t, i, j, "leave-reaction"),
                        (_, Zone::Collision) => {
                            if before == Zone::Safe {
                                self.reaction_entries[j] += 1;
                            }
                            self.penetrations[j] += 1;
                            self.push_event(t, i, j, "enter-collision");
                            let depth = -self.obstacles[j].point_clearance(&x[i]);
                            self.violations.push(Violation {
                                t,
                                vehicle: self.ids[i].clone(),
                                obstacle: self.obstacles[j].id.to_string(),
                                kind: "point".into(),
                                depth_m: depth,
                            });
                        }
                        (Zone::Collision, _) => self.push_event(t, i, j, "leave-collision"),
                        _ => {}
                    }
                    self.zone[k] = z;
                }
                inside |= z == Zone::Collision;
            }
        }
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
            .enumerate()
            .map(|(j, o)| ObstacleSummary {
                id: o.id.to_string(),
                appear_at_s: o.appear_at,
                min_point_clearance_m: self.min_clear[j].map(|m| m.value),
                min_point_clearance_t_s: self.min_clear[j].map(|m| m.t),
                min_point_clearance_vehicle: self.min_clear[j].map(|m| self.ids[m.vehicle].clone()),
                min_hull_clearance_m: self.min_hull[j],
                penetrations: self.penetrations[j],
                reaction_entries: self.reaction_entries[j],
            })
            .collect()
    }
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
