//! The ideal plant's loops (ẋ_i = u_i): adaptive dopri5 with event location on zone boundaries
//! and the consensus tolerance, or fixed-step euler (zero-order hold) / rk4. Each is a type whose
//! methods are the stages of one step, in ARCHITECTURE.md's order.

use std::ops::ControlFlow::{self, Break, Continue};

use shoal_core::{Vec3, ViolationKind};
use shoal_law::{ConsensusLaw, LawError, ObstacleField};
use shoal_scenario::{Integrator, Scenario};

use super::SimError;
use super::context::Ctx;
use crate::dopri::{Dopri5, StepError};

/// Interior points per dopri5 step at which clearance and zone boundaries are sampled.
const INTERIOR: usize = 8;

/// Runs the ideal plant: V(X0) and the first rows at t = 0, the integrator's loop, then a
/// final row if the end is not on the output grid.
pub(super) fn run_ideal(ctx: &mut Ctx<'_, '_>, field0: ObstacleField) -> Result<(), SimError> {
    let s = ctx.setup.s;
    let x0 = ctx.measured.x.clone();
    let terms0 = ctx.law_at(&x0, &field0);
    ctx.measured.v0 = terms0.map(|t| t.v);
    if let Some(t) = &terms0 {
        ctx.note_terms(t);
    }
    ctx.measured.monitor.observe(0.0, &x0, terms0.as_ref());
    let u0 = ctx.measured.u.clone();
    ctx.write_rows(0.0, &x0, &u0)?;
    ctx.out.sample_k = 1;
    match s.integrator {
        Integrator::Dopri5 { rtol, atol, max_step } => DopriLoop::new(ctx, field0, rtol, atol, max_step).run(ctx)?,
        Integrator::Euler { step } => FixedLoop::new(s, field0, step, false).run(ctx)?,
        Integrator::Rk4 { step } => FixedLoop::new(s, field0, step, true).run(ctx)?,
    }
    if ctx.out.last_sample_t != ctx.measured.t {
        let x = ctx.measured.x.clone();
        let field = ObstacleField::active_at(&ctx.setup.law_obstacles, ctx.measured.t);
        ctx.law_at(&x, &field);
        let u = ctx.measured.u.clone();
        ctx.write_rows(ctx.measured.t, &x, &u)?;
    }
    Ok(())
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

fn unpack(y: &[f64], x: &mut [Vec3]) {
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = Vec3::new(y[3 * i], y[3 * i + 1], y[3 * i + 2]);
    }
}

/// The consensus stop rule's reason.
fn consensus_reason(s: &Scenario, since: f64) -> String {
    format!(
        "consensus: spread stayed under {} m for {} s (from t = {} s)",
        s.consensus.tolerance,
        s.consensus.hold,
        crate::summary::round_t(since)
    )
}

/// The dopri5 loop: state y = (x_1 … x_n, J1, J2, J3).
struct DopriLoop {
    n: usize,
    stepper: Dopri5,
    field: ObstacleField,
    appear: std::iter::Peekable<std::vec::IntoIter<f64>>,
    /// Boundary functions at the start of the step and at the current sample.
    b_prev: Vec<f64>,
    b_cur: Vec<f64>,
    /// Scratch for dense-output samples.
    xs: Vec<Vec3>,
    ys: Vec<f64>,
    /// Scratch for the right-hand side.
    rx: Vec<Vec3>,
    ru: Vec<Vec3>,
    /// Times closer than this are the same time.
    eps_t: f64,
}

impl DopriLoop {
    fn new(ctx: &mut Ctx<'_, '_>, field: ObstacleField, rtol: f64, atol: f64, max_step: f64) -> Self {
        let s = ctx.setup.s;
        let n = s.vehicles.len();
        let dim = 3 * n + 3;
        let mut stepper = Dopri5::new(dim, rtol, atol, max_step);
        let mut y = vec![0.0; dim];
        for (i, p) in ctx.measured.x.iter().enumerate() {
            y[3 * i..3 * i + 3].copy_from_slice(p.as_slice());
        }
        stepper.reset(0.0, &y);
        let mut b_prev = Vec::new();
        ctx.measured.monitor.boundary_values(0.0, &ctx.measured.x, &mut b_prev);
        Self {
            n,
            stepper,
            field,
            appear: appear_times(s).into_iter().peekable(),
            b_prev,
            b_cur: Vec::new(),
            xs: vec![Vec3::zeros(); n],
            ys: vec![0.0; dim],
            rx: vec![Vec3::zeros(); n],
            ru: vec![Vec3::zeros(); n],
            eps_t: 1e-12 * s.duration.max(1.0),
        }
    }

