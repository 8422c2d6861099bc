//! One run in progress, in four documented parts: what the run is ([`Setup`]), what it has
//! measured ([`Measured`]), where it writes ([`Sink`]) and who watches it ([`Hooks`]). The loops
//! of both plants share these and the helpers below; each loop keeps its own working state.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use shoal_core::{Obstacle, Quat, Vec3, ViolationKind};
use shoal_law::{ConsensusLaw, CostTerms, Lambda2, LawError, ObstacleField};
use shoal_scenario::{Integrator, PlantKind, Scenario};

use super::{Observer, RunOptions, SimError};
use crate::external::External;
use crate::mcap_log::McapLog;
use crate::monitor::Monitor;
use crate::record::{Sample, ThrusterLog, ThrusterSample, Trajectory};
use crate::summary::{self, BridgeSummary, CommsSummary, RigidSummary, Summary, Verdict, Violation};

/// Wall time between summary checkpoints by default (a killed run leaves the last one, marked
/// interrupted; a run shorter than this writes its summary once, at the end).
pub const CHECKPOINT_EVERY: Duration = Duration::from_secs(2);
/// Steps between looks at the clock for a checkpoint.
const CLOCK_EVERY_STEPS: u32 = 16;

/// What the run is: the scenario and what is derived from it once, before the first step.
pub(super) struct Setup<'s> {
    /// The validated scenario.
    pub s: &'s Scenario,
    /// The law over the scenario's graph, weights and formation offsets.
    pub law: ConsensusLaw,
    /// Vehicle ids, in the scenario's order (the index of every per-vehicle vector).
    pub ids: Vec<String>,
    /// The seed of every random stream (the scenario's, or the override).
    pub seed: u64,
    /// The obstacles as the law sees them (radii inflated by `law.inflate`).
    pub law_obstacles: Vec<Obstacle>,
    /// λ2 of the (fixed) graph, computed once: it costs O(n³) for a large dense fleet.
    pub lambda2: Option<Lambda2>,
    /// The step of euler / rk4 (None for dopri5 and the rigid plant).
    pub fixed_step: Option<f64>,
    /// Each vehicle level at its initial heading: the ideal plant's attitudes.
    pub headings: Vec<Quat>,
    /// Wall-clock start, for `wall_s` only (the loops never read a clock).
    pub started: Instant,
}

/// What the run has measured so far: the state reached and every figure of the summary.
pub(super) struct Measured {
    /// The judge's findings, zone events, spread and h (shoal-safety behind it).
    pub monitor: Monitor,
    /// Simulated time reached, s.
    pub t: f64,
    /// Positions reached, m.
    pub x: Vec<Vec3>,
    /// The law's command at the last state it was evaluated at (the ideal plant's rows), m/s.
    pub u: Vec<Vec3>,
    /// The certificate's integrals J1, J2, J3 (ideal plant).
    pub j: [f64; 3],
    /// V(X0) (None when the law is undefined at the start; always None on the rigid plant).
    pub v0: Option<f64>,
    /// Sum of the jumps of V when obstacles appeared.
    pub v_jumps: f64,
    /// Whether h < 0 was seen at an evaluated state.
    pub h_negative: bool,
    /// Accepted steps (integrator or physics).
    pub steps: u64,
    /// Rejected dopri5 steps.
    pub rejected: u64,
    /// Law evaluations.
    pub evaluations: u64,
    /// Largest |u_i| seen, m/s.
    pub max_command: f64,
    /// Vehicle physics steps with a saturated thruster.
    pub actuator_limit_steps: u64,
    /// Vehicle control ticks clipped by the speed limit.
    pub speed_limited_ticks: u64,
    /// Largest distance a vehicle moved in one fixed step, m (the warning about jumped zones).
    pub max_step_move: f64,
    /// Rigid-plant figures (kept current at checkpoints and at the end).
    pub rigid: Option<RigidSummary>,
    /// Acoustic link figures (rigid plant with acoustic comms).
    pub comms: Option<CommsSummary>,
    /// What the external controller did.
    pub bridge: Option<BridgeSummary>,
    /// Why the run ended (empty until a loop or a stop says why; "reached duration-s" then).
    pub stop_reason: String,
    /// The interrupt flag ended the run.
    pub interrupted: bool,
    /// A non-finite number reached an output (or the integrator could not advance): a
    /// "diverged" violation is recorded and the run ends at the next tick.
    pub diverged: bool,
}

