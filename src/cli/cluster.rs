//! A sweep on a cluster: `shoal sweep … --slurm DIR` plans it (and submits the job array),
//! `shoal sweep-task DIR` runs one task, `shoal sweep-collect DIR` merges the tasks' chunks
//! into the CSV a local sweep writes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use shoal::sweep::plan::{self, Plan, TaskOutcome, TaskState};
use shoal::sweep::slurm::{self, SlurmOptions};

use super::args::{SweepArgs, SweepCollectArgs, SweepTaskArgs};
use super::{EXIT_BAD_INPUT, EXIT_FAIL, EXIT_INTERRUPTED, EXIT_PASS, bad_input};

/// Exit code of `sweep-collect` while some tasks are not done (nothing is merged).
pub const EXIT_INCOMPLETE: u8 = 3;
/// Wall time between a task's progress lines.
const PROGRESS_EVERY: Duration = Duration::from_secs(10);

/// `path` made absolute against the working directory (the script runs elsewhere).
fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// `shoal sweep … --slurm DIR`: validates every variant, writes the plan and the job-array
/// script into DIR, and submits it unless `--no-submit`.
pub fn plan(a: &SweepArgs, dir: &Path, interrupt: &AtomicBool) -> anyhow::Result<u8> {
    let c = &a.cluster;
    let opts = SlurmOptions { array_limit: c.array_limit, partition: c.partition.clone(), time: c.time.clone() };
    if let Err(e) = opts.check() {
        return Ok(bad_input(e));
    }
    let sw = match super::sweep::described(a) {
        Ok(sw) => sw,
        Err(e) => return Ok(bad_input(e)),
    };
    let dir = absolute(dir);
    let tasks = c.tasks.map(|t| t as usize);
    let planned = plan::write_plan(&dir, &sw, tasks, c.cpus_per_task as usize, Some(interrupt));
    let p = match planned {
        Ok(p) => p,
        Err(e) => return Ok(bad_input(e)),
    };
    let exe = std::env::current_exe().map(|e| std::fs::canonicalize(&e).unwrap_or(e))?;
    let script = match slurm::write_script(&p, &dir, &exe, &opts) {
        Ok(s) => s,
        Err(e) => return Ok(bad_input(e)),
    };
    println!(
        "planned {} runs of {} in {} tasks ({} {} each) into {}",
        p.runs,
        p.name,
        p.tasks,
        p.cpus_per_task,
        if p.cpus_per_task == 1 { "core" } else { "cores" },
        dir.display()
    );
    if c.no_submit {
        println!("submit:   sbatch {}", script.display());
    } else {
        match slurm::submit(&script, None) {
            Ok(job) => {
                println!("submitted job {job}");
                println!("follow:   squeue -j {job}");
            }
            Err(e) => {
                eprintln!("{e}");
                eprintln!("submit it by hand: sbatch {}", script.display());
                return Ok(EXIT_BAD_INPUT);
            }
        }
    }
    println!("one task: shoal sweep-task {} --index 0", dir.display());
    println!("collect:  shoal sweep-collect {}", dir.display());
    Ok(EXIT_PASS)
}

