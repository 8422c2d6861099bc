//! The rigid loop's side of external control: which vehicles the controller flies, their
//! commands checked tick by tick, the scenario's fault policy, and the record of every fault.

use shoal_core::Vec3;
use shoal_plant::Six;
use shoal_scenario::{BridgeMode, FaultPolicy, Scenario};

use crate::external::{Answer, Command, External, Fault, TickState};
use crate::summary::{BridgeSummary, FaultKind, FaultRecord};

/// Gain of the position hold a faulted vehicle falls back to, 1/s (then the speed limit).
const HOLD_GAIN: f64 = 0.5;
/// Faults kept in the summary (all are counted).
const MAX_FAULTS: usize = 1000;
/// Timeouts in a row after which a controller counts as gone (no more waiting).
const TIMEOUTS_BEFORE_GONE: u32 = 5;

/// An external controller and what the loop knows of it.
pub(super) struct Bridged<'o> {
    ext: &'o mut dyn External,
    /// The vehicles it flies (of those the plant drives).
    external: Vec<bool>,
    /// This tick's accepted commands.
    fresh: Vec<Option<Command>>,
    /// The last accepted command per vehicle, with its stamp (free mode reuses it).
    last: Vec<Option<(u64, Command)>>,
    /// Where a faulted vehicle holds.
    hold: Vec<Option<Vec3>>,
    /// The controller is gone (dead, or stopped answering): no more ticks are handed over.
    gone: bool,
    /// Timeouts in a row.
    timeouts: u32,
    summary: BridgeSummary,
    /// Set by a fault under the abort policy: why the run must end.
    abort: Option<String>,
}

/// A fault at the start (no controller, a dead one, a transport error), as (kind, detail).
fn start_fault(f: Fault) -> (FaultKind, String) {
    match f {
        Fault::Timeout => (FaultKind::Timeout, "no controller appeared".to_string()),
        Fault::Dead(why) => (FaultKind::Dead, why),
        f @ (Fault::Interrupted | Fault::Transport { .. }) => (FaultKind::Transport, f.to_string()),
    }
}

impl<'o> Bridged<'o> {
    /// Starts the controller for the scenario's `[bridge] external` vehicles that `driven`
    /// marks; a controller that does not appear, is dead or cannot be reached is a fault at tick 0
    /// (and it counts as gone).
    pub fn start(ext: &'o mut dyn External, s: &Scenario, ids: &[String], driven: &[bool]) -> Self {
        let n = ids.len();
        let external: Vec<bool> = (0..n).map(|i| s.bridge.external[i] && driven[i]).collect();
        let summary = BridgeSummary {
            run_id: ext.run_id(),
            mode: ext.mode(),
            on_fault: s.bridge.on_fault.as_str().into(),
            external: (0..n).filter(|&i| external[i]).map(|i| ids[i].clone()).collect(),
            ticks: 0,
            answered_ticks: 0,
            faults: Vec::new(),
            faults_total: 0,
            dead_at_tick: None,
            max_command_age_ticks: None,
            gone: None,
        };
        let started = ext.start(s, &external);
        let mut b = Bridged {
            ext,
            external,
            fresh: vec![None; n],
            last: vec![None; n],
            hold: vec![None; n],
            gone: false,
            timeouts: 0,
            summary,
            abort: None,
        };
        if let Err(f) = started {
            let (kind, detail) = start_fault(f);
            b.gone = true;
            b.summary.dead_at_tick = Some(0);
            b.fault(0, 0.0, None, kind, detail, s.bridge.on_fault);
        }
        b
    }

    /// A fault under the abort policy is pending.
    pub fn aborting(&self) -> bool {
        self.abort.is_some()
    }

    /// Why the run must end, once (a fault under the abort policy).
    pub fn take_abort(&mut self) -> Option<String> {
        self.abort.take()
    }

    /// What the controller did so far.
    pub fn summary(&self) -> &BridgeSummary {
        &self.summary
    }

    /// Ends the handing-over and returns the summary, with what became of a controller that
    /// went (and when it went).
    pub fn end(mut self, t: f64, s: &Scenario) -> (BridgeSummary, Option<f64>) {
        self.ext.end(self.summary.ticks, t);
        let went = self.gone.then(|| self.went(s)).flatten();
        self.summary.gone = went.as_ref().map(|w| w.1.clone());
        (self.summary, went.map(|w| w.0))
    }