/// Where the run writes: the run directory's files and the output grid k / rate-hz.
pub(super) struct Sink {
    traj: Option<Trajectory>,
    mcap: Option<McapLog>,
    thrusters: Option<ThrusterLog>,
    traj_path: PathBuf,
    summary_path: Option<PathBuf>,
    rate_hz: f64,
    /// Index of the next output sample.
    pub sample_k: u64,
    /// Time of the last rows written (NaN before the first).
    pub last_sample_t: f64,
    /// Wall time between summary checkpoints.
    checkpoint_every: Duration,
    /// When the last checkpoint was written (or the run started).
    last_checkpoint: Instant,
    /// Steps until the clock is read again.
    clock_in: u32,
    /// A checkpoint is due (set by [`Sink::checkpoint_due`], cleared when it is written).
    due: bool,
}

/// Who watches the run and may stop it.
pub(super) struct Hooks<'o> {
    interrupt: Option<Arc<AtomicBool>>,
    progress: Option<&'o mut dyn FnMut(f64)>,
    observer: Option<&'o mut Observer<'o>>,
    /// The external controller (the rigid loop takes it).
    pub external: Option<&'o mut dyn External>,
}

/// One run in progress.
pub(super) struct Ctx<'s, 'o> {
    pub setup: Setup<'s>,
    pub measured: Measured,
    pub out: Sink,
    pub hooks: Hooks<'o>,
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T, SimError> {
    r.map_err(|source| SimError::Output { path: path.to_path_buf(), source })
}

impl Sink {
    /// Opens the run directory's files (none without a directory).
    fn open(s: &Scenario, dir: Option<&Path>, checkpoint_every: Duration) -> Result<Self, SimError> {
        let mut sink = Sink {
            traj: None,
            mcap: None,
            thrusters: None,
            traj_path: PathBuf::new(),
            summary_path: None,
            rate_hz: s.output_rate_hz,
            sample_k: 0,
            last_sample_t: f64::NAN,
            checkpoint_every,
            last_checkpoint: Instant::now(),
            clock_in: CLOCK_EVERY_STEPS,
            due: false,
        };
        let Some(dir) = dir else { return Ok(sink) };
        io(dir, std::fs::create_dir_all(dir))?;
        // What an earlier run left here would pass for this run's where this one does not
        // write it (trajectory.mcap without [output] mcap): the optional outputs go first, and
        // are made again below when asked for. The summary goes too: until this run's first
        // checkpoint (or its end) there is none, never an earlier run's verdict.
        for name in ["summary.json", "summary.json.tmp", "trajectory.mcap", "thrusters.csv"] {
            let path = dir.join(name);
            io(&path, crate::remove_if_there(&path))?;
        }
        sink.traj_path = dir.join("trajectory.csv");
        sink.traj = Some(io(&sink.traj_path, Trajectory::create(&sink.traj_path))?);
        if s.output_mcap {
            let path = dir.join("trajectory.mcap");
            let hulls = s.vehicles.iter().map(|v| v.model.hull.clone()).collect();
            sink.mcap = Some(io(&path, McapLog::create(&path, hulls, s.obstacles.clone()))?);
        }
        if s.output_thrusters && s.plant == PlantKind::Rigid {
            let path = dir.join("thrusters.csv");
            sink.thrusters = Some(io(&path, ThrusterLog::create(&path))?);
        }
        sink.summary_path = Some(dir.join("summary.json"));
        Ok(sink)
    }

    /// The time of output sample `k`, s.
    pub fn sample_time(&self, k: u64) -> f64 {
        k as f64 / self.rate_hz
    }

    /// Writes one row per vehicle at `t` (trajectory.csv, and trajectory.mcap when asked).
    fn rows(&mut self, t: f64, ids: &[String], r: &Sample<'_>) -> Result<(), SimError> {
        // The paths are built only for an error: this runs at every output sample.
        if let Some(tr) = self.traj.as_mut() {
            tr.rows(t, ids, r).map_err(|source| SimError::Output { path: self.traj_path.clone(), source })?;
        }
        if let Some(m) = self.mcap.as_mut() {
            m.rows(t, ids, r.x, r.q)
                .map_err(|source| SimError::Output { path: self.traj_path.with_extension("mcap"), source })?;
        }
        self.last_sample_t = t;
        Ok(())
    }

