//! The multi-rate loop of the rigid plant (DESIGN.md §3): the law at the control rate from the
//! vehicles' states, the command shaped and held; the autopilot, thrusters, hydrodynamics and one
//! rapier step at the physics rate; the monitor every physics step.

use rand::RngExt;
use rand_distr::StandardNormal;
use shoal_core::{Quat, Vec3};
use shoal_law::{ObstacleField, local_command};
use shoal_plant::{Contact, CurrentProfile, Environment, RigidPlant, VehicleSetup};
use shoal_scenario::CommsSpec;

use super::{Ctx, SimError};
use crate::comms::Comms;
use crate::external::{Answer, Command, Fault, TickState};
use crate::streams::stream;
use crate::summary::{BridgeSummary, CommsSummary, ContactRecord, FaultRecord, RigidSummary, VehicleSpeed, Violation};
use shoal_plant::Six;
use shoal_scenario::{BridgeMode, FaultPolicy};

/// Gain of the position hold a faulted vehicle falls back to, 1/s (then the speed limit).
const HOLD_GAIN: f64 = 0.5;
/// Faults kept in the summary (all are counted).
const MAX_FAULTS: usize = 1000;
/// Timeouts in a row after which a controller counts as gone (no more waiting).
const TIMEOUTS_BEFORE_GONE: u32 = 5;

/// The loop's side of external control: which vehicles, their last commands, holds, faults.
struct Bridged {
    external: Vec<bool>,
    /// This tick's accepted commands.
    fresh: Vec<Option<Command>>,
    /// The last accepted command per vehicle (free mode reuses it).
    last: Vec<Option<(u64, Command)>>,
    hold: Vec<Option<Vec3>>,
    /// The controller is gone (dead, or stopped answering): no more ticks are handed over.
    gone: bool,
    /// Timeouts in a row.
    timeouts: u32,
    summary: BridgeSummary,
    abort: Option<String>,
}

impl Bridged {
    fn fault(&mut self, tick: u64, t: f64, vehicle: Option<&str>, kind: &str, detail: String, policy: FaultPolicy) {
        self.summary.faults_total += 1;
        if self.summary.faults.len() < MAX_FAULTS {
            self.summary.faults.push(FaultRecord {
                tick,
                t,
                vehicle: vehicle.map(str::to_string),
                kind: kind.into(),
                detail: detail.clone(),
                policy: policy.as_str().into(),
            });
        }
        if policy == FaultPolicy::Abort && self.abort.is_none() {
            self.abort = Some(format!(
                "external controller fault at tick {tick} (t = {t} s): {kind}{}: {detail}; policy abort",
                vehicle.map_or(String::new(), |v| format!(" ({v})"))
            ));
        }
    }

