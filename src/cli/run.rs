//! `shoal run`: one scenario into its run directory, with progress, an optional live video and
//! an optional external controller; the summary printed.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context;
use shoal::core::ViolationKind;
use shoal::{RunOptions, Summary, Verdict};

use super::args::RunArgs;
use super::bridge::Controller;
use super::progress::Progress;
use super::video::Live;
use super::{EXIT_BAD_INPUT, bad_input, chain, exit_for, load};

pub fn run(a: RunArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<u8> {
    let loaded = load(a.scenario.as_deref()).and_then(|s| match a.plant {
        Some(p) => s.with_plant(p.kind()),
        None => Ok(s),
    });
    let s = match loaded {
        Ok(s) => s,
        Err(e) => return Ok(bad_input(e)),
    };
    let (s, mut controller) = match Controller::from_flags(s, &a.bridge, interrupt.clone()) {
        Ok(x) => x,
        Err(e) => return Ok(bad_input(chain(&e))),
    };
    let out = a.out.unwrap_or_else(|| PathBuf::from("runs").join(s.dir_name()));
    if let Err(e) = remove_stale_video(&out, a.video, a.frames) {
        return Ok(bad_input(chain(&e)));
    }
    let mut live = match Live::start(&s, &out, a.video, a.frames, &a.look) {
        Ok(v) => v,
        Err(e) => return Ok(bad_input(chain(&e))),
    };
    let wants_video = live.wanted();
    let mut observe = |o: &shoal::sim::Observation<'_>| live.observe(&s, o);
    let mut progress = Progress::new(s.duration, !a.quiet);
    let mut cb = |t: f64| progress.update(t);
    let opts = RunOptions {
        out_dir: Some(out.clone()),
        seed: a.seed,
        interrupt: Some(interrupt),
        progress: Some(&mut cb),
        external: controller.external(),
        observer: if wants_video { Some(&mut observe) } else { None },
        checkpoint_every: None,
    };
    let summary = shoal::run(&s, opts).with_context(|| format!("running {}", s.source.display()))?;
    progress.finish();
    let video_failed = match live.finish(a.quiet) {
        Ok(()) => false,
        Err(e) => {
            eprintln!("the run finished (its summary is in {}), but its video failed: {}", out.display(), chain(&e));
            true
        }
    };
    controller.close();
    // What became of a controller that went is said on stderr, whatever --quiet says.
    if let Some(gone) = summary.bridge.as_ref().and_then(|b| b.gone.as_ref()) {
        eprintln!("controller: {gone}");
    }
    if !a.quiet {
        print_summary(&summary, &out);
        if a.scenario.is_none() {
            println!(
                "built-in   the hull-aware flagship; its point-protecting twin, scenarios/fleet-5-bluerov2.toml, \
                 fails: the law keeps each reference point out of the collision zones, not the hull"
            );
        }
    }
    if video_failed && summary.verdict == Verdict::Pass {
        // The run passed but what was asked of it (the video) was not made.
        return Ok(EXIT_BAD_INPUT);
    }
    Ok(exit_for(summary.verdict))
}

/// The fleet's worst attitude, and the allocation groups that lost authority (summed over the
/// fleet), from the rigid figures.
fn print_attitude(r: &shoal::sim::summary::RigidSummary) {
    let worst = |f: fn(&shoal::sim::summary::VehicleAttitude) -> f64| {
        r.attitude.iter().max_by(|a, b| f(a).total_cmp(&f(b))).map(|a| (f(a), a.vehicle.as_str()))
    };
    if let (Some(roll), Some(pitch), Some(err)) =
        (worst(|a| a.max_roll_deg), worst(|a| a.max_pitch_deg), worst(|a| a.rms_attitude_error_deg))
    {
        println!(
            "attitude   max |roll| {:.1}° ({}), max |pitch| {:.1}° ({}), RMS attitude error up to {:.2}° ({})",
            roll.0, roll.1, pitch.0, pitch.1, err.0, err.1
        );
    }
    let lost = r.authority_lost.iter().fold([0u64; 4], |acc, l| {
        [acc[0] + l.roll_pitch_steps, acc[1] + l.yaw_steps, acc[2] + l.heave_steps, acc[3] + l.horizontal_steps]
    });
    if lost.iter().any(|n| *n > 0) {
        let names = ["roll-pitch", "yaw", "heave", "horizontal"];
        let parts: Vec<String> =
            names.iter().zip(lost).filter(|(_, n)| *n > 0).map(|(g, n)| format!("{g} {n}")).collect();
        println!("authority  vehicle steps short of the demand: {}", parts.join(", "));
    }
}

fn fmt_opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.6} {unit}"))
}

/// A time as the printout shows it (to the microsecond, no float noise).
fn fmt_t(t: Option<f64>) -> String {
    t.map_or("-".to_string(), |t| format!("{} s", shoal::sim::summary::round_t(t)))
}

/// "0.000020 m (auv1 at t = 12.78 s)" or "-".
fn clearance(m: Option<f64>, who: Option<&str>, t: Option<f64>) -> String {
    match m {
        Some(_) => format!("{} ({} at t = {})", fmt_opt(m, "m"), who.unwrap_or("-"), fmt_t(t)),
        None => "-".into(),
    }
}

