//! The multi-rate loop of the rigid plant (DESIGN.md §3). [`RigidLoop::step`] is one physics
//! step, and reads as ARCHITECTURE.md's tick: at a control tick the law's commands
//! ([`RigidLoop::control_tick`]), the external controller's ([`RigidLoop::apply_external`]) and
//! their shaping ([`RigidLoop::shape_commands`]); then every step the plant
//! ([`RigidLoop::step_plant`]), rapier's contacts ([`RigidLoop::note_contacts`]), appearing
//! obstacles ([`RigidLoop::show_appearing`]), the new state ([`RigidLoop::read_state`]), the
//! acoustic links ([`RigidLoop::exchange_links`]), the divergence guard
//! ([`RigidLoop::check_divergence`]), the judge ([`RigidLoop::judge`]), the rows
//! ([`RigidLoop::record`]) and the stop rules ([`RigidLoop::check_stops`]).

use std::ops::ControlFlow::{self, Break, Continue};

use rand::RngExt;
use rand_distr::StandardNormal;
use shoal_core::{Quat, Vec3, ViolationKind};
use shoal_law::{ObstacleField, local_command};
use shoal_plant::{Contact, CurrentProfile, Environment, GaussMarkov, RigidPlant, Six, StepStats, VehicleSetup};
use shoal_scenario::{CommsSpec, Scenario};

use super::SimError;
use super::bridged::Bridged;
use super::context::Ctx;
use crate::comms::Comms;
use crate::external::{Command, TickState};
use crate::record::{Sample, ThrusterSample};
use crate::streams::stream;
use crate::summary::{
    AuthorityLost, ContactKind, ContactRecord, RigidSummary, TorpedoSummary, VehicleAttitude, VehicleSpeed, Violation,
};

/// Runs the rigid plant from t = 0 to the end or a stop rule.
pub(super) fn run_rigid(ctx: &mut Ctx<'_, '_>, field: ObstacleField) -> Result<(), SimError> {
    let mut rig = RigidLoop::new(ctx, field)?;
    for k in 0..rig.steps {
        if rig.step(ctx, k)?.is_break() {
            break;
        }
    }
    rig.finish(ctx)
}

/// The fleet's state as the plant reports it, and what the rows need beside it.
pub(super) struct FleetState {
    pub x: Vec<Vec3>,
    pub q: Vec<Quat>,
    pub v: Vec<Vec3>,
    /// Σ|f_i| per vehicle, N, and whether a thruster is at its limit: read only for rows.
    thrust: Vec<f64>,
    saturated: Vec<bool>,
}

/// The rigid loop's working state.
pub(super) struct RigidLoop<'o> {
    plant: RigidPlant,
    /// The law's obstacles active now.
    field: ObstacleField,
    /// Physics step, s; physics steps per control tick; physics steps in the run.
    dt: f64,
    pub per_tick: u64,
    pub steps: u64,
    /// Which vehicles the plant drives (not anchored, with a rigid model).
    pub driven: Vec<bool>,
    n_driven: u64,
    /// Acoustic links (None: ideal links), navigation noise σ and each vehicle's stream.
    pub comms: Option<Comms>,
    nav_sigma: f64,
    nav: Vec<rand_pcg::Pcg64Mcg>,
    /// The external controller, if any.
    bridged: Option<Bridged<'o>>,
    /// Commands handed in for the next control tick by a run stepped from outside (empty
    /// otherwise): each replaces the law's for its vehicle, for that tick only.
    pub injected: Vec<Option<Command>>,
    /// Obstacles that appear later: (time, index), in order, and the next one.
    appear: Vec<(f64, usize)>,
    next_appear: usize,
    /// The law's command, the shaped command held until the next tick, and wrench commands.
    u: Vec<Vec3>,
    pub commands: Vec<Vec3>,
    wrench: Vec<Option<Six>>,
    pub state: FleetState,
    /// Vehicle control ticks (the law-saturation fraction's denominator).
    ticks: u64,
    /// Per vehicle: largest |roll| and |pitch| (rad), Σ attitude error² (rad²), steps counted,
    /// and the steps each allocation group lost authority.
    attitude: Vec<(f64, f64, f64, u64)>,
    authority_lost: Vec<[u64; 4]>,
    /// Per vehicle, physics steps with a torpedo fin past its stall.
    stalled_steps: Vec<u64>,
    summary: RigidSummary,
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

