//! `shoal sweep`: the grid × seeds of a scenario on the cores, its CSV (written atomically), an
//! optional figure, and a table per grid point.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;
use shoal::sweep::{Axis, Row, RunStats, Sweep, SweepError};

use super::args::SweepArgs;
use super::progress::runs_bar;
use super::{EXIT_FAIL, EXIT_INTERRUPTED, EXIT_PASS, bad_input};

/// The sweep the flags describe, every variant validated.
fn setup(a: &SweepArgs, interrupt: &AtomicBool) -> Result<Sweep, SweepError> {
    let sw = described(a)?;
    sw.check(Some(interrupt))?;
    Ok(sw)
}

/// The sweep the flags describe (its variants not yet validated).
pub fn described(a: &SweepArgs) -> Result<Sweep, SweepError> {
    let mut sw = Sweep::new(&a.scenario)?;
    sw.axes = a.params.iter().map(|p| p.parse::<Axis>()).collect::<Result<_, _>>()?;
    for s in &a.sets {
        let axis: Axis = s.parse()?;
        if axis.values.len() != 1 {
            return Err(SweepError::Argument { arg: s.clone(), reason: "--set takes one value".into() });
        }
        sw.fixed.push((axis.key, axis.values[0].clone()));
    }
    (sw.seeds, sw.seed0) = (a.seeds.max(1), a.seed0);
    if a.plot.is_some() && sw.axes.len() != 1 {
        return Err(SweepError::Argument {
            arg: "--plot".into(),
            reason: format!("a plot needs exactly one --param axis, got {}", sw.axes.len()),
        });
    }
    if let Some(p) = &a.plot
        && let Err(e) = shoal::plot::sweep_format(p)
    {
        return Err(SweepError::Argument { arg: "--plot".into(), reason: e.to_string() });
    }
    Ok(sw)
}

/// Whether the CSV can be written at `out`: its folder made, its temporary file created (and
/// removed again), and `out` not a directory.
pub fn writable(out: &Path) -> anyhow::Result<()> {
    if out.is_dir() {
        anyhow::bail!("--out {}: is a directory; name the CSV file", out.display());
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--out {}: cannot create {}", out.display(), dir.display()))?;
    }
    let tmp = out.with_extension("csv.tmp");
    std::fs::File::create(&tmp).with_context(|| format!("--out {}: cannot write there", out.display()))?;
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// Writes the CSV to a temporary file beside `out`, then renames it (a failed write leaves no
/// temporary file).
fn write_rows(out: &Path, sw: &Sweep, rows: &[Row]) -> anyhow::Result<()> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = out.with_extension("csv.tmp");
    shoal::sim::summary::replace_atomically(out, &tmp, |f| {
        shoal::sweep::write_csv(f, &sw.axes, rows).map_err(std::io::Error::from)
    })
    .with_context(|| format!("writing {}", out.display()))
}

/// One line per grid point: passes, median time to consensus, median smallest hull clearance.
pub fn print_table(axes: &[Axis], rows: &[RunStats], out: &Path) {
    let keys: Vec<&str> = axes.iter().map(|a| a.key.as_str()).collect();
    println!("{:<40} {:>6} {:>20} {:>22}", keys.join(", "), "pass", "median consensus (s)", "median min hull (m)");
    for (values, runs, passes, ttc, hull) in shoal::sweep::by_point(rows) {
        let v: Vec<String> = values.iter().map(|v| v.to_string()).collect();
        let f = |x: Option<f64>| x.map_or("—".to_string(), |x| format!("{x:.3}"));
        println!("{:<40} {:>6} {:>20} {:>22}", v.join(", "), format!("{passes}/{runs}"), f(ttc), f(hull));
    }
    println!("written {} ({} runs)", out.display(), rows.len());
}

/// The sweep figure of `stats` (a one-axis sweep) into `path`; its title names the scenario,
/// the seeds and the fixed overrides, and the minimum separation comes from the first variant.
pub fn plot(path: &Path, sw: &Sweep, name: &str, stats: &[RunStats]) -> anyhow::Result<()> {
    let fixed: Vec<String> = sw.fixed.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    let title =
        format!("{name}: {} seeds per point{}{}", sw.seeds, if fixed.is_empty() { "" } else { "; " }, fixed.join(", "));
    let min_sep = sw.points().first().and_then(|p| sw.scenario(p).ok()).and_then(|s| s.min_separation);
    shoal::plot::sweep_figure(path, &sw.axes[0], stats, min_sep, &title)
        .with_context(|| format!("plotting {}", path.display()))
}

pub fn sweep(a: SweepArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<u8> {
    if let Some(dir) = &a.cluster.slurm {
        return super::cluster::plan(&a, dir, &interrupt);
    }
    let sw = match setup(&a, &interrupt) {
        Ok(sw) => sw,
        Err(e) => return Ok(bad_input(e)),
    };
    let first = sw.points().first().and_then(|p| sw.scenario(p).ok());
    let (name, dir) = first.map(|s| (s.name.clone(), s.dir_name())).unwrap_or_default();
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("{dir}-sweep.csv")));
    // Where the CSV goes must be writable before anything runs (it was found out after).
    if let Err(e) = writable(&out) {
        return Ok(bad_input(super::chain(&e)));
    }
    let bar = runs_bar(sw.len(), a.quiet);
    let workers = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let rows = sw.run(workers, Some(interrupt.clone()), &|| bar.inc(1));
    bar.finish_and_clear();
    write_rows(&out, &sw, &rows)?;
    let stats: Vec<RunStats> = rows.iter().map(RunStats::of).collect();
    if let Some(p) = &a.plot {
        plot(p, &sw, &name, &stats)?;
    }
    if !a.quiet {
        print_table(&sw.axes, &stats, &out);
    }
    let errors = rows.iter().filter(|r| r.outcome.is_err()).count();
    if errors > 0 {
        eprintln!("{errors} of {} runs could not run (see the error column)", rows.len());
    }
    Ok(if interrupt.load(Ordering::SeqCst) {
        EXIT_INTERRUPTED
    } else if errors > 0 {
        EXIT_FAIL
    } else {
        EXIT_PASS
    })
}
