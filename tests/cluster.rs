//! Sweeps on a cluster: `shoal sweep … --slurm DIR` plans, `shoal sweep-task DIR` runs one
//! task, `shoal sweep-collect DIR` merges — byte for byte the CSV of a local `shoal sweep`.
//! The Slurm tests need the single-node cluster of `ci/slurm/start.sh` (`.ci/run` starts it and
//! sets SHOAL_REQUIRE_SLURM, so there they fail instead of skipping).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::util::{root, shoal, temp_dir, write};

/// `shoal` without the scheduler variables a task reads its index and cores from (so that a
/// test run inside a Slurm job does not inherit its own).
fn shoal_clean() -> Command {
    let mut c = shoal();
    for v in shoal::sweep::plan::INDEX_VARS.into_iter().chain(["SLURM_CPUS_PER_TASK"]) {
        c.env_remove(v);
    }
    c
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn run(c: &mut Command) -> Output {
    c.output().expect("shoal runs")
}

/// A scenario tree outside the repository: the flagship (rigid, five BlueROV2 Heavy) whose
/// model is a copy with a convex-hull mesh, all found by relative paths — what a plan must
/// copy to be self-contained.
fn user_tree(dir: &Path) -> PathBuf {
    let flagship =
        std::fs::read_to_string(root().join("scenarios/fleet-5-bluerov2-hull-aware.toml")).expect("flagship");
    let model = std::fs::read_to_string(root().join("models/bluerov2-heavy.toml")).expect("model");
    let hull = "[hull]\nshape = \"cuboid\"\nhalf-extents-m = [0.2285, 0.2875, 0.127]";
    assert!(model.contains(hull), "the shipped model's hull line moved; update this test");
    let model = model.replace(hull, "[hull]\nshape = \"convex-hull\"\nmesh = \"meshes/hull.obj\"");
    for sub in ["scenarios", "models/meshes"] {
        std::fs::create_dir_all(dir.join(sub)).expect("tree");
    }
    std::fs::copy(root().join("models/meshes/bluerov2-heavy-hull.obj"), dir.join("models/meshes/hull.obj"))
        .expect("mesh");
    write(&dir.join("models"), "mine.toml", &model);
    write(
        &dir.join("scenarios"),
        "fleet.toml",
        &flagship.replace("../models/bluerov2-heavy.toml", "../models/mine.toml"),
    )
}

/// The flagship grid of these tests: 3 values × 2 seeds, short runs.
const GRID: [&str; 6] = ["--param", "law.w-p=0.6,0.8,1.0", "--seeds", "2", "--set", "duration-s=4"];

/// The CSV of a local `shoal sweep` of `scenario` with `args`.
fn local_csv(scenario: &Path, args: &[&str], out: &Path) -> Vec<u8> {
    let o = run(shoal_clean().arg("sweep").arg(scenario).args(args).arg("--out").arg(out).arg("--quiet"));
    assert_eq!(o.status.code(), Some(0), "local sweep: {}", text(&o.stderr));
    std::fs::read(out).expect("local CSV")
}

fn collect(dir: &Path, extra: &[&str]) -> Output {
    run(shoal_clean().arg("sweep-collect").arg(dir).args(extra))
}

fn task(dir: &Path, index: usize) -> Output {
    run(shoal_clean().arg("sweep-task").arg(dir).args(["--index", &index.to_string()]))
}

#[test]
fn a_plan_run_task_by_task_collects_the_local_sweeps_bytes_and_needs_nothing_outside_it() {
    let tmp = temp_dir("cluster-plan");
    let src = tmp.join("src");
    let scenario = user_tree(&src);
    let local_plot = tmp.join("local.svg");
    let with_plot: Vec<&str> = GRID.iter().copied().chain(["--plot", local_plot.to_str().expect("utf-8")]).collect();
    let local = local_csv(&scenario, &with_plot, &tmp.join("local.csv"));
    assert_eq!(local.iter().filter(|b| **b == b'\n').count(), 7, "header and 6 rows:\n{}", text(&local));

    let dir = tmp.join("plan");
    let o = run(shoal_clean().arg("sweep").arg(&scenario).args(GRID).arg("--slurm").arg(&dir).args([
        "--tasks",
        "3",
        "--no-submit",
    ]));
    let out = text(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", text(&o.stderr));
    assert!(out.contains("planned 6 runs of fleet-5-bluerov2-hull-aware in 3 tasks"), "{out}");
    assert!(out.contains(&format!("sbatch {}", dir.join("sweep.sbatch").display())), "{out}");
    // The scenario, the model and its mesh are copied at their relative places.
    for f in ["input/scenarios/fleet.toml", "input/models/mine.toml", "input/models/meshes/hull.obj", "plan.toml"] {
        assert!(dir.join(f).is_file(), "{f} in the plan");
    }
    let script = std::fs::read_to_string(dir.join("sweep.sbatch")).expect("script");
    assert!(script.contains("#SBATCH --array=0-2\n") && script.contains("#SBATCH --cpus-per-task=1\n"), "{script}");
    assert!(script.contains(" sweep-task '"), "{script}");
    // A task must not depend on files that can change after planning.
    std::fs::remove_dir_all(&src).expect("remove the user's files");

    // Nothing done yet: nothing merged, the one line that submits every task.
    let o = collect(&dir, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("3 of 3 tasks are not done; nothing merged"), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains(&format!("sbatch --array=0-2 {}", dir.join("sweep.sbatch").display())));
    assert!(!dir.join("results.csv").exists(), "no partial CSV");

    // The index from the flag, from Slurm's variable, from Kubernetes' variable.
    let o = task(&dir, 0);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("task 0 of 3: runs 0..2 (2)"), "{}", text(&o.stderr));
    let o = run(shoal_clean().arg("sweep-task").arg(&dir).env("SLURM_ARRAY_TASK_ID", "1"));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let o = collect(&dir, &[]);
    assert_eq!(o.status.code(), Some(3));
    assert!(text(&o.stderr).contains("task 2: missing"), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains(&format!("sbatch --array=2 {}", dir.join("sweep.sbatch").display())));
    let o = run(shoal_clean().arg("sweep-task").arg(&dir).env("JOB_COMPLETION_INDEX", "2"));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));

    // Running a finished task again is a no-op.
    let chunk = dir.join("chunks/task-000000.csv");
    let (before, when) =
        (std::fs::read(&chunk).expect("chunk"), std::fs::metadata(&chunk).and_then(|m| m.modified()).ok());
    let o = task(&dir, 0);
    assert_eq!(o.status.code(), Some(0));
    assert!(text(&o.stderr).contains("task 0: already complete (2 runs); nothing to do"), "{}", text(&o.stderr));
    assert_eq!(
        (std::fs::read(&chunk).expect("chunk"), std::fs::metadata(&chunk).and_then(|m| m.modified()).ok()),
        (before, when)
    );

    let (merged, plot) = (tmp.join("merged.csv"), tmp.join("collected.svg"));
    let o = collect(&dir, &["--out", merged.to_str().expect("utf-8"), "--plot", plot.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("from 3 tasks"), "{}", text(&o.stdout));
    assert_eq!(text(&std::fs::read(&merged).expect("merged")), text(&local), "the local sweep's bytes");
    // The figure from the collected rows is the local sweep's figure.
    let svg = std::fs::read_to_string(&plot).expect("figure");
    assert!(svg.contains("<svg") && svg.contains("time to consensus"), "{svg:.200}");
    assert_eq!(svg, std::fs::read_to_string(&local_plot).expect("local figure"));
    assert!(
        std::fs::read_dir(dir.join("chunks"))
            .expect("chunks")
            .flatten()
            .all(|e| !e.path().to_string_lossy().ends_with(".tmp"))
    );
}