/// Vehicle `i`'s thrusters now: command, thrust, and whether the command is at a limit.
fn thruster_samples(plant: &RigidPlant, i: usize) -> impl Iterator<Item = ThrusterSample<'_>> {
    plant.thrusters(i).iter().enumerate().map(move |(k, spec)| {
        let command = plant.thrust_command(i).get(k).copied().unwrap_or(0.0);
        ThrusterSample {
            index: k,
            name: spec.name.as_deref().unwrap_or(""),
            command,
            thrust: plant.thrust(i).get(k).copied().unwrap_or(0.0),
            at_limit: command.abs() >= spec.limit_for(command) * (1.0 - 1e-9),
        }
    })
}

/// The plant of `s`: its vehicles, obstacles, water and current.
fn build_plant(s: &Scenario, seed: u64, dt: f64) -> Result<RigidPlant, SimError> {
    let setups: Vec<VehicleSetup> = s
        .vehicles
        .iter()
        .map(|v| VehicleSetup {
            hull: v.model.hull.clone(),
            model: v.model.rigid.clone(),
            anchored: v.model.anchored,
            position: v.position,
            attitude: Quat::from_euler_angles(0.0, 0.0, v.heading),
            yaw_mode: s.rigid.yaw,
        })
        .collect();
    let e = &s.environment;
    let env = Environment { water_density: e.water_density, gravity: e.gravity, current: e.current };
    let mut plant = RigidPlant::new(&setups, &s.obstacles, env, dt).map_err(SimError::Plant)?;
    if !e.current_profile.is_empty() {
        plant.set_current_profile(CurrentProfile::new(e.current_profile.clone()));
    }
    if let Some(g) = e.current_gauss_markov {
        let rng = stream(seed, "current", &[]);
        plant.set_current_wander(Some(GaussMarkov::new(g.time_constant, g.sigma, g.max_deviation, dt, rng)));
    }
    Ok(plant)
}

impl<'o> RigidLoop<'o> {
    pub fn new(ctx: &mut Ctx<'_, 'o>, field: ObstacleField) -> Result<Self, SimError> {
        let (s, seed) = (ctx.setup.s, ctx.setup.seed);
        let cfg = s.rigid;
        let n = s.vehicles.len();
        let dt = 1.0 / cfg.physics_rate_hz;
        let plant = build_plant(s, seed, dt)?;
        let ids: Vec<&str> = s.vehicles.iter().map(|v| v.id.as_str()).collect();
        let comms = match s.comms {
            CommsSpec::Ideal => None,
            CommsSpec::Acoustic(spec) => Some(Comms::new(spec, ctx.setup.law.graph(), &ids, seed, &ctx.measured.x)),
        };
        let driven: Vec<bool> = s.vehicles.iter().map(|v| !v.model.anchored && v.model.rigid.is_some()).collect();
        let bridged = ctx.hooks.external.take().map(|ext| Bridged::start(ext, s, &ctx.setup.ids, &driven));
        let mut appear: Vec<(f64, usize)> =
            s.obstacles.iter().enumerate().filter(|(_, o)| o.appear_at > 0.0).map(|(j, o)| (o.appear_at, j)).collect();
        appear.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut rig = RigidLoop {
            field,
            dt,
            per_tick: cfg.steps_per_tick().max(1),
            // Validation makes the duration a whole number of physics steps.
            steps: (s.duration * cfg.physics_rate_hz).round().max(1.0) as u64,
            n_driven: driven.iter().filter(|d| **d).count() as u64,
            driven,
            nav_sigma: comms.as_ref().map_or(0.0, |c| c.spec().nav_sigma),
            comms,
            nav: ids.iter().map(|id| stream(seed, "nav", &[id])).collect(),
            bridged,
            injected: Vec::new(),
            appear,
            next_appear: 0,
            u: vec![Vec3::zeros(); n],
            commands: vec![Vec3::zeros(); n],
            wrench: vec![None; n],
            state: FleetState {
                x: vec![Vec3::zeros(); n],
                q: vec![Quat::identity(); n],
                v: vec![Vec3::zeros(); n],
                thrust: vec![0.0; n],
                saturated: vec![false; n],
            },
            ticks: 0,
            attitude: vec![(0.0, 0.0, 0.0, 0); n],
            authority_lost: vec![[0; 4]; n],
            stalled_steps: vec![0; n],
            summary: RigidSummary {
                physics_rate_hz: cfg.physics_rate_hz,
                control_rate_hz: cfg.control_rate_hz,
                speed_limit_m_s: cfg.speed_limit,
                law_saturation_fraction: 0.0,
                thruster_saturation_fraction: 0.0,
                thruster_energy_j: Some(0.0),
                max_speed: ctx
                    .setup
                    .ids
                    .iter()
                    .map(|id| VehicleSpeed { vehicle: id.clone(), max_speed_m_s: 0.0 })
                    .collect(),
                contacts: Vec::new(),
                attitude: Vec::new(),
                authority_lost: Vec::new(),
                torpedoes: Vec::new(),
            },
            plant,
        };
        rig.read_state();
        ctx.measured.monitor.observe(0.0, &rig.state.x, None);
        Ok(rig)
    }