    /// Whether a summary checkpoint is due: a run directory, and the checkpoint interval of wall
    /// time passed since the last (the clock is read every few steps only). Called once a step;
    /// the rigid loop refreshes its figures when it says yes. Only when the summary is written
    /// depends on the clock, never what any file says.
    pub fn checkpoint_due(&mut self) -> bool {
        if self.due {
            return true;
        }
        if self.summary_path.is_none() {
            return false;
        }
        self.clock_in -= 1;
        if self.clock_in > 0 {
            return false;
        }
        self.clock_in = CLOCK_EVERY_STEPS;
        self.due = self.last_checkpoint.elapsed() >= self.checkpoint_every;
        self.due
    }

    /// Whether thrusters.csv is being written.
    pub fn wants_thrusters(&self) -> bool {
        self.thrusters.is_some()
    }

    /// Writes vehicle `id`'s thrusters at `t` into thrusters.csv (when asked for).
    pub fn thruster_rows<'a>(
        &mut self,
        t: f64,
        id: &str,
        rows: impl Iterator<Item = ThrusterSample<'a>>,
    ) -> Result<(), SimError> {
        match self.thrusters.as_mut() {
            Some(log) => log
                .rows(t, id, rows)
                .map_err(|source| SimError::Output { path: self.traj_path.with_file_name("thrusters.csv"), source }),
            None => Ok(()),
        }
    }

    /// Flushes trajectory.csv (and thrusters.csv).
    fn flush(&mut self) -> Result<(), SimError> {
        if let Some(log) = self.thrusters.as_mut() {
            io(&self.traj_path.with_file_name("thrusters.csv"), log.flush())?;
        }
        match self.traj.as_mut() {
            Some(tr) => io(&self.traj_path, tr.flush()),
            None => Ok(()),
        }
    }

    /// Flushes trajectory.csv and closes trajectory.mcap.
    pub fn close(&mut self) -> Result<(), SimError> {
        self.flush()?;
        if let Some(m) = self.mcap.as_mut() {
            io(&self.traj_path.with_extension("mcap"), m.finish())?;
        }
        Ok(())
    }

    /// Writes the final summary.json (when there is a run directory).
    pub fn write_summary(&self, summary: &Summary) -> Result<(), SimError> {
        match &self.summary_path {
            Some(p) => io(p, summary::write_atomic(p, summary)),
            None => Ok(()),
        }
    }
}

impl<'s, 'o> Ctx<'s, 'o> {
    /// Sets the run up and opens its directory (an earlier run's summary removed).
    pub fn new(s: &'s Scenario, opts: RunOptions<'o>) -> Result<Self, SimError> {
        let n = s.vehicles.len();
        let law = ConsensusLaw::new(s.law, s.graph.clone(), Some(s.offsets()));
        let monitor = Monitor::new(s);
        // `wall_s` counts from here, as it always has: λ2 (O(n³) for a dense fleet) is part of it.
        let started = Instant::now();
        let setup = Setup {
            s,
            law,
            ids: s.vehicles.iter().map(|v| v.id.to_string()).collect(),
            seed: opts.seed.unwrap_or(s.seed),
            law_obstacles: s.law_obstacles(),
            lambda2: s.graph.algebraic_connectivity(),
            fixed_step: match (s.plant, s.integrator) {
                (PlantKind::Ideal, Integrator::Euler { step } | Integrator::Rk4 { step }) => Some(step),
                _ => None,
            },
            headings: s.vehicles.iter().map(|v| Quat::from_euler_angles(0.0, 0.0, v.heading)).collect(),
            started,
        };
        let measured = Measured {
            monitor,
            t: 0.0,
            x: s.initial_positions(),
            u: vec![Vec3::zeros(); n],
            j: [0.0; 3],
            v0: None,
            v_jumps: 0.0,
            h_negative: false,
            steps: 0,
            rejected: 0,
            evaluations: 0,
            max_command: 0.0,
            actuator_limit_steps: 0,
            speed_limited_ticks: 0,
            max_step_move: 0.0,
            rigid: None,
            comms: None,
            bridge: None,
            stop_reason: String::new(),
            interrupted: false,
            diverged: false,
        };
        let hooks = Hooks {
            interrupt: opts.interrupt,
            progress: opts.progress,
            observer: opts.observer,
            external: opts.external,
        };
        let every = opts.checkpoint_every.unwrap_or(CHECKPOINT_EVERY);
        let out = Sink::open(s, opts.out_dir.as_deref(), every)?;
        Ok(Ctx { setup, measured, out, hooks })
    }

