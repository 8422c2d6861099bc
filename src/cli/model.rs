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
        Some(r) => format!("{} thrusters, {} allocation", r.thrusters.len(), r.allocation.as_str()),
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
