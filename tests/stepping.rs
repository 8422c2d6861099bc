//! A run stepped one control tick at a time (`shoal::sim::Stepper`, what `shoal.Sim` in Python
//! binds) against the whole run: the same bytes with no commands, and the same bytes as an
//! external controller sending the same commands.

use shoal::Scenario;
use shoal::core::Vec3;
use shoal::sim::external::{Answer, Command, External, Fault, TickState};
use shoal::sim::{StepError, StepOptions, Stepper};
use shoal::{RunOptions, Verdict};

use crate::util::{edited, temp_dir};

fn read(dir: &std::path::Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The summary without its wall time (the one figure read from a clock).
fn summary_without_wall(dir: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(&read(dir, "summary.json")).expect("json");
    v.as_object_mut().expect("object").remove("wall_s");
    v
}

/// The commands of tick `tick`: auv2 flies east for the first 40 ticks, auv4 gets a zero
/// wrench at ticks 10–14; everyone else, and every other tick, the built-in law.
fn plan(tick: u64) -> Vec<(usize, Command)> {
    let mut c = Vec::new();
    if tick < 40 {
        c.push((1, Command::Velocity(Vec3::new(0.3, 0.0, 0.0))));
    }
    if (10..15).contains(&tick) {
        c.push((3, Command::Wrench(shoal::plant::Six::new(Vec3::zeros(), Vec3::zeros()))));
    }
    c
}

/// The same plan as an external controller in lockstep (no command: the fallback policy flies
/// the built-in law for that vehicle and tick).
struct Planned;

impl External for Planned {
    fn start(&mut self, _: &Scenario, _: &[bool]) -> Result<(), Fault> {
        Ok(())
    }
    fn tick(&mut self, st: &TickState<'_>) -> Result<Answer, Fault> {
        let commands = plan(st.tick).into_iter().map(|(i, c)| (i as u32, st.tick, c)).collect();
        Ok(Answer { commands, unreadable: Vec::new() })
    }
    fn end(&mut self, _: u64, _: f64) {}
    fn run_id(&self) -> String {
        "in-process".into()
    }
    fn mode(&self) -> String {
        "lockstep".into()
    }
}

fn step_through(s: &Scenario, dir: &std::path::Path, commands: impl Fn(u64) -> Vec<(usize, Command)>) -> u64 {
    let mut sim = Stepper::new(s.clone(), StepOptions { out_dir: Some(dir.to_path_buf()), ..Default::default() })
        .expect("stepper");
    let mut ticks = 0;
    while sim.step(&commands(sim.state().tick)).expect("step") {
        ticks += 1;
    }
    assert!(sim.ended());
    // After the end the end is what is said, whatever the commands.
    let e = sim.step(&[(99, Command::Velocity(Vec3::zeros()))]).expect_err("no step after the end");
    assert!(matches!(e, StepError::Ended { .. }), "{e}");
    ticks + 1
}

#[test]
fn stepping_with_no_commands_writes_the_bytes_of_the_whole_run() {
    // Ideal links (the flagship), and acoustic links with navigation noise (the sea trial):
    // every random stream is drawn in the same order.
    for (name, duration) in [("fleet-5-bluerov2-hull-aware.toml", "240.0"), ("sea-trial.toml", "1200.0")] {
        let s = edited(name, |t| t.replace(&format!("duration-s = {duration}"), "duration-s = 30.0"));
        let (a, b) = (temp_dir(&format!("whole-{name}")), temp_dir(&format!("stepped-{name}")));
        let whole = shoal::run(&s, RunOptions { out_dir: Some(a.clone()), ..Default::default() }).expect("run");
        let ticks = step_through(&s, &b, |_| Vec::new());
        assert_eq!(ticks, 300, "{name}: 30 s at 10 Hz");
        assert_eq!(read(&a, "trajectory.csv"), read(&b, "trajectory.csv"), "{name}");
        assert_eq!(summary_without_wall(&a), summary_without_wall(&b), "{name}");
        assert_eq!(whole.verdict, Verdict::Pass);
    }
}

#[test]
fn stepped_commands_fly_as_the_same_commands_from_an_external_controller() {
    let mut s = edited("fleet-5-bluerov2-hull-aware.toml", |t| t.replace("duration-s = 240.0", "duration-s = 20.0"));
    let (a, b) = (temp_dir("external-plan"), temp_dir("stepped-plan"));
    s.bridge.external = vec![true; s.vehicles.len()];
    s.bridge.on_fault = shoal::scenario::FaultPolicy::Fallback;
    let mut ext = Planned;
    shoal::run(&s, RunOptions { out_dir: Some(a.clone()), external: Some(&mut ext), ..Default::default() })
        .expect("run");
    step_through(&s, &b, plan);
    assert_eq!(read(&a, "trajectory.csv"), read(&b, "trajectory.csv"));
    // And the commands did something: auv2 is commanded 0.3 m/s east for 4 s.
    let text = String::from_utf8(read(&b, "trajectory.csv")).expect("utf-8");
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (t, id, ux) = (col("t_s"), col("vehicle"), col("ux_m_s"));
    let row = text.lines().find(|l| {
        let f: Vec<&str> = l.split(',').collect();
        f[id] == "auv2" && f[t] == "2"
    });
    let ux: f64 = row.expect("auv2 at t = 2 s").split(',').nth(ux).expect("ux").parse().expect("number");
    assert_eq!(ux, 0.3);
}

#[test]
fn a_stepped_run_refuses_bad_commands_says_what_it_has_seen_and_ends_when_dropped() {
    let s = edited("fleet-5-bluerov2-hull-aware.toml", |t| t.replace("duration-s = 240.0", "duration-s = 20.0"));
    let dir = temp_dir("stepped-refusals");
    let mut sim =
        Stepper::new(s.clone(), StepOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("stepper");
    let bad = [
        (9, Command::Velocity(Vec3::zeros())),
        (0, Command::Velocity(Vec3::new(f64::NAN, 0.0, 0.0))),
        (0, Command::Velocity(Vec3::new(s.bridge.max_velocity + 1.0, 0.0, 0.0))),
    ];
    for c in bad {
        let e = sim.step(&[c]).expect_err("refused");
        assert!(matches!(e, StepError::UnknownVehicle { .. } | StepError::Invalid { .. }), "{e}");
    }
    let twice = [(1, Command::Velocity(Vec3::zeros())), (1, Command::Velocity(Vec3::zeros()))];
    assert!(matches!(sim.step(&twice), Err(StepError::Twice { .. })));
    assert_eq!(sim.state().tick, 0, "a refused command flies nothing");
    for _ in 0..25 {
        assert!(sim.step(&[]).expect("step"));
    }
    let st = sim.state();
    assert_eq!((st.tick, st.t), (25, 2.5));
    // Ideal links: what a vehicle holds of its neighbours is where they are, age 0.
    for (j, p, age) in sim.held(0) {
        assert_eq!((p, age), (sim.state().position[j], 0.0));
    }
    assert!(!sim.held(0).is_empty());
    let clear = sim.clearances();
    assert!(clear.iter().all(|c| c.is_finite() && *c > 0.0), "{clear:?}");
    let now = sim.summary();
    assert_eq!((now.verdict, now.duration_s), (Verdict::Interrupted, 2.5));
    assert!(now.stop_reason.starts_with("still running at t = 2.5 s"), "{}", now.stop_reason);
    drop(sim);
    let v: serde_json::Value = serde_json::from_slice(&read(&dir, "summary.json")).expect("json");
    assert_eq!(v["verdict"], "interrupted");
    assert!(v["stop_reason"].as_str().is_some_and(|r| r.contains("ended by the caller at t = 2.5 s")), "{v}");
}

#[test]
fn the_ideal_plant_is_not_stepped() {
    let s = crate::util::scenario("paper-5-1.toml");
    let e = Stepper::new(s, StepOptions::default()).err().expect("refused");
    assert!(e.to_string().contains("rigid plant"), "{e}");
}