    /// Rows of the ideal plant: level attitude, velocity = command, no thrust.
    pub fn write_rows(&mut self, t: f64, x: &[Vec3], u: &[Vec3]) -> Result<(), SimError> {
        let (zero, none) = (vec![0.0; x.len()], vec![false; x.len()]);
        let headings = std::mem::take(&mut self.setup.headings);
        let r = Sample { x, q: &headings, v: u, u, thrust: &zero, saturated: &none };
        let written = self.write_sample(t, &r);
        self.setup.headings = headings;
        written
    }

    /// Rows of the rigid plant. A non-finite number never reaches a file: the sample is left
    /// out and the run ends as diverged.
    pub fn write_sample(&mut self, t: f64, r: &Sample<'_>) -> Result<(), SimError> {
        if let Some((i, what)) = r.non_finite() {
            self.diverged(t, Some(i), what);
            return Ok(());
        }
        self.out.rows(t, &self.setup.ids, r)
    }

    /// Records that the run diverged at `t`: vehicle `i`'s `what` became non-finite (or, with
    /// no vehicle, the integrator could not advance: `what` says why). The first call counts.
    pub fn diverged(&mut self, t: f64, i: Option<usize>, what: &str) {
        let m = &mut self.measured;
        if m.diverged {
            return;
        }
        m.diverged = true;
        let id = i.and_then(|i| self.setup.ids.get(i)).map_or("", String::as_str);
        m.stop_reason = match i {
            Some(_) => format!("diverged: the {what} of {id} is not finite at t = {} s", summary::round_t(t)),
            None => format!("diverged: {what} at t = {} s", summary::round_t(t)),
        };
        m.monitor.violations.push(Violation::of_run(t, id, ViolationKind::Diverged));
    }

    /// The law at `x` (into `measured.u`) for the rows and h; zeros where it is undefined.
    pub fn law_at(&mut self, x: &[Vec3], field: &ObstacleField) -> Option<CostTerms> {
        let m = &mut self.measured;
        m.evaluations += 1;
        match self.setup.law.evaluate(x, field, Some(&mut m.u)) {
            Ok(t) => {
                let fastest = m.u.iter().map(|u| u.norm()).fold(0.0, f64::max);
                m.max_command = m.max_command.max(fastest);
                Some(t)
            }
            Err(_) => {
                m.u.iter_mut().for_each(|u| *u = Vec3::zeros());
                None
            }
        }
    }

    /// Notes h at an evaluated state (for "h ≥ 0 held").
    pub fn note_terms(&mut self, terms: &CostTerms) {
        if terms.h < 0.0 {
            self.measured.h_negative = true;
        }
    }

    /// Hands the current poses to the observer (the ideal plant's attitudes are the headings).
    pub fn observe(&mut self) {
        if let Some(o) = self.hooks.observer.as_mut() {
            let m = &self.measured;
            let q = if self.setup.s.plant == PlantKind::Rigid { &m.monitor.attitudes } else { &self.setup.headings };
            o(&super::Observation { t: m.t, x: &m.x, q, violations: &m.monitor.violations });
        }
    }