    /// A turn: the context's tick, then either a stop or an appear restart at a limit, or one
    /// accepted step (integrate, locate events, record, settle).
    fn run(mut self, ctx: &mut Ctx<'_, '_>) -> Result<(), SimError> {
        loop {
            if ctx.tick()? {
                return Ok(());
            }
            let t = self.stepper.t();
            let (t_limit, stop_at) = self.limit(ctx, t);
            if t >= t_limit - self.eps_t {
                if self.at_limit(ctx, t, stop_at).is_break() {
                    return Ok(());
                }
                continue;
            }
            if self.integrate(ctx, t, t_limit).is_break() {
                return Ok(());
            }
            let (end, event) = self.locate_events(ctx);
            self.record_samples(ctx, end)?;
            if self.settle(ctx, end, event).is_break() {
                return Ok(());
            }
        }
    }

    /// Where this step must stop: the duration, the next appear time, the consensus stop.
    fn limit(&mut self, ctx: &Ctx<'_, '_>, t: f64) -> (f64, Option<f64>) {
        let s = ctx.setup.s;
        let mut t_limit = s.duration;
        if let Some(&ta) = self.appear.peek() {
            t_limit = t_limit.min(ta);
        }
        let gathered = ctx.measured.monitor.gathered_since;
        let stop_at = if s.consensus.stop { gathered.map(|g| g + s.consensus.hold) } else { None };
        if let Some(ts) = stop_at {
            t_limit = t_limit.min(ts.max(t));
        }
        (t_limit, stop_at)
    }

    /// At a limit: stop (consensus, the end) or let an obstacle appear and restart there.
    fn at_limit(&mut self, ctx: &mut Ctx<'_, '_>, t: f64, stop_at: Option<f64>) -> ControlFlow<()> {
        let s = ctx.setup.s;
        if stop_at.is_some_and(|ts| t >= ts - self.eps_t) {
            ctx.measured.stop_reason = consensus_reason(s, ctx.measured.monitor.gathered_since.unwrap_or(t));
            return Break(());
        }
        if t >= s.duration - self.eps_t {
            return Break(());
        }
        // An obstacle appears now (at exactly its appear time, whatever rounding did to t).
        let ta = self.appear.next().unwrap_or(t);
        let (new, ok) = ctx.appear(ta, &self.field);
        self.field = new;
        if !ok {
            return Break(());
        }
        self.stepper.reset(t, self.stepper.y().to_vec().as_slice());
        ctx.measured.monitor.boundary_values(t, &ctx.measured.x, &mut self.b_prev);
        Continue(())
    }

    /// One dopri5 step toward `t_limit` with the law (and the certificate's integrands) as the
    /// right-hand side; a law failure is a violation that ends the run.
    fn integrate(&mut self, ctx: &mut Ctx<'_, '_>, t: f64, t_limit: f64) -> ControlFlow<()> {
        let DopriLoop { n, stepper, field, rx, ru, .. } = self;
        let (n, law) = (*n, &ctx.setup.law);
        let mut rhs = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), LawError> {
            unpack(y, rx);
            let terms = law.evaluate(rx, field, Some(ru))?;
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
        let m = &mut ctx.measured;
        m.evaluations += stepper.evaluations - evals_before;
        m.steps = stepper.accepted;
        m.rejected = stepper.rejected;
        match result {
            Ok(()) => Continue(()),
            Err(StepError::Rhs(e)) => {
                ctx.law_violation(t, e, "dopri5", ViolationKind::Point);
                Break(())
            }
            Err(StepError::StepUnderflow { t: tu, last }) => {
                match last {
                    Some(e) => ctx.law_violation(
                        tu,
                        e,
                        "dopri5 step underflow at a collision-zone boundary",
                        ViolationKind::Point,
                    ),
                    None => ctx.diverged(tu, None, "dopri5 could not advance (step size underflow)"),
                }
                Break(())
            }
        }
    }

