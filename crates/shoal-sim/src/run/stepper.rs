//! A run driven from outside one control tick at a time (the Python package's `shoal.Sim`, a
//! reinforcement-learning environment): the rigid loop of [`super::run`], paused between
//! control ticks. Each [`Stepper::step`] hands in commands for some vehicles (the rest fly the
//! built-in law), flies one control tick of physics steps, and stops before the next tick's
//! control. Nothing else differs from a whole run: the same judge, links, rows and summary,
//! so the same scenario, seed and commands give the same bytes as `shoal run`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use shoal_core::Vec3;
use shoal_law::ObstacleField;
use shoal_safety::{Hull, hull_clearance, point_clearance};
use shoal_scenario::{PlantKind, Scenario};

use super::context::Ctx;
use super::rigid::RigidLoop;
use super::{RunOptions, SimError};
use crate::external::{Command, TickState};
use crate::summary::{Summary, Verdict, round_t};

/// How to start a stepped run.
#[derive(Debug, Clone, Default)]
pub struct StepOptions {
    /// Run directory for `summary.json` and `trajectory.csv` (none: nothing is written).
    pub out_dir: Option<PathBuf>,
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    /// Set to end the run at the next physics step; the summary then says "interrupted".
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// A command handed to [`Stepper::step`] that cannot be flown. Nothing was stepped.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// The run has ended (its duration, a stop rule, a violation or an interrupt).
    #[error("the run has ended at t = {t} s ({reason}); reset it to fly again")]
    Ended {
        /// Simulated time at the end, s.
        t: f64,
        /// Why it ended.
        reason: String,
    },
    /// No such vehicle.
    #[error("a command for vehicle index {index}, but the scenario has {vehicles} vehicles")]
    UnknownVehicle {
        /// The index given.
        index: usize,
        /// How many there are.
        vehicles: usize,
    },
    /// The vehicle is anchored (a station) or has no rigid model: the plant does not drive it.
    #[error("vehicle {id} is not driven by the plant (anchored, or without a rigid model): it takes no command")]
    NotDriven {
        /// Its id.
        id: String,
    },
    /// Two commands for one vehicle in one tick.
    #[error("two commands for vehicle {id} in one tick")]
    Twice {
        /// Its id.
        id: String,
    },
    /// The command's values are out of bounds (`[bridge] max-velocity-m-s` / `max-wrench`, the
    /// limits an external controller flies under) or not finite.
    #[error("the command for {id}: {problem}")]
    Invalid {
        /// Its id.
        id: String,
        /// What is wrong.
        problem: String,
    },
    /// Writing the run directory failed; the run has ended.
    #[error(transparent)]
    Sim(#[from] SimError),
}

struct Running<'s> {
    ctx: Ctx<'s, 'static>,
    rig: RigidLoop<'static>,
    /// The next physics step.
    k: u64,
    /// The summary, once the run has ended.
    ended: Option<Summary>,
}

impl Running<'_> {
    /// An error ended the run: the summary on disk says so ([`Ctx::abandon`]), and so does
    /// the one kept.
    fn abandon(&mut self, e: SimError) -> SimError {
        self.ctx.abandon(&e);
        self.ended = Some(self.ctx.summary(Verdict::Interrupted));
        e
    }
}

self_cell::self_cell!(
    /// The scenario and the run that borrows it.
    struct Live {
        owner: Scenario,
        #[covariant]
        dependent: Running,
    }
);

/// A rigid-plant run stepped one control tick at a time.
pub struct Stepper {
    live: Live,
    hulls: Vec<Option<Hull>>,
}

impl Stepper {
    /// Sets the run up (and opens its directory); the fleet is at tick 0, nothing flown yet.
    pub fn new(s: Scenario, opts: StepOptions) -> Result<Self, SimError> {
        if s.plant == PlantKind::Ideal {
            return Err(SimError::SteppingIdeal);
        }
        let hulls = s.vehicles.iter().map(|v| Hull::new(&v.model.hull)).collect();
        let live = Live::try_new(s, |s| {
            let run =
                RunOptions { out_dir: opts.out_dir, seed: opts.seed, interrupt: opts.interrupt, ..Default::default() };
            let mut ctx = Ctx::new(s, run)?;
            let field0 = ObstacleField::active_at(&ctx.setup.law_obstacles, 0.0);
            let mut rig = RigidLoop::new(&mut ctx, field0)?;
            rig.injected = vec![None; s.vehicles.len()];
            Ok::<_, SimError>(Running { ctx, rig, k: 0, ended: None })
        })?;
        Ok(Self { live, hulls })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        self.live.borrow_owner()
    }

    /// The vehicle ids, in the scenario's order (the index of every per-vehicle array).
    pub fn ids(&self) -> &[String] {
        &self.live.borrow_dependent().ctx.setup.ids
    }

    /// The seed of every random stream.
    pub fn seed(&self) -> u64 {
        self.live.borrow_dependent().ctx.setup.seed
    }

    /// Physics steps per control tick.
    pub fn steps_per_tick(&self) -> u64 {
        self.live.borrow_dependent().rig.per_tick
    }

    /// Which vehicles take commands (not anchored, with a rigid model).
    pub fn driven(&self) -> &[bool] {
        &self.live.borrow_dependent().rig.driven
    }

