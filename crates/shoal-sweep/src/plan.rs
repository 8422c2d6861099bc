//! A sweep on a cluster: a **plan** written once into a directory (self-contained: the scenario
//! and the files it reads are copied in), **tasks** that each run one chunk of it wherever a
//! scheduler starts them (a Slurm job array, a Kubernetes Indexed Job, AWS Batch), and a
//! **collection** that merges the chunks into the CSV a local sweep of the same arguments
//! writes, byte for byte.
//!
//! The directory:
//! - `plan.toml`: the shoal version, the grid, the seeds, the tasks ([`Plan`]);
//! - `input/`: the scenario, its model files and their meshes, at the same relative places;
//! - `chunks/task-NNNNNN.csv`: a finished task's CSV records (no header), written whole or not
//!   at all; `chunks/task-NNNNNN.incomplete.toml`: a task that was stopped ([`Incomplete`]);
//! - `logs/`, and the scheduler's script (see [`crate::slurm`]).
//!
//! Task `i` of `T` runs the sweep's runs `i·R/T .. (i+1)·R/T` (R runs, numbered as
//! [`Sweep::run`] orders them), so the chunks in task order are the local sweep's rows in order.

use std::collections::BTreeSet;
use std::io::Write as _;
use std::ops::Range;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use serde::{Deserialize, Serialize};
use shoal_sim::Verdict;

use crate::{Axis, Row, RunStats, Sweep, SweepError, write_header, write_records};

/// The plan's file in its directory.
pub const PLAN_FILE: &str = "plan.toml";
/// Where the plan's copies of its input files are.
pub const INPUT_DIR: &str = "input";
/// Where the tasks write their chunks.
pub const CHUNK_DIR: &str = "chunks";
/// Where the scheduler writes the tasks' output.
pub const LOG_DIR: &str = "logs";
/// The plan format this shoal writes and reads.
pub const FORMAT: u32 = 1;
/// Most tasks in a plan: Slurm's default `MaxArraySize` is 1001 (indices 0..=1000).
pub const MAX_TASKS: usize = 1000;
/// The variables a task index is read from, in order: Slurm job arrays, Kubernetes Indexed
/// Jobs, AWS Batch array jobs.
pub const INDEX_VARS: [&str; 3] = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "AWS_BATCH_JOB_ARRAY_INDEX"];

/// Why a plan cannot be written, read, run or collected.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A file of the plan cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The directory already holds a plan (its chunks would mix with the new plan's).
    #[error("{}: already holds a plan ({PLAN_FILE}); plan into a new directory, or remove this one", dir.display())]
    Exists {
        /// The directory.
        dir: PathBuf,
    },
    /// The directory is not empty (and holds no plan).
    #[error("{}: is not empty; plan into a new or empty directory", dir.display())]
    NotEmpty {
        /// The directory.
        dir: PathBuf,
    },
    /// `plan.toml` is not a plan.
    #[error("{}: not a shoal sweep plan: {reason}", path.display())]
    Plan {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The plan was written by another shoal (its runs could differ from this one's).
    #[error(
        "{}: planned by shoal {planned}, this is shoal {this}; run the tasks with the shoal that planned them (or plan again)",
        path.display()
    )]
    Version {
        /// The plan file.
        path: PathBuf,
        /// Its shoal version.
        planned: String,
        /// This shoal's.
        this: String,
    },
    /// No task index given, and none of [`INDEX_VARS`] is set.
    #[error(
        "no task index: pass --index I, or run under a scheduler that sets SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX"
    )]
    NoIndex,
    /// A task index that is not a number.
    #[error("{var} = {value:?}: not a task index (a whole number from 0)")]
    BadIndex {
        /// Where it came from.
        var: String,
        /// What it said.
        value: String,
    },
    /// A task index past the plan's tasks.
    #[error("task {task}: the plan has tasks 0 to {} only", tasks - 1)]
    NoSuchTask {
        /// The index.
        task: usize,
        /// The plan's tasks.
        tasks: usize,
    },
    /// A finished chunk whose records are not the plan's rows.
    #[error("{}: record {record}: {reason} (not this plan's chunk; delete it and run the task again)", path.display())]
    Chunk {
        /// The chunk.
        path: PathBuf,
        /// 1-based record.
        record: usize,
        /// Why.
        reason: String,
    },
    /// The sweep of the plan (its copied scenario) does not validate.
    #[error(transparent)]
    Sweep(#[from] SweepError),
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T, PlanError> {
    r.map_err(|source| PlanError::Io { path: path.to_path_buf(), source })
}

/// One fixed override of the plan (`--set KEY=VALUE`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setting {
    /// Key path in the scenario file.
    pub key: String,
    /// Its value.
    pub value: toml::Value,
}