    /// Physics step `k`, from t = k·dt to (k + 1)·dt.
    pub fn step(&mut self, ctx: &mut Ctx<'_, '_>, k: u64) -> Result<ControlFlow<()>, SimError> {
        // No controller came and the policy is abort: the run ends before its first step.
        if self.bridged.as_ref().is_some_and(Bridged::aborting) {
            return Ok(Break(()));
        }
        let t = k as f64 * self.dt;
        if k.is_multiple_of(self.per_tick) {
            if self.control_tick(ctx, t).is_break() || self.apply_external(ctx, k / self.per_tick, t).is_break() {
                return Ok(Break(()));
            }
            self.shape_commands(ctx);
            if k == 0 {
                self.write_rows(ctx, 0.0)?;
                ctx.out.sample_k = 1;
            }
        }
        let t_next = (k + 1) as f64 * self.dt;
        let stats = self.step_plant(ctx);
        self.note_contacts(ctx, &stats, t_next);
        self.show_appearing(ctx, t_next);
        self.read_state();
        self.exchange_links(t_next);
        if self.check_divergence(ctx, t_next).is_break() {
            return Ok(Break(()));
        }
        self.note_motion();
        if self.judge(ctx, t_next)?.is_break() {
            return Ok(Break(()));
        }
        self.record(ctx, t_next)?;
        self.check_stops(ctx, t_next)
    }

    /// Control tick: every vehicle runs the law, with ideal links from the fleet's true
    /// positions, with acoustic links from its own (navigation) position and the newest fix it
    /// holds of each neighbour. A vehicle inside a collision zone ends the run.
    fn control_tick(&mut self, ctx: &mut Ctx<'_, '_>, t: f64) -> ControlFlow<()> {
        ctx.measured.evaluations += 1;
        let (law, x, field) = (&ctx.setup.law, &self.state.x, &self.field);
        let result = match self.comms.as_mut() {
            None => law.fleet_command(x, field, &mut self.u),
            Some(c) => (0..x.len()).filter(|&i| self.driven[i]).try_for_each(|i| {
                let own = if self.nav_sigma > 0.0 {
                    let r = &mut self.nav[i];
                    x[i] + self.nav_sigma
                        * Vec3::new(r.sample(StandardNormal), r.sample(StandardNormal), r.sample(StandardNormal))
                } else {
                    x[i]
                };
                let neighbours = c.view(i, t).map(|(w, j, fix)| (w, fix.position - law.offset(j)));
                self.u[i] = local_command(law.params(), i, &own, &(own - law.offset(i)), neighbours, field)?;
                Ok(())
            }),
        };
        match result {
            Ok(()) => Continue(()),
            Err(e) => {
                ctx.law_violation(t, e, "rigid control tick", ViolationKind::Point);
                Break(())
            }
        }
    }

    /// The tick's state goes to the external controller (if any) and its answer comes back
    /// checked; a fault under the abort policy ends the run (a "controller" violation).
    fn apply_external(&mut self, ctx: &mut Ctx<'_, '_>, tick: u64, t: f64) -> ControlFlow<()> {
        let Some(b) = self.bridged.as_mut() else { return Continue(()) };
        let st = &self.state;
        let state = TickState { tick, t, position: &st.x, attitude: &st.q, velocity: &st.v, commanded: &self.commands };
        if !b.tick(&state, ctx.setup.s, &ctx.setup.ids) {
            return Continue(());
        }
        match b.take_abort() {
            None => Continue(()),
            Some(reason) => {
                ctx.measured.stop_reason = reason;
                ctx.measured.monitor.violations.push(Violation::of_run(t, "", ViolationKind::Controller));
                Break(())
            }
        }
    }

