//! Acoustic links, currents and the sea trial through the rigid loop.

use shoal::{RunOptions, Scenario, Verdict};

use crate::util::{edited, scenario, temp_dir};

fn with_comms(name: &str, comms: &str) -> Scenario {
    edited(name, |t| t.replace("[consensus]", &format!("[comms]\n{comms}\n\n[consensus]")))
}

fn rows_of(dir: &std::path::Path, vehicle: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    text.lines()
        .filter(|l| l.split(',').nth(1) == Some(vehicle))
        .map(|l| l.split(',').filter_map(|v| v.parse().ok()).collect())
        .collect()
}

#[test]
fn ideal_links_are_todays_behaviour_to_the_byte() {
    let (a, b) = (temp_dir("comms-none"), temp_dir("comms-ideal"));
    let plain = scenario("fleet-5-bluerov2-hull-aware.toml");
    let ideal = with_comms("fleet-5-bluerov2-hull-aware.toml", "model = \"ideal\"");
    let ra = shoal::run(&plain, RunOptions { out_dir: Some(a.clone()), ..Default::default() }).expect("run");
    let rb = shoal::run(&ideal, RunOptions { out_dir: Some(b.clone()), ..Default::default() }).expect("run");
    assert!(ra.comms.is_none() && rb.comms.is_none());
    let (ta, tb) =
        (std::fs::read(a.join("trajectory.csv")).expect("a"), std::fs::read(b.join("trajectory.csv")).expect("b"));
    assert!(ta.len() > 10_000 && ta == tb);
}

#[test]
fn with_a_send_period_the_law_sees_data_no_older_than_the_period_plus_the_delay() {
    let (period, latency, dt) = (2.0, 0.1, 1.0 / 200.0);
    let s = with_comms(
        "fleet-5-bluerov2-hull-aware.toml",
        &format!("model = \"acoustic\"\nperiod-s = {period}\nlatency-s = {latency}"),
    );
    let r = shoal::run(&s, RunOptions::default()).expect("run");
    let c = r.comms.expect("acoustic figures");
    assert_eq!((c.links, c.lost, c.out_of_range), (10, 0, 0));
    assert!(c.delivered + 10 >= c.sent, "all but the last broadcast's copies arrive: {c:?}");
    // Fleet ranges are tens of metres: delays of latency + up to ~0.03 s.
    assert!(c.max_delay_s > latency && c.max_delay_s < latency + 0.04, "{c:?}");
    // Sends and deliveries happen at physics steps: one step of slack each.
    assert!(c.max_age_s <= period + c.max_delay_s + 2.0 * dt + 1e-9, "{c:?}");
    assert!(c.max_age_s >= period, "the bound is reached, not just respected: {c:?}");
    let mean = c.mean_age_s.expect("ages");
    assert!((mean - (period / 2.0 + latency)).abs() < 0.1, "a fix is on average half a period old: {mean}");
    // Held data slow the gathering but do not break it here.
    assert_eq!(r.verdict, Verdict::Pass, "{:?}", r.violations);
}

