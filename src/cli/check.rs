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
    /// The violation classes its judge checks (none when it did not load).
    checks: Vec<shoal::core::ViolationKind>,
    outcome: Result<Summary, CheckFailure>,
}

fn check_one(p: &Path, interrupt: &Arc<AtomicBool>) -> CheckRow {
    match Scenario::from_file(p) {
        Err(e) => CheckRow {
            file: p.to_path_buf(),
            name: p.display().to_string(),
            checks: Vec::new(),
            outcome: Err(e.into()),
        },
        Ok(s) => {
            let r = shoal::run(&s, RunOptions { interrupt: Some(interrupt.clone()), ..Default::default() });
            let checks = shoal::junit::checks(&s);
            CheckRow { file: p.to_path_buf(), name: s.name.clone(), checks, outcome: r.map_err(CheckFailure::from) }
        }
    }
}

/// The table's columns after the scenario and the verdict.
const HEADER: [&str; 4] = ["hull clearance", "point clearance", "closest pair", "why"];

/// The table's line for a run: its worst hull clearance (the judge's: what touches) beside its
/// worst point clearance (the paper's), its closest vehicle pair, and why the verdict is what
/// it is.
fn table_line(s: &Summary) -> String {
    let metres = |m: Option<f64>| m.map_or("-".into(), |d| format!("{d:.4} m"));
    format!(
        "{:<30} {:<11} {:>15} {:>15} {:>13}  {}",
        s.scenario,
        s.verdict.as_str(),
        metres(s.min_hull_clearance()),
        metres(s.min_point_clearance()),
        metres(s.separation.closest_m),
        s.verdict_reason()
    )
}

pub fn check(a: CheckArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<u8> {
    // Scenarios run in parallel, up to the cores; the table and the report keep the given order.
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let paths = &a.scenarios;
    let rows: Vec<CheckRow> = shoal::sweep::parallel_map(paths.len(), workers, |k| check_one(&paths[k], &interrupt));
    let mut code = EXIT_PASS;
    if !a.quiet {
        let [h, p, c, w] = HEADER;
        println!("{:<30} {:<11} {h:>15} {p:>15} {c:>13}  {w}", "scenario", "verdict");
    }
    for r in &rows {
        match &r.outcome {
            Err(e) => {
                eprintln!("{e}");
                code = EXIT_BAD_INPUT;
                if !a.quiet {
                    let text = e.to_string();
                    let mut lines = text.lines();
                    let first = lines.next().unwrap_or_default();
                    let more = match lines.count() {
                        0 => String::new(),
                        n => format!(" (and {n} more problems)"),
                    };
                    println!("{:<30} {:<11} {:>15} {:>15} {:>13}  {first}{more}", r.name, "bad-input", "-", "-", "-");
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
                checks: &r.checks,
                outcome: r.outcome.as_ref().map_err(|e| e as &dyn std::error::Error),
            })
            .collect();
        let file = std::fs::File::create(path).with_context(|| format!("writing {}", path.display()))?;
        shoal::junit::write(std::io::BufWriter::new(file), &cases)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(code)
}