    /// Each driven vehicle's command for the tick: the law's, or the external controller's (a
    /// velocity, or a wrench that bypasses autopilot and thrusters), clipped to the speed limit
    /// (counted as law-level saturation) and held until the next tick.
    fn shape_commands(&mut self, ctx: &mut Ctx<'_, '_>) {
        let (s, m) = (ctx.setup.s, &mut ctx.measured);
        for i in 0..self.u.len() {
            self.wrench[i] = None;
            if !self.driven[i] {
                self.commands[i] = Vec3::zeros();
                continue;
            }
            m.max_command = m.max_command.max(self.u[i].norm());
            let mut c = self.u[i];
            if let Some(b) = self.bridged.as_mut() {
                (c, self.wrench[i]) = b.command(i, self.u[i], self.state.x[i], s.bridge.on_fault);
            }
            match self.injected.get_mut(i).and_then(Option::take) {
                Some(Command::Velocity(v)) => c = v,
                Some(Command::Wrench(w)) => (c, self.wrench[i]) = (Vec3::zeros(), Some(w)),
                None => {}
            }
            self.ticks += 1;
            if shape(&mut c, s.rigid.speed_limit) {
                m.speed_limited_ticks += 1;
            }
            self.commands[i] = c;
        }
    }

    /// One plant step (current, autopilot, allocation, hydrodynamics, rapier); its counters.
    fn step_plant(&mut self, ctx: &mut Ctx<'_, '_>) -> StepStats {
        let wrench = &self.wrench;
        let stats = self.plant.step_mixed(&self.commands, |i| wrench[i]);
        let m = &mut ctx.measured;
        m.steps += 1;
        m.actuator_limit_steps += stats.saturated as u64;
        let energy = &mut self.summary.thruster_energy_j;
        *energy = energy.zip(stats.energy).map(|(a, b)| a + b);
        stats
    }

    /// rapier's contacts are the plant's account, kept as a cross-check; the verdict is the
    /// independent judge's (shoal-safety, from the poses alone).
    fn note_contacts(&mut self, ctx: &Ctx<'_, '_>, stats: &StepStats, t_next: f64) {
        let (ids, obstacles) = (&ctx.setup.ids, &ctx.setup.s.obstacles);
        for &(c, _) in &stats.contacts {
            let (a, b, kind) = match c {
                Contact::Vehicles(a, b) => (ids[a].clone(), ids[b].clone(), ContactKind::VehicleVehicle),
                Contact::Obstacle { vehicle, obstacle } => {
                    (ids[vehicle].clone(), obstacles[obstacle].id.to_string(), ContactKind::VehicleObstacle)
                }
            };
            self.summary.contacts.push(ContactRecord { t: t_next, a, b, kind });
        }
    }

    /// Obstacles whose appear time has come join the plant and the law's field.
    fn show_appearing(&mut self, ctx: &Ctx<'_, '_>, t_next: f64) {
        while self.next_appear < self.appear.len() && self.appear[self.next_appear].0 <= t_next {
            self.plant.show_obstacle(self.appear[self.next_appear].1);
            self.next_appear += 1;
            self.field = ObstacleField::active_at(&ctx.setup.law_obstacles, t_next);
        }
    }

    /// Positions, attitudes and velocities from the plant.
    fn read_state(&mut self) {
        let st = &mut self.state;
        for i in 0..st.x.len() {
            let p = self.plant.state(i);
            (st.x[i], st.q[i], st.v[i]) = (p.position, p.attitude, p.velocity);
        }
    }

    /// Acoustic links: broadcasts due now are sent, copies due now delivered.
    fn exchange_links(&mut self, t_next: f64) {
        if let Some(c) = self.comms.as_mut() {
            c.advance(t_next, &self.state.x);
        }
    }

    /// Never write a NaN: a non-finite pose, velocity, command or thrust ends the run, saying
    /// whose, what and when, and the last finite rows stay the last rows.
    fn check_divergence(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64) -> ControlFlow<()> {
        let st = &self.state;
        let vec_ok = |v: &Vec3| v.iter().all(|c| c.is_finite());
        let bad = (0..st.x.len()).find_map(|i| {
            let what = if !vec_ok(&st.x[i]) {
                "position"
            } else if !st.q[i].coords.iter().all(|c| c.is_finite()) {
                "attitude"
            } else if !vec_ok(&st.v[i]) {
                "velocity"
            } else if !vec_ok(&self.commands[i]) {
                "command"
            } else if !self.plant.thrust(i).iter().all(|f| f.is_finite()) {
                "thrust"
            } else {
                return None;
            };
            Some((i, what))
        });
        let Some((i, what)) = bad else { return Continue(()) };
        ctx.diverged(t_next, Some(i), what);
        Break(())
    }

