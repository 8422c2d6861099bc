//! The bridge with real processes: the example controllers over iceoryx2, faults, isolation,
//! observers and cleanup. The sim runs in this process (through the library, as `shoal run
//! --controller external` does); every controller is a child process.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use shoal::sim::external::External;
use shoal::sim::summary::FaultKind;
use shoal::{RunOptions, Scenario, Summary, Verdict};
use shoal_bridge::Server;

use crate::util::{root, scenario, shoal, temp_dir};

/// Held by the tests that start `shoal run --controller` (a CLI bridged run first cleans up the
/// shared memory of dead runs, which must not take the killed run of the cleanup test before
/// that test's own next run sees it).
static CLI_BRIDGED: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn cli_bridged() -> std::sync::MutexGuard<'static, ()> {
    CLI_BRIDGED.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A run id no other test (or test run) shares.
fn run_id(name: &str) -> String {
    format!("t{}{name}", std::process::id())
}

fn controller(id: &str, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_shoal-rust-controller"))
        .args(["--run-id", id, "--wait-s", "20"])
        .args(extra)
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the controller")
}

/// Runs `s` with the bridge under `id`, starting `spawn` once the services exist.
fn run_bridged(
    s: &Scenario,
    id: &str,
    out: Option<PathBuf>,
    spawn: impl FnOnce() -> Vec<Child>,
) -> (Summary, Vec<Child>) {
    let mut server = Server::new(id, s).expect("bridge");
    let children = spawn();
    let summary =
        shoal::run(s, RunOptions { out_dir: out, external: Some(&mut server), ..Default::default() }).expect("run");
    assert_eq!(summary.bridge.as_ref().map(|b| b.run_id.as_str()), Some(id));
    drop(server);
    (summary, children)
}

fn finish(children: Vec<Child>) {
    for mut c in children {
        let _ = c.wait();
    }
}

fn no_leftovers(id: &str) {
    shoal_bridge::remove_run_counter(id);
    let left = shoal_bridge::leftover_files(id);
    assert!(left.is_empty(), "shared memory of run {id} left behind: {left:?}");
}

fn flagship(edit: impl Fn(String) -> String) -> Scenario {
    let path = root().join("scenarios/fleet-5-bluerov2-hull-aware.toml");
    let text = std::fs::read_to_string(&path).expect("read");
    Scenario::from_toml_str(&edit(text), &path).expect("valid")
}

fn with_bridge(table: &str) -> Scenario {
    flagship(|t| t.replace("[consensus]", &format!("[bridge]\n{table}\n\n[consensus]")))
}

fn trajectory(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("trajectory.csv")).expect("trajectory")
}

