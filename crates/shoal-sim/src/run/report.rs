//! What a run found, as `summary.json` says it: the certificate, the `[assert]` bounds, the
//! warnings and the summary itself, from [`Setup`](super::context::Setup) and
//! [`Measured`](super::context::Measured).

use shoal_core::ViolationKind;
use shoal_law::ObstacleField;
use shoal_scenario::PlantKind;

use super::context::Ctx;
use crate::summary::{
    AssertionResult, Certificate, ConsensusSummary, GraphSummary, ObstacleSummary, SafetyCounters, SeparationSummary,
    Summary, Verdict,
};

impl Ctx<'_, '_> {
    /// Plain-language warnings about figures that should not be trusted as they stand.
    fn warnings(&self, certificate_gap: Option<f64>) -> Vec<String> {
        let s = self.setup.s;
        let mut w = Vec::new();
        if let Some(h) = self.setup.fixed_step {
            let r_min = s.obstacles.iter().map(|o| o.collision_radius).fold(f64::INFINITY, f64::min);
            if self.measured.max_step_move > r_min {
                w.push(format!(
                    "a single {h} s step moved a vehicle {:.3} m, more than the smallest collision radius ({r_min} m): \
                     a step can jump over a collision zone without landing in it; use a smaller step-s or dopri5",
                    self.measured.max_step_move
                ));
            }
        }
        if s.plant == PlantKind::Ideal && !s.environment.still_water() {
            w.push(
                "the ideal plant flies the commanded velocity exactly: the scenario's current is ignored (it acts on the rigid plant)"
                    .to_string(),
            );
        }
        if let Some(gap) = certificate_gap.filter(|g| *g > 1e-3) {
            w.push(format!(
                "certificate gap {gap:.3e}: the trajectory is not an accurate solution of the continuous law \
                 (a fixed step too coarse for the barrier?), so its figures describe the discretisation"
            ));
        }
        w
    }