    /// When and how the controller went, and what its vehicles did then.
    fn went(&self, s: &Scenario) -> Option<(f64, String)> {
        let f = self.summary.faults.iter().rev().find(|f| matches!(f.kind, FaultKind::Dead | FaultKind::Timeout))?;
        let vehicles = self.summary.external.join(", ");
        let then = match s.bridge.on_fault {
            FaultPolicy::Hold => format!("{vehicles} held their positions"),
            FaultPolicy::Fallback => format!("{vehicles} flew the built-in law"),
            FaultPolicy::Abort => "the run was aborted".to_string(),
        };
        let what = if f.tick == 0 && self.summary.ticks == 0 {
            format!("no controller connected within {} s", s.bridge.connect_timeout)
        } else {
            format!("the controller went at tick {} (t = {} s): {}", f.tick, crate::summary::round_t(f.t), f.detail)
        };
        Some((f.t, format!("{what}; {then}")))
    }

    fn fault(
        &mut self,
        tick: u64,
        t: f64,
        vehicle: Option<&str>,
        kind: FaultKind,
        detail: String,
        policy: FaultPolicy,
    ) {
        self.summary.faults_total += 1;
        if self.summary.faults.len() < MAX_FAULTS {
            self.summary.faults.push(FaultRecord {
                tick,
                t,
                vehicle: vehicle.map(str::to_string),
                kind,
                detail: detail.clone(),
                policy: policy.as_str().into(),
            });
        }
        if policy == FaultPolicy::Abort && self.abort.is_none() {
            self.abort = Some(format!(
                "external controller fault at tick {tick} (t = {} s): {}{}: {detail}; policy abort",
                crate::summary::round_t(t),
                kind.as_str(),
                vehicle.map_or(String::new(), |v| format!(" ({v})"))
            ));
        }
    }

    /// Control tick `tick`: hands the state over (unless the controller is gone: then false)
    /// and takes its answer, or records why there is none.
    pub fn tick(&mut self, state: &TickState<'_>, s: &Scenario, ids: &[String]) -> bool {
        if self.gone {
            return false;
        }
        self.summary.ticks += 1;
        let (tick, t, policy) = (state.tick, state.t, s.bridge.on_fault);
        match self.ext.tick(state) {
            Ok(answer) => {
                self.timeouts = 0;
                self.accept(tick, t, answer, s, ids);
            }
            Err(f) => {
                self.fresh.iter_mut().for_each(|c| *c = None);
                let (kind, detail) = match f {
                    Fault::Timeout if self.timeouts + 1 >= TIMEOUTS_BEFORE_GONE => {
                        self.gone = true;
                        self.summary.dead_at_tick = Some(tick);
                        (FaultKind::Dead, format!("stopped answering: {TIMEOUTS_BEFORE_GONE} timeouts in a row"))
                    }
                    Fault::Timeout => {
                        self.timeouts += 1;
                        (FaultKind::Timeout, format!("no command within {} ms", s.bridge.timeout * 1e3))
                    }
                    Fault::Dead(why) => {
                        self.gone = true;
                        self.summary.dead_at_tick = Some(tick);
                        (FaultKind::Dead, why)
                    }
                    f @ (Fault::Interrupted | Fault::Transport { .. }) => (FaultKind::Transport, f.to_string()),
                };
                self.fault(tick, t, None, kind, detail, policy);
            }
        }
        true
    }

    /// Vehicle `i`'s command this tick: the law's `law_u` unless the controller flies it; then
    /// its velocity, or its wrench (with a zero velocity), or the fault policy's command.
    pub fn command(&mut self, i: usize, law_u: Vec3, x: Vec3, policy: FaultPolicy) -> (Vec3, Option<Six>) {
        if !self.external[i] {
            return (law_u, None);
        }
        let mine = if self.gone { None } else { self.fresh[i] };
        match mine {
            Some(Command::Velocity(cv)) => {
                self.hold[i] = None;
                (cv, None)
            }
            Some(Command::Wrench(w)) => {
                self.hold[i] = None;
                (Vec3::zeros(), Some(w))
            }
            // No valid command this tick: the policy (abort has ended the run).
            None => match policy {
                FaultPolicy::Fallback => (law_u, None),
                FaultPolicy::Hold | FaultPolicy::Abort => (HOLD_GAIN * (*self.hold[i].get_or_insert(x) - x), None),
            },
        }
    }