#[test]
fn the_rust_controller_in_lockstep_reproduces_the_built_in_law_bit_for_bit_with_observers() {
    let s = scenario("fleet-5-bluerov2-hull-aware.toml");
    let (a, b) = (temp_dir("bridge-builtin"), temp_dir("bridge-external"));
    let builtin = shoal::run(&s, RunOptions { out_dir: Some(a.clone()), ..Default::default() }).expect("run");
    let id = run_id("bitwise");
    // The controller, and two observers that read every state and never answer, all attached
    // before the first tick.
    let mut server = Server::new(&id, &s).expect("bridge");
    let children = vec![controller(&id, &["--observe"]), controller(&id, &["--observe"]), controller(&id, &[])];
    let t0 = std::time::Instant::now();
    while server.state_subscribers() < 3 {
        assert!(t0.elapsed().as_secs() < 20, "the controller and observers attach");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let r = shoal::run(&s, RunOptions { out_dir: Some(b.clone()), external: Some(&mut server), ..Default::default() })
        .expect("run");
    drop(server);
    finish(children);
    let br = r.bridge.as_ref().expect("bridge figures");
    assert_eq!((br.faults_total, br.ticks, br.answered_ticks), (0, br.ticks, br.ticks), "{br:?}");
    assert!(br.ticks > 500);
    assert_eq!(r.verdict, builtin.verdict);
    assert_eq!(trajectory(&a), trajectory(&b), "the external law flies the same bits, observers or not");
    no_leftovers(&id);
}

#[test]
fn faults_are_recorded_at_their_tick_and_the_policy_is_applied() {
    let short = |policy: &str| with_bridge(&format!("timeout-ms = 1000.0\non-fault = \"{policy}\""));
    // A NaN velocity at tick 30: one invalid command, auv1 holds for that tick, the run goes on.
    let id = run_id("nan");
    let (r, ch) = run_bridged(&short("hold"), &id, None, || vec![controller(&id, &["--fault", "nan@30"])]);
    finish(ch);
    let b = r.bridge.as_ref().expect("bridge");
    assert_eq!(b.faults.len(), 1, "{:?}", b.faults);
    let f = &b.faults[0];
    assert_eq!(
        (f.tick, f.kind.as_str(), f.vehicle.as_deref(), f.policy.as_str()),
        (30, "invalid", Some("auv1"), "hold")
    );
    assert!(f.detail.contains("non-finite"), "{f:?}");
    assert_eq!(b.answered_ticks, b.ticks - 1);
    assert_eq!(r.verdict, Verdict::Pass, "a held tick is not a violation: {:?}", r.violations);
    no_leftovers(&id);

    // A stale stamp at tick 40: every vehicle's command is stale there.
    let id = run_id("stale");
    let (r, ch) = run_bridged(&short("hold"), &id, None, || vec![controller(&id, &["--fault", "stale@40"])]);
    finish(ch);
    let b = r.bridge.as_ref().expect("bridge");
    assert!(
        !b.faults.is_empty() && b.faults.iter().all(|f| f.tick == 40 && f.kind == FaultKind::Stale),
        "{:?}",
        b.faults
    );
    assert_eq!(b.faults.len(), 5, "one per vehicle");
    assert!(b.faults[0].detail.contains("tick 39"), "{:?}", b.faults[0]);
    no_leftovers(&id);

    // With abort, the NaN ends the run at tick 30 as a failure.
    let id = run_id("abort");
    let (r, ch) = run_bridged(&short("abort"), &id, None, || vec![controller(&id, &["--fault", "nan@30"])]);
    finish(ch);
    assert_eq!(r.verdict, Verdict::Fail);
    assert!(r.stop_reason.contains("tick 30") && r.stop_reason.contains("abort"), "{}", r.stop_reason);
    assert!((r.duration_s - 3.0).abs() < 0.01, "stops at t = 3 s: {}", r.duration_s);
    assert_eq!(r.violations.last().map(|v| v.kind.as_str()), Some("controller"));
    no_leftovers(&id);
}

#[test]
fn a_controller_that_stops_answering_or_is_killed_never_hangs_the_run() {
    // Stops answering at tick 50: five timeouts (ticks 50–54), then it counts as gone and the
    // vehicles hold where they were; the run finishes.
    let s = with_bridge("timeout-ms = 500.0\non-fault = \"hold\"");
    let id = run_id("hang");
    let (r, mut ch) = run_bridged(&s, &id, None, || vec![controller(&id, &["--fault", "hang@50"])]);
    let b = r.bridge.as_ref().expect("bridge");
    let kinds: Vec<(u64, &str)> = b.faults.iter().map(|f| (f.tick, f.kind.as_str())).collect();
    assert_eq!(kinds, [(50, "timeout"), (51, "timeout"), (52, "timeout"), (53, "timeout"), (54, "dead")], "{kinds:?}");
    assert_eq!(b.dead_at_tick, Some(54));
    assert_eq!(r.stop_reason, format!("reached duration-s = {} s", s.duration), "the run went to its end");
    // A controller that went fails the run, dated when it was found gone, and says so.
    assert_eq!(r.verdict, Verdict::Fail);
    let v = r.violations.last().expect("a violation");
    assert_eq!(v.kind.as_str(), "controller");
    assert!((v.t - 5.4).abs() < 1e-9, "found gone at tick 54: {}", v.t);
    let gone = b.gone.as_deref().expect("what became of it");
    assert!(gone.starts_with("the controller went at tick 54") && gone.contains("held their positions"), "{gone}");
    for c in &mut ch {
        let _ = c.kill();
    }
    finish(ch);
    // Killed after its run had ended, nobody of the run was left to notice: the cleanup tool.
    let cleaned = shoal_bridge::cleanup_run(&id).expect("cleanup");
    assert!(cleaned <= 1, "at most the one dead controller: {cleaned}");
    no_leftovers(&id);

    // kill -9 at tick 100, with the fallback policy: the built-in law takes over and the fleet
    // still gathers. The controller hangs at tick 100 before it is killed, so the tick of the
    // kill is known however late the killing thread is scheduled (on a loaded machine the
    // controller would otherwise answer more ticks before the kill lands).
    let s = with_bridge("timeout-ms = 2000.0\non-fault = \"fallback\"\nrequire-controller = false");
    let id = run_id("kill");
    let killed_at = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let k2 = killed_at.clone();
    let (r, ch) = run_bridged(&s, &id, None, || {
        let mut c = controller(&id, &["--verbose", "--fault", "hang@100"]);
        let out = c.stdout.take().expect("stdout");
        let mut c = c;
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if let Some(t) = line.strip_prefix("tick ").and_then(|t| t.parse::<u64>().ok())
                    && t >= 100
                {
                    k2.store(t, std::sync::atomic::Ordering::SeqCst);
                    c.kill().expect("SIGKILL");
                    let _ = c.wait();
                    break;
                }
            }
        });
        Vec::new()
    });
    let b = r.bridge.as_ref().expect("bridge");
    let t_kill = killed_at.load(std::sync::atomic::Ordering::SeqCst);
    assert!(t_kill >= 100);
    let dead = b.faults.iter().find(|f| f.kind == FaultKind::Dead).expect("the death is recorded");
    assert!(dead.tick >= t_kill && dead.tick <= t_kill + 2, "killed after tick {t_kill}, found dead at {}", dead.tick);
    assert!(dead.detail.contains("died"), "{dead:?}");
    assert_eq!(dead.policy, "fallback");
    assert_eq!(r.verdict, Verdict::Pass, "{:?}", r.violations);
    assert!(r.consensus.time_to_consensus_s.is_some(), "the built-in law gathered the fleet");
    finish(ch);
    no_leftovers(&id);
}

