//! Slurm: a plan's job-array script (`sweep.sbatch`) and its submission with `sbatch`. shoal
//! schedules nothing itself: Slurm runs the tasks, each `shoal sweep-task DIR` reading its
//! index from `SLURM_ARRAY_TASK_ID`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::plan::{LOG_DIR, Plan};

/// The script's file in the plan's directory.
pub const SCRIPT_FILE: &str = "sweep.sbatch";

/// What the script asks Slurm for besides the array.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SlurmOptions {
    /// At most this many tasks at once (`--array=…%K`).
    pub array_limit: Option<usize>,
    /// The partition (`--partition`); the cluster's default without.
    pub partition: Option<String>,
    /// Each task's time limit (`--time`, e.g. `01:30:00`); the partition's default without.
    pub time: Option<String>,
}

/// A bad Slurm option, or a submission that failed.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// `--time` is not a Slurm time.
    #[error("--time {0:?}: not a Slurm time limit (MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS)")]
    Time(String),
    /// `--partition` is not a partition name.
    #[error("--partition {0:?}: not a partition name (letters, digits, '_', '-', '.', ',')")]
    Partition(String),
    /// `--array-limit 0`.
    #[error("--array-limit 0: at least one task must run at a time")]
    ArrayLimit,
    /// The script cannot be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// `sbatch` is not on this machine.
    #[error("sbatch not found ({0}): not a Slurm login node? The plan is written; submit it where Slurm is")]
    NoSbatch(#[source] std::io::Error),
    /// `sbatch` refused the job.
    #[error("sbatch refused the job (exit {code}): {stderr}")]
    Refused {
        /// Its exit code (-1: a signal).
        code: i32,
        /// What it said.
        stderr: String,
    },
}

/// Whether `t` is one of Slurm's time formats.
fn is_slurm_time(t: &str) -> bool {
    let nums = |s: &str, n: usize| {
        let parts: Vec<&str> = s.split(':').collect();
        parts.len() <= n && parts.iter().all(|p| !p.is_empty() && p.len() <= 6 && p.bytes().all(|b| b.is_ascii_digit()))
    };
    match t.split_once('-') {
        Some((days, rest)) => nums(days, 1) && nums(rest, 3),
        None => nums(t, 3),
    }
}

impl SlurmOptions {
    /// Checks the options before anything is written.
    pub fn check(&self) -> Result<(), SlurmError> {
        if let Some(t) = &self.time
            && !is_slurm_time(t)
        {
            return Err(SlurmError::Time(t.clone()));
        }
        if let Some(p) = &self.partition
            && (p.is_empty() || !p.bytes().all(|b| b.is_ascii_alphanumeric() || b"_-.,".contains(&b)))
        {
            return Err(SlurmError::Partition(p.clone()));
        }
        if self.array_limit == Some(0) {
            return Err(SlurmError::ArrayLimit);
        }
        Ok(())
    }
}

/// `s` as one word for bash.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `path` as an `#SBATCH` option's value (quoted where it holds a space).
fn directive_path(path: &Path) -> String {
    let s = path.display().to_string();
    if s.contains(char::is_whitespace) { format!("\"{s}\"") } else { s }
}

/// The `--array` value of the whole plan: `0-(T-1)`, with `%K` when limited.
pub fn array_of(plan: &Plan, limit: Option<usize>) -> String {
    let all = if plan.tasks == 1 { "0".to_string() } else { format!("0-{}", plan.tasks - 1) };
    match limit {
        Some(k) => format!("{all}%{k}"),
        None => all,
    }
}

/// The job-array script of the plan in `dir` (absolute), running `exe` (absolute).
pub fn script(plan: &Plan, dir: &Path, exe: &Path, o: &SlurmOptions) -> String {
    let job: String = plan
        .name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' })
        .take(48)
        .collect();
    let mut s = format!(
        "#!/bin/bash\n\
         # A shoal sweep on Slurm, written by shoal {version} (`shoal sweep … --slurm`): {runs} runs of\n\
         # {name} in {tasks} task(s), {cpus} core(s) each. Submit it again for some tasks only with\n\
         # `sbatch --array=LIST {script}` (`shoal sweep-collect` prints the list).\n\
         #SBATCH --job-name=shoal-{job}\n\
         #SBATCH --array={array}\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --output={log}\n",
        version = plan.shoal_version,
        runs = plan.runs,
        name = plan.name,
        tasks = plan.tasks,
        cpus = plan.cpus_per_task,
        script = dir.join(SCRIPT_FILE).display(),
        array = array_of(plan, o.array_limit),
        log = directive_path(&dir.join(LOG_DIR).join("task-%a.job-%A.log")),
    );
    if let Some(p) = &o.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &o.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    s.push_str(&format!(
        "\n# SIGTERM (the time limit, a preemption, scancel) stops the task cleanly: its chunk is marked\n\
         # incomplete and nothing half-written is left.\n\
         exec {} sweep-task {}\n",
        quoted(&exe.display().to_string()),
        quoted(&dir.display().to_string())
    ));
    s
}

/// Writes the script into `dir`; its path.
pub fn write_script(plan: &Plan, dir: &Path, exe: &Path, o: &SlurmOptions) -> Result<PathBuf, SlurmError> {
    let path = dir.join(SCRIPT_FILE);
    std::fs::write(&path, script(plan, dir, exe, o))
        .map_err(|source| SlurmError::Write { path: path.clone(), source })?;
    Ok(path)
}

/// Submits `script` with `sbatch --parsable` (with `--array=…` to run only some tasks); the
/// job id.
pub fn submit(script: &Path, array: Option<&str>) -> Result<String, SlurmError> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable");
    if let Some(a) = array {
        cmd.arg(format!("--array={a}"));
    }
    let out = cmd.arg(script).output().map_err(SlurmError::NoSbatch)?;
    if !out.status.success() {
        return Err(SlurmError::Refused {
            code: out.status.code().unwrap_or(-1),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    // `--parsable` prints "jobid" or "jobid;cluster".
    let text = String::from_utf8_lossy(&out.stdout);
    Ok(text.trim().split(';').next().unwrap_or_default().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_times_and_partitions_are_checked() {
        for ok in ["30", "30:00", "01:30:00", "2-00", "2-12:00", "2-12:00:00"] {
            assert!(is_slurm_time(ok), "{ok}");
        }
        for bad in ["", "1h", "01:30:00:00", "-1", "1:", "2-", "a-01"] {
            assert!(!is_slurm_time(bad), "{bad}");
        }
        let o = SlurmOptions { partition: Some("gpu\n#SBATCH --x".into()), ..Default::default() };
        assert!(matches!(o.check(), Err(SlurmError::Partition(_))));
        assert!(matches!(
            SlurmOptions { array_limit: Some(0), ..Default::default() }.check(),
            Err(SlurmError::ArrayLimit)
        ));
    }

    #[test]
    fn words_are_quoted_for_bash() {
        assert_eq!(quoted("/a b/it's"), r"'/a b/it'\''s'");
    }
}