/// `plan.toml`: everything a task needs besides the copied input files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Plan {
    /// Plan format ([`FORMAT`]).
    pub format: u32,
    /// The shoal that planned it (a task refuses another).
    pub shoal_version: String,
    /// The scenario's name.
    pub name: String,
    /// The scenario file as the planner was given it (for messages only).
    pub source: PathBuf,
    /// Its copy, relative to the plan's directory.
    pub scenario: PathBuf,
    /// Seeds per grid point.
    pub seeds: u64,
    /// The first seed.
    pub seed0: u64,
    /// Runs in all (grid points × seeds).
    pub runs: usize,
    /// Tasks the runs are split into.
    pub tasks: usize,
    /// Cores each task is given (the scheduler's `--cpus-per-task`).
    pub cpus_per_task: usize,
    /// Overrides applied to every run.
    pub fixed: Vec<Setting>,
    /// The grid.
    pub axes: Vec<Axis>,
}

/// Tasks for `runs` runs when none are asked for: one per core-sized chunk (as many runs as a
/// task has cores), at most [`MAX_TASKS`].
pub fn default_tasks(runs: usize, cpus_per_task: usize) -> usize {
    runs.div_ceil(cpus_per_task.max(1)).clamp(1, MAX_TASKS)
}

impl Plan {
    /// The runs of task `task` (indices in the sweep's order).
    pub fn chunk(&self, task: usize) -> Range<usize> {
        let (r, t) = (self.runs, self.tasks.max(1));
        task * r / t..(task + 1) * r / t
    }

    /// The plan in `dir`, checked: its format, and that this shoal planned it.
    pub fn read(dir: &Path) -> Result<Self, PlanError> {
        let path = dir.join(PLAN_FILE);
        let text = match std::fs::read_to_string(&path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(PlanError::Plan {
                    path,
                    reason: "no such file (plan with `shoal sweep … --slurm DIR`)".into(),
                });
            }
            r => io(&path, r)?,
        };
        let plan: Plan = toml::from_str(&text)
            .map_err(|e| PlanError::Plan { path: path.clone(), reason: e.message().to_string() })?;
        if plan.format != FORMAT {
            return Err(PlanError::Plan {
                path,
                reason: format!("format {} (this shoal reads format {FORMAT})", plan.format),
            });
        }
        if plan.shoal_version != env!("CARGO_PKG_VERSION") {
            return Err(PlanError::Version {
                path,
                planned: plan.shoal_version,
                this: env!("CARGO_PKG_VERSION").into(),
            });
        }
        if plan.tasks == 0 || plan.tasks > plan.runs.max(1) || plan.cpus_per_task == 0 {
            return Err(PlanError::Plan {
                path,
                reason: format!("{} tasks of {} runs with {} cores each", plan.tasks, plan.runs, plan.cpus_per_task),
            });
        }
        Ok(plan)
    }

    /// The plan's sweep, on its copy of the scenario.
    pub fn sweep(&self, dir: &Path) -> Result<Sweep, PlanError> {
        let mut sw = Sweep::new(&dir.join(&self.scenario))?;
        sw.fixed = self.fixed.iter().map(|s| (s.key.clone(), s.value.clone())).collect();
        sw.axes = self.axes.clone();
        (sw.seeds, sw.seed0) = (self.seeds, self.seed0);
        if sw.len() != self.runs {
            return Err(PlanError::Plan {
                path: dir.join(PLAN_FILE),
                reason: format!("its grid × seeds is {} runs, it says {}", sw.len(), self.runs),
            });
        }
        Ok(sw)
    }
}