#[test]
fn two_runs_at_once_do_not_see_each_other() {
    let s = scenario("fleet-5-bluerov2-hull-aware.toml");
    let reference = temp_dir("bridge-two-ref");
    shoal::run(&s, RunOptions { out_dir: Some(reference.clone()), ..Default::default() }).expect("run");
    let expected = trajectory(&reference);
    // Run B flies only auv2 externally: if its controller read run A's states or A's controller
    // answered B, the trajectories would differ from the built-in ones.
    let runs: Vec<_> = [("twoa", None), ("twob", Some("auv2"))]
        .into_iter()
        .map(|(name, only)| {
            let s = s.clone();
            std::thread::spawn(move || {
                let mut s = s;
                if let Some(v) = only {
                    s.bridge.external = s.vehicles.iter().map(|x| x.id.as_str() == v).collect();
                }
                let id = run_id(name);
                let dir = temp_dir(&format!("bridge-{name}"));
                let (r, ch) = run_bridged(&s, &id, Some(dir.clone()), || vec![controller(&id, &[])]);
                finish(ch);
                no_leftovers(&id);
                (r, trajectory(&dir))
            })
        })
        .collect();
    for h in runs {
        let (r, traj) = h.join().expect("thread");
        let b = r.bridge.as_ref().expect("bridge");
        assert_eq!(b.faults_total, 0, "{:?}", b.faults);
        assert_eq!(traj, expected, "run {} saw only its own samples", b.run_id);
    }
}

#[test]
fn a_run_without_a_controller_times_out_cleanly_and_says_so() {
    let s = with_bridge("connect-timeout-ms = 300.0\non-fault = \"fallback\"");
    let id = run_id("nobody");
    let (r, ch) = run_bridged(&s, &id, None, Vec::new);
    finish(ch);
    let b = r.bridge.as_ref().expect("bridge");
    assert_eq!((b.faults[0].tick, b.faults[0].kind.as_str()), (0, "timeout"));
    assert_eq!(b.ticks, 0, "nothing is handed to a controller that never came");
    // Failed by default: a run asked for an external controller and none came.
    assert_eq!(r.verdict, Verdict::Fail, "{:?}", r.violations);
    assert_eq!(r.violations.iter().filter(|v| v.kind.as_str() == "controller").count(), 1);
    let gone = b.gone.as_deref().expect("said");
    assert!(gone.contains("no controller connected within 0.3 s") && gone.contains("flew the built-in law"), "{gone}");
    no_leftovers(&id);
    // Opted out: the built-in law flew the fleet, and that is judged.
    let s = with_bridge("connect-timeout-ms = 300.0\non-fault = \"fallback\"\nrequire-controller = false");
    let id = run_id("nobodyok");
    let (r, ch) = run_bridged(&s, &id, None, Vec::new);
    finish(ch);
    assert_eq!(r.verdict, Verdict::Pass, "the built-in law flew the fleet: {:?}", r.violations);
    no_leftovers(&id);
    // With abort, nothing runs at all.
    let s = with_bridge("connect-timeout-ms = 300.0\non-fault = \"abort\"");
    let id = run_id("nobodyabort");
    let (r, ch) = run_bridged(&s, &id, None, Vec::new);
    finish(ch);
    assert_eq!(r.verdict, Verdict::Fail);
    assert!(r.stop_reason.contains("abort") && r.duration_s == 0.0, "{} at {} s", r.stop_reason, r.duration_s);
    no_leftovers(&id);
    let _: Option<&dyn External> = None;
}