    /// Each driven vehicle's top speed, attitude (largest roll and pitch, error from the
    /// autopilot's target) and the allocation groups that lost authority this step.
    fn note_motion(&mut self) {
        for (i, vi) in self.state.v.iter().enumerate() {
            let m = &mut self.summary.max_speed[i].max_speed_m_s;
            *m = m.max(vi.norm());
            let Some(target) = self.plant.attitude_target(i) else { continue };
            let q = self.state.q[i].quaternion();
            let a = &mut self.attitude[i];
            // Roll and pitch as nalgebra's Euler angles compute them, with the trigonometry done
            // only when the angle could beat the largest so far (it rarely does).
            let (sr, cr) = (2.0 * (q.w * q.i + q.j * q.k), 1.0 - 2.0 * (q.i * q.i + q.j * q.j));
            if !(cr > 0.0 && sr.abs() <= a.0.tan() * cr && a.0 < std::f64::consts::FRAC_PI_2) {
                a.0 = a.0.max(sr.atan2(cr).abs());
            }
            let sp = 2.0 * (q.w * q.j - q.k * q.i);
            if sp.abs() > a.1.sin() {
                a.1 = a.1.max(sp.clamp(-1.0, 1.0).asin().abs());
            }
            let error = self.state.q[i].angle_to(&target);
            a.2 += error * error;
            a.3 += 1;
            for (lost, share) in self.authority_lost[i].iter_mut().zip(self.plant.authority(i)) {
                *lost += u64::from(share < 1.0);
            }
            self.stalled_steps[i] += u64::from(self.plant.stalled_fins(i) > 0);
        }
    }

    /// The judge on the new poses. A reference point inside a collision
    /// zone is recorded as a violation, and the law is undefined there, so the run ends (as on
    /// the ideal plant), with rows at that time.
    fn judge(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64) -> Result<ControlFlow<()>, SimError> {
        let m = &mut ctx.measured;
        m.t = t_next;
        m.x.copy_from_slice(&self.state.x);
        m.monitor.attitudes.copy_from_slice(&self.state.q);
        if !m.monitor.observe(t_next, &self.state.x, None) {
            return Ok(Continue(()));
        }
        m.stop_reason =
            format!("a vehicle entered a collision zone at t = {} s (see violations)", crate::summary::round_t(t_next));
        if ctx.out.last_sample_t != t_next {
            self.write_rows(ctx, t_next)?;
        }
        Ok(Break(()))
    }

    /// Rows at the output rate.
    fn record(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64) -> Result<(), SimError> {
        let out = &mut ctx.out;
        if t_next >= out.sample_time(out.sample_k) - 1e-9 * self.dt {
            while out.sample_time(out.sample_k) <= t_next + 1e-9 * self.dt {
                out.sample_k += 1;
            }
            self.write_rows(ctx, t_next)?;
        }
        Ok(())
    }

    /// The consensus stop rule; the figures refreshed for a checkpoint that is due; then the
    /// context's tick (progress, observer, checkpoint, interrupt).
    fn check_stops(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64) -> Result<ControlFlow<()>, SimError> {
        let s = ctx.setup.s;
        let held = |g: &f64| s.consensus.stop && t_next - g >= s.consensus.hold - 1e-9;
        if let Some(g) = ctx.measured.monitor.gathered_since.filter(held) {
            ctx.measured.stop_reason = format!(
                "consensus: spread stayed under {} m for {} s (from t = {} s)",
                s.consensus.tolerance,
                s.consensus.hold,
                crate::summary::round_t(g)
            );
            return Ok(Break(()));
        }
        if ctx.out.checkpoint_due() {
            self.publish(ctx);
            ctx.measured.bridge = self.bridged.as_ref().map(|b| b.summary().clone());
        }
        Ok(if ctx.tick()? { Break(()) } else { Continue(()) })
    }