    /// Zone-boundary and consensus crossings inside the step: the end of the step, or the
    /// earliest crossing (bisected on the dense output) and whether the step is cut there.
    fn locate_events(&mut self, ctx: &mut Ctx<'_, '_>) -> (f64, bool) {
        let (t0, t1) = (self.stepper.t_prev(), self.stepper.t());
        let samples = self.interior_samples(ctx, t0, t1);
        let mut t_lo = t0;
        for k in 1..=samples {
            let tk = if k == samples { t1 } else { t0 + (t1 - t0) * k as f64 / samples as f64 };
            self.stepper.dense(tk, &mut self.ys);
            unpack(&self.ys, &mut self.xs);
            let monitor = &mut ctx.measured.monitor;
            monitor.boundary_values(tk, &self.xs, &mut self.b_cur);
            if k < samples {
                monitor.clearance(tk, &self.xs);
            }
            // Most samples cross nothing: look before collecting what crossed.
            if self.b_prev.iter().zip(&self.b_cur).any(|(a, b)| sign_changed(*a, *b)) {
                let changed: Vec<usize> =
                    (0..self.b_cur.len()).filter(|&c| sign_changed(self.b_prev[c], self.b_cur[c])).collect();
                let end = changed.iter().map(|&c| self.bisect(ctx, c, t_lo, tk)).fold(tk, f64::min);
                return (end, end < t1);
            }
            t_lo = tk;
        }
        (t1, false)
    }

    /// Only steps that may bring a vehicle near a zone are sampled inside: a vehicle moves at
    /// most about h·max|u| in a step, and 2·h·max(|u(t0)|, |u(t1)|) is a generous bound on that.
    fn interior_samples(&mut self, ctx: &Ctx<'_, '_>, t0: f64, t1: f64) -> usize {
        let n = self.n;
        let vmax =
            |d: &[f64]| (0..n).map(|i| Vec3::new(d[3 * i], d[3 * i + 1], d[3 * i + 2]).norm()).fold(0.0, f64::max);
        let reach = 2.0 * (t1 - t0) * vmax(self.stepper.dy()).max(vmax(self.stepper.dy_prev()));
        unpack(self.stepper.y(), &mut self.xs);
        if ctx.measured.monitor.near_any_zone(t1, &ctx.measured.x, &self.xs, reach) { INTERIOR } else { 1 }
    }

    /// The crossing of boundary function `c` in [a, b], to ~1 ulp.
    fn bisect(&mut self, ctx: &Ctx<'_, '_>, c: usize, mut a: f64, mut b: f64) -> f64 {
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            self.stepper.dense(m, &mut self.ys);
            unpack(&self.ys, &mut self.xs);
            if sign_changed(self.b_prev[c], ctx.measured.monitor.boundary_value(c, m, &self.xs)) {
                b = m;
            } else {
                a = m;
            }
        }
        b
    }

    /// Output samples in (t0, end] from the dense output.
    fn record_samples(&mut self, ctx: &mut Ctx<'_, '_>, end: f64) -> Result<(), SimError> {
        loop {
            let ts = ctx.out.sample_time(ctx.out.sample_k);
            if ts > end + self.eps_t {
                return Ok(());
            }
            self.stepper.dense(ts, &mut self.ys);
            unpack(&self.ys, &mut self.xs);
            let terms = ctx.law_at(&self.xs, &self.field);
            if let Some(tt) = &terms {
                ctx.note_terms(tt);
            }
            ctx.measured.monitor.observe(ts.min(end), &self.xs, terms.as_ref());
            let u = ctx.measured.u.clone();
            ctx.write_rows(ts, &self.xs, &u)?;
            ctx.out.sample_k += 1;
        }
    }

    /// The state at the end of the (possibly cut) step: observed, and the run ends if a vehicle
    /// is inside a collision zone.
    fn settle(&mut self, ctx: &mut Ctx<'_, '_>, end: f64, event: bool) -> ControlFlow<()> {
        if event {
            self.stepper.dense(end, &mut self.ys);
            self.stepper.reset(end, &self.ys);
        } else {
            self.ys.copy_from_slice(self.stepper.y());
        }
        let n = self.n;
        unpack(&self.ys, &mut self.xs);
        ctx.measured.t = end;
        ctx.measured.x.copy_from_slice(&self.xs);
        ctx.measured.j = [self.ys[3 * n], self.ys[3 * n + 1], self.ys[3 * n + 2]];
        let terms = ctx.law_at(&self.xs, &self.field);
        if let Some(tt) = &terms {
            ctx.note_terms(tt);
        }
        let inside = ctx.measured.monitor.observe(end, &self.xs, terms.as_ref());
        ctx.measured.monitor.boundary_values(end, &self.xs, &mut self.b_prev);
        if !inside {
            return Continue(());
        }
        // A step ends exactly at each appear time, where the new obstacle already counts.
        ctx.measured.stop_reason = if self.appear.peek().is_some_and(|&ta| end >= ta - self.eps_t) {
            format!("an obstacle appeared at t = {} s over a vehicle (see violations)", crate::summary::round_t(end))
        } else {
            format!("a vehicle entered a collision zone at t = {} s (see violations)", crate::summary::round_t(end))
        };
        Break(())
    }
}

