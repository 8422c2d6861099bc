//! The run loop of the ideal plant: adaptive dopri5 with events, or fixed-step euler / rk4.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use shoal_core::{Quat, Vec3};
use shoal_law::{ConsensusLaw, CostTerms, LawError, ObstacleField};
use shoal_scenario::{Integrator, PlantKind, Scenario};

use crate::dopri::{Dopri5, StepError};
use crate::monitor::Monitor;
use crate::record::Trajectory;
use crate::summary::{
    self, AssertionResult, BridgeSummary, Certificate, CommsSummary, ConsensusSummary, GraphSummary, RigidSummary,
    SafetyCounters, SeparationSummary, Summary, Verdict, Violation,
};

mod rigid;

/// A run's output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// What the run was asked cannot be done (e.g. an external controller on the ideal plant).
    #[error("{0}")]
    Unsupported(String),
    /// The rigid plant could not be built (a scenario that validated should never cause this).
    #[error("cannot build the rigid plant: {0}")]
    Plant(String),
    /// Creating or writing a file of the run directory failed.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// A live view of a run: simulated time, positions, attitudes.
pub type Observer<'a> = dyn FnMut(f64, &[Vec3], &[Quat]) + 'a;

/// How to run a scenario.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Run directory for `summary.json` and `trajectory.csv` (none: nothing is written).
    pub out_dir: Option<PathBuf>,
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    /// Set to stop the run early; the summary then says "interrupted".
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Called after every step with the simulated time reached.
    pub progress: Option<&'a mut dyn FnMut(f64)>,
    /// An external controller for the scenario's `[bridge] external` vehicles (rigid plant).
    pub external: Option<&'a mut dyn crate::external::External>,
    /// Called with the fleet's poses (time, positions, attitudes) after every step and at the
    /// end: a live view of the run (e.g. a video), independent of the output rate.
    pub observer: Option<&'a mut Observer<'a>>,
}

/// Interior points per dopri5 step at which clearance and zone boundaries are sampled.
const INTERIOR: usize = 8;
/// Summary checkpoints per run (a killed run leaves the last one, marked interrupted).
const CHECKPOINTS: f64 = 20.0;

struct Ctx<'s, 'o> {
    s: &'s Scenario,
    law: ConsensusLaw,
    monitor: Monitor,
    ids: Vec<String>,
    traj: Option<Trajectory>,
    mcap: Option<crate::mcap_log::McapLog>,
    traj_path: PathBuf,
    summary_path: Option<PathBuf>,
    seed: u64,
    interrupt: Option<Arc<AtomicBool>>,
    progress: Option<&'o mut dyn FnMut(f64)>,
    external: Option<&'o mut dyn crate::external::External>,
    observer: Option<&'o mut Observer<'o>>,
    bridge: Option<BridgeSummary>,
    started: Instant,
    sample_k: u64,
    last_sample_t: f64,
    next_checkpoint: f64,
    steps: u64,
    rejected: u64,
    evaluations: u64,
    v0: Option<f64>,
    v_jumps: f64,
    h_negative: bool,
    stop_reason: String,
    interrupted: bool,
    t: f64,
    x: Vec<Vec3>,
    j: [f64; 3],
    max_command: f64,
    /// Vehicle physics steps with a saturated thruster; vehicle ticks clipped by the speed limit.
    actuator_limit_steps: u64,
    speed_limited_ticks: u64,
    fixed_step: Option<f64>,
    max_step_move: f64,
    rigid: Option<RigidSummary>,
    /// Acoustic link figures (rigid plant with acoustic comms).
    comms: Option<CommsSummary>,
    /// λ2 of the (fixed) graph, computed once: it costs O(n³) for a large dense fleet.
    lambda2: Option<shoal_law::Lambda2>,
    /// The obstacles as the law sees them (radii inflated by `law.inflate`).
    law_obstacles: Vec<shoal_core::Obstacle>,
    // scratch
    u: Vec<Vec3>,
    quat: Vec<Quat>,
}

fn unpack(y: &[f64], x: &mut [Vec3]) {
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = Vec3::new(y[3 * i], y[3 * i + 1], y[3 * i + 2]);
    }
}

impl Ctx<'_, '_> {
    fn io<T>(&self, path: &Path, r: std::io::Result<T>) -> Result<T, SimError> {
        r.map_err(|source| SimError::Output { path: path.to_path_buf(), source })
    }