    /// Checks and takes the controller's answer to `tick`.
    fn accept(&mut self, tick: u64, t: f64, answer: Answer, s: &Scenario, ids: &[String]) {
        let policy = s.bridge.on_fault;
        self.fresh.iter_mut().for_each(|f| *f = None);
        let mut faulted = vec![false; ids.len()];
        for (vid, _, why) in answer.unreadable {
            let vehicle = ids.get(vid as usize).filter(|_| self.external.get(vid as usize) == Some(&true));
            if let Some(f) = faulted.get_mut(vid as usize) {
                *f = true;
            }
            self.fault(tick, t, vehicle.map(String::as_str), FaultKind::Invalid, why, policy);
        }
        for (vid, stamp, cmd) in answer.commands {
            self.take_command(tick, t, (vid, stamp, cmd), s, ids, &mut faulted);
        }
        let mut complete = true;
        for i in 0..ids.len() {
            if !self.external[i] || self.fresh[i].is_some() {
                continue;
            }
            match s.bridge.mode {
                BridgeMode::Free => {
                    // The newest command, however old; none yet: hold (not a fault).
                    self.fresh[i] = self.last[i].map(|(stamp, c)| {
                        self.note_age(tick - stamp);
                        c
                    });
                }
                BridgeMode::Lockstep => {
                    complete = false;
                    if !faulted[i] {
                        let detail = "no command for this tick".into();
                        self.fault(tick, t, Some(&ids[i]), FaultKind::Missing, detail, policy);
                    }
                }
            }
        }
        if complete {
            self.summary.answered_ticks += 1;
        }
    }

    /// One command of an answer: refused (unknown vehicle, stale, invalid: a fault) or kept.
    fn take_command(
        &mut self,
        tick: u64,
        t: f64,
        (vid, stamp, cmd): (u32, u64, Command),
        s: &Scenario,
        ids: &[String],
        faulted: &mut [bool],
    ) {
        let (b, policy, i) = (&s.bridge, s.bridge.on_fault, vid as usize);
        if i >= ids.len() || !self.external[i] {
            let detail = format!("a command for vehicle index {vid}, which the controller does not fly");
            self.fault(tick, t, None, FaultKind::UnknownVehicle, detail, policy);
            return;
        }
        let stale = match b.mode {
            BridgeMode::Lockstep => stamp != tick,
            BridgeMode::Free => stamp > tick,
        };
        if stale {
            faulted[i] = true;
            let detail = format!("stamped with tick {stamp}, this is tick {tick}");
            self.fault(tick, t, Some(&ids[i]), FaultKind::Stale, detail, policy);
            return;
        }
        if let Some(p) = problem(&cmd, b.max_velocity, b.max_wrench) {
            faulted[i] = true;
            self.fault(tick, t, Some(&ids[i]), FaultKind::Invalid, p, policy);
            return;
        }
        // Several commands for one vehicle in one answer: the newest stamp wins.
        if self.fresh[i].is_none() || self.last[i].is_none_or(|(s0, _)| stamp >= s0) {
            self.fresh[i] = Some(cmd);
        }
        if self.last[i].is_none_or(|(s0, _)| stamp >= s0) {
            self.last[i] = Some((stamp, cmd));
        }
        if b.mode == BridgeMode::Free {
            self.note_age(tick - stamp);
        }
    }

    /// Free mode: the largest age of a command used, ticks.
    fn note_age(&mut self, age: u64) {
        let m = &mut self.summary.max_command_age_ticks;
        *m = Some(m.map_or(age, |m| m.max(age)));
    }
}

/// What is wrong with a command's values, if anything.
pub(super) fn problem(cmd: &Command, max_velocity: f64, max_wrench: f64) -> Option<String> {
    match cmd {
        Command::Velocity(v) if !v.iter().all(|c| c.is_finite()) => Some(format!("non-finite velocity {v:?}")),
        Command::Velocity(v) if v.norm() > max_velocity => {
            Some(format!("velocity {:.3} m/s over the {max_velocity} m/s limit", v.norm()))
        }
        Command::Wrench(w) if !w.to_array().iter().all(|c| c.is_finite()) => Some("non-finite wrench".into()),
        Command::Wrench(w) if w.to_array().iter().any(|c| c.abs() > max_wrench) => {
            Some(format!("a wrench component over the {max_wrench} limit"))
        }
        _ => None,
    }
}