#[test]
fn a_killed_observer_is_not_the_controller() {
    let s = flagship(|t| t.replace("duration-s = 240.0", "duration-s = 20.0"));
    let id = run_id("obskill");
    let killed = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let k2 = killed.clone();
    let mut watcher = None;
    let (r, ch) = run_bridged(&s, &id, None, || {
        let id = id.clone();
        // The controller starts only once the observer is subscribed (the run publishes its
        // setup when it starts, then waits for the controller): on a loaded machine an observer
        // started beside the controller could join after the 200 ticks were flown.
        watcher = Some(std::thread::spawn(move || {
            let mut obs = controller(&id, &["--observe", "--verbose"]);
            let out = obs.stdout.take().expect("stdout");
            let mut lines = BufReader::new(out).lines().map_while(Result::ok);
            let connected = lines.any(|l| l == "connected observer");
            let flier = controller(&id, &[]);
            // An observer sees the newest state, so it may skip ticks: kill it from tick 30 on.
            if connected
                && lines.any(|l| l.strip_prefix("tick ").and_then(|t| t.parse::<u64>().ok()).is_some_and(|t| t >= 30))
            {
                obs.kill().expect("SIGKILL");
                k2.store(true, std::sync::atomic::Ordering::SeqCst);
            }
            let _ = obs.wait();
            (connected, flier)
        }));
        Vec::new()
    });
    finish(ch);
    let (connected, flier) = watcher.expect("started").join().expect("the watcher");
    finish(vec![flier]);
    assert!(connected, "the observer connected");
    assert!(killed.load(std::sync::atomic::Ordering::SeqCst), "the observer was killed mid-run");
    let b = r.bridge.as_ref().expect("bridge");
    assert_eq!((b.faults_total, b.answered_ticks, b.dead_at_tick), (0, b.ticks, None), "{:?}", b.faults);
    let _ = shoal_bridge::cleanup_run(&id);
    no_leftovers(&id);
}

fn python() -> Command {
    Command::new(std::env::var("SHOAL_PYTHON").unwrap_or_else(|_| "python3".into()))
}

fn python_ready() {
    let ok = python().args(["-c", "import iceoryx2, shoal.bridge"]).status().is_ok_and(|s| s.success());
    assert!(
        ok,
        "the Python controller needs the shoal package: `python3 -m pip install \"./python[test]\"` (.ci/run does it)"
    );
}

#[test]
fn the_python_ctypes_mirrors_match_the_rust_wire_layout() {
    python_ready();
    let out = python().args(["-m", "shoal.wire"]).output().expect("python");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let py: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let rust = shoal_bridge::wire::layouts();
    let py = py.as_array().expect("a list");
    assert_eq!(py.len(), rust.len());
    for ((name, size, fields), p) in rust.iter().zip(py) {
        assert_eq!(p[0].as_str(), Some(*name), "type names in the same order");
        assert_eq!(p[1].as_u64(), Some(*size as u64), "{name}: size");
        let pf: Vec<(String, u64)> = p[2]
            .as_array()
            .expect("fields")
            .iter()
            .map(|f| (f[0].as_str().unwrap_or("").to_string(), f[1].as_u64().unwrap_or(u64::MAX)))
            .collect();
        let rf: Vec<(String, u64)> = fields.iter().map(|(f, o)| (f.to_string(), *o as u64)).collect();
        assert_eq!(pf, rf, "{name}: fields and offsets");
    }
}