    fn sample_time(&self, k: u64) -> f64 {
        k as f64 / self.s.output_rate_hz
    }

    /// Rows of the ideal plant: level attitude, velocity = command, no thrust.
    fn write_rows(&mut self, t: f64, x: &[Vec3], u: &[Vec3]) -> Result<(), SimError> {
        let (q, zero) = (std::mem::take(&mut self.quat), vec![0.0; x.len()]);
        let r = self.write_full_rows(t, x, &q, u, u, &zero, &vec![false; x.len()]);
        self.quat = q;
        r
    }

    fn write_full_rows(
        &mut self,
        t: f64,
        x: &[Vec3],
        q: &[Quat],
        v: &[Vec3],
        u: &[Vec3],
        thrust: &[f64],
        saturated: &[bool],
    ) -> Result<(), SimError> {
        // The paths are built only for an error: this runs at every output sample.
        if let Some(tr) = self.traj.as_mut() {
            tr.rows(t, &self.ids, x, q, v, u, thrust, saturated)
                .map_err(|source| SimError::Output { path: self.traj_path.clone(), source })?;
        }
        if let Some(m) = self.mcap.as_mut() {
            m.rows(t, &self.ids, x, q)
                .map_err(|source| SimError::Output { path: self.traj_path.with_extension("mcap"), source })?;
        }
        self.last_sample_t = t;
        Ok(())
    }

    /// Law at `x` for output and h; zeros if the law is undefined there.
    fn law_at(&mut self, x: &[Vec3], field: &ObstacleField) -> Option<CostTerms> {
        self.evaluations += 1;
        match self.law.evaluate(x, field, Some(&mut self.u)) {
            Ok(t) => {
                let fastest = self.u.iter().map(|u| u.norm()).fold(0.0, f64::max);
                self.max_command = self.max_command.max(fastest);
                Some(t)
            }
            Err(_) => {
                self.u.iter_mut().for_each(|u| *u = Vec3::zeros());
                None
            }
        }
    }

    fn note_terms(&mut self, terms: &CostTerms) {
        if terms.h < 0.0 {
            self.h_negative = true;
        }
    }

    /// Hands the current poses to the observer (the ideal plant's attitudes are the headings).
    fn observe(&mut self) {
        if let Some(o) = self.observer.as_mut() {
            let q = if self.s.plant == PlantKind::Rigid { &self.monitor.attitudes } else { &self.quat };
            o(self.t, &self.x, q);
        }
    }