    /// The `[assert]` bounds against the figures so far.
    fn assertions(&self, spread: f64) -> Vec<AssertionResult> {
        let (a, m) = (&self.setup.s.assertions, &self.measured);
        let obstacles = m.monitor.obstacle_summaries();
        let min_of = |f: fn(&ObstacleSummary) -> Option<f64>| {
            obstacles.iter().filter_map(f).fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.min(v))))
        };
        let mut out = Vec::new();
        let mut push = |name: &str, bound: Option<f64>, measured: Option<f64>, at_least: bool| {
            if let Some(bound) = bound {
                let pass = match measured {
                    Some(m) => {
                        if at_least {
                            m >= bound
                        } else {
                            m <= bound
                        }
                    }
                    // Nothing to measure: a clearance with no obstacle holds; a consensus
                    // time that never came does not.
                    None => at_least,
                };
                out.push(AssertionResult { name: name.into(), bound, measured, pass });
            }
        };
        push("min-hull-clearance-m", a.min_hull_clearance, min_of(|o| o.min_hull_clearance_m), true);
        push("min-point-clearance-m", a.min_point_clearance, min_of(|o| o.min_point_clearance_m), true);
        let ttc = if spread <= self.setup.s.consensus.tolerance { m.monitor.gathered_since } else { None };
        push("max-time-to-consensus-s", a.max_time_to_consensus, ttc, false);
        push("max-final-spread-m", a.max_final_spread, Some(spread), false);
        let sat = m.rigid.as_ref().map_or(0.0, |r| r.thruster_saturation_fraction);
        push("max-saturation-fraction", a.max_saturation_fraction, Some(sat), false);
        let count =
            |kinds: &[ViolationKind]| m.monitor.violations.iter().filter(|v| kinds.contains(&v.kind)).count() as f64;
        if a.no_contacts {
            let touches = [ViolationKind::Contact, ViolationKind::Hull, ViolationKind::Point];
            push("no-contacts", Some(0.0), Some(count(&touches)), false);
        }
        if a.no_vehicle_contacts {
            push("no-vehicle-contacts", Some(0.0), Some(count(&[ViolationKind::Contact])), false);
        }
        if a.no_separation_violations {
            push("no-separation-violations", Some(0.0), Some(count(&[ViolationKind::Separation])), false);
        }
        out
    }

    /// The optimality certificate (ideal plant: None without V(X0)).
    fn certificate(&self) -> Option<Certificate> {
        let m = &self.measured;
        let field = ObstacleField::active_at(&self.setup.law_obstacles, m.t);
        m.v0.map(|v0| {
            let v_end = self.setup.law.cost_terms(&m.x, &field).map(|t| t.v).ok();
            let j = m.j[0] + m.j[1] + m.j[2];
            let budget = v0 + m.v_jumps;
            let gap = v_end
                .map(|v_end| (j - (budget - v_end)).abs() / budget.abs().max(f64::MIN_POSITIVE))
                .filter(|g| g.is_finite());
            let (h_min, h_t, h_i) = m.monitor.h_min;
            Certificate {
                j,
                j1: m.j[0],
                j2: m.j[1],
                j3: m.j[2],
                v0,
                v_end,
                v_jumps: m.v_jumps,
                gap_rel: gap,
                h_min: if h_min.is_finite() { h_min } else { 0.0 },
                h_min_t: h_t,
                h_min_vehicle: m.monitor.vehicle_id(h_i).to_string(),
                h_nonnegative: !m.h_negative,
            }
        })
    }

    /// Vehicle–vehicle separation: the closest pair always, the minimum when set.
    fn separation(&self) -> SeparationSummary {
        let monitor = &self.measured.monitor;
        let c = monitor.closest_pair();
        SeparationSummary {
            min_separation_m: self.setup.s.min_separation,
            closest_m: c.map(|c| c.0),
            closest_t_s: c.map(|c| c.1),
            closest_pair: c.map(|c| [self.setup.ids[c.2].clone(), self.setup.ids[c.3].clone()]),
            too_close_samples: monitor.counters().too_close_samples,
        }
    }

    /// The summary as of now: `verdict` unless an `[assert]` bound failed (then fail).
    pub fn summary(&self, verdict: Verdict) -> Summary {
        let (s, m) = (self.setup.s, &self.measured);
        let (spread, point) = m.monitor.spread(&m.x);
        let lambda2 = self.setup.lambda2;
        let certificate = self.certificate();
        let assertions = self.assertions(spread);
        let verdict =
            if verdict == Verdict::Pass && assertions.iter().any(|a| !a.pass) { Verdict::Fail } else { verdict };
        let time_to_consensus_s = if spread <= s.consensus.tolerance { m.monitor.gathered_since } else { None };
        Summary {
            shoal_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: s.name.clone(),
            scenario_file: s.source.display().to_string(),
            plant: s.plant.name().to_string(),
            integrator: match s.plant {
                PlantKind::Ideal => s.integrator.name().to_string(),
                PlantKind::Rigid => "rapier-symplectic-euler".to_string(),
            },
            seed: self.setup.seed,
            verdict,
            stop_reason: m.stop_reason.clone(),
            duration_s: m.t,
            requested_duration_s: s.duration,
            steps: m.steps,
            rejected_steps: m.rejected,
            law_evaluations: m.evaluations,
            wall_s: self.setup.started.elapsed().as_secs_f64(),
            graph: GraphSummary {
                vehicles: s.vehicles.len(),
                edges: s.graph.edge_count(),
                topology: s.topology.clone(),
                lambda2: lambda2.map(|l| l.value),
                lambda2_method: lambda2.map(|l| format!("{:?}", l.method).to_lowercase()),
            },
            consensus: ConsensusSummary {
                point: [point.x, point.y, point.z],
                spread_m: spread,
                tolerance_m: s.consensus.tolerance,
                time_to_consensus_s,
            },
            obstacles: m.monitor.obstacle_summaries(),
            violations: m.monitor.violations.clone(),
            zone_events: m.monitor.events.clone(),
            zone_events_dropped: m.monitor.events_dropped,
            max_command_m_s: m.max_command,
            warnings: self.warnings(certificate.as_ref().and_then(|c| c.gap_rel)),
            certificate,
            saturation_fraction: m.rigid.as_ref().map_or(0.0, |r| r.thruster_saturation_fraction),
            rigid: m.rigid.clone(),
            comms: m.comms.clone(),
            bridge: m.bridge.clone(),
            assertions,
            separation: self.separation(),
            counters: SafetyCounters {
                actuator_limit_steps: m.actuator_limit_steps,
                speed_limited_ticks: m.speed_limited_ticks,
                ..m.monitor.counters()
            },
        }
    }
}
