//! `shoal model FILE`: a vehicle model checked and characterised.

use std::path::Path;

use shoal::plant::Environment;
use shoal::plant::characterise::{ModelReport, characterise};
use shoal::scenario::VehicleModel;

use super::args::ModelArgs;
use super::{EXIT_PASS, bad_input};

/// Whether `path` holds a vehicle model rather than a scenario: a TOML table with a `hull`,
/// `rigid-body` or `thrusters` and no `vehicles`.
pub fn is_model_file(path: &Path) -> bool {
    let Ok(text) = shoal::scenario::read::read_text(path, shoal::scenario::read::MAX_TEXT_BYTES) else { return false };
    let Ok(table) = text.parse::<toml::Table>() else { return false };
    !table.contains_key("vehicles") && ["hull", "rigid-body", "thrusters"].iter().any(|k| table.contains_key(*k))
}

/// A model in a few words: a station, a point, or how many thrusters.
pub fn kind(m: &VehicleModel) -> String {
    match &m.rigid {
        _ if m.anchored => "an anchored station".into(),
        None => "no rigid body: the ideal plant only".into(),
        Some(r) => match &r.torpedo {
            Some(t) => format!("a torpedo: one propeller, {} fins", t.fins.len()),
            None => format!("{} thrusters, {} allocation", r.thrusters.len(), r.allocation.as_str()),
        },
    }
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("—".into(), |v| format!("{v:.3} {unit}"))
}

/// The report as a table.
fn print(m: &VehicleModel, r: &ModelReport) {
    println!("model      {} ({})", m.name, kind(m));
    println!("thrusters  {} (thruster matrix rank {})", r.thrusters, r.rank);
    println!("{:<8} {:>10} {:>14} {:>14}  coupled with", "axis", "actuated", "max + (N|N·m)", "max − (N|N·m)");
    for l in &r.limits {
        let coupled = if l.coupled.is_empty() { "-".to_string() } else { l.coupled.join(", ") };
        let actuated = if l.actuated { "yes" } else { "no" };
        println!("{:<8} {:>10} {:>14.3} {:>14.3}  {coupled}", l.axis, actuated, l.positive, l.negative);
    }
    println!("buoyancy   {:+.3} N net (buoyancy − weight)", r.net_buoyancy_n);
    println!(
        "restoring  roll {}, pitch {}",
        opt(r.roll_restoring_rad_s, "rad/s"),
        opt(r.pitch_restoring_rad_s, "rad/s")
    );
    for t in &r.terminal_speeds {
        println!(
            "terminal   {:<6} +{:.3} m/s, −{:.3} m/s (level flight, thrust limits against damping)",
            t.axis, t.positive, t.negative
        );
    }
    println!(
        "{:<8} {:>10} {:>12} {:>10} {:>10} {:>10}",
        "step", "size", "settling", "overshoot", "max roll", "max pitch"
    );
    for s in &r.steps {
        println!(
            "{:<8} {:>10.3} {:>12} {:>9.1}% {:>9.1}° {:>9.1}°",
            s.axis,
            s.step,
            s.settling_s.map_or("not in 20 s".into(), |t| format!("{t:.2} s")),
            100.0 * s.overshoot,
            s.max_roll_deg,
            s.max_pitch_deg
        );
    }
}

pub fn model(a: ModelArgs) -> u8 {
    if !(a.water_density > 0.0 && a.water_density.is_finite()) {
        return bad_input(format!("--water-density {}: must be a positive number of kg/m³", a.water_density));
    }
    let m = match shoal::scenario::load_model(&a.file) {
        Ok(m) => m,
        Err(e) => return bad_input(e),
    };
    let Some(rigid) = &m.rigid else {
        println!("{}: ok (vehicle model \"{}\", {})", a.file.display(), m.name, kind(&m));
        return EXIT_PASS;
    };
    let env = Environment { water_density: a.water_density, ..Environment::default() };
    if let Some(t) = &rigid.torpedo {
        return torpedo(&a, &m, rigid, t, &env);
    }
    let report = characterise(rigid, &m.hull, &env);
    if a.json {
        match serde_json::to_string_pretty(&report) {
            Ok(text) => println!("{text}"),
            Err(e) => return bad_input(format!("the report cannot be written as JSON: {e}")),
        }
    } else {
        print(&m, &report);
    }
    if rigid.thrusters.is_empty() && !m.anchored {
        return bad_input(format!(
            "{}: a rigid body without thrusters (not anchored) cannot move on the rigid plant: give it thrusters or set anchored = true",
            a.file.display()
        ));
    }
    EXIT_PASS
}

/// A torpedo in a few lines: its propeller's top speed in closed form, its speed band and turns,
/// its restoring frequencies; the manoeuvres (`shoal maneuver`) say the rest.
fn torpedo(
    a: &ModelArgs,
    m: &VehicleModel,
    rigid: &shoal::core::RigidModel,
    t: &shoal::core::TorpedoSpec,
    env: &Environment,
) -> u8 {
    let p = &t.propeller;
    let h = &rigid.hydro;
    let rho = env.water_density;
    let top = shoal::plant::torpedo::steady_speed(p, h.linear_damping[0], h.quadratic_damping[0], p.max_rpm, rho);
    let g = &t.guidance;
    let report = serde_json::json!({
        "model": m.name,
        "kind": "torpedo",
        "fins": t.fins.iter().map(|f| serde_json::json!({
            "name": f.name, "role": f.role.as_str(), "max_deg": f.max_angle.to_degrees(),
        })).collect::<Vec<_>>(),
        "max_rpm": p.max_rpm,
        "top_speed_m_s": top,
        "min_speed_m_s": g.min_speed,
        "max_speed_m_s": g.max_speed,
        "turn_radius_m": g.turn_radius,
        "loiter_radius_m": g.loiter_radius,
        "roll_restoring_rad_s": h.restoring_frequency(3, rho, env.gravity),
        "pitch_restoring_rad_s": h.restoring_frequency(4, rho, env.gravity),
        "net_buoyancy_n": (rho * h.displaced_volume - h.mass) * env.gravity,
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report).unwrap_or_default());
        return EXIT_PASS;
    }
    println!("model      {} ({})", m.name, kind(m));
    let fins: Vec<String> = t
        .fins
        .iter()
        .enumerate()
        .map(|(i, f)| {
            format!(
                "{} ({}, ±{:.0}°)",
                f.name.clone().unwrap_or_else(|| format!("fin {i}")),
                f.role.as_str(),
                f.max_angle.to_degrees()
            )
        })
        .collect();
    println!("fins       {}", fins.join(", "));
    println!(
        "propeller  {:.3} m, at most {:.0} rpm: top speed {top:.3} m/s in still water (thrust against drag, closed form)",
        p.diameter, p.max_rpm
    );
    println!(
        "guidance   {:.2}–{:.2} m/s, turns down to {:.1} m radius, loiters on {:.1} m below {:.2} m/s",
        g.min_speed, g.max_speed, g.turn_radius, g.loiter_radius, g.min_speed
    );
    println!("buoyancy   {:+.3} N net (buoyancy − weight)", (rho * h.displaced_volume - h.mass) * env.gravity);
    println!(
        "restoring  roll {}, pitch {}",
        opt(h.restoring_frequency(3, rho, env.gravity), "rad/s"),
        opt(h.restoring_frequency(4, rho, env.gravity), "rad/s")
    );
    println!("manoeuvres shoal maneuver {} --kind turning-circle | zigzag | speed | step", a.file.display());
    EXIT_PASS
}