/// Cores for a task's runs: `--jobs`, else what the scheduler gave it, else the machine's.
fn workers(jobs: Option<usize>) -> usize {
    jobs.or_else(|| std::env::var("SLURM_CPUS_PER_TASK").ok()?.trim().parse().ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// `shoal sweep-task DIR [--index I]`: one task of the plan.
pub fn task(a: SweepTaskArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<u8> {
    let p = match Plan::read(&a.dir) {
        Ok(p) => p,
        Err(e) => return Ok(bad_input(e)),
    };
    let task = match plan::task_index(a.index, |v| std::env::var(v).ok()) {
        Ok(t) if t < p.tasks => t,
        Ok(t) => return Ok(bad_input(plan::PlanError::NoSuchTask { task: t, tasks: p.tasks })),
        Err(e) => return Ok(bad_input(e)),
    };
    let runs = p.chunk(task);
    let workers = workers(a.jobs);
    if !a.quiet {
        eprintln!(
            "task {task} of {}: runs {}..{} ({}) of {} on {workers} {}",
            p.tasks,
            runs.start,
            runs.end,
            runs.len(),
            p.name,
            if workers == 1 { "core" } else { "cores" }
        );
    }
    let started = Instant::now();
    // A plain line every PROGRESS_EVERY on stderr (a task's log is a file, not a terminal).
    let (finished, last_line) = (AtomicUsize::new(0), Mutex::new(Instant::now()));
    let progress = || {
        let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
        let Ok(mut last) = last_line.lock() else { return };
        if a.quiet || k == runs.len() || last.elapsed() < PROGRESS_EVERY {
            return;
        }
        *last = Instant::now();
        let secs = started.elapsed().as_secs_f64();
        let eta = secs / k as f64 * (runs.len() - k) as f64;
        eprintln!("task {task}: {k} of {} runs in {secs:.0} s, about {eta:.0} s to go", runs.len());
    };
    let outcome = match plan::run_task(&a.dir, &p, task, workers, Some(interrupt), &progress) {
        Ok(o) => o,
        Err(plan::PlanError::Io { path, source }) => {
            eprintln!("{}: {source}", path.display());
            return Ok(EXIT_FAIL);
        }
        Err(e) => return Ok(bad_input(e)),
    };
    let secs = started.elapsed().as_secs_f64();
    Ok(match outcome {
        TaskOutcome::AlreadyDone { runs } => {
            if !a.quiet {
                eprintln!("task {task}: already complete ({runs} runs); nothing to do");
            }
            EXIT_PASS
        }
        TaskOutcome::Done { runs, errors } => {
            if !a.quiet {
                let errs =
                    if errors > 0 { format!(", {errors} could not run (see the error column)") } else { String::new() };
                eprintln!(
                    "task {task}: {runs} runs in {secs:.2} s{errs} → {}",
                    plan::chunk_path(&a.dir, task).display()
                );
            }
            EXIT_PASS
        }
        TaskOutcome::Interrupted(m) => {
            eprintln!(
                "task {task}: stopped by a signal after {} of {} runs; marked incomplete ({}), nothing written",
                m.finished,
                m.runs,
                plan::incomplete_path(&a.dir, task).display()
            );
            EXIT_INTERRUPTED
        }
    })
}

/// `shoal sweep-collect DIR`: the merged CSV when every task is done; otherwise which are not
/// and the one sbatch line that runs only those (`--resubmit` runs it).
pub fn collect(a: SweepCollectArgs) -> u8 {
    let p = match Plan::read(&a.dir) {
        Ok(p) => p,
        Err(e) => return bad_input(e),
    };
    let dir = absolute(&a.dir);
    if let Some(plot) = &a.plot {
        if p.axes.len() != 1 {
            return bad_input(format!("--plot: a plot needs exactly one --param axis, the plan has {}", p.axes.len()));
        }
        if let Err(e) = shoal::plot::sweep_format(plot) {
            return bad_input(format!("--plot: {e}"));
        }
    }
    let out = a.out.clone().unwrap_or_else(|| dir.join("results.csv"));
    if let Err(e) = super::sweep::writable(&out) {
        return bad_input(super::chain(&e));
    }
    let undone: Vec<(usize, TaskState)> =
        (0..p.tasks).map(|t| (t, plan::task_state(&dir, &p, t))).filter(|(_, s)| *s != TaskState::Complete).collect();
    if !undone.is_empty() {
        return report_undone(&p, &dir, &undone, a.resubmit);
    }
    let stats = match plan::collect(&dir, &p, &out) {
        Ok(s) => s,
        Err(e) => return bad_input(e),
    };
    if let Some(plot) = &a.plot {
        let sw = match p.sweep(&dir) {
            Ok(sw) => sw,
            Err(e) => return bad_input(e),
        };
        if let Err(e) = super::sweep::plot(plot, &sw, &p.name, &stats) {
            eprintln!("{}", super::chain(&e));
            return EXIT_FAIL;
        }
    }
    if !a.quiet {
        super::sweep::print_table(&p.axes, &stats, &out);
        println!("from {} tasks", p.tasks);
    }
    let errors = stats.iter().filter(|s| !s.ran).count();
    if errors > 0 {
        eprintln!("{errors} of {} runs could not run (see the error column)", stats.len());
        return EXIT_FAIL;
    }
    EXIT_PASS
}

/// Lists the tasks that are not done and the line that resubmits only them.
fn report_undone(p: &Plan, dir: &Path, undone: &[(usize, TaskState)], resubmit: bool) -> u8 {
    eprintln!("{} of {} tasks are not done; nothing merged:", undone.len(), p.tasks);
    for (t, s) in undone {
        match s {
            TaskState::Incomplete(m) => {
                eprintln!("  task {t}: incomplete, {} (after {} of {} runs)", m.reason, m.finished, m.runs)
            }
            _ => eprintln!("  task {t}: missing (not run yet, still running, or killed outright)"),
        }
    }
    let list: Vec<usize> = undone.iter().map(|(t, _)| *t).collect();
    let array = plan::array_list(&list);
    let script = dir.join(slurm::SCRIPT_FILE);
    println!("sbatch --array={array} {}", script.display());
    if resubmit {
        match slurm::submit(&script, Some(&array)) {
            Ok(job) => println!("resubmitted as job {job}"),
            Err(e) => {
                eprintln!("{e}");
                return EXIT_BAD_INPUT;
            }
        }
    }
    EXIT_INCOMPLETE
}
