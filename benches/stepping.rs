//! A run stepped one control tick at a time (`shoal_sim::Stepper`, what Python's `shoal.Sim`
//! binds), for 5 and 100 BlueROV2 Heavy (200 Hz physics, 10 Hz control: 20 physics steps per
//! tick): the run loop alone per tick, with no commands (the built-in law) and with a velocity
//! command for every vehicle. `benches/python_step.py` times the same ticks from Python and over
//! the bridge; the difference is the Python-side overhead. Numbers go in BENCHMARKS.md.
//!
//! `cargo bench --bench stepping`

use criterion::Criterion;
use shoal::Scenario;
use shoal::core::Vec3;
use shoal::sim::external::Command;
use shoal::sim::{StepOptions, Stepper};

/// The fleet of `benches/python_step.py` (the same text): `n` vehicles 5 m apart on a grid, in
/// formation from the start (their offsets are their places), so every tick costs the same and
/// no hull touches another; a ring graph, no obstacles, the consensus stop off, 10 h long.
pub fn fleet_text(n: usize) -> String {
    let mut t = String::from(
        "name = \"step-bench\"\nduration-s = 36000.0\nplant = \"rigid\"\n[rigid]\nphysics-rate-hz = 200.0\n\
         control-rate-hz = 10.0\nspeed-limit-m-s = 0.6\n[law]\nw-p = 0.8\nw-c = 4.0\n[graph]\ntopology = \"ring\"\n\
         [consensus]\nstop = false\n",
    );
    for i in 0..n {
        t += &format!(
            "[[vehicles]]\nid = \"v{i}\"\nposition-m = [{}.0, {}.0, -10.0]\noffset-m = [{}.0, {}.0, 0.0]\n\
             model = \"../models/bluerov2-heavy.toml\"\n",
            5 * (i % 10),
            5 * (i / 10),
            5 * (i % 10),
            5 * (i / 10)
        );
    }
    t
}

fn bench(c: &mut Criterion) {
    let origin = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/step-bench.toml");
    for n in [5usize, 100] {
        let s = Scenario::from_toml_str(&fleet_text(n), &origin).expect("bench fleet");
        let mut g = c.benchmark_group(format!("stepper tick, {n} vehicles"));
        let mut sim = Stepper::new(s.clone(), StepOptions::default()).expect("stepper");
        g.bench_function("built-in law", |b| b.iter(|| sim.step(&[]).expect("step")));
        let mut sim = Stepper::new(s, StepOptions::default()).expect("stepper");
        let commands: Vec<(usize, Command)> =
            (0..n).map(|i| (i, Command::Velocity(Vec3::new(0.1, 0.0, 0.0)))).collect();
        g.bench_function("a command for every vehicle", |b| b.iter(|| sim.step(&commands).expect("step")));
        g.finish();
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