#[test]
fn the_python_controller_drives_the_flagship_to_consensus_in_lockstep() {
    python_ready();
    let s = scenario("fleet-5-bluerov2-hull-aware.toml");
    let (a, b) = (temp_dir("py-builtin"), temp_dir("py-external"));
    shoal::run(&s, RunOptions { out_dir: Some(a.clone()), ..Default::default() }).expect("run");
    let id = run_id("python");
    let (r, ch) = run_bridged(&s, &id, Some(b.clone()), || {
        vec![
            python()
                .arg(root().join("examples/python/controller.py"))
                .args(["--run-id", &id, "--wait-s", "20"])
                .spawn()
                .expect("start the Python controller"),
        ]
    });
    for mut c in ch {
        assert!(c.wait().expect("wait").success(), "the controller exits cleanly when the run ends");
    }
    let br = r.bridge.as_ref().expect("bridge");
    assert_eq!((br.faults_total, br.answered_ticks), (0, br.ticks), "{:?}", br.faults);
    assert_eq!(r.verdict, Verdict::Pass, "{:?}", r.violations);
    assert!(r.consensus.spread_m <= s.consensus.tolerance && r.consensus.time_to_consensus_s.is_some());
    // NumPy sums in another order than shoal-law: the same law, not the same bits. How far apart:
    let rows = |d: &Path| -> Vec<[f64; 3]> {
        std::fs::read_to_string(d.join("trajectory.csv"))
            .expect("csv")
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').skip(2).take(3).map(|c| c.parse().expect("number")).collect();
                [v[0], v[1], v[2]]
            })
            .collect()
    };
    let (pa, pb) = (rows(&a), rows(&b));
    assert_eq!(pa.len(), pb.len(), "same samples");
    let worst = pa.iter().zip(&pb).flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs())).fold(0.0, f64::max);
    assert!(worst < 1e-6, "the Python law's trajectory is {worst:e} m from the built-in one");
    no_leftovers(&id);
}

#[test]
fn shoal_run_with_an_external_controller_from_the_command_line_in_free_mode() {
    let _serial = cli_bridged();
    let dir = temp_dir("bridge-cli");
    let id = run_id("cli");
    let flagship = root().join("scenarios/fleet-5-bluerov2-hull-aware.toml");
    let sim = shoal()
        .arg("run")
        .arg(&flagship)
        .args(["--controller", "external:auv1,auv3", "--free", "--run-id", &id, "--quiet", "--out"])
        .arg(&dir)
        .stderr(Stdio::piped())
        .spawn()
        .expect("shoal run");
    let ctl = controller(&id, &[]);
    let out = sim.wait_with_output().expect("sim");
    finish(vec![ctl]);
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("run id {id}")), "the id is printed");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("json");
    // Free-running, the sim does not wait: how old auv1's and auv3's commands are depends on how
    // the OS schedules the two processes, and on a loaded machine a command many ticks old can
    // fly auv1 into obstacle-3 (seen in CI). So the verdict is the run's, not a given: the exit
    // code must say what the summary says, and the controller must really have flown them.
    let code = if summary["verdict"] == "pass" { 0 } else { 1 };
    assert_eq!(out.status.code(), Some(code), "{}", String::from_utf8_lossy(&out.stderr));
    let b = &summary["bridge"];
    assert_eq!(b["run_id"], id.as_str());
    assert_eq!(b["mode"], "free");
    assert_eq!(b["external"], serde_json::json!(["auv1", "auv3"]));
    // Free-running: a tick takes the newest command, which may be a tick or more old.
    assert!(b["max_command_age_ticks"].as_u64().is_some(), "{b}");
    // (Near a zone the controller's law, computed on a state a few ticks old, can ask for more
    // than the 100 m/s limit: "invalid" faults, held, are free mode's to record, not a defect.)
    assert!(b["answered_ticks"].as_u64() > Some(0), "{b}");
    no_leftovers(&id);

    let bad =
        shoal().arg("run").arg(&flagship).args(["--controller", "external:nobody", "--quiet"]).output().expect("run");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("nobody"));
}

