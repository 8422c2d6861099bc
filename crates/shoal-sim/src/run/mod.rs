//! Running a scenario: set up the run ([`context`]), hand it to its plant's loop ([`ideal`] or
//! [`rigid`]), then write what it found ([`report`]). ARCHITECTURE.md's code map names the
//! function of every stage of a tick.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use shoal_core::{Quat, Vec3};
use shoal_law::ObstacleField;
use shoal_scenario::{PlantKind, Scenario};

use crate::summary::{Summary, Verdict};

mod bridged;
mod context;
mod ideal;
mod report;
mod rigid;
mod stepper;

pub use context::CHECKPOINT_EVERY;
use context::Ctx;
pub use stepper::{StepError, StepOptions, Stepper};

/// A run could not be made or its output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// An external controller was given for the ideal plant (only the rigid plant tracks
    /// commands through an autopilot).
    #[error(
        "an external controller flies the rigid plant (its commands are tracked by the autopilot); run with --plant rigid"
    )]
    ExternalOnIdeal,
    /// A run stepped from outside ([`Stepper`]) was asked of the ideal plant (its dopri5 steps
    /// are chosen by the integrator, not by control ticks).
    #[error("a run is stepped one control tick at a time on the rigid plant; this scenario has plant = \"ideal\"")]
    SteppingIdeal,
    /// The rigid plant could not be built (a scenario that validated should never cause this).
    #[error("cannot build the rigid plant: {0}")]
    Plant(#[source] shoal_plant::PlantError),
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
pub type Observer<'a> = dyn FnMut(&Observation<'_>) + 'a;

/// What the observer sees at each step.
pub struct Observation<'a> {
    /// Simulated time, s.
    pub t: f64,
    /// Positions, m.
    pub x: &'a [Vec3],
    /// Attitudes (the ideal plant's are the headings).
    pub q: &'a [Quat],
    /// Every violation found so far, in the order found (the new ones last).
    pub violations: &'a [crate::summary::Violation],
}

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
    /// Wall time between summary checkpoints in the run directory (default
    /// [`CHECKPOINT_EVERY`], 2 s; a run shorter than that writes its summary once, at the end).
    pub checkpoint_every: Option<std::time::Duration>,
}

/// Runs a scenario on its plant (ideal or rigid) and returns its summary (also written to the
/// run directory when one is given). The returned verdict is never `Interrupted` unless the
/// interrupt flag was raised.
pub fn run(s: &Scenario, opts: RunOptions<'_>) -> Result<Summary, SimError> {
    if opts.external.is_some() && s.plant == PlantKind::Ideal {
        return Err(SimError::ExternalOnIdeal);
    }
    let mut ctx = Ctx::new(s, opts)?;
    let field0 = ObstacleField::active_at(&ctx.setup.law_obstacles, 0.0);
    // The observer sees the start, then every step, then the end.
    ctx.observe();
    let ran = match s.plant {
        PlantKind::Ideal => ideal::run_ideal(&mut ctx, field0),
        PlantKind::Rigid => rigid::run_rigid(&mut ctx, field0),
    };
    if let Err(e) = ran {
        ctx.abandon(&e);
        return Err(e);
    }
    conclude(&mut ctx)
}

/// After the last step of either plant: the verdict, the stop reason, the summary written.
fn conclude(ctx: &mut Ctx<'_, '_>) -> Result<Summary, SimError> {
    ctx.observe();
    let verdict = if ctx.measured.interrupted {
        Verdict::Interrupted
    } else if ctx.measured.monitor.violations.is_empty() {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    let m = &mut ctx.measured;
    if m.stop_reason.is_empty() {
        m.stop_reason = format!("reached duration-s = {} s", ctx.setup.s.duration);
    }
    let summary = ctx.summary(verdict);
    if let Err(e) = ctx.out.close().and_then(|()| ctx.out.write_summary(&summary)) {
        ctx.abandon(&e);
        return Err(e);
    }
    Ok(summary)
}