    /// Checks and takes the controller's answer to `tick`.
    fn accept(&mut self, tick: u64, t: f64, answer: Answer, s: &shoal_scenario::Scenario, ids: &[String]) {
        let b = &s.bridge;
        let policy = b.on_fault;
        self.fresh.iter_mut().for_each(|f| *f = None);
        let mut faulted = vec![false; ids.len()];
        for (vid, _, why) in answer.unreadable {
            let vehicle = ids.get(vid as usize).filter(|_| self.external.get(vid as usize) == Some(&true));
            if let Some(f) = faulted.get_mut(vid as usize) {
                *f = true;
            }
            self.fault(tick, t, vehicle.map(String::as_str), "invalid", why, policy);
        }
        for (vid, stamp, cmd) in answer.commands {
            let i = vid as usize;
            if i >= ids.len() || !self.external[i] {
                self.fault(
                    tick,
                    t,
                    None,
                    "unknown-vehicle",
                    format!("a command for vehicle index {vid}, which the controller does not fly"),
                    policy,
                );
                continue;
            }
            let stale = match b.mode {
                BridgeMode::Lockstep => stamp != tick,
                BridgeMode::Free => stamp > tick,
            };
            if stale {
                faulted[i] = true;
                self.fault(
                    tick,
                    t,
                    Some(&ids[i]),
                    "stale",
                    format!("stamped with tick {stamp}, this is tick {tick}"),
                    policy,
                );
                continue;
            }
            let problem = match cmd {
                Command::Velocity(v) if !v.iter().all(|c| c.is_finite()) => Some(format!("non-finite velocity {v:?}")),
                Command::Velocity(v) if v.norm() > b.max_velocity => {
                    Some(format!("velocity {:.3} m/s over the {} m/s limit", v.norm(), b.max_velocity))
                }
                Command::Wrench(w) if !w.to_array().iter().all(|c| c.is_finite()) => Some("non-finite wrench".into()),
                Command::Wrench(w) if w.to_array().iter().any(|c| c.abs() > b.max_wrench) => {
                    Some(format!("a wrench component over the {} limit", b.max_wrench))
                }
                _ => None,
            };
            if let Some(p) = problem {
                faulted[i] = true;
                self.fault(tick, t, Some(&ids[i]), "invalid", p, policy);
                continue;
            }
            // Several commands for one vehicle in one answer: the newest stamp wins.
            if self.fresh[i].is_none() || self.last[i].is_none_or(|(s0, _)| stamp >= s0) {
                self.fresh[i] = Some(cmd);
            }
            if self.last[i].is_none_or(|(s0, _)| stamp >= s0) {
                self.last[i] = Some((stamp, cmd));
            }
            if b.mode == BridgeMode::Free {
                let age = tick - stamp;
                self.summary.max_command_age_ticks =
                    Some(self.summary.max_command_age_ticks.map_or(age, |m| m.max(age)));
            }
        }
        let mut complete = true;
        for i in 0..ids.len() {
            if !self.external[i] || self.fresh[i].is_some() {
                continue;
            }
            match b.mode {
                BridgeMode::Free => {
                    // The newest command, however old; none yet: hold (not a fault).
                    self.fresh[i] = self.last[i].map(|(stamp, c)| {
                        let age = tick - stamp;
                        self.summary.max_command_age_ticks =
                            Some(self.summary.max_command_age_ticks.map_or(age, |m| m.max(age)));
                        c
                    });
                }
                BridgeMode::Lockstep => {
                    complete = false;
                    if !faulted[i] {
                        self.fault(tick, t, Some(&ids[i]), "missing", "no command for this tick".into(), policy);
                    }
                }
            }
        }
        if complete {
            self.summary.answered_ticks += 1;
        }
    }
}

fn comms_summary(c: &Comms) -> CommsSummary {
    let k = c.counters();
    CommsSummary {
        period_s: c.spec().period,
        links: c.links(),
        sent: k.sent,
        delivered: k.delivered,
        lost: k.lost,
        out_of_range: k.out_of_range,
        loss_fraction: k.lost as f64 / k.sent.max(1) as f64,
        max_delay_s: k.max_delay,
        max_age_s: k.max_age,
        mean_age_s: (k.age_count > 0).then(|| k.age_sum / k.age_count as f64),
    }
}

/// The slowly varying part of the current: a first-order Gauss–Markov process per axis, exact
/// over a step (e^{−dt/τ} decay, matching variance), clamped to ±max, from its own stream.
struct GaussMarkovCurrent {
    decay: f64,
    kick: f64,
    max: f64,
    deviation: Vec3,
    rng: rand_pcg::Pcg64Mcg,
}

impl GaussMarkovCurrent {
    fn step(&mut self) -> Vec3 {
        for k in 0..3 {
            let w: f64 = self.rng.sample(StandardNormal);
            self.deviation[k] = (self.decay * self.deviation[k] + self.kick * w).clamp(-self.max, self.max);
        }
        self.deviation
    }
}

/// Clips `u` to `limit` keeping its direction; returns whether it was clipped.
fn shape(u: &mut Vec3, limit: Option<f64>) -> bool {
    match limit {
        Some(l) if u.norm() > l => {
            *u *= l / u.norm();
            true
        }
        _ => false,
    }
}