#[test]
fn shoal_run_says_on_stderr_that_no_controller_came_and_fails() {
    let _serial = cli_bridged();
    let dir = temp_dir("bridge-nobody-cli");
    let text = std::fs::read_to_string(root().join("scenarios/fleet-5-bluerov2-hull-aware.toml")).expect("flagship");
    let text = text.replace("../models/", &format!("{}/models/", root().display()))
        + "\n[bridge]\nconnect-timeout-ms = 300.0\n";
    let scenario = crate::util::write(&dir, "nobody.toml", &text);
    let id = run_id("nobodycli");
    let out = shoal()
        .arg("run")
        .arg(&scenario)
        .args(["--controller", "external:auv1,auv2", "--timeout-ms", "200", "--run-id", &id, "--quiet", "--out"])
        .arg(dir.join("run"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(1), "a failed run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("controller: no controller connected within 0.3 s; auv1, auv2 held their positions"), "{err}");
    no_leftovers(&id);
}

/// Files of run `id` in /dev/shm and /tmp/iceoryx2 (the node counter included) with their modes.
fn files_of(id: &str) -> Vec<(PathBuf, u32)> {
    use std::os::unix::fs::PermissionsExt;
    let prefix = shoal_bridge::prefix_of(id);
    let mut out = Vec::new();
    let mut walk = vec![PathBuf::from("/dev/shm"), PathBuf::from("/tmp/iceoryx2")];
    while let Some(dir) = walk.pop() {
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk.push(p);
            } else if e.file_name().to_string_lossy().starts_with(&prefix)
                && let Ok(m) = e.metadata()
            {
                out.push((p, m.permissions().mode() & 0o777));
            }
        }
    }
    out
}

#[test]
fn a_run_killed_by_sigkill_is_cleaned_up_by_the_next_run_and_no_file_is_world_writable() {
    let _serial = cli_bridged();
    let dir = temp_dir("bridge-stale");
    let flagship = root().join("scenarios/fleet-5-bluerov2-hull-aware.toml");
    let (dead, next) = (run_id("stale"), run_id("next"));
    // A run waiting for its controller, killed: nobody is left to remove its shared memory.
    let mut victim = shoal()
        .arg("run")
        .arg(&flagship)
        .args(["--controller", "external", "--run-id", &dead, "--quiet", "--out"])
        .arg(dir.join("dead"))
        .stderr(Stdio::null())
        .spawn()
        .expect("shoal run");
    let until = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while files_of(&dead).len() < 10 && std::time::Instant::now() < until {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let files = files_of(&dead);
    assert!(!files.is_empty(), "the run made its services");
    // Not one of them may be written by another user (iceoryx2 makes its node counter 0666).
    let open: Vec<_> = files.iter().filter(|(_, mode)| mode & 0o022 != 0).collect();
    assert!(open.is_empty(), "group- or world-writable: {open:?}");
    victim.kill().expect("SIGKILL");
    victim.wait().expect("wait");
    assert!(!shoal_bridge::leftover_files(&dead).is_empty(), "SIGKILL leaves the run's shared memory behind");
    // The next run, under another id, removes it, and says so.
    let bridge = std::fs::read_to_string(&flagship).expect("flagship")
        + "\n[bridge]\nconnect-timeout-ms = 200\nrequire-controller = false\n";
    let models = format!("\"{}/", root().join("models").display());
    let scenario = crate::util::write(&dir, "next.toml", &bridge.replace("\"../models/", &models));
    let out = shoal()
        .arg("run")
        .arg(&scenario)
        .args(["--controller", "external", "--run-id", &next, "--quiet", "--out"])
        .arg(dir.join("next"))
        .output()
        .expect("the next run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("of earlier runs") && err.contains(&dead), "{err}");
    assert!(files_of(&dead).is_empty(), "left: {:?}", files_of(&dead));
    no_leftovers(&next);
}

#[test]
fn the_protocol_document_gives_every_wire_layout() {
    // docs/bridge-protocol.md is what a client is written from: every type's size and every
    // field's offset there must be the Rust layout's.
    let doc = std::fs::read_to_string(root().join("docs/bridge-protocol.md")).expect("the protocol document");
    for (name, size, fields) in shoal_bridge::wire::layouts() {
        let heading = format!("### {name} ({size} bytes)");
        let at = doc.find(&heading).unwrap_or_else(|| panic!("no heading {heading:?}"));
        let rest = &doc[at + heading.len()..];
        let section = &rest[..rest.find("\n#").unwrap_or(rest.len())];
        for (field, offset) in fields {
            let row = format!("| `{field}` | {offset} |");
            assert!(section.contains(&row), "{name}: no row starting {row:?}");
        }
    }
}
