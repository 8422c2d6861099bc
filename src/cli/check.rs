//! `shoal check`: scenarios headless and in parallel, a table, and a JUnit report.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context;
use shoal::{RunOptions, Scenario, Summary};

use super::args::CheckArgs;
use super::{EXIT_BAD_INPUT, EXIT_FAIL, EXIT_PASS, exit_for};

/// Why a scenario of the check has no summary.
#[derive(Debug, thiserror::Error)]
enum CheckFailure {
    #[error(transparent)]
    Scenario(#[from] shoal::ScenarioError),
    #[error(transparent)]
    Run(#[from] shoal::sim::SimError),
}

struct CheckRow {
    file: PathBuf,
    name: String,
    outcome: Result<Summary, CheckFailure>,
}

fn check_one(p: &Path, interrupt: &Arc<AtomicBool>) -> CheckRow {
    match Scenario::from_file(p) {
        Err(e) => CheckRow { file: p.to_path_buf(), name: p.display().to_string(), outcome: Err(e.into()) },
        Ok(s) => {
            let r = shoal::run(&s, RunOptions { interrupt: Some(interrupt.clone()), ..Default::default() });
            CheckRow { file: p.to_path_buf(), name: s.name.clone(), outcome: r.map_err(CheckFailure::from) }
        }
    }
}

/// The table's line for a run: its worst point clearance and what failed first.
fn table_line(s: &Summary) -> String {
    let worst = s.obstacles.iter().filter_map(|o| o.min_point_clearance_m).fold(f64::INFINITY, f64::min);
    let first = s
        .violations
        .first()
        .map(|v| {
            let gap = if v.between_samples { ", between samples" } else { "" };
            format!("t = {:.4} s {} in {} ({}{gap})", v.t, v.vehicle, v.other, v.kind)
        })
        .or_else(|| s.assertions.iter().find(|a| !a.pass).map(|a| format!("assert {} failed", a.name)))
        .unwrap_or_else(|| "-".to_string());
    let worst = if worst.is_finite() { format!("{worst:.4} m") } else { "-".into() };
    format!("{:<28} {:<12} {:>16}  {}", s.scenario, s.verdict.as_str(), worst, first)
}

pub fn check(a: CheckArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<u8> {
    // Scenarios run in parallel, up to the cores; the table and the report keep the given order.
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let paths = &a.scenarios;
    let rows: Vec<CheckRow> = shoal::sweep::parallel_map(paths.len(), workers, |k| check_one(&paths[k], &interrupt));
    let mut code = EXIT_PASS;
    if !a.quiet {
        println!("{:<28} {:<12} {:>16}  first violation", "scenario", "verdict", "worst clearance");
    }
    for r in &rows {
        match &r.outcome {
            Err(e) => {
                eprintln!("{e}");
                code = EXIT_BAD_INPUT;
                if !a.quiet {
                    println!("{:<28} {:<12} {:>16}  -", r.name, "bad-input", "-");
                }
            }
            Ok(s) => {
                if code != EXIT_BAD_INPUT {
                    code = code.max(exit_for(s.verdict).min(EXIT_FAIL));
                }
                if !a.quiet {
                    println!("{}", table_line(s));
                }
            }
        }
    }
    if let Some(path) = &a.junit {
        let cases: Vec<shoal::junit::Case<'_>> = rows
            .iter()
            .map(|r| shoal::junit::Case {
                name: &r.name,
                file: &r.file,
                outcome: r.outcome.as_ref().map_err(|e| e as &dyn std::error::Error),
            })
            .collect();
        let file = std::fs::File::create(path).with_context(|| format!("writing {}", path.display()))?;
        shoal::junit::write(std::io::BufWriter::new(file), &cases)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(code)
}