#[test]
fn bad_task_and_plan_arguments_say_what_to_fix() {
    let tmp = temp_dir("cluster-bad");
    let scenario = root().join("scenarios/paper-5-2.toml");
    let dir = tmp.join("plan");
    let plan = |dir: &Path, extra: &[&str]| {
        run(shoal_clean()
            .arg("sweep")
            .arg(&scenario)
            .args(["--param", "law.w-p=0.4,0.8"])
            .arg("--slurm")
            .arg(dir)
            .args(extra))
    };
    let o = plan(&dir, &["--no-submit"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // One task per core-sized chunk by default: two runs, one core each.
    assert!(text(&o.stdout).contains("planned 2 runs of paper-5-2 in 2 tasks (1 core each)"), "{}", text(&o.stdout));
    let cases: [(&[&str], &str); 2] =
        [(&["--index", "2"], "task 2: the plan has tasks 0 to 1 only"), (&[], "no task index: pass --index I")];
    for (args, says) in cases {
        let o = run(shoal_clean().arg("sweep-task").arg(&dir).args(args));
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(text(&o.stderr).contains(says), "{args:?}: {}", text(&o.stderr));
    }
    let o = run(shoal_clean().arg("sweep-task").arg(&dir).env("SLURM_ARRAY_TASK_ID", "x"));
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("SLURM_ARRAY_TASK_ID = \"x\": not a task index"), "{}", text(&o.stderr));
    // A plan from another shoal is refused, naming both versions.
    let plan_file = dir.join("plan.toml");
    let original = std::fs::read_to_string(&plan_file).expect("plan");
    let version = format!("shoal-version = \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(original.contains(&version), "{original}");
    std::fs::write(&plan_file, original.replace(&version, "shoal-version = \"0.0.1\"")).expect("edit");
    let o = task(&dir, 0);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("planned by shoal 0.0.1, this is shoal"), "{}", text(&o.stderr));
    std::fs::write(&plan_file, original).expect("restore");
    // Planning over a plan, into a non-empty folder, with a bad time or partition.
    let o = plan(&dir, &["--no-submit"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("already holds a plan"), "{}", text(&o.stderr));
    let full = tmp.join("full");
    write(&std::fs::create_dir_all(&full).map(|_| full.clone()).expect("dir"), "x", "");
    assert!(text(&plan(&full, &["--no-submit"]).stderr).contains("is not empty"));
    let o = plan(&tmp.join("p2"), &["--no-submit", "--time", "1h"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--time \"1h\": not a Slurm time limit"), "{}", text(&o.stderr));
    assert!(!tmp.join("p2").exists(), "nothing written for a bad option");
    // A bad value is found while planning, with its key, as a local sweep finds it.
    let o = run(shoal_clean()
        .arg("sweep")
        .arg(&scenario)
        .args(["--param", "law.w-p=0.4,-1"])
        .arg("--slurm")
        .arg(tmp.join("p3"))
        .arg("--no-submit"));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("law.w-p") && text(&o.stderr).contains("(the sweep sets law.w-p = -1)"),
        "{}",
        text(&o.stderr)
    );
    // Not a plan.
    let o = run(shoal_clean().arg("sweep-collect").arg(&tmp));
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("not a shoal sweep plan"), "{}", text(&o.stderr));
}