    /// The state the next control tick will see (what an external controller is handed; its
    /// `tick` is the one about to be flown).
    pub fn state(&self) -> TickState<'_> {
        let r = self.live.borrow_dependent();
        let st = &r.rig.state;
        TickState {
            tick: r.k / r.rig.per_tick,
            t: r.ctx.measured.t,
            position: &st.x,
            attitude: &st.q,
            velocity: &st.v,
            commanded: &r.rig.commands,
        }
    }

    /// What vehicle `i` knows of its graph neighbours: (neighbour index, position received, age
    /// s). With acoustic links, the newest fix it holds of each (its age is now − send time);
    /// with ideal links, their true positions, age 0.
    pub fn held(&self, i: usize) -> Vec<(usize, Vec3, f64)> {
        let r = self.live.borrow_dependent();
        let t = r.ctx.measured.t;
        match r.rig.comms.as_ref() {
            Some(c) => c.held(i).map(|(j, fix)| (j, fix.position, t - fix.sent)).collect(),
            None => r.ctx.setup.law.graph().neighbours(i).map(|(j, _)| (j, r.rig.state.x[j], 0.0)).collect(),
        }
    }

    /// Each vehicle's clearance now, m: the smallest distance from its hull (its reference
    /// point, without one) to the collision zone of an obstacle present now (negative inside;
    /// +∞ without obstacles).
    pub fn clearances(&self) -> Vec<f64> {
        let s = self.live.borrow_owner();
        let r = self.live.borrow_dependent();
        let (t, st) = (r.ctx.measured.t, &r.rig.state);
        (0..st.x.len())
            .map(|i| {
                s.obstacles
                    .iter()
                    .filter(|o| o.is_present(t))
                    .map(|o| match &self.hulls[i] {
                        Some(h) => hull_clearance(h, &st.x[i], &st.q[i], o),
                        None => point_clearance(&st.x[i], o),
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    }

    /// Violations found so far (the judge's, the law's, a divergence): the count that makes a
    /// verdict "fail".
    pub fn violations(&self) -> usize {
        self.live.borrow_dependent().ctx.measured.monitor.violations.len()
    }

    /// Whether the run has ended.
    pub fn ended(&self) -> bool {
        self.live.borrow_dependent().ended.is_some()
    }

    /// Flies one control tick: `commands` (vehicle index, command) replace the law's for their
    /// vehicles for this tick (a velocity is then clipped to the speed limit and tracked by the
    /// autopilot, as the law's is; a wrench replaces autopilot and thrusters), the rest fly the
    /// built-in law. Returns whether the run goes on; once it has ended, [`Stepper::summary`] is
    /// the final one (and summary.json is written).
    pub fn step(&mut self, commands: &[(usize, Command)]) -> Result<bool, StepError> {
        if let Some(done) = &self.live.borrow_dependent().ended {
            return Err(StepError::Ended { t: done.duration_s, reason: done.stop_reason.clone() });
        }
        self.check(commands)?;
        self.live.with_dependent_mut(|_, r| {
            for &(i, c) in commands {
                r.rig.injected[i] = Some(c);
            }
            let per_tick = r.rig.per_tick;
            let end = loop {
                let end = match r.rig.step(&mut r.ctx, r.k) {
                    Ok(flow) => flow.is_break(),
                    Err(e) => return Err(r.abandon(e).into()),
                };
                r.k += 1;
                if end || r.k >= r.rig.steps || r.k.is_multiple_of(per_tick) {
                    break end;
                }
            };
            r.rig.injected.iter_mut().for_each(|c| *c = None);
            if end || r.k >= r.rig.steps {
                Self::conclude(r)?;
                return Ok(false);
            }
            Ok(true)
        })
    }

    /// Checks commands before anything is flown.
    fn check(&self, commands: &[(usize, Command)]) -> Result<(), StepError> {
        let s = self.live.borrow_owner();
        let driven = self.driven();
        let mut seen = vec![false; s.vehicles.len()];
        for &(i, c) in commands {
            let Some(v) = s.vehicles.get(i) else {
                return Err(StepError::UnknownVehicle { index: i, vehicles: s.vehicles.len() });
            };
            if std::mem::replace(&mut seen[i], true) {
                return Err(StepError::Twice { id: v.id.to_string() });
            }
            if !driven[i] {
                return Err(StepError::NotDriven { id: v.id.to_string() });
            }
            if let Some(problem) = super::bridged::problem(&c, s.bridge.max_velocity, s.bridge.max_wrench) {
                return Err(StepError::Invalid { id: v.id.to_string(), problem });
            }
        }
        Ok(())
    }

    /// The last steps of a whole run: the loop's end, the verdict, the summary written.
    fn conclude(r: &mut Running<'_>) -> Result<(), SimError> {
        match r.rig.finish(&mut r.ctx).and_then(|()| super::conclude(&mut r.ctx)) {
            Ok(summary) => {
                r.ended = Some(summary);
                Ok(())
            }
            Err(e) => Err(r.abandon(e)),
        }
    }

    /// What summary.json says now: the final summary once the run has ended; before, the
    /// checkpoint a whole run would write at this time (verdict interrupted, "still running").
    pub fn summary(&mut self) -> Summary {
        self.live.with_dependent_mut(|_, r| match &r.ended {
            Some(done) => done.clone(),
            None => {
                r.rig.publish(&mut r.ctx);
                r.ctx.checkpoint_summary()
            }
        })
    }

    /// Ends the run now (if it has not ended): the summary is marked interrupted, saying that
    /// the caller ended it, and written. Returns the final summary.
    pub fn finish(&mut self) -> Result<Summary, SimError> {
        self.live.with_dependent_mut(|_, r| {
            if r.ended.is_none() {
                let m = &mut r.ctx.measured;
                m.interrupted = true;
                m.stop_reason = format!("ended by the caller at t = {} s, before the end", round_t(m.t));
                Self::conclude(r)?;
            }
            Ok(r.ended.clone().unwrap_or_else(|| r.ctx.summary(Verdict::Interrupted)))
        })
    }
}

impl Drop for Stepper {
    /// A stepped run dropped before its end leaves a summary that says so.
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