/// The files a sweep reads, canonical: the scenario, every model file a variant uses (not the
/// built-in ones) and every model's mesh. Every variant is validated on the way (as
/// [`Sweep::check`]).
fn inputs(sw: &Sweep, interrupt: Option<&AtomicBool>) -> Result<BTreeSet<PathBuf>, PlanError> {
    let canonical = |p: &Path| io(p, std::fs::canonicalize(p));
    let mut models = BTreeSet::new();
    sw.check_each(interrupt, |s| {
        models.extend(s.vehicles.iter().filter_map(|v| v.model.source.clone()));
    })?;
    let mut files = BTreeSet::from([canonical(&sw.origin)?]);
    for m in models.iter().filter(|m| !m.starts_with(shoal_scenario::SHIPPED_ORIGIN)) {
        let m = canonical(m)?;
        let text = io(&m, std::fs::read_to_string(&m))?;
        let mesh = toml::from_str::<toml::Table>(&text)
            .ok()
            .and_then(|t| t.get("hull")?.get("mesh")?.as_str().map(str::to_string));
        if let Some(mesh) = mesh {
            files.insert(canonical(&m.parent().unwrap_or(Path::new("/")).join(mesh))?);
        }
        files.insert(m);
    }
    Ok(files)
}

/// The deepest folder holding all of `files` (absolute paths).
fn common_folder(files: &BTreeSet<PathBuf>) -> PathBuf {
    let mut common: Option<Vec<Component<'_>>> = None;
    for f in files {
        let parts: Vec<Component<'_>> = f.parent().unwrap_or(f).components().collect();
        common = Some(match common {
            None => parts,
            Some(c) => c.iter().zip(&parts).take_while(|(a, b)| a == b).map(|(a, _)| *a).collect(),
        });
    }
    common.map(|c| c.iter().collect()).unwrap_or_else(|| PathBuf::from("/"))
}

/// Writes the plan of `sw` into `dir` (new or empty): every variant validated, the input files
/// copied under `input/` at the places they have relative to one another (so relative model
/// and mesh paths resolve there as they did), `plan.toml`, and empty `chunks/` and `logs/`.
pub fn write_plan(
    dir: &Path,
    sw: &Sweep,
    tasks: Option<usize>,
    cpus_per_task: usize,
    interrupt: Option<&AtomicBool>,
) -> Result<Plan, PlanError> {
    if dir.join(PLAN_FILE).exists() {
        return Err(PlanError::Exists { dir: dir.into() });
    }
    if dir.exists() && io(dir, std::fs::read_dir(dir))?.next().is_some() {
        return Err(PlanError::NotEmpty { dir: dir.into() });
    }
    if sw.len() > crate::MAX_RUNS {
        return Err(SweepError::TooLarge { runs: sw.len() }.into());
    }
    let files = inputs(sw, interrupt)?;
    let base = common_folder(&files);
    let input = dir.join(INPUT_DIR);
    for f in &files {
        let to = input.join(f.strip_prefix(&base).unwrap_or(f));
        if let Some(parent) = to.parent() {
            io(parent, std::fs::create_dir_all(parent))?;
        }
        io(&to, std::fs::copy(f, &to))?;
    }
    let origin = io(&sw.origin, std::fs::canonicalize(&sw.origin))?;
    let scenario = Path::new(INPUT_DIR).join(origin.strip_prefix(&base).unwrap_or(&origin));
    let name = sw.points().first().map(|p| sw.scenario(p)).transpose()?.map(|s| s.name).unwrap_or_default();
    let runs = sw.len();
    let cpus_per_task = cpus_per_task.max(1);
    let plan = Plan {
        format: FORMAT,
        shoal_version: env!("CARGO_PKG_VERSION").into(),
        name,
        source: sw.origin.clone(),
        scenario,
        seeds: sw.seeds.max(1),
        seed0: sw.seed0,
        runs,
        tasks: tasks.unwrap_or_else(|| default_tasks(runs, cpus_per_task)).clamp(1, runs.max(1)),
        cpus_per_task,
        fixed: sw.fixed.iter().map(|(k, v)| Setting { key: k.clone(), value: v.clone() }).collect(),
        axes: sw.axes.clone(),
    };
    // The copy must give the same first variant as the original.
    let copy = plan.sweep(dir)?;
    if let Some(p) = copy.points().first() {
        copy.scenario(p)?;
    }
    for sub in [CHUNK_DIR, LOG_DIR] {
        io(&dir.join(sub), std::fs::create_dir_all(dir.join(sub)))?;
    }
    let text =
        toml::to_string(&plan).map_err(|e| PlanError::Plan { path: dir.join(PLAN_FILE), reason: e.to_string() })?;
    write_bytes(&dir.join(PLAN_FILE), text.as_bytes())?;
    Ok(plan)
}