    /// The rigid figures as of now into the context (for a checkpoint or the end).
    pub fn publish(&mut self, ctx: &mut Ctx<'_, '_>) {
        let m = &mut ctx.measured;
        self.summary.law_saturation_fraction = m.speed_limited_ticks as f64 / self.ticks.max(1) as f64;
        self.summary.thruster_saturation_fraction =
            m.actuator_limit_steps as f64 / (m.steps * self.n_driven).max(1) as f64;
        self.summary.attitude = (0..self.attitude.len())
            .filter(|&i| self.attitude[i].3 > 0)
            .map(|i| {
                let (roll, pitch, sum_sq, steps) = self.attitude[i];
                VehicleAttitude {
                    vehicle: ctx.setup.ids[i].clone(),
                    max_roll_deg: roll.to_degrees(),
                    max_pitch_deg: pitch.to_degrees(),
                    rms_attitude_error_deg: (sum_sq / steps as f64).sqrt().to_degrees(),
                }
            })
            .collect();
        self.summary.authority_lost = (0..self.attitude.len())
            .filter(|&i| self.attitude[i].3 > 0)
            .map(|i| {
                let [roll_pitch_steps, yaw_steps, heave_steps, horizontal_steps] = self.authority_lost[i];
                AuthorityLost {
                    vehicle: ctx.setup.ids[i].clone(),
                    roll_pitch_steps,
                    yaw_steps,
                    heave_steps,
                    horizontal_steps,
                }
            })
            .collect();
        self.summary.torpedoes = (0..self.attitude.len())
            .filter_map(|i| {
                let f = self.plant.shortfall(i)?;
                Some(TorpedoSummary {
                    vehicle: ctx.setup.ids[i].clone(),
                    unrealised_share: f.share(f.unrealised),
                    below_min_speed_share: f.share(f.below_min_speed),
                    turn_limited_share: f.share(f.turn_limited),
                    climb_limited_share: f.share(f.climb_limited),
                    loiter_s: f.loiter_s,
                    turn_limited_s: f.turn_limited_s,
                    climb_limited_s: f.climb_limited_s,
                    stalled_fin_steps: self.stalled_steps[i],
                })
            })
            .collect();
        let m = &mut ctx.measured;
        m.rigid = Some(self.summary.clone());
        m.comms = self.comms.as_ref().map(Comms::summary);
    }

    /// Rows of every vehicle at `t` (thrust and saturation read from the plant now).
    fn write_rows(&mut self, ctx: &mut Ctx<'_, '_>, t: f64) -> Result<(), SimError> {
        let st = &mut self.state;
        for (i, thrust) in st.thrust.iter_mut().enumerate() {
            *thrust =
                self.plant.propeller_thrust(i).unwrap_or_else(|| self.plant.thrust(i).iter().map(|f| f.abs()).sum());
            st.saturated[i] = self.plant.saturated(i);
        }
        let r =
            Sample { x: &st.x, q: &st.q, v: &st.v, u: &self.commands, thrust: &st.thrust, saturated: &st.saturated };
        ctx.write_sample(t, &r)?;
        if ctx.out.wants_thrusters() {
            for i in 0..st.x.len() {
                ctx.out.thruster_rows(t, &ctx.setup.ids[i], thruster_samples(&self.plant, i))?;
            }
        }
        Ok(())
    }

    /// After the last step: the figures, the bridge's end (a fault before the first tick under
    /// the abort policy is its violation), and the final rows if the end is not a sample.
    pub fn finish(&mut self, ctx: &mut Ctx<'_, '_>) -> Result<(), SimError> {
        self.publish(ctx);
        if let Some(mut b) = self.bridged.take() {
            let aborted = b.take_abort().map(|reason| {
                ctx.measured.stop_reason = reason;
                ctx.measured.monitor.violations.push(Violation::of_run(0.0, "", ViolationKind::Controller));
            });
            let s = ctx.setup.s;
            let (summary, went) = b.end(ctx.measured.t, s);
            // A controller that went fails the run (unless the scenario says its policy may fly
            // on); an abort has said so already.
            let already = aborted.is_some()
                || ctx.measured.monitor.violations.iter().any(|v| v.kind == ViolationKind::Controller);
            if let Some(t) = went.filter(|_| s.bridge.require_controller && !already) {
                ctx.measured.monitor.violations.push(Violation::of_run(t, "", ViolationKind::Controller));
            }
            ctx.measured.bridge = Some(summary);
        }
        let st = &self.state;
        let finite = st.x.iter().chain(&st.v).all(|p| p.iter().all(|c| c.is_finite()));
        if ctx.out.last_sample_t != ctx.measured.t && finite {
            self.write_rows(ctx, ctx.measured.t)?;
        }
        Ok(())
    }
}