pub(super) fn run_rigid(ctx: &mut Ctx<'_, '_>, mut field: ObstacleField) -> Result<(), SimError> {
    let s = ctx.s;
    let cfg = s.rigid;
    let n = s.vehicles.len();
    let dt = 1.0 / cfg.physics_rate_hz;
    let per_tick = cfg.steps_per_tick().max(1);
    let setups: Vec<VehicleSetup> = s
        .vehicles
        .iter()
        .map(|v| VehicleSetup {
            hull: v.model.hull.clone(),
            model: v.model.rigid.clone(),
            anchored: v.model.anchored,
            position: v.position,
            attitude: Quat::from_euler_angles(0.0, 0.0, v.heading),
            yaw_mode: cfg.yaw,
        })
        .collect();
    let env = Environment {
        water_density: s.environment.water_density,
        gravity: s.environment.gravity,
        current: s.environment.current,
    };
    let mut plant = RigidPlant::new(&setups, &s.obstacles, env, dt).map_err(|e| SimError::Plant(e.to_string()))?;
    if !s.environment.current_profile.is_empty() {
        plant.set_current_profile(CurrentProfile::new(s.environment.current_profile.clone()));
    }
    let mut gauss_markov = s.environment.current_gauss_markov.map(|g| {
        let decay = (-dt / g.time_constant).exp();
        GaussMarkovCurrent {
            decay,
            kick: g.sigma * (1.0 - decay * decay).sqrt(),
            max: g.max_deviation,
            deviation: Vec3::zeros(),
            rng: stream(ctx.seed, "current", &[]),
        }
    });
    let ids: Vec<&str> = s.vehicles.iter().map(|v| v.id.as_str()).collect();
    let x0: Vec<Vec3> = s.vehicles.iter().map(|v| v.position).collect();
    let mut comms = match s.comms {
        CommsSpec::Ideal => None,
        CommsSpec::Acoustic(spec) => Some(Comms::new(spec, ctx.law.graph(), &ids, ctx.seed, &x0)),
    };
    let nav_sigma = comms.as_ref().map_or(0.0, |c| c.spec().nav_sigma);
    let mut nav: Vec<_> = ids.iter().map(|id| stream(ctx.seed, "nav", &[id])).collect();
    let driven: Vec<bool> = s.vehicles.iter().map(|v| !v.model.anchored && v.model.rigid.is_some()).collect();
    let n_driven = driven.iter().filter(|d| **d).count() as u64;
    // External control: the scenario's [bridge] vehicles that the plant drives.
    let mut external = ctx.external.take();
    let mut wrench: Vec<Option<Six>> = vec![None; n];
    let mut bridged = match external.as_mut() {
        None => None,
        Some(ext) => {
            let flags: Vec<bool> = (0..n).map(|i| s.bridge.external[i] && driven[i]).collect();
            let mut b = Bridged {
                fresh: vec![None; n],
                last: vec![None; n],
                hold: vec![None; n],
                gone: false,
                timeouts: 0,
                summary: BridgeSummary {
                    run_id: ext.run_id(),
                    mode: ext.mode(),
                    on_fault: s.bridge.on_fault.as_str().into(),
                    external: (0..n).filter(|&i| flags[i]).map(|i| ctx.ids[i].clone()).collect(),
                    ticks: 0,
                    answered_ticks: 0,
                    faults: Vec::new(),
                    faults_total: 0,
                    dead_at_tick: None,
                    max_command_age_ticks: None,
                },
                external: flags,
                abort: None,
            };
            if let Err(f) = ext.start(s, &b.external) {
                let (kind, detail) = match f {
                    Fault::Timeout => ("timeout", "no controller appeared".to_string()),
                    Fault::Dead(why) => ("dead", why),
                    Fault::Transport(why) => ("transport", why),
                };
                b.gone = true;
                b.summary.dead_at_tick = Some(0);
                b.fault(0, 0.0, None, kind, detail, s.bridge.on_fault);
            }
            Some(b)
        }
    };
    // Validation makes the duration a whole number of physics steps.
    let steps = (s.duration * cfg.physics_rate_hz).round().max(1.0) as u64;
    let mut appear: Vec<(f64, usize)> =
        s.obstacles.iter().enumerate().filter(|(_, o)| o.appear_at > 0.0).map(|(j, o)| (o.appear_at, j)).collect();
    appear.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut next_appear = 0;

    let mut summary = RigidSummary {
        physics_rate_hz: cfg.physics_rate_hz,
        control_rate_hz: cfg.control_rate_hz,
        speed_limit_m_s: cfg.speed_limit,
        law_saturation_fraction: 0.0,
        thruster_saturation_fraction: 0.0,
        thruster_energy_j: Some(0.0),
        max_speed: s.vehicles.iter().map(|v| VehicleSpeed { vehicle: v.id.to_string(), max_speed_m_s: 0.0 }).collect(),
        contacts: Vec::new(),
    };
    // Clipped ticks and saturated steps are counted once, in ctx (the summary's counters); the
    // fractions below divide those.
    let mut ticks = 0u64;
    let mut commands = vec![Vec3::zeros(); n];
    let mut u = vec![Vec3::zeros(); n];
    let mut x = vec![Vec3::zeros(); n];
    let mut q = vec![Quat::identity(); n];
    let mut v = vec![Vec3::zeros(); n];
    let mut thrust = vec![0.0; n];
    let read = |plant: &RigidPlant, x: &mut [Vec3], q: &mut [Quat], v: &mut [Vec3]| {
        for i in 0..x.len() {
            let st = plant.state(i);
            (x[i], q[i], v[i]) = (st.position, st.attitude, st.velocity);
        }
    };
    // Σ|f_i| per vehicle: only the rows need it, so it is summed when one is written.
    // Σ|f_i| and whether a thruster is at its limit, per vehicle: only the rows need them, so
    // they are read when one is written.
    let mut saturated = vec![false; n];
    let total_thrust = |plant: &RigidPlant, thrust: &mut [f64], saturated: &mut [bool]| {
        for (i, t) in thrust.iter_mut().enumerate() {
            *t = plant.thrust(i).iter().map(|f| f.abs()).sum();
            saturated[i] = plant.saturated(i);
        }
    };
    let fractions = |summary: &mut RigidSummary, ctx: &Ctx<'_, '_>, ticks: u64| {
        let (clipped, saturated, steps) = (ctx.speed_limited_ticks, ctx.actuator_limit_steps, ctx.steps);
        summary.law_saturation_fraction = clipped as f64 / ticks.max(1) as f64;
        summary.thruster_saturation_fraction = saturated as f64 / (steps * n_driven).max(1) as f64;
    };
    read(&plant, &mut x, &mut q, &mut v);
    ctx.monitor.observe(0.0, &x, None);

    for k in 0..steps {
        // No controller came and the policy is abort: the run ends before its first step.
        if bridged.as_ref().is_some_and(|b| b.abort.is_some()) {
            break;
        }
        let t = k as f64 * dt;
        if k % per_tick == 0 {
            // Control tick: every vehicle runs the law from the fleet's current states.
            ctx.evaluations += 1;
            let law = match comms.as_mut() {
                None => ctx.law.fleet_command(&x, &field, &mut u),
                // Each vehicle runs the law from its own (navigation) position and the newest
                // fix it holds of each neighbour.
                Some(c) => (0..n).filter(|&i| driven[i]).try_for_each(|i| {
                    let own = if nav_sigma > 0.0 {
                        let r = &mut nav[i];
                        x[i] + nav_sigma
                            * Vec3::new(r.sample(StandardNormal), r.sample(StandardNormal), r.sample(StandardNormal))
                    } else {
                        x[i]
                    };
                    let law = &ctx.law;
                    let neighbours = c.view(i, t).map(|(w, j, fix)| (w, fix.position - law.offset(j)));
                    u[i] = local_command(law.params(), i, &own, &(own - law.offset(i)), neighbours, &field)?;
                    Ok(())
                }),
            };
            if let Err(e) = law {
                ctx.law_violation(t, e, "rigid control tick", "point");
                break;
            }
            let tick = k / per_tick;
            if let (Some(b), Some(ext)) = (bridged.as_mut(), external.as_mut())
                && !b.gone
            {
                b.summary.ticks += 1;
                let state = TickState { tick, t, position: &x, attitude: &q, velocity: &v, commanded: &commands };
                let policy = s.bridge.on_fault;
                match ext.tick(&state) {
                    Ok(answer) => {
                        b.timeouts = 0;
                        b.accept(tick, t, answer, s, &ctx.ids);
                    }
                    Err(f) => {
                        b.fresh.iter_mut().for_each(|c| *c = None);
                        let (kind, detail) = match f {
                            Fault::Timeout if b.timeouts + 1 >= TIMEOUTS_BEFORE_GONE => {
                                b.gone = true;
                                b.summary.dead_at_tick = Some(tick);
                                ("dead", format!("stopped answering: {TIMEOUTS_BEFORE_GONE} timeouts in a row"))
                            }
                            Fault::Timeout => {
                                b.timeouts += 1;
                                ("timeout", format!("no command within {} ms", s.bridge.timeout * 1e3))
                            }
                            Fault::Dead(why) => {
                                b.gone = true;
                                b.summary.dead_at_tick = Some(tick);
                                ("dead", why)
                            }
                            Fault::Transport(why) => ("transport", why),
                        };
                        b.fault(tick, t, None, kind, detail, policy);
                    }
                }
                if let Some(reason) = b.abort.take() {
                    ctx.stop_reason = reason;
                    ctx.monitor.violations.push(Violation {
                        t,
                        vehicle: String::new(),
                        obstacle: String::new(),
                        kind: "controller".into(),
                        depth_m: 0.0,
                        between_samples: false,
                    });
                    break;
                }
            }
            for i in 0..n {
                wrench[i] = None;
                if !driven[i] {
                    commands[i] = Vec3::zeros();
                    continue;
                }
                ctx.max_command = ctx.max_command.max(u[i].norm());
                let mut c = u[i];
                if let Some(b) = bridged.as_mut().filter(|b| b.external[i]) {
                    let mine = if b.gone { None } else { b.fresh[i] };
                    c = match mine {
                        Some(Command::Velocity(cv)) => {
                            b.hold[i] = None;
                            cv
                        }
                        Some(Command::Wrench(w)) => {
                            b.hold[i] = None;
                            wrench[i] = Some(w);
                            Vec3::zeros()
                        }
                        // No valid command this tick: the policy (abort has ended the run).
                        None => match s.bridge.on_fault {
                            FaultPolicy::Fallback => u[i],
                            FaultPolicy::Hold | FaultPolicy::Abort => {
                                HOLD_GAIN * (*b.hold[i].get_or_insert(x[i]) - x[i])
                            }
                        },
                    };
                }
                ticks += 1;
                if shape(&mut c, cfg.speed_limit) {
                    ctx.speed_limited_ticks += 1;
                }
                commands[i] = c;
            }
            if k == 0 {
                total_thrust(&plant, &mut thrust, &mut saturated);
                ctx.write_full_rows(0.0, &x, &q, &v, &commands, &thrust, &saturated)?;
                ctx.sample_k = 1;
            }
        }
        if let Some(g) = gauss_markov.as_mut() {
            plant.set_current(s.environment.current + g.step());
        }
        let stats = plant.step_mixed(&commands, |i| wrench[i]);
        ctx.steps += 1;
        ctx.actuator_limit_steps += stats.saturated as u64;
        summary.thruster_energy_j = summary.thruster_energy_j.zip(stats.energy).map(|(a, b)| a + b);
        let t_next = (k + 1) as f64 * dt;
        // rapier's contacts are the plant's account, kept as a cross-check; the verdict is the
        // independent judge's (shoal-safety, from the poses alone).
        for &(c, _) in &stats.contacts {
            let (a, b, kind) = match c {
                Contact::Vehicles(a, b) => (ctx.ids[a].clone(), ctx.ids[b].clone(), "vehicle-vehicle"),
                Contact::Obstacle { vehicle, obstacle } => {
                    (ctx.ids[vehicle].clone(), s.obstacles[obstacle].id.to_string(), "vehicle-obstacle")
                }
            };
            summary.contacts.push(ContactRecord { t: t_next, a, b, kind: kind.into() });
        }
        while next_appear < appear.len() && appear[next_appear].0 <= t_next {
            plant.show_obstacle(appear[next_appear].1);
            next_appear += 1;
            field = ObstacleField::active_at(&ctx.law_obstacles, t_next);
        }
        read(&plant, &mut x, &mut q, &mut v);
        if let Some(c) = comms.as_mut() {
            c.advance(t_next, &x);
        }
        if let Some(i) = (0..n).find(|&i| !(x[i].iter().chain(v[i].iter()).all(|c| c.is_finite()))) {
            // Never write a NaN: end the run, say where and when, keep the last finite rows.
            ctx.stop_reason = format!(
                "the rigid plant diverged: vehicle {} has a non-finite state at t = {t_next} s (physics step too long for the model?)",
                ctx.ids[i]
            );
            ctx.monitor.violations.push(Violation {
                t: t_next,
                vehicle: ctx.ids[i].clone(),
                obstacle: String::new(),
                kind: "diverged".into(),
                depth_m: 0.0,
                between_samples: false,
            });
            break;
        }
        for (i, vi) in v.iter().enumerate() {
            let m = &mut summary.max_speed[i].max_speed_m_s;
            *m = m.max(vi.norm());
        }
        ctx.t = t_next;
        ctx.x.copy_from_slice(&x);
        ctx.monitor.attitudes.copy_from_slice(&q);
        if ctx.monitor.observe(t_next, &x, None) {
            // A reference point is inside a collision zone: the violation is recorded, and the
            // law is undefined there, so the run ends (as on the ideal plant).
            ctx.stop_reason = format!("a vehicle entered a collision zone at t = {t_next} s (see violations)");
            if ctx.last_sample_t != t_next {
                total_thrust(&plant, &mut thrust, &mut saturated);
                ctx.write_full_rows(t_next, &x, &q, &v, &commands, &thrust, &saturated)?;
            }
            break;
        }
        if t_next >= ctx.sample_time(ctx.sample_k) - 1e-9 * dt {
            while ctx.sample_time(ctx.sample_k) <= t_next + 1e-9 * dt {
                ctx.sample_k += 1;
            }
            total_thrust(&plant, &mut thrust, &mut saturated);
            ctx.write_full_rows(t_next, &x, &q, &v, &commands, &thrust, &saturated)?;
        }
        if let Some(g) =
            ctx.monitor.gathered_since.filter(|g| s.consensus.stop && t_next - g >= s.consensus.hold - 1e-9)
        {
            ctx.stop_reason = format!(
                "consensus: spread stayed under {} m for {} s (from t = {g} s)",
                s.consensus.tolerance, s.consensus.hold
            );
            break;
        }
        if ctx.t >= ctx.next_checkpoint {
            fractions(&mut summary, ctx, ticks);
            ctx.rigid = Some(summary.clone());
            ctx.comms = comms.as_ref().map(comms_summary);
            ctx.bridge = bridged.as_ref().map(|b| b.summary.clone());
        }
        if ctx.tick()? {
            break;
        }
    }
    fractions(&mut summary, ctx, ticks);
    ctx.rigid = Some(summary);
    ctx.comms = comms.as_ref().map(comms_summary);
    if let Some(mut b) = bridged {
        if let Some(reason) = b.abort.take() {
            // A fault before the first tick (no controller) with policy abort.
            ctx.stop_reason = reason;
            ctx.monitor.violations.push(Violation {
                t: 0.0,
                vehicle: String::new(),
                obstacle: String::new(),
                kind: "controller".into(),
                depth_m: 0.0,
                between_samples: false,
            });
        }
        if let Some(ext) = external.as_mut() {
            ext.end(b.summary.ticks, ctx.t);
        }
        ctx.bridge = Some(b.summary);
    }
    let finite = x.iter().chain(&v).all(|p| p.iter().all(|c| c.is_finite()));
    if ctx.last_sample_t != ctx.t && finite {
        total_thrust(&plant, &mut thrust, &mut saturated);
        ctx.write_full_rows(ctx.t, &x, &q, &v, &commands, &thrust, &saturated)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gauss_markov_current_has_its_variance_correlation_time_and_bound() {
        let (dt, tau, sigma): (f64, f64, f64) = (0.01, 5.0, 0.05);
        let decay = (-dt / tau).exp();
        let mut g = GaussMarkovCurrent {
            decay,
            kick: sigma * (1.0 - decay * decay).sqrt(),
            max: 10.0,
            deviation: Vec3::zeros(),
            rng: stream(11, "current", &[]),
        };
        let xs: Vec<f64> = (0..400_000).map(|_| g.step().x).collect();
        let n = xs.len() as f64;
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n;
        assert!((var.sqrt() - sigma).abs() < 0.1 * sigma, "stationary σ {}", var.sqrt());
        // Autocorrelation at one time constant: e^{−1}.
        let lag = (tau / dt) as usize;
        let r = xs.iter().zip(&xs[lag..]).map(|(a, b)| a * b).sum::<f64>() / (n - lag as f64) / var;
        assert!((r - (-1.0f64).exp()).abs() < 0.1, "ρ(τ) = {r}");
        // Clamped to its bound.
        let mut g =
            GaussMarkovCurrent { max: 0.5 * sigma, deviation: Vec3::zeros(), rng: stream(11, "current", &[]), ..g };
        assert!((0..100_000).all(|_| g.step().amax() <= 0.5 * sigma));
    }
}