/// Writes `path` whole or not at all: `write` fills a temporary file beside it, which is synced
/// and renamed (a failed write leaves no temporary file).
fn write_whole(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    shoal_sim::summary::replace_atomically(path, Path::new(&tmp), write)
}

/// [`write_whole`] of `bytes`.
fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), PlanError> {
    io(path, write_whole(path, |f| f.write_all(bytes)))
}

/// The task index: `explicit` (`--index`), else the first of [`INDEX_VARS`] that `env` has.
pub fn task_index(explicit: Option<usize>, env: impl Fn(&str) -> Option<String>) -> Result<usize, PlanError> {
    if let Some(i) = explicit {
        return Ok(i);
    }
    for var in INDEX_VARS {
        if let Some(value) = env(var) {
            return value.trim().parse().map_err(|_| PlanError::BadIndex { var: var.into(), value });
        }
    }
    Err(PlanError::NoIndex)
}

/// A task's finished chunk.
pub fn chunk_path(dir: &Path, task: usize) -> PathBuf {
    dir.join(CHUNK_DIR).join(format!("task-{task:06}.csv"))
}

/// A task's mark that it stopped before its chunk was done.
pub fn incomplete_path(dir: &Path, task: usize) -> PathBuf {
    dir.join(CHUNK_DIR).join(format!("task-{task:06}.incomplete.toml"))
}

/// What a task that was stopped leaves (`chunks/task-NNNNNN.incomplete.toml`); its finished
/// runs are not kept: the task runs its whole chunk again when resubmitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Incomplete {
    /// The task.
    pub task: usize,
    /// Runs in its chunk.
    pub runs: usize,
    /// Runs that had finished when it stopped.
    pub finished: usize,
    /// Why it stopped.
    pub reason: String,
}

/// Where a task stands.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskState {
    /// Its chunk is written, with every run.
    Complete,
    /// It was stopped (a signal): what it left.
    Incomplete(Incomplete),
    /// No chunk and no mark: never ran, still running, or killed outright (SIGKILL, a lost node).
    Missing,
}

/// How a task ended.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskOutcome {
    /// It ran its chunk: runs, and how many of them could not run (the error column).
    Done {
        /// Runs in the chunk.
        runs: usize,
        /// Of which could not run.
        errors: usize,
    },
    /// Its chunk was already complete; nothing ran.
    AlreadyDone {
        /// Runs in the chunk.
        runs: usize,
    },
    /// A signal stopped it; it is marked incomplete.
    Interrupted(Incomplete),
}

/// The CSV records (no header) of the chunk file `path`, whose bytes are `bytes`.
fn chunk_records(path: &Path, bytes: &[u8]) -> Result<Vec<csv::StringRecord>, PlanError> {
    let mut r = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(bytes);
    r.records()
        .enumerate()
        .map(|(k, rec)| rec.map_err(|e| PlanError::Chunk { path: path.into(), record: k + 1, reason: e.to_string() }))
        .collect()
}

/// Where task `task` of `plan` stands.
pub fn task_state(dir: &Path, plan: &Plan, task: usize) -> TaskState {
    let want = plan.chunk(task).len();
    let chunk = chunk_path(dir, task);
    if chunk.exists() {
        return match io(&chunk, std::fs::read(&chunk)).and_then(|bytes| chunk_records(&chunk, &bytes)) {
            Ok(recs) if recs.len() == want => TaskState::Complete,
            Ok(recs) => TaskState::Incomplete(Incomplete {
                task,
                runs: want,
                finished: 0,
                reason: format!("{} holds {} rows, its chunk has {want} runs", chunk.display(), recs.len()),
            }),
            Err(e) => TaskState::Incomplete(Incomplete { task, runs: want, finished: 0, reason: e.to_string() }),
        };
    }
    let mark = incomplete_path(dir, task);
    match std::fs::read_to_string(&mark).ok().and_then(|t| toml::from_str::<Incomplete>(&t).ok()) {
        Some(i) => TaskState::Incomplete(i),
        None if mark.exists() => TaskState::Incomplete(Incomplete {
            task,
            runs: want,
            finished: 0,
            reason: format!("{} is unreadable", mark.display()),
        }),
        None => TaskState::Missing,
    }
}