/// The fixed-step loop: euler (the law held over the step) or rk4.
struct FixedLoop {
    field: ObstacleField,
    h: f64,
    rk4: bool,
    steps: u64,
    appear: Vec<f64>,
    next_appear: usize,
    /// The stages' velocities and certificate rates.
    k_stage: [Vec<Vec3>; 4],
    rates: [[f64; 3]; 4],
    /// Scratch: a stage's positions, the step's start and end.
    xs: Vec<Vec3>,
    x: Vec<Vec3>,
    xn: Vec<Vec3>,
    /// The law at the step's start state was already evaluated at the end of the previous step
    /// (for the monitor and the rows): its rates, reused (`measured.u` holds U there).
    cached: Option<[f64; 3]>,
}

impl FixedLoop {
    fn new(s: &Scenario, field: ObstacleField, h: f64, rk4: bool) -> Self {
        let n = s.vehicles.len();
        Self {
            field,
            h,
            rk4,
            steps: (s.duration / h - 1e-9).ceil().max(1.0) as u64,
            appear: appear_times(s),
            next_appear: 0,
            k_stage: std::array::from_fn(|_| vec![Vec3::zeros(); n]),
            rates: [[0.0; 3]; 4],
            xs: vec![Vec3::zeros(); n],
            x: vec![Vec3::zeros(); n],
            xn: vec![Vec3::zeros(); n],
            cached: None,
        }
    }

    fn run(mut self, ctx: &mut Ctx<'_, '_>) -> Result<(), SimError> {
        let duration = ctx.setup.s.duration;
        for k in 0..self.steps {
            if ctx.tick()? {
                return Ok(());
            }
            let t = ctx.measured.t;
            let t_next = ((k + 1) as f64 * self.h).min(duration);
            let dt = t_next - t;
            self.x.copy_from_slice(&ctx.measured.x);
            if self.first_stage(ctx, t).is_break() || (self.rk4 && self.rk4_stages(ctx, t, dt).is_break()) {
                return Ok(());
            }
            self.advance(ctx, t_next, dt);
            if self.observe(ctx, t_next).is_break() {
                return Ok(());
            }
            self.record(ctx, t_next)?;
            if self.check_consensus(ctx, t_next).is_break() {
                return Ok(());
            }
        }
        Ok(())
    }

    /// The law at the step's start (cached from the previous step's end when it was evaluated).
    fn first_stage(&mut self, ctx: &mut Ctx<'_, '_>, t: f64) -> ControlFlow<()> {
        let r = match self.cached.take() {
            Some(r) => {
                self.k_stage[0].copy_from_slice(&ctx.measured.u);
                Ok(r)
            }
            None => {
                ctx.measured.evaluations += 1;
                stage(&ctx.setup.law, &self.field, &self.x, &mut self.k_stage[0])
            }
        };
        match r {
            Ok(r) => {
                self.rates[0] = r;
                Continue(())
            }
            Err(e) => {
                ctx.law_violation(t, e, "euler/rk4 step", ViolationKind::Point);
                Break(())
            }
        }
    }