#[test]
fn the_sea_trial_brings_auv1_in_front_of_the_station() {
    let dir = temp_dir("sea-trial");
    let s = scenario("sea-trial.toml");
    let r = shoal::run(&s, RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    assert_eq!(r.verdict, Verdict::Pass, "{:?}", r.violations);
    let arrival = r.consensus.time_to_consensus_s.expect("arrives");
    // 300 m at the 0.6 m/s limit is 500 s.
    assert!((480.0..560.0).contains(&arrival), "{arrival}");
    // The goal: 3 m ahead of the station and 1 m above, within the fix noise (0.1 m + 0.2 %).
    let station = rows_of(&dir, "auv0");
    assert!(station.iter().all(|p| p[1..4] == [0.0, 0.0, -1500.0]), "the station never moves");
    let last = rows_of(&dir, "auv1").pop().expect("rows");
    let err = ((last[1] - 3.0).powi(2) + last[2].powi(2) + (last[3] + 1499.0).powi(2)).sqrt();
    assert!(err < 0.3, "ends {err:.3} m from its place in front of the station");
    let c = r.comms.expect("acoustic figures");
    assert_eq!(c.period_s, 8.0);
    // 10 % loss: within four binomial standard deviations over the copies sent.
    let sd = (0.1 * 0.9 / c.sent as f64).sqrt();
    assert!((c.loss_fraction - 0.1).abs() <= 4.0 * sd, "{c:?}");
    // Two losses in a row leave a fix up to three periods old.
    assert!(c.max_age_s > 8.0 && c.max_age_s < 3.0 * 8.0 + c.max_delay_s + 0.02, "{c:?}");
}

#[test]
fn on_the_rigid_plant_a_vehicle_reacts_to_an_obstacle_only_inside_its_diagnostic_zone() {
    // Obstacle 3 sits on auv1's way (paper 5.2); auv1 first enters its diagnostic zone at some
    // time t_e. Up to t_e the run with the obstacle and the run without it are the same to the
    // bit; after it, they part.
    let (with, without) = (temp_dir("react-with"), temp_dir("react-without"));
    let s = scenario("fleet-5-bluerov2-hull-aware.toml");
    let r = shoal::run(&s, RunOptions { out_dir: Some(with.clone()), ..Default::default() }).expect("run");
    let t_e = r
        .zone_events
        .iter()
        .find(|e| e.vehicle == "auv1" && e.obstacle == "obstacle-3" && e.event == "enter-reaction")
        .expect("auv1 reaches obstacle 3's diagnostic zone")
        .t;
    let gone = edited("fleet-5-bluerov2-hull-aware.toml", |t| {
        let k = t.find("[[obstacles]]\nid = \"obstacle-3\"").expect("obstacle 3");
        let end = t[k..].find("\n\n").map_or(t.len(), |e| k + e);
        format!("{}{}", &t[..k], &t[end..])
    });
    assert_eq!(gone.obstacles.len(), 2);
    shoal::run(&gone, RunOptions { out_dir: Some(without.clone()), ..Default::default() }).expect("run");
    let (a, b) = (rows_of(&with, "auv1"), rows_of(&without, "auv1"));
    let before = |rows: &[Vec<f64>]| rows.iter().filter(|p| p[0] <= t_e).cloned().collect::<Vec<_>>();
    assert!(before(&a).len() > 10 && before(&a) == before(&b), "identical until t = {t_e} s");
    let after = a.iter().zip(&b).find(|(p, q)| p[0] > t_e + 1.0 && p != q);
    assert!(after.is_some(), "the obstacle acts once auv1 is inside its diagnostic zone");
    // An obstacle that appears while auv1 is already inside its diagnostic zone is nothing until
    // it appears, and acts from then on: on this plant too.
    let t_a = (t_e + 1.0).ceil();
    let late = edited("fleet-5-bluerov2-hull-aware.toml", |t| {
        t.replace(
            "collision-radius-m = 1.0\ndiagnostic-radius-m = 2.5",
            &format!("collision-radius-m = 1.0\ndiagnostic-radius-m = 2.5\nappear-at-s = {t_a}"),
        )
    });
    let late_dir = temp_dir("react-late");
    let rl = shoal::run(&late, RunOptions { out_dir: Some(late_dir.clone()), ..Default::default() }).expect("run");
    assert_eq!(rl.obstacles[2].appear_at_s, t_a);
    let c = rows_of(&late_dir, "auv1");
    let upto = |rows: &[Vec<f64>], t: f64| rows.iter().filter(|p| p[0] <= t).cloned().collect::<Vec<_>>();
    assert!(upto(&c, t_a) == upto(&b, t_a), "absent until t = {t_a} s: the run without it");
    assert!(c.iter().zip(&b).any(|(p, q)| p[0] > t_a && p != q), "present from t = {t_a} s: auv1 reacts");
}

#[test]
fn navigation_noise_and_a_wandering_current_are_seeded_streams() {
    let noisy = edited("fleet-5-bluerov2-hull-aware.toml", |t| {
        t.replace("duration-s = 240.0", "duration-s = 20.0")
            .replace(
                "current-m-s = [0.0, 0.0, 0.0]",
                "current-m-s = [0.1, 0.0, 0.0]\n\n[environment.current-gauss-markov]\ntime-constant-s = 30.0\nsigma-m-s = 0.05",
            )
            .replace("[consensus]", "[comms]\nmodel = \"acoustic\"\nperiod-s = 1.0\nnav-sigma-m = 0.05\n\n[consensus]")
    });
    let rows = |seed: u64, name: &str| {
        let dir = temp_dir(name);
        let opts = RunOptions { out_dir: Some(dir.clone()), seed: Some(seed), ..Default::default() };
        shoal::run(&noisy, opts).expect("run");
        std::fs::read(dir.join("trajectory.csv")).expect("csv")
    };
    let (a, b, c) = (rows(3, "nav-a"), rows(3, "nav-b"), rows(4, "nav-c"));
    assert!(a.len() > 1000 && a == b, "the same seed, the same bytes");
    assert_ne!(a, c, "another seed draws other noise and another current");
}