/// Runs task `task` of the plan in `dir` on `workers` threads (`done` after each run): its
/// chunk is written whole (temporary file, renamed) when every run finished; when `interrupt`
/// is raised first (SIGTERM at a time limit or on preemption), nothing of the chunk is written
/// and the task is marked incomplete. A task whose chunk is complete runs nothing.
pub fn run_task(
    dir: &Path,
    plan: &Plan,
    task: usize,
    workers: usize,
    interrupt: Option<Arc<AtomicBool>>,
    done: &(dyn Fn() + Sync),
) -> Result<TaskOutcome, PlanError> {
    if task >= plan.tasks {
        return Err(PlanError::NoSuchTask { task, tasks: plan.tasks });
    }
    let runs = plan.chunk(task);
    if task_state(dir, plan, task) == TaskState::Complete {
        return Ok(TaskOutcome::AlreadyDone { runs: runs.len() });
    }
    let sw = plan.sweep(dir)?;
    let rows = sw.run_range(runs.clone(), workers, interrupt.clone(), done);
    let stopped = |r: &Row| matches!(&r.outcome, Ok(s) if s.verdict == Verdict::Interrupted);
    let raised = interrupt.as_ref().is_some_and(|f| f.load(std::sync::atomic::Ordering::SeqCst));
    if raised || rows.iter().any(stopped) {
        let mark = Incomplete {
            task,
            runs: runs.len(),
            finished: rows.iter().filter(|r| !stopped(r)).count(),
            reason: "stopped by a signal (SIGTERM, SIGINT or SIGHUP: a time limit, a preemption, scancel)".into(),
        };
        let text = toml::to_string(&mark)
            .map_err(|e| PlanError::Plan { path: incomplete_path(dir, task), reason: e.to_string() })?;
        write_bytes(&incomplete_path(dir, task), text.as_bytes())?;
        return Ok(TaskOutcome::Interrupted(mark));
    }
    let mut bytes = Vec::new();
    write_records(&mut bytes, &rows)
        .map_err(|e| PlanError::Io { path: chunk_path(dir, task), source: std::io::Error::from(e) })?;
    write_bytes(&chunk_path(dir, task), &bytes)?;
    let mark = incomplete_path(dir, task);
    if mark.exists() {
        io(&mark, std::fs::remove_file(&mark))?;
    }
    let errors = rows.iter().filter(|r| r.outcome.is_err()).count();
    Ok(TaskOutcome::Done { runs: runs.len(), errors })
}

/// Tasks as a Slurm `--array` list: `0-3,7,9-10`.
pub fn array_list(tasks: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut k = 0;
    while k < tasks.len() {
        let start = tasks[k];
        while k + 1 < tasks.len() && tasks[k + 1] == tasks[k] + 1 {
            k += 1;
        }
        parts.push(if tasks[k] == start { start.to_string() } else { format!("{start}-{}", tasks[k]) });
        k += 1;
    }
    parts.join(",")
}

/// Merges the plan's chunks, in task order, under the CSV's header into `out` (written whole
/// or not at all): the bytes a local `shoal sweep` of the same arguments writes. Every task must
/// be [`TaskState::Complete`]. Gives the runs' figures for the table and the figure.
pub fn collect(dir: &Path, plan: &Plan, out: &Path) -> Result<Vec<RunStats>, PlanError> {
    let points = crate::points(&plan.axes);
    let mut stats = Vec::with_capacity(plan.runs);
    // Each chunk is read once: checked, then written from the same bytes. A bad chunk stops
    // the write (no output file) and is the error.
    let mut bad_chunk = None;
    let written = write_whole(out, |f| {
        write_header(&mut *f, &plan.axes).map_err(std::io::Error::from)?;
        for task in 0..plan.tasks {
            let path = chunk_path(dir, task);
            let checked = io(&path, std::fs::read(&path))
                .and_then(|bytes| chunk_stats(plan, &points, task, &path, &bytes).map(|s| (bytes, s)));
            let (bytes, chunk) = checked.map_err(|e| {
                bad_chunk = Some(e);
                std::io::Error::other("a chunk is not the plan's")
            })?;
            f.write_all(&bytes)?;
            stats.extend(chunk);
        }
        Ok(())
    });
    if let Some(e) = bad_chunk {
        return Err(e);
    }
    io(out, written)?;
    Ok(stats)
}

