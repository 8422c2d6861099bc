//! `shoal maneuver MODEL --kind …`: a standard manoeuvre of one vehicle in still water, with its
//! IMO terms as a table, maneuver.json, maneuver.csv and a figure (SVG and PNG).

use std::path::{Path, PathBuf};

use anyhow::Context;
use shoal::plant::Environment;
use shoal::plant::maneuver::{Maneuver, ManeuverReport, ManeuverTerms, fly};
use shoal::scenario::VehicleModel;

use super::args::{ManeuverArgs, ManeuverKindArg};
use super::{EXIT_PASS, bad_input};

/// The model by path, or by a shipped model's name.
fn model_of(arg: &str) -> Result<VehicleModel, String> {
    let path = Path::new(arg);
    if path.exists() {
        return shoal::scenario::load_model(path).map_err(|e| e.to_string());
    }
    match shoal::scenario::SHIPPED_MODELS.iter().find(|(name, _)| *name == arg) {
        Some((name, text)) => {
            let origin = Path::new(shoal::scenario::SHIPPED_ORIGIN).join(format!("{name}.toml"));
            shoal::scenario::model_from_str(text, &origin).map_err(|e| e.to_string())
        }
        None => {
            let names: Vec<&str> = shoal::scenario::SHIPPED_MODELS.iter().map(|(n, _)| *n).collect();
            Err(format!("{arg}: no such model file, and no shipped model of that name (shipped: {})", names.join(", ")))
        }
    }
}

fn table(model: &str, r: &ManeuverReport) {
    println!("model      {model}");
    println!("maneuver   {} {}", r.maneuver.name(), serde_json::to_string(&r.maneuver).unwrap_or_default());
    let opt = |v: Option<f64>, unit: &str| v.map_or("—".to_string(), |v| format!("{v:.2} {unit}"));
    match &r.terms {
        ManeuverTerms::TurningCircle {
            approach_speed_m_s,
            advance_m,
            transfer_m,
            tactical_diameter_m,
            steady_diameter_m,
            steady_speed_m_s,
            steady_yaw_rate_deg_s,
            height_change_m,
            time_to_90_s,
            time_to_180_s,
        } => {
            println!("approach   {approach_speed_m_s:.3} m/s");
            println!("advance    {advance_m:.2} m (at 90°, {time_to_90_s:.1} s)");
            println!("transfer   {transfer_m:.2} m");
            println!("tactical   {tactical_diameter_m:.2} m diameter (at 180°, {time_to_180_s:.1} s)");
            println!(
                "steady     {steady_diameter_m:.2} m diameter at {steady_speed_m_s:.3} m/s, {steady_yaw_rate_deg_s:.2}°/s"
            );
            println!("height     {height_change_m:+.2} m over the manoeuvre (planes at zero)");
        }
        ManeuverTerms::Zigzag {
            approach_speed_m_s,
            first_overshoot_deg,
            second_overshoot_deg,
            initial_turning_s,
            first_cycle_s,
        } => {
            println!("approach   {approach_speed_m_s:.3} m/s");
            println!("overshoot  first {first_overshoot_deg:.2}°, second {second_overshoot_deg:.2}°");
            println!("times      first reversal {initial_turning_s:.1} s, first cycle {first_cycle_s:.1} s");
        }
        ManeuverTerms::Speed { steady_speed_m_s, closed_form_speed_m_s, t63_s, t90_s, overshoot } => {
            let closed = closed_form_speed_m_s.map_or("—".to_string(), |v| format!("{v:.4} m/s"));
            println!("steady     {steady_speed_m_s:.4} m/s (closed form {closed})");
            println!("rise       63 % at {t63_s:.2} s, 90 % at {t90_s:.2} s, overshoot {:.1} %", 100.0 * overshoot);
        }
        ManeuverTerms::Step { quantity, size, rise_s, overshoot, settling_s } => {
            println!("step       {quantity} by {size}");
            println!(
                "response   rise (10–90 %) {}, overshoot {:.1} %, settling (2 %) {}",
                opt(*rise_s, "s"),
                100.0 * overshoot,
                opt(*settling_s, "s")
            );
        }
    }
}