/// Waits until `file` exists and holds `needle` (at most `secs`).
fn wait_for(file: &Path, needle: &str, secs: u64) -> bool {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(secs) {
        if std::fs::read_to_string(file).is_ok_and(|t| t.contains(needle)) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

/// A plan of the flagship whose single task runs long enough to be stopped in the middle: its
/// directory, the local sweep's CSV, what planning printed.
fn long_plan(tmp: &Path, submit: bool) -> (PathBuf, Vec<u8>, String) {
    let scenario = root().join("scenarios/fleet-5-bluerov2-hull-aware.toml");
    // About a second per run here: the task is mid-chunk for several seconds.
    let grid =
        ["--param", "law.w-p=0.6,0.8", "--seeds", "4", "--set", "duration-s=120", "--set", "consensus.stop=false"];
    // The local sweep first: a submitted task must not be done before it can be stopped.
    let local = local_csv(&scenario, &grid, &tmp.join("local.csv"));
    let dir = tmp.join("plan");
    let mut c = shoal_clean();
    c.arg("sweep").arg(&scenario).args(grid).arg("--slurm").arg(&dir).args(["--tasks", "1"]);
    if !submit {
        c.arg("--no-submit");
    }
    let o = run(&mut c);
    assert_eq!(o.status.code(), Some(0), "{}{}", text(&o.stdout), text(&o.stderr));
    (dir, local, text(&o.stdout))
}

fn assert_stopped_cleanly(dir: &Path) {
    let chunks: Vec<String> = std::fs::read_dir(dir.join("chunks"))
        .expect("chunks")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(chunks, ["task-000000.incomplete.toml"], "marked incomplete, nothing half-written");
    let o = collect(dir, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.contains("task 0: incomplete, stopped by a signal") && err.contains("of 8 runs)"), "{err}");
    assert!(text(&o.stdout).contains(&format!("sbatch --array=0 {}", dir.join("sweep.sbatch").display())));
}

#[test]
fn sigterm_stops_a_task_cleanly_and_running_it_again_completes_it() {
    let tmp = temp_dir("cluster-term");
    let (dir, local, _) = long_plan(&tmp, false);
    let log = tmp.join("task.log");
    let child = shoal_clean()
        .arg("sweep-task")
        .arg(&dir)
        .args(["--index", "0", "--jobs", "1"])
        .stderr(std::fs::File::create(&log).expect("log"))
        .spawn()
        .expect("task");
    assert!(wait_for(&log, "task 0 of 1", 60), "the task started");
    std::thread::sleep(Duration::from_millis(500));
    let kill = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().expect("kill");
    assert!(kill.success());
    let out = child.wait_with_output().expect("wait");
    assert_eq!(out.status.code(), Some(130), "{}", std::fs::read_to_string(&log).unwrap_or_default());
    assert!(std::fs::read_to_string(&log).unwrap_or_default().contains("marked incomplete"));
    assert_stopped_cleanly(&dir);

    let o = task(&dir, 0);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(!dir.join("chunks/task-000000.incomplete.toml").exists(), "the mark goes with the chunk");
    let o = collect(&dir, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(text(&std::fs::read(dir.join("results.csv")).expect("merged")), text(&local));
}

/// Why the Slurm tests cannot run here, or None when a node is idle. Under
/// SHOAL_REQUIRE_SLURM (CI) a missing cluster fails the test.
fn slurm_missing() -> Option<String> {
    let why = match Command::new("sinfo").args(["-h", "-N", "-o", "%T"]).output() {
        Err(e) => format!("no sinfo ({e})"),
        Ok(o) if !o.status.success() => format!("sinfo failed: {}", text(&o.stderr).trim()),
        Ok(o) if !text(&o.stdout).lines().any(|l| matches!(l.trim(), "idle" | "mixed" | "allocated")) => {
            format!("no node up: {}", text(&o.stdout).trim())
        }
        Ok(_) => return None,
    };
    assert!(
        std::env::var_os("SHOAL_REQUIRE_SLURM").is_none(),
        "SHOAL_REQUIRE_SLURM is set but Slurm is not ready: {why}"
    );
    eprintln!("skipped: no Slurm cluster here ({why}); ci/slurm/start.sh starts one");
    Some(why)
}

/// The job id `shoal sweep --slurm` or `sweep-collect --resubmit` printed.
fn job_id(stdout: &str, after: &str) -> String {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix(after))
        .map(|j| j.trim().to_string())
        .unwrap_or_else(|| panic!("no {after:?} in {stdout}"))
}

/// Waits until Slurm no longer lists job `job` (at most `secs`).
fn wait_job(job: &str, secs: u64) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(secs) {
        let o = Command::new("squeue").args(["-h", "-j", job, "-o", "%i %T"]).output().expect("squeue");
        if o.status.success() && text(&o.stdout).trim().is_empty() {
            return;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    panic!("job {job} still queued after {secs} s");
}

#[test]
fn a_sweep_through_slurm_collects_the_local_sweeps_bytes() {
    if slurm_missing().is_some() {
        return;
    }
    let tmp = temp_dir("cluster-slurm");
    let scenario = root().join("scenarios/paper-5-2.toml");
    let grid = ["--param", "law.w-p=0.4,0.8,1.2", "--seeds", "3", "--set", "comms.model=\"ideal\""];
    let local = local_csv(&scenario, &grid, &tmp.join("local.csv"));
    let dir = tmp.join("plan");
    let o = run(shoal_clean().arg("sweep").arg(&scenario).args(grid).arg("--slurm").arg(&dir).args([
        "--tasks",
        "4",
        "--array-limit",
        "2",
    ]));
    assert_eq!(o.status.code(), Some(0), "{}{}", text(&o.stdout), text(&o.stderr));
    let job = job_id(&text(&o.stdout), "submitted job ");
    wait_job(&job, 300);
    let o = collect(&dir, &[]);
    assert_eq!(o.status.code(), Some(0), "{}{}", text(&o.stderr), logs(&dir));
    assert_eq!(text(&std::fs::read(dir.join("results.csv")).expect("merged")), text(&local));
    let log = dir.join("logs").join(format!("task-3.job-{job}.log"));
    assert!(
        std::fs::read_to_string(&log).is_ok_and(|l| l.contains("task 3 of 4")),
        "each task logs into DIR/logs: {}",
        logs(&dir)
    );
}

/// The tasks' logs, for a failure message.
fn logs(dir: &Path) -> String {
    let mut out = String::new();
    for e in std::fs::read_dir(dir.join("logs")).into_iter().flatten().flatten() {
        out.push_str(&format!("--- {}\n{}", e.path().display(), std::fs::read_to_string(e.path()).unwrap_or_default()));
    }
    out
}

#[test]
fn a_task_scancelled_with_sigterm_is_reported_and_its_resubmission_completes_it() {
    if slurm_missing().is_some() {
        return;
    }
    let tmp = temp_dir("cluster-scancel");
    let (dir, local, planned) = long_plan(&tmp, true);
    let job = job_id(&planned, "submitted job ");
    let log = dir.join("logs").join(format!("task-0.job-{job}.log"));
    assert!(wait_for(&log, "task 0 of 1", 120), "the task started: {}", logs(&dir));
    std::thread::sleep(Duration::from_millis(500));
    let c = Command::new("scancel").args(["--signal=TERM", "--full", &format!("{job}_0")]).output().expect("scancel");
    assert!(c.status.success(), "{}", text(&c.stderr));
    wait_job(&job, 120);
    assert!(logs(&dir).contains("marked incomplete"), "{}", logs(&dir));
    assert_stopped_cleanly(&dir);

    let o = collect(&dir, &["--resubmit"]);
    assert_eq!(o.status.code(), Some(3));
    let again = job_id(&text(&o.stdout), "resubmitted as job ");
    wait_job(&again, 300);
    let o = collect(&dir, &[]);
    assert_eq!(o.status.code(), Some(0), "{}{}", text(&o.stderr), logs(&dir));
    assert_eq!(text(&std::fs::read(dir.join("results.csv")).expect("merged")), text(&local));
}