/// The run's figures, one topic a line.
fn print_summary(s: &Summary, out: &Path) {
    println!("scenario   {} ({} plant, {})", s.scenario, s.plant, s.integrator);
    println!("verdict    {} — {}", s.verdict.as_str(), s.verdict_reason());
    println!("stopped    {}", s.stop_reason);
    println!("simulated  {:.3} s in {} steps, {:.3} s wall", s.duration_s, s.steps, s.wall_s);
    let p = s.consensus.point;
    println!(
        "consensus  ({:.4}, {:.4}, {:.4}) m, spread {:.3e} m, time to consensus {}",
        p[0],
        p[1],
        p[2],
        s.consensus.spread_m,
        fmt_opt(s.consensus.time_to_consensus_s, "s")
    );
    for o in &s.obstacles {
        println!(
            "obstacle   {:<12} hull clearance {}, point clearance {}; entries: hull {}, point {}",
            o.id,
            clearance(o.min_hull_clearance_m, o.min_hull_clearance_vehicle.as_deref(), o.min_hull_clearance_t_s),
            clearance(o.min_point_clearance_m, o.min_point_clearance_vehicle.as_deref(), o.min_point_clearance_t_s),
            s.violations.iter().filter(|v| v.kind == ViolationKind::Hull && v.other == o.id).count(),
            o.penetrations
        );
    }
    let sep = &s.separation;
    if let (Some(d), Some([a, b])) = (sep.closest_m, sep.closest_pair.as_ref()) {
        let min = sep.min_separation_m.map_or(String::new(), |m| format!(" (minimum {m} m)"));
        println!("closest    {a} and {b}, {d:.6} m apart hull to hull at t = {}{min}", fmt_t(sep.closest_t_s));
    }
    for v in &s.violations {
        println!("VIOLATION  {} ({})", v.description(), v.kind);
    }
    if let Some(c) = &s.certificate {
        println!(
            "certificate J = {:.6} (J1 {:.6}, J2 {:.6}, J3 {:.6}), V0 = {:.6}, V_end = {}, gap {}; h_min = {:.6e} at t = {:.4} s ({}), h >= 0 {}",
            c.j,
            c.j1,
            c.j2,
            c.j3,
            c.v0,
            c.v_end.map_or("undefined".into(), |v| format!("{v:.3e}")),
            c.gap_rel.map_or("undefined".into(), |v| format!("{v:.2e}")),
            c.h_min,
            c.h_min_t,
            c.h_min_vehicle,
            if c.h_nonnegative { "held" } else { "VIOLATED" }
        );
    }
    if let Some(r) = &s.rigid {
        println!(
            "rigid      {} Hz physics / {} Hz control; speed limit {}; law-level clipping {:.1} % of ticks, thruster saturation {:.2} % of steps; thruster energy {}",
            r.physics_rate_hz,
            r.control_rate_hz,
            r.speed_limit_m_s.map_or("none".into(), |v| format!("{v} m/s")),
            100.0 * r.law_saturation_fraction,
            100.0 * r.thruster_saturation_fraction,
            r.thruster_energy_j.map_or("unknown".into(), |e| format!("{e:.0} J (ideal actuator disc)"))
        );
        let speeds: Vec<String> = r.max_speed.iter().map(|v| format!("{} {:.2}", v.vehicle, v.max_speed_m_s)).collect();
        println!("max speed  {} m/s", speeds.join(", "));
        if !r.contacts.is_empty() {
            use shoal::sim::summary::ContactKind;
            let between = r.contacts.iter().filter(|c| c.kind == ContactKind::VehicleVehicle).count();
            println!(
                "rapier     {} contacts ({} with obstacles, {between} between vehicles): a cross-check of the judge's violations",
                r.contacts.len(),
                r.contacts.len() - between
            );
        }
        print_attitude(r);
    }
    if let Some(b) = &s.bridge {
        println!(
            "bridge     {} ({}): {} ticks handed over, {} answered in full; {} faults",
            b.run_id, b.mode, b.ticks, b.answered_ticks, b.faults_total
        );
        for f in &b.faults {
            let who = f.vehicle.as_deref().map_or(String::new(), |v| format!(" {v}"));
            println!(
                "FAULT      tick {} (t = {}){who}: {} — {} ({})",
                f.tick,
                fmt_t(Some(f.t)),
                f.kind.as_str(),
                f.detail,
                f.policy
            );
        }
        if b.faults_total > b.faults.len() as u64 {
            println!(
                "FAULT      … {} more (summary.json keeps the first {})",
                b.faults_total - b.faults.len() as u64,
                b.faults.len()
            );
        }
    }
    for a in &s.assertions {
        println!(
            "assert     {:<26} {} (measured {}, bound {})",
            a.name,
            if a.pass { "ok" } else { "FAILED" },
            a.measured.map_or("-".to_string(), |m| format!("{m:.6}")),
            a.bound
        );
    }
    for w in &s.warnings {
        println!("WARNING    {w}");
    }
    println!("run dir    {}", out.display());
}

/// Removes from the run directory the video an earlier run left there that this run does not
/// make (it would pass for this run's): video.mp4 (and a `.part`) without --video, the frames'
/// PNGs (`frames/frame_*.png`, then the folder if empty) without --frames.
fn remove_stale_video(out: &Path, mp4: bool, frames: bool) -> anyhow::Result<()> {
    let gone = |p: &Path| shoal::sim::remove_if_there(p).with_context(|| format!("{}: cannot remove it", p.display()));
    if !mp4 {
        gone(&out.join("video.mp4"))?;
        gone(&out.join("video.mp4.part"))?;
    }
    let dir = out.join("frames");
    if !frames && dir.is_dir() {
        let pngs = std::fs::read_dir(&dir).with_context(|| dir.display().to_string())?;
        for entry in pngs.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with("frame_") && name.ends_with(".png") {
                gone(&entry.path())?;
            }
        }
        let _ = std::fs::remove_dir(&dir);
    }
    Ok(())
}