    fn tick(&mut self) -> Result<bool, SimError> {
        if let Some(p) = self.progress.as_mut() {
            p(self.t);
        }
        self.observe();
        if self.t >= self.next_checkpoint {
            self.next_checkpoint += self.s.duration / CHECKPOINTS;
            self.checkpoint()?;
        }
        if self.interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
            self.interrupted = true;
            self.stop_reason = "interrupted by the user (SIGINT) before the end".into();
            return Ok(true);
        }
        Ok(false)
    }

    fn checkpoint(&mut self) -> Result<(), SimError> {
        if let Some(tr) = self.traj.as_mut() {
            let r = tr.flush();
            let path = self.traj_path.clone();
            self.io(&path, r)?;
        }
        if let Some(p) = self.summary_path.clone() {
            let mut s = self.summary(Verdict::Interrupted);
            s.stop_reason = format!("still running at t = {} s (or killed there)", self.t);
            let r = summary::write_atomic(&p, &s);
            self.io(&p, r)?;
        }
        Ok(())
    }

    /// Plain-language warnings about figures that should not be trusted as they stand.
    fn warnings(&self, certificate_gap: Option<f64>) -> Vec<String> {
        let mut w = Vec::new();
        if let Some(h) = self.fixed_step {
            let r_min = self.s.obstacles.iter().map(|o| o.collision_radius).fold(f64::INFINITY, f64::min);
            if self.max_step_move > r_min {
                w.push(format!(
                    "a single {h} s step moved a vehicle {:.3} m, more than the smallest collision radius ({r_min} m): \
                     a step can jump over a collision zone without landing in it; use a smaller step-s or dopri5",
                    self.max_step_move
                ));
            }
        }
        if self.s.plant == PlantKind::Ideal && !self.s.environment.still_water() {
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
        let a = &self.s.assertions;
        let obstacles = self.monitor.obstacle_summaries();
        let min_of = |f: fn(&summary::ObstacleSummary) -> Option<f64>| {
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
        let ttc = if spread <= self.s.consensus.tolerance { self.monitor.gathered_since } else { None };
        push("max-time-to-consensus-s", a.max_time_to_consensus, ttc, false);
        push("max-final-spread-m", a.max_final_spread, Some(spread), false);
        let sat = self.rigid.as_ref().map_or(0.0, |r| r.thruster_saturation_fraction);
        push("max-saturation-fraction", a.max_saturation_fraction, Some(sat), false);
        if a.no_contacts {
            let contacts = self.monitor.violations.iter().filter(|v| v.kind == "contact").count();
            push("no-contacts", Some(0.0), Some(contacts as f64), false);
        }
        if a.no_separation_violations {
            let n = self.monitor.violations.iter().filter(|v| v.kind == "separation").count();
            push("no-separation-violations", Some(0.0), Some(n as f64), false);
        }
        out
    }

    fn summary(&self, verdict: Verdict) -> Summary {
        let s = self.s;
        let (spread, point) = self.monitor.spread(&self.x);
        let lambda2 = self.lambda2;
        let field = ObstacleField::active_at(&self.law_obstacles, self.t);
        let certificate = self.v0.map(|v0| {
            let v_end = self.law.cost_terms(&self.x, &field).map(|t| t.v).ok();
            let j = self.j[0] + self.j[1] + self.j[2];
            let budget = v0 + self.v_jumps;
            let gap = v_end
                .map(|v_end| (j - (budget - v_end)).abs() / budget.abs().max(f64::MIN_POSITIVE))
                .filter(|g| g.is_finite());
            let (h_min, h_t, h_i) = self.monitor.h_min;
            Certificate {
                j,
                j1: self.j[0],
                j2: self.j[1],
                j3: self.j[2],
                v0,
                v_end,
                v_jumps: self.v_jumps,
                gap_rel: gap,
                h_min: if h_min.is_finite() { h_min } else { 0.0 },
                h_min_t: h_t,
                h_min_vehicle: self.monitor.vehicle_id(h_i).to_string(),
                h_nonnegative: !self.h_negative,
            }
        });
        let assertions = self.assertions(spread);
        let verdict =
            if verdict == Verdict::Pass && assertions.iter().any(|a| !a.pass) { Verdict::Fail } else { verdict };
        let time_to_consensus_s = if spread <= s.consensus.tolerance { self.monitor.gathered_since } else { None };
        Summary {
            shoal_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: s.name.clone(),
            scenario_file: s.source.display().to_string(),
            plant: s.plant.name().to_string(),
            integrator: match s.plant {
                PlantKind::Ideal => s.integrator.name().to_string(),
                PlantKind::Rigid => "rapier-symplectic-euler".to_string(),
            },
            seed: self.seed,
            verdict,
            stop_reason: self.stop_reason.clone(),
            duration_s: self.t,
            requested_duration_s: s.duration,
            steps: self.steps,
            rejected_steps: self.rejected,
            law_evaluations: self.evaluations,
            wall_s: self.started.elapsed().as_secs_f64(),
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
            obstacles: self.monitor.obstacle_summaries(),
            violations: self.monitor.violations.clone(),
            zone_events: self.monitor.events.clone(),
            zone_events_dropped: self.monitor.events_dropped,
            max_command_m_s: self.max_command,
            warnings: self.warnings(certificate.as_ref().and_then(|c| c.gap_rel)),
            certificate,
            saturation_fraction: self.rigid.as_ref().map_or(0.0, |r| r.thruster_saturation_fraction),
            rigid: self.rigid.clone(),
            comms: self.comms.clone(),
            bridge: self.bridge.clone(),
            assertions,
            separation: s.min_separation.map(|m| {
                let c = self.monitor.closest_pair();
                SeparationSummary {
                    min_separation_m: m,
                    closest_m: c.map(|c| c.0),
                    closest_t_s: c.map(|c| c.1),
                    closest_pair: c.map(|c| [self.ids[c.2].clone(), self.ids[c.3].clone()]),
                    too_close_samples: self.monitor.counters().too_close_samples,
                }
            }),
            counters: SafetyCounters {
                actuator_limit_steps: self.actuator_limit_steps,
                speed_limited_ticks: self.speed_limited_ticks,
                ..self.monitor.counters()
            },
        }
    }

    /// Rebuilds the obstacle field at an appear time and accounts for the jump of V.
    /// Returns false if a vehicle is inside the new obstacle's collision zone.
    fn appear(&mut self, t: f64, old: &ObstacleField) -> (ObstacleField, bool) {
        let new = ObstacleField::active_at(&self.law_obstacles, t);
        let before = self.law.cost_terms(&self.x, old).map(|c| c.v);
        let after = self.law.cost_terms(&self.x, &new).map(|c| c.v);
        if let (Ok(a), Ok(b)) = (before, after) {
            self.v_jumps += b - a;
        }
        let x = self.x.clone();
        let terms = self.law_at(&x, &new);
        let inside = self.monitor.observe(t, &x, terms.as_ref());
        if inside {
            self.stop_reason = format!("an obstacle appeared at t = {t} s over a vehicle (see violations)");
        }
        (new, !inside)
    }

    /// Records that the law could not be evaluated: at a position the vehicle occupies
    /// (`kind` "point") or at an intermediate RK4 stage (`kind` "stage", a point the vehicle
    /// never occupied but that the scheme needs, so the run cannot go on).
    fn law_violation(&mut self, t: f64, e: LawError, at: &str, kind: &str) {
        let LawError::InsideCollisionZone { vehicle, obstacle, distance, radius } = e;
        let (vid, oid) = (
            self.ids.get(vehicle).cloned().unwrap_or_default(),
            self.s.obstacles.get(obstacle).map(|o| o.id.to_string()).unwrap_or_default(),
        );
        // With an inflated barrier the law fails at r + inflation: the point may still be
        // outside the true collision zone, and then it is the hull margin that was breached
        // (the judge says separately whether the hull itself touched).
        let true_r = radius - self.s.law_inflation;
        let (kind, depth) = if self.s.law_inflation > 0.0 && distance > true_r {
            ("margin", radius - distance)
        } else {
            (kind, true_r - distance)
        };
        self.monitor.violations.push(Violation {
            t,
            vehicle: vid.clone(),
            obstacle: oid.clone(),
            kind: kind.into(),
            depth_m: depth,
            between_samples: false,
        });
        self.stop_reason =
            format!("{at}: vehicle {vid} inside the collision zone of {oid} at t = {t} s; the law is undefined there");
    }
}

/// Runs a scenario on its plant (ideal or rigid) and returns its summary (also written to the
/// run directory when one is given). The returned verdict is never `Interrupted` unless the
/// interrupt flag was raised.
pub fn run(s: &Scenario, opts: RunOptions<'_>) -> Result<Summary, SimError> {
    if opts.external.is_some() && s.plant == PlantKind::Ideal {
        return Err(SimError::Unsupported(
            "an external controller flies the rigid plant (its commands are tracked by the autopilot); run with --plant rigid".into(),
        ));
    }
    let n = s.vehicles.len();
    let mut ctx = Ctx {
        s,
        law: ConsensusLaw::new(s.law, s.graph.clone(), Some(s.offsets())),
        monitor: Monitor::new(s),
        ids: s.vehicles.iter().map(|v| v.id.to_string()).collect(),
        traj: None,
        mcap: None,
        traj_path: PathBuf::new(),
        summary_path: None,
        seed: opts.seed.unwrap_or(s.seed),
        interrupt: opts.interrupt,
        progress: opts.progress,
        external: opts.external,
        observer: opts.observer,
        bridge: None,
        started: Instant::now(),
        sample_k: 0,
        last_sample_t: f64::NAN,
        next_checkpoint: 0.0,
        steps: 0,
        rejected: 0,
        evaluations: 0,
        v0: None,
        v_jumps: 0.0,
        h_negative: false,
        stop_reason: String::new(),
        interrupted: false,
        t: 0.0,
        x: s.initial_positions(),
        j: [0.0; 3],
        max_command: 0.0,
        actuator_limit_steps: 0,
        speed_limited_ticks: 0,
        fixed_step: match s.integrator {
            Integrator::Euler { step } | Integrator::Rk4 { step } => Some(step),
            Integrator::Dopri5 { .. } => None,
        },
        max_step_move: 0.0,
        rigid: None,
        comms: None,
        lambda2: s.graph.algebraic_connectivity(),
        law_obstacles: s.law_obstacles(),
        u: vec![Vec3::zeros(); n],
        quat: s.vehicles.iter().map(|v| Quat::from_euler_angles(0.0, 0.0, v.heading)).collect(),
    };
    if let Some(dir) = &opts.out_dir {
        ctx.io(dir, std::fs::create_dir_all(dir))?;
        ctx.traj_path = dir.join("trajectory.csv");
        let tr = Trajectory::create(&ctx.traj_path);
        ctx.traj = Some(ctx.io(&ctx.traj_path.clone(), tr)?);
        if s.output_mcap {
            let path = dir.join("trajectory.mcap");
            let hulls = s.vehicles.iter().map(|v| v.model.hull.clone()).collect();
            let m = crate::mcap_log::McapLog::create(&path, hulls, s.obstacles.clone());
            ctx.mcap = Some(ctx.io(&path, m)?);
        }
        ctx.summary_path = Some(dir.join("summary.json"));
        ctx.stop_reason = "started".into();
        ctx.checkpoint()?;
    }
    ctx.next_checkpoint = s.duration / CHECKPOINTS;

    let field0 = ObstacleField::active_at(&ctx.law_obstacles, 0.0);
    // The observer sees the start, then every step, then the end.
    ctx.observe();
    match s.plant {
        PlantKind::Ideal => {
            // t = 0: V(X0), first observation and first rows.
            let x0 = ctx.x.clone();
            let terms0 = ctx.law_at(&x0, &field0);
            ctx.v0 = terms0.map(|t| t.v);
            if let Some(t) = &terms0 {
                ctx.note_terms(t);
            }
            ctx.monitor.observe(0.0, &x0, terms0.as_ref());
            let u0 = ctx.u.clone();
            ctx.write_rows(0.0, &x0, &u0)?;
            ctx.sample_k = 1;
            match s.integrator {
                Integrator::Dopri5 { rtol, atol, max_step } => run_dopri(&mut ctx, field0, rtol, atol, max_step)?,
                Integrator::Euler { step } => run_fixed(&mut ctx, field0, step, false)?,
                Integrator::Rk4 { step } => run_fixed(&mut ctx, field0, step, true)?,
            }
            // Final row if the end is not on the sampling grid.
            if ctx.last_sample_t != ctx.t {
                let x = ctx.x.clone();
                let field = ObstacleField::active_at(&ctx.law_obstacles, ctx.t);
                ctx.law_at(&x, &field);
                let u = ctx.u.clone();
                ctx.write_rows(ctx.t, &x, &u)?;
            }
        }
        PlantKind::Rigid => {
            ctx.fixed_step = None;
            rigid::run_rigid(&mut ctx, field0)?;
        }
    }
    ctx.observe();
    let verdict = if ctx.interrupted {
        Verdict::Interrupted
    } else if ctx.monitor.violations.is_empty() {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    if ctx.stop_reason.is_empty() || ctx.stop_reason == "started" {
        ctx.stop_reason = format!("reached duration-s = {} s", s.duration);
    }
    if let Some(tr) = ctx.traj.as_mut() {
        let r = tr.flush();
        let p = ctx.traj_path.clone();
        ctx.io(&p, r)?;
    }
    if let Some(m) = ctx.mcap.as_mut() {
        let r = m.finish();
        let p = ctx.traj_path.with_extension("mcap");
        ctx.io(&p, r)?;
    }
    let summary = ctx.summary(verdict);
    if let Some(p) = &ctx.summary_path {
        ctx.io(p, summary::write_atomic(p, &summary))?;
    }
    Ok(summary)
}

/// Appear times strictly inside (0, duration), sorted, deduplicated.
fn appear_times(s: &Scenario) -> Vec<f64> {
    let mut v: Vec<f64> = s.obstacles.iter().map(|o| o.appear_at).filter(|&t| t > 0.0 && t < s.duration).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn sign_changed(a: f64, b: f64) -> bool {
    (a > 0.0) != (b > 0.0)
}

fn run_dopri(
    ctx: &mut Ctx<'_, '_>,
    mut field: ObstacleField,
    rtol: f64,
    atol: f64,
    max_step: f64,
) -> Result<(), SimError> {
    let s = ctx.s;
    let n = s.vehicles.len();
    let dim = 3 * n + 3;
    let mut stepper = Dopri5::new(dim, rtol, atol, max_step);
    let mut y = vec![0.0; dim];
    for (i, p) in ctx.x.iter().enumerate() {
        y[3 * i..3 * i + 3].copy_from_slice(p.as_slice());
    }
    stepper.reset(0.0, &y);
    let mut appear = appear_times(s).into_iter().peekable();
    let mut b_prev = Vec::new();
    let mut b_cur = Vec::new();
    let mut xs = vec![Vec3::zeros(); n];
    let mut ys = vec![0.0; dim];
    ctx.monitor.boundary_values(0.0, &ctx.x, &mut b_prev);
    let eps_t = 1e-12 * s.duration.max(1.0);
    // Scratch for the right-hand side.
    let mut rx = vec![Vec3::zeros(); n];
    let mut ru = vec![Vec3::zeros(); n];

    loop {
        if ctx.tick()? {
            return Ok(());
        }
        let t = stepper.t();
        let mut t_limit = s.duration;
        if let Some(&ta) = appear.peek() {
            t_limit = t_limit.min(ta);
        }
        let stop_at = if s.consensus.stop { ctx.monitor.gathered_since.map(|g| g + s.consensus.hold) } else { None };
        if let Some(ts) = stop_at {
            t_limit = t_limit.min(ts.max(t));
        }
        if t >= t_limit - eps_t {
            if stop_at.is_some_and(|ts| t >= ts - eps_t) {
                ctx.stop_reason = format!(
                    "consensus: spread stayed under {} m for {} s (from t = {} s)",
                    s.consensus.tolerance,
                    s.consensus.hold,
                    ctx.monitor.gathered_since.unwrap_or(t)
                );
                return Ok(());
            }
            if t >= s.duration - eps_t {
                return Ok(());
            }
            // An obstacle appears now (at exactly its appear time, whatever rounding did to t).
            let ta = appear.next().unwrap_or(t);
            let (new, ok) = ctx.appear(ta, &field);
            field = new;
            if !ok {
                return Ok(());
            }
            stepper.reset(t, stepper.y().to_vec().as_slice());
            ctx.monitor.boundary_values(t, &ctx.x, &mut b_prev);
            continue;
        }

        let law = &ctx.law;
        let fref = &field;
        let mut rhs = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), LawError> {
            unpack(y, &mut rx);
            let terms = law.evaluate(&rx, fref, Some(&mut ru))?;
            for (i, u) in ru.iter().enumerate() {
                dy[3 * i..3 * i + 3].copy_from_slice(u.as_slice());
            }
            dy[3 * n] = terms.effort_rate;
            dy[3 * n + 1] = terms.consensus_rate;
            dy[3 * n + 2] = terms.h;
            Ok(())
        };
        let evals_before = stepper.evaluations;
        let result = stepper.step(&mut rhs, t_limit);
        ctx.evaluations += stepper.evaluations - evals_before;
        ctx.steps = stepper.accepted;
        ctx.rejected = stepper.rejected;
        match result {
            Ok(()) => {}
            Err(StepError::Rhs(e)) => {
                ctx.law_violation(t, e, "dopri5", "point");
                return Ok(());
            }
            Err(StepError::StepUnderflow { t: tu, last }) => {
                match last {
                    Some(e) => ctx.law_violation(tu, e, "dopri5 step underflow at a collision-zone boundary", "point"),
                    None => ctx.stop_reason = format!("dopri5 step size underflow at t = {tu} s"),
                }
                return Ok(());
            }
        }
        let (t0, t1) = (stepper.t_prev(), stepper.t());

        // Look for zone-boundary and consensus crossings at interior points of the step. Only
        // steps that may bring a vehicle near a zone are sampled inside: a vehicle moves at most
        // about h·max|u| in a step, and 2·h·max(|u(t0)|, |u(t1)|) is a generous bound on that.
        let vmax =
            |d: &[f64]| (0..n).map(|i| Vec3::new(d[3 * i], d[3 * i + 1], d[3 * i + 2]).norm()).fold(0.0, f64::max);
        let reach = 2.0 * (t1 - t0) * vmax(stepper.dy()).max(vmax(stepper.dy_prev()));
        unpack(stepper.y(), &mut xs);
        let samples = if ctx.monitor.near_any_zone(t1, &ctx.x, &xs, reach) { INTERIOR } else { 1 };
        let mut end = t1;
        let mut event = false;
        let mut t_lo = t0;
        for k in 1..=samples {
            let tk = if k == samples { t1 } else { t0 + (t1 - t0) * k as f64 / samples as f64 };
            stepper.dense(tk, &mut ys);
            unpack(&ys, &mut xs);
            ctx.monitor.boundary_values(tk, &xs, &mut b_cur);
            if k < samples {
                ctx.monitor.clearance(tk, &xs);
            }
            if !b_prev.iter().zip(&b_cur).any(|(a, b)| sign_changed(*a, *b)) {
                t_lo = tk;
                continue;
            }
            let changed: Vec<usize> = (0..b_cur.len()).filter(|&c| sign_changed(b_prev[c], b_cur[c])).collect();
            if !changed.is_empty() {
                // Bisect each changed function on [t_lo, tk]; keep the earliest crossing.
                let mut best = tk;
                for &c in &changed {
                    let (mut a, mut b) = (t_lo, tk);
                    for _ in 0..60 {
                        let m = 0.5 * (a + b);
                        if m <= a || m >= b {
                            break;
                        }
                        stepper.dense(m, &mut ys);
                        unpack(&ys, &mut xs);
                        if sign_changed(b_prev[c], ctx.monitor.boundary_value(c, m, &xs)) {
                            b = m;
                        } else {
                            a = m;
                        }
                    }
                    best = best.min(b);
                }
                end = best;
                event = end < t1;
                break;
            }
            t_lo = tk;
        }

        // Output samples in (t0, end].
        loop {
            let ts = ctx.sample_time(ctx.sample_k);
            if ts > end + eps_t {
                break;
            }
            stepper.dense(ts, &mut ys);
            unpack(&ys, &mut xs);
            let terms = ctx.law_at(&xs, &field);
            if let Some(tt) = &terms {
                ctx.note_terms(tt);
            }
            ctx.monitor.observe(ts.min(end), &xs, terms.as_ref());
            let u = ctx.u.clone();
            ctx.write_rows(ts, &xs, &u)?;
            ctx.sample_k += 1;
        }

        // The state at the end of the (possibly truncated) step.
        if event {
            stepper.dense(end, &mut ys);
            stepper.reset(end, &ys);
        } else {
            ys.copy_from_slice(stepper.y());
        }
        unpack(&ys, &mut xs);
        ctx.t = end;
        ctx.x.copy_from_slice(&xs);
        ctx.j = [ys[3 * n], ys[3 * n + 1], ys[3 * n + 2]];
        let terms = ctx.law_at(&xs, &field);
        if let Some(tt) = &terms {
            ctx.note_terms(tt);
        }
        let inside = ctx.monitor.observe(end, &xs, terms.as_ref());
        ctx.monitor.boundary_values(end, &xs, &mut b_prev);
        if inside {
            // A step ends exactly at each appear time, where the new obstacle already counts.
            ctx.stop_reason = if appear.peek().is_some_and(|&ta| end >= ta - eps_t) {
                format!("an obstacle appeared at t = {end} s over a vehicle (see violations)")
            } else {
                format!("a vehicle entered a collision zone at t = {end} s (see violations)")
            };
            return Ok(());
        }
    }
}

fn run_fixed(ctx: &mut Ctx<'_, '_>, mut field: ObstacleField, h: f64, rk4: bool) -> Result<(), SimError> {
    let s = ctx.s;
    let n = s.vehicles.len();
    let steps = (s.duration / h - 1e-9).ceil().max(1.0) as u64;
    let appear = appear_times(s);
    let mut next_appear = 0;
    let mut k_stage: [Vec<Vec3>; 4] = std::array::from_fn(|_| vec![Vec3::zeros(); n]);
    let mut rates = [[0.0f64; 3]; 4];
    let mut xs = vec![Vec3::zeros(); n];
    let (mut x, mut xn) = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
    // The law at the step's start state was already evaluated at the end of the previous step
    // (for the monitor and the rows): reuse it (ctx.u holds U there) instead of evaluating again.
    let mut cached: Option<[f64; 3]> = None;
    for k in 0..steps {
        if ctx.tick()? {
            return Ok(());
        }
        let t = ctx.t;
        let t_next = ((k + 1) as f64 * h).min(s.duration);
        let dt = t_next - t;
        x.copy_from_slice(&ctx.x);
        let stage = |law: &ConsensusLaw, x: &[Vec3], out: &mut [Vec3]| {
            law.evaluate(x, &field, Some(out)).map(|t| [t.effort_rate, t.consensus_rate, t.h])
        };
        let r = match cached.take() {
            Some(r) => {
                k_stage[0].copy_from_slice(&ctx.u);
                Ok(r)
            }
            None => {
                ctx.evaluations += 1;
                stage(&ctx.law, &x, &mut k_stage[0])
            }
        };
        match r {
            Ok(r) => rates[0] = r,
            Err(e) => {
                ctx.law_violation(t, e, "euler/rk4 step", "point");
                return Ok(());
            }
        }
        if rk4 {
            for (st, c) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
                for i in 0..n {
                    xs[i] = x[i] + c * dt * k_stage[st - 1][i];
                }
                let (head, tail) = k_stage.split_at_mut(st);
                let _ = head;
                let r = stage(&ctx.law, &xs, &mut tail[0]);
                ctx.evaluations += 1;
                match r {
                    Ok(r) => rates[st] = r,
                    Err(e) => {
                        ctx.law_violation(t + c * dt, e, "rk4 stage", "stage");
                        return Ok(());
                    }
                }
            }
            for i in 0..n {
                ctx.x[i] =
                    x[i] + dt / 6.0 * (k_stage[0][i] + 2.0 * k_stage[1][i] + 2.0 * k_stage[2][i] + k_stage[3][i]);
            }
            for c in 0..3 {
                ctx.j[c] += dt / 6.0 * (rates[0][c] + 2.0 * rates[1][c] + 2.0 * rates[2][c] + rates[3][c]);
            }
        } else {
            for i in 0..n {
                ctx.x[i] = x[i] + dt * k_stage[0][i];
            }
            for c in 0..3 {
                ctx.j[c] += dt * rates[0][c];
            }
        }
        let moved = x.iter().zip(&ctx.x).map(|(a, b)| (b - a).norm()).fold(0.0, f64::max);
        ctx.max_step_move = ctx.max_step_move.max(moved);
        ctx.t = t_next;
        ctx.steps += 1;
        // Obstacles appear at the first step time at or after their appear time.
        let mut appeared = false;
        while next_appear < appear.len() && appear[next_appear] <= t_next {
            next_appear += 1;
            appeared = true;
        }
        xn.copy_from_slice(&ctx.x);
        if appeared {
            let (new, ok) = ctx.appear(t_next, &field);
            field = new;
            if !ok {
                return Ok(());
            }
        } else {
            let terms = ctx.law_at(&xn, &field);
            if let Some(tt) = &terms {
                ctx.note_terms(tt);
            }
            cached = terms.map(|t| [t.effort_rate, t.consensus_rate, t.h]);
            if ctx.monitor.observe(t_next, &xn, terms.as_ref()) {
                ctx.stop_reason = format!(
                    "a {} step of {h} s landed inside a collision zone at t = {t_next} s (see violations); the law is undefined there",
                    if rk4 { "rk4" } else { "euler" }
                );
                return Ok(());
            }
        }
        if t_next >= ctx.sample_time(ctx.sample_k) - 1e-9 * h {
            while ctx.sample_time(ctx.sample_k) <= t_next + 1e-9 * h {
                ctx.sample_k += 1;
            }
            // ctx.u already holds the law at xn (from the observation above or the appear).
            let u = ctx.u.clone();
            ctx.write_rows(t_next, &xn, &u)?;
        }
        if let Some(g) =
            ctx.monitor.gathered_since.filter(|g| s.consensus.stop && t_next - g >= s.consensus.hold - 1e-9 * h)
        {
            ctx.stop_reason = format!(
                "consensus: spread stayed under {} m for {} s (from t = {g} s)",
                s.consensus.tolerance, s.consensus.hold
            );
            return Ok(());
        }
    }
    Ok(())
}