/// The figures of task `task`'s chunk (at `path`, its `bytes`), each record checked against the
/// plan: as many as the chunk has runs, each starting with its run's axis values and seed.
fn chunk_stats(
    plan: &Plan,
    points: &[Vec<toml::Value>],
    task: usize,
    path: &Path,
    bytes: &[u8],
) -> Result<Vec<RunStats>, PlanError> {
    let seeds = plan.seeds.max(1) as usize;
    let recs = chunk_records(path, bytes)?;
    let runs = plan.chunk(task);
    if recs.len() != runs.len() {
        return Err(PlanError::Chunk {
            path: path.into(),
            record: recs.len(),
            reason: format!("{} rows, the chunk has {} runs", recs.len(), runs.len()),
        });
    }
    let mut stats = Vec::with_capacity(recs.len());
    for (n, (k, rec)) in runs.zip(&recs).enumerate() {
        let values = points[k / seeds].clone();
        let bad = |reason: String| PlanError::Chunk { path: path.into(), record: n + 1, reason };
        let seed = plan.seed0 + (k % seeds) as u64;
        let cells: Vec<String> = values.iter().map(|v| v.to_string()).chain([seed.to_string()]).collect();
        if rec.iter().take(cells.len()).ne(cells.iter().map(String::as_str)) {
            return Err(bad(format!(
                "starts {:?}, run {k} is {cells:?}",
                rec.iter().take(cells.len()).collect::<Vec<_>>()
            )));
        }
        stats.push(RunStats::from_record(values, rec).map_err(|e| bad(e.0))?);
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_split_the_runs_in_order_without_gaps_or_overlaps() {
        for (runs, tasks) in [(10, 3), (7, 7), (1000, 999), (5, 1)] {
            let plan = Plan {
                format: FORMAT,
                shoal_version: String::new(),
                name: String::new(),
                source: PathBuf::new(),
                scenario: PathBuf::new(),
                seeds: 1,
                seed0: 0,
                runs,
                tasks,
                cpus_per_task: 1,
                fixed: Vec::new(),
                axes: Vec::new(),
            };
            let all: Vec<usize> = (0..tasks).flat_map(|t| plan.chunk(t)).collect();
            assert_eq!(all, (0..runs).collect::<Vec<_>>());
            assert!((0..tasks).all(|t| !plan.chunk(t).is_empty()), "{runs} runs in {tasks} tasks: none empty");
        }
        assert_eq!((default_tasks(10, 4), default_tasks(5000, 1), default_tasks(0, 1)), (3, MAX_TASKS, 1));
    }

    #[test]
    fn the_index_comes_from_the_flag_then_slurm_kubernetes_aws() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
        };
        assert_eq!(task_index(Some(4), env(&[("SLURM_ARRAY_TASK_ID", "1")])).ok(), Some(4));
        assert_eq!(task_index(None, env(&[("SLURM_ARRAY_TASK_ID", "1"), ("JOB_COMPLETION_INDEX", "2")])).ok(), Some(1));
        assert_eq!(task_index(None, env(&[("JOB_COMPLETION_INDEX", "2")])).ok(), Some(2));
        assert_eq!(task_index(None, env(&[("AWS_BATCH_JOB_ARRAY_INDEX", "3")])).ok(), Some(3));
        assert!(matches!(task_index(None, env(&[])), Err(PlanError::NoIndex)));
        let e = task_index(None, env(&[("SLURM_ARRAY_TASK_ID", "x")])).expect_err("not a number");
        assert_eq!(e.to_string(), "SLURM_ARRAY_TASK_ID = \"x\": not a task index (a whole number from 0)");
    }

    #[test]
    fn array_lists_join_runs_of_tasks() {
        assert_eq!(array_list(&[0, 1, 2, 3, 7, 9, 10]), "0-3,7,9-10");
        assert_eq!(array_list(&[5]), "5");
        assert_eq!(array_list(&[]), "");
    }

    #[test]
    fn the_common_folder_is_the_deepest_one_holding_every_file() {
        let files: BTreeSet<PathBuf> = ["/a/b/scenarios/s.toml", "/a/b/models/m.toml", "/a/b/models/meshes/h.obj"]
            .iter()
            .map(PathBuf::from)
            .collect();
        assert_eq!(common_folder(&files), PathBuf::from("/a/b"));
        let one: BTreeSet<PathBuf> = [PathBuf::from("/x/s.toml")].into();
        assert_eq!(common_folder(&one), PathBuf::from("/x"));
    }
}
