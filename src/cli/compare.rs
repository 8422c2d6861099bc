//! `shoal compare`: one scenario on both plants, and the table of how far apart they are.

use std::path::PathBuf;

use super::args::CompareArgs;
use super::{EXIT_PASS, bad_input, load};

pub fn compare(a: CompareArgs) -> anyhow::Result<u8> {
    let s = match load(a.scenario.as_deref()) {
        Ok(s) => s,
        Err(e) => return Ok(bad_input(e)),
    };
    let out = a.out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-compare", s.dir_name())));
    let c = match shoal::sim::compare(&s, &out, a.seed) {
        Ok(c) => c,
        Err(shoal::sim::CompareError::Scenario(e)) => return Ok(bad_input(e)),
        Err(e) => return Err(e.into()),
    };
    let opt = |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.3} {unit}"));
    println!("scenario            {}  ({} common samples)", c.scenario, c.samples);
    println!(
        "deviation rigid−ideal: max {:.3} m ({} at t = {:.1} s), RMS {:.3} m; consensus point shift {:.3} m",
        c.max_deviation_m, c.max_deviation_at.0, c.max_deviation_at.1, c.rms_deviation_m, c.consensus_shift_m
    );
    println!("{:<22} {:>14} {:>14}", "", "ideal", "rigid");
    let row = |name: &str, a: String, b: String| println!("{name:<22} {a:>14} {b:>14}");
    row("verdict", c.ideal.verdict.clone(), c.rigid.verdict.clone());
    let p = |f: &shoal::sim::PlantFigures| {
        format!("({:.2}, {:.2}, {:.2})", f.consensus_point[0], f.consensus_point[1], f.consensus_point[2])
    };
    row("consensus point (m)", p(&c.ideal), p(&c.rigid));
    row("time to consensus", opt(c.ideal.time_to_consensus_s, "s"), opt(c.rigid.time_to_consensus_s, "s"));
    row("min point clearance", opt(c.ideal.min_point_clearance_m, "m"), opt(c.rigid.min_point_clearance_m, "m"));
    row("min hull clearance", opt(c.ideal.min_hull_clearance_m, "m"), opt(c.rigid.min_hull_clearance_m, "m"));
    row(
        "saturation",
        format!("{:.2} %", 100.0 * c.ideal.saturation_fraction),
        format!("{:.2} %", 100.0 * c.rigid.saturation_fraction),
    );
    row("thruster energy", opt(c.ideal.thruster_energy_j, "J"), opt(c.rigid.thruster_energy_j, "J"));
    println!("written             {}", out.join("compare.json").display());
    Ok(EXIT_PASS)
}