    /// Once a step (the ideal loops call it at the top of each turn, the rigid loop after each
    /// physics step): progress, the observer, a checkpoint when one is due, the interrupt flag.
    /// True when the run must stop (interrupted).
    pub fn tick(&mut self) -> Result<bool, SimError> {
        if self.measured.diverged {
            return Ok(true);
        }
        if let Some(p) = self.hooks.progress.as_mut() {
            p(self.measured.t);
        }
        self.observe();
        if self.out.checkpoint_due() {
            self.checkpoint()?;
        }
        if self.hooks.interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
            self.measured.interrupted = true;
            self.measured.stop_reason = "interrupted by a signal (SIGINT, SIGTERM or SIGHUP) before the end".into();
            return Ok(true);
        }
        Ok(false)
    }

    /// After an error that ends the run (a file that cannot be written: a full disk): the
    /// summary on disk must not say "still running". It is rewritten, marked interrupted, with
    /// the error as its stop reason; where even that cannot be written, it is removed (no
    /// summary rather than a wrong one).
    pub fn abandon(&mut self, e: &SimError) {
        let Some(path) = self.out.summary_path.clone() else { return };
        let mut s = self.summary(Verdict::Interrupted);
        s.stop_reason = format!(
            "stopped at t = {} s by an error; the run's files are incomplete: {e}",
            summary::round_t(self.measured.t)
        );
        if self.out.write_summary(&s).is_err() {
            let _ = std::fs::remove_file(&path);
        }
    }

    /// Flushes trajectory.csv and rewrites summary.json, marked interrupted, with the figures
    /// so far.
    fn checkpoint(&mut self) -> Result<(), SimError> {
        self.out.due = false;
        self.out.last_checkpoint = Instant::now();
        self.out.flush()?;
        if self.out.summary_path.is_some() {
            self.out.write_summary(&self.checkpoint_summary())?;
        }
        Ok(())
    }

    /// The summary of a run still going: the figures so far, marked interrupted (what a
    /// checkpoint writes, and what a stepped run says between ticks).
    pub fn checkpoint_summary(&self) -> Summary {
        let mut s = self.summary(Verdict::Interrupted);
        s.stop_reason = format!("still running at t = {} s (or killed there)", summary::round_t(self.measured.t));
        s
    }

    /// Rebuilds the obstacle field at an appear time and accounts for the jump of V.
    /// Returns false if a vehicle is inside the new obstacle's collision zone.
    pub fn appear(&mut self, t: f64, old: &ObstacleField) -> (ObstacleField, bool) {
        let new = ObstacleField::active_at(&self.setup.law_obstacles, t);
        let law = &self.setup.law;
        let before = law.cost_terms(&self.measured.x, old).map(|c| c.v);
        let after = law.cost_terms(&self.measured.x, &new).map(|c| c.v);
        if let (Ok(a), Ok(b)) = (before, after) {
            self.measured.v_jumps += b - a;
        }
        let x = self.measured.x.clone();
        let terms = self.law_at(&x, &new);
        let inside = self.measured.monitor.observe(t, &x, terms.as_ref());
        if inside {
            self.measured.stop_reason =
                format!("an obstacle appeared at t = {} s over a vehicle (see violations)", summary::round_t(t));
        }
        (new, !inside)
    }

    /// Records that the law could not be evaluated: at a position the vehicle occupies
    /// (`kind` point) or at an intermediate RK4 stage (`kind` stage, a point the vehicle never
    /// occupied but that the scheme needs, so the run cannot go on).
    pub fn law_violation(&mut self, t: f64, e: LawError, at: &str, kind: ViolationKind) {
        let LawError::InsideCollisionZone { vehicle, obstacle, distance, radius } = e;
        let s = self.setup.s;
        let (vid, oid) = (
            self.setup.ids.get(vehicle).cloned().unwrap_or_default(),
            s.obstacles.get(obstacle).map(|o| o.id.to_string()).unwrap_or_default(),
        );
        // With an inflated barrier the law fails at r + inflation: the point may still be
        // outside the true collision zone, and then it is the hull margin that was breached
        // (the judge says separately whether the hull itself touched).
        let true_r = radius - s.law_inflation;
        let (kind, depth) = if s.law_inflation > 0.0 && distance > true_r {
            (ViolationKind::Margin, radius - distance)
        } else {
            (kind, true_r - distance)
        };
        self.measured.monitor.violations.push(Violation {
            t,
            vehicle: vid.clone(),
            other: oid.clone(),
            kind,
            depth_m: depth,
            between_samples: false,
        });
        self.measured.stop_reason = format!(
            "{at}: vehicle {vid} inside the collision zone of {oid} at t = {} s; the law is undefined there",
            summary::round_t(t)
        );
    }
}