fn write(dir: &Path, model: &str, hull: &shoal::core::HullShape, r: &ManeuverReport) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot make the folder", dir.display()))?;
    let json = serde_json::json!({ "model": model, "maneuver": r.maneuver, "terms": r.terms });
    let path = dir.join("maneuver.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("{}: cannot write", path.display()))?;
    let csv_path = dir.join("maneuver.csv");
    let mut w = csv::Writer::from_path(&csv_path).with_context(|| format!("{}: cannot write", csv_path.display()))?;
    for s in &r.samples {
        w.serialize(s)?;
    }
    w.flush()?;
    let figures = shoal::plot::maneuver_figure(&dir.join("maneuver.svg"), model, hull, r)?;
    Ok([vec![path, csv_path], figures].concat())
}

pub fn maneuver(a: ManeuverArgs) -> u8 {
    if !(a.water_density > 0.0 && a.water_density.is_finite()) {
        return bad_input(format!("--water-density {}: must be a positive number of kg/m³", a.water_density));
    }
    let speed = a.speed_m_s.unwrap_or(0.5);
    for (flag, v) in [
        ("--rudder-deg", a.rudder_deg.abs()),
        ("--heading-deg", a.heading_deg),
        ("--speed-m-s", speed),
        ("--step-deg", a.step_deg),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return bad_input(format!("{flag}: must be a positive finite number"));
        }
    }
    let m = match model_of(&a.model) {
        Ok(m) => m,
        Err(e) => return bad_input(e),
    };
    let Some(rigid) = m.rigid.as_ref().filter(|_| !m.anchored) else {
        return bad_input(format!(
            "{}: model \"{}\" does not move on the rigid plant (no rigid body, or anchored)",
            a.model, m.name
        ));
    };
    let max_rpm = rigid.torpedo.as_ref().map(|t| t.propeller.max_rpm);
    let speed = match (&rigid.torpedo, a.speed_m_s) {
        (_, Some(v)) => v,
        (Some(_), None) => 1.5,
        (None, None) => speed,
    };
    let rpm = a.rpm.or(max_rpm).unwrap_or(0.0);
    if let Some(max) = max_rpm.filter(|max| !(rpm > 0.0 && rpm <= *max)) {
        return bad_input(format!("--rpm {rpm}: must be within (0, {max}] for model \"{}\"", m.name));
    }
    let fin_limit =
        rigid.torpedo.as_ref().and_then(|t| t.fins.iter().map(|f| f.max_angle.to_degrees()).reduce(f64::min));
    if let Some(limit) = fin_limit.filter(|l| a.rudder_deg.abs() > *l + 1e-9) {
        return bad_input(format!(
            "--rudder-deg {}: beyond the fins' ±{limit}° limit of model \"{}\"",
            a.rudder_deg, m.name
        ));
    }
    let maneuver = match a.kind {
        ManeuverKindArg::TurningCircle => Maneuver::TurningCircle { rudder_deg: a.rudder_deg, rpm },
        ManeuverKindArg::Zigzag => Maneuver::Zigzag { rudder_deg: a.rudder_deg.abs(), heading_deg: a.heading_deg, rpm },
        ManeuverKindArg::Speed => Maneuver::Speed { rpm, speed_m_s: speed },
        ManeuverKindArg::Step => Maneuver::Step { speed_m_s: speed, step_deg: a.step_deg },
    };
    let env = Environment { water_density: a.water_density, ..Environment::default() };
    let report = match fly(maneuver, rigid, &m.hull, &env) {
        Ok(r) => r,
        Err(e) => return bad_input(format!("{}: {e}", m.name)),
    };
    let dir =
        a.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("maneuver-{}-{}", m.name, maneuver.name())));
    let written = match write(&dir, &m.name, &m.hull, &report) {
        Ok(w) => w,
        Err(e) => return bad_input(super::chain(&e)),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report.terms).unwrap_or_default());
    } else {
        table(&m.name, &report);
        println!("wrote      {}", written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
    }
    EXIT_PASS
}