    /// RK4's three further stages; a stage inside a collision zone ends the run.
    fn rk4_stages(&mut self, ctx: &mut Ctx<'_, '_>, t: f64, dt: f64) -> ControlFlow<()> {
        for (st, c) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
            for i in 0..self.x.len() {
                self.xs[i] = self.x[i] + c * dt * self.k_stage[st - 1][i];
            }
            let r = stage(&ctx.setup.law, &self.field, &self.xs, &mut self.k_stage[st]);
            ctx.measured.evaluations += 1;
            match r {
                Ok(r) => self.rates[st] = r,
                Err(e) => {
                    ctx.law_violation(t + c * dt, e, "rk4 stage", ViolationKind::Stage);
                    return Break(());
                }
            }
        }
        Continue(())
    }

    /// The step's update of the positions and the certificate's integrals.
    fn advance(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64, dt: f64) {
        let (k, r, m) = (&self.k_stage, &self.rates, &mut ctx.measured);
        if self.rk4 {
            for i in 0..self.x.len() {
                m.x[i] = self.x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
            }
            for c in 0..3 {
                m.j[c] += dt / 6.0 * (r[0][c] + 2.0 * r[1][c] + 2.0 * r[2][c] + r[3][c]);
            }
        } else {
            for i in 0..self.x.len() {
                m.x[i] = self.x[i] + dt * k[0][i];
            }
            for c in 0..3 {
                m.j[c] += dt * r[0][c];
            }
        }
        let moved = self.x.iter().zip(&m.x).map(|(a, b)| (b - a).norm()).fold(0.0, f64::max);
        m.max_step_move = m.max_step_move.max(moved);
        m.t = t_next;
        m.steps += 1;
    }

    /// Obstacles appear at the first step time at or after their appear time; otherwise the
    /// law at the new state (cached for the next step) and the judge. A step inside a
    /// collision zone ends the run.
    fn observe(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64) -> ControlFlow<()> {
        let mut appeared = false;
        while self.next_appear < self.appear.len() && self.appear[self.next_appear] <= t_next {
            self.next_appear += 1;
            appeared = true;
        }
        self.xn.copy_from_slice(&ctx.measured.x);
        if appeared {
            let (new, ok) = ctx.appear(t_next, &self.field);
            self.field = new;
            return if ok { Continue(()) } else { Break(()) };
        }
        let terms = ctx.law_at(&self.xn, &self.field);
        if let Some(tt) = &terms {
            ctx.note_terms(tt);
        }
        self.cached = terms.map(|t| [t.effort_rate, t.consensus_rate, t.h]);
        if !ctx.measured.monitor.observe(t_next, &self.xn, terms.as_ref()) {
            return Continue(());
        }
        ctx.measured.stop_reason = format!(
            "a {} step of {} s landed inside a collision zone at t = {} s (see violations); the law is undefined there",
            if self.rk4 { "rk4" } else { "euler" },
            self.h,
            crate::summary::round_t(t_next)
        );
        Break(())
    }

    /// Rows at the output rate (`measured.u` holds the law at the new state).
    fn record(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64) -> Result<(), SimError> {
        let h = self.h;
        if t_next >= ctx.out.sample_time(ctx.out.sample_k) - 1e-9 * h {
            while ctx.out.sample_time(ctx.out.sample_k) <= t_next + 1e-9 * h {
                ctx.out.sample_k += 1;
            }
            let u = ctx.measured.u.clone();
            ctx.write_rows(t_next, &self.xn, &u)?;
        }
        Ok(())
    }

    /// The consensus stop rule.
    fn check_consensus(&mut self, ctx: &mut Ctx<'_, '_>, t_next: f64) -> ControlFlow<()> {
        let s = ctx.setup.s;
        let held = |g: &f64| s.consensus.stop && t_next - g >= s.consensus.hold - 1e-9 * self.h;
        match ctx.measured.monitor.gathered_since.filter(held) {
            Some(g) => {
                ctx.measured.stop_reason = consensus_reason(s, g);
                Break(())
            }
            None => Continue(()),
        }
    }
}

/// One stage of a fixed-step scheme: the law's velocities into `out`, and the certificate's
/// rates.
fn stage(law: &ConsensusLaw, field: &ObstacleField, x: &[Vec3], out: &mut [Vec3]) -> Result<[f64; 3], LawError> {
    law.evaluate(x, field, Some(out)).map(|t| [t.effort_rate, t.consensus_rate, t.h])
}
