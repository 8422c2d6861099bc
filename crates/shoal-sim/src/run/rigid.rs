//! The multi-rate loop of the rigid plant (DESIGN.md §3): the law at the control rate from the
//! vehicles' states, the command shaped and held; the autopilot, thrusters, hydrodynamics and one
//! rapier step at the physics rate; the monitor every physics step.

use shoal_core::{Quat, Vec3};
use shoal_law::ObstacleField;
use shoal_plant::{Contact, Environment, RigidPlant, VehicleSetup};

use super::{Ctx, SimError};
use crate::summary::{ContactRecord, RigidSummary, VehicleSpeed, Violation};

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
    let driven: Vec<bool> = s.vehicles.iter().map(|v| !v.model.anchored && v.model.rigid.is_some()).collect();
    let n_driven = driven.iter().filter(|d| **d).count() as u64;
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
    let (mut ticks, mut clipped, mut saturated_steps) = (0u64, 0u64, 0u64);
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
    let total_thrust = |plant: &RigidPlant, thrust: &mut [f64]| {
        for (i, t) in thrust.iter_mut().enumerate() {
            *t = plant.thrust(i).iter().map(|f| f.abs()).sum();
        }
    };
    let fractions = |summary: &mut RigidSummary, clipped: u64, ticks: u64, saturated: u64, steps: u64| {
        summary.law_saturation_fraction = clipped as f64 / ticks.max(1) as f64;
        summary.thruster_saturation_fraction = saturated as f64 / (steps * n_driven).max(1) as f64;
    };
    read(&plant, &mut x, &mut q, &mut v);
    ctx.monitor.observe(0.0, &x, None);

    for k in 0..steps {
        let t = k as f64 * dt;
        if k % per_tick == 0 {
            // Control tick: every vehicle runs the law from the fleet's current states.
            ctx.evaluations += 1;
            if let Err(e) = ctx.law.fleet_command(&x, &field, &mut u) {
                ctx.law_violation(t, e, "rigid control tick", "point");
                break;
            }
            for i in 0..n {
                if !driven[i] {
                    commands[i] = Vec3::zeros();
                    continue;
                }
                ctx.max_command = ctx.max_command.max(u[i].norm());
                let mut c = u[i];
                ticks += 1;
                if shape(&mut c, cfg.speed_limit) {
                    clipped += 1;
                    ctx.speed_limited_ticks += 1;
                }
                commands[i] = c;
            }
            if k == 0 {
                total_thrust(&plant, &mut thrust);
                ctx.write_full_rows(0.0, &x, &q, &v, &commands, &thrust)?;
                ctx.sample_k = 1;
            }
        }
        let stats = plant.step(&commands);
        ctx.steps += 1;
        saturated_steps += stats.saturated as u64;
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
                total_thrust(&plant, &mut thrust);
                ctx.write_full_rows(t_next, &x, &q, &v, &commands, &thrust)?;
            }
            break;
        }
        if t_next >= ctx.sample_time(ctx.sample_k) - 1e-9 * dt {
            while ctx.sample_time(ctx.sample_k) <= t_next + 1e-9 * dt {
                ctx.sample_k += 1;
            }
            total_thrust(&plant, &mut thrust);
            ctx.write_full_rows(t_next, &x, &q, &v, &commands, &thrust)?;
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
            fractions(&mut summary, clipped, ticks, saturated_steps, ctx.steps);
            ctx.rigid = Some(summary.clone());
        }
        if ctx.tick()? {
            break;
        }
    }
    fractions(&mut summary, clipped, ticks, saturated_steps, ctx.steps);
    ctx.rigid = Some(summary);
    let finite = x.iter().chain(&v).all(|p| p.iter().all(|c| c.is_finite()));
    if ctx.last_sample_t != ctx.t && finite {
        total_thrust(&plant, &mut thrust);
        ctx.write_full_rows(ctx.t, &x, &q, &v, &commands, &thrust)?;
    }
    Ok(())
}
