//! Parameter sweeps: a scenario, fixed overrides, a grid of values for some keys, and seeds; every
//! combination runs (in parallel, up to the cores) and gives one row.
//!
//! Keys are the scenario file's own key paths (`comms.period-s`, `environment.current-m-s[0]`),
//! values are TOML values; each variant is validated like a file, so a bad value is reported with
//! its key.
//!
//! ```
//! use shoal::sweep::{Axis, set_key};
//! let axis: Axis = "comms.period-s=0.5,2,8".parse().unwrap();
//! assert_eq!(axis.values.len(), 3);
//! let mut t: toml::Table = toml::from_str("[environment]\ncurrent-m-s = [0.0, 0.0, 0.0]").unwrap();
//! set_key(&mut t, "environment.current-m-s[1]", toml::Value::Float(0.4)).unwrap();
//! assert_eq!(t["environment"]["current-m-s"][1].as_float(), Some(0.4));
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::{RunOptions, Scenario, Summary};

/// A bad sweep argument.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// `KEY=VALUES` could not be read.
    #[error("{arg}: {reason}")]
    Argument {
        /// The argument as given.
        arg: String,
        /// Why.
        reason: String,
    },
    /// A variant did not validate.
    #[error("{0}")]
    Scenario(#[from] crate::ScenarioError),
    /// The scenario file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// One grid axis: a key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Key path in the scenario file.
    pub key: String,
    /// Values, in order.
    pub values: Vec<toml::Value>,
}

/// Splits `s` at commas outside brackets and quotes.
fn split_top(s: &str) -> Vec<&str> {
    let (mut depth, mut quoted, mut start, mut out) = (0i32, false, 0, Vec::new());
    for (k, c) in s.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '[' | '{' if !quoted => depth += 1,
            ']' | '}' if !quoted => depth -= 1,
            ',' if !quoted && depth == 0 => {
                out.push(&s[start..k]);
                start = k + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// A TOML value from its text (`8`, `0.5`, `"acoustic"`, `[0.5, 0.0, 0.0]`).
pub fn parse_value(text: &str) -> Result<toml::Value, String> {
    let t: toml::Table = toml::from_str(&format!("v = {}", text.trim())).map_err(|e| e.message().to_string())?;
    t.get("v").cloned().ok_or_else(|| "no value".to_string())
}

impl std::str::FromStr for Axis {
    type Err = SweepError;
    /// `KEY=V1,V2,…`.
    fn from_str(arg: &str) -> Result<Self, SweepError> {
        let bad = |reason: String| SweepError::Argument { arg: arg.to_string(), reason };
        let (key, values) = arg.split_once('=').ok_or_else(|| bad("expected KEY=V1,V2,…".into()))?;
        let values = split_top(values)
            .into_iter()
            .map(|v| parse_value(v).map_err(|e| bad(format!("value {v:?}: {e}"))))
            .collect::<Result<Vec<_>, _>>()?;
        if key.trim().is_empty() || values.is_empty() {
            return Err(bad("expected KEY=V1,V2,…".into()));
        }
        Ok(Self { key: key.trim().to_string(), values })
    }
}

/// Sets `key` (dotted path; a last segment may index an array, `name[2]`) in `table`, creating
/// tables on the way.
pub fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().ok_or("empty key")?;
    let mut t = table;
    for p in path {
        let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().ok_or_else(|| format!("{p} is not a table"))?;
    }
    match last.split_once('[') {
        None => {
            t.insert(last.to_string(), value);
        }
        Some((name, idx)) => {
            let k: usize = idx.trim_end_matches(']').parse().map_err(|_| format!("bad index in {last}"))?;
            let arr = t
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Array(vec![toml::Value::Float(0.0); 3]))
                .as_array_mut()
                .ok_or_else(|| format!("{name} is not an array"))?;
            let len = arr.len();
            *arr.get_mut(k).ok_or_else(|| format!("{name} has {len} elements, no [{k}]"))? = value;
        }
    }
    Ok(())
}

/// The scenario at `origin` with `sets` applied (each validated as a file would be).
pub fn variant(text: &str, origin: &Path, sets: &[(String, toml::Value)]) -> Result<Scenario, SweepError> {
    let mut table: toml::Table = toml::from_str(text)
        .map_err(|e| SweepError::Argument { arg: origin.display().to_string(), reason: e.message().to_string() })?;
    for (k, v) in sets {
        set_key(&mut table, k, v.clone()).map_err(|reason| SweepError::Argument { arg: format!("{k}={v}"), reason })?;
    }
    let text =
        toml::to_string(&table).map_err(|e| SweepError::Argument { arg: "scenario".into(), reason: e.to_string() })?;
    Ok(Scenario::from_toml_str(&text, origin)?)
}

/// One run of the grid.
#[derive(Debug, Clone)]
pub struct Row {
    /// The axis values of this run, in axis order.
    pub values: Vec<toml::Value>,
    /// The seed.
    pub seed: u64,
    /// The run's summary, or why it could not run.
    pub outcome: Result<Summary, String>,
}

/// Maps `f` over `0..n` on up to `workers` threads; results in index order.
pub fn parallel_map<T: Send>(n: usize, workers: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let next = AtomicUsize::new(0);
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    let parts: Vec<Vec<(usize, T)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers.clamp(1, n.max(1)))
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        if k >= n {
                            break;
                        }
                        mine.push((k, f(k)));
                    }
                    mine
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_default()).collect()
    });
    for (k, v) in parts.into_iter().flatten() {
        out[k] = Some(v);
    }
    out.into_iter().flatten().collect()
}

/// A sweep: a base scenario, fixed overrides, grid axes and seeds.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The scenario file's text.
    pub text: String,
    /// Its path (models resolve against it).
    pub origin: PathBuf,
    /// Overrides applied to every run.
    pub fixed: Vec<(String, toml::Value)>,
    /// The grid.
    pub axes: Vec<Axis>,
    /// Seeds: `seed0 .. seed0 + seeds`.
    pub seeds: u64,
    /// The first seed.
    pub seed0: u64,
}

impl Sweep {
    /// Reads the scenario at `path`.
    pub fn new(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Read { path: path.into(), source })?;
        Ok(Self { text, origin: path.into(), fixed: Vec::new(), axes: Vec::new(), seeds: 1, seed0: 0 })
    }

    /// Every combination of axis values, in row-major order (the last axis fastest).
    pub fn points(&self) -> Vec<Vec<toml::Value>> {
        let mut points = vec![Vec::new()];
        for a in &self.axes {
            points = points
                .into_iter()
                .flat_map(|p| {
                    a.values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push(v.clone());
                        q
                    })
                })
                .collect();
        }
        points
    }

    /// Validates every variant without running it (so a bad value stops the sweep up front).
    pub fn check(&self) -> Result<(), SweepError> {
        for p in self.points() {
            self.scenario(&p)?;
        }
        Ok(())
    }

    /// The scenario of one grid point (axis values in axis order), validated.
    pub fn scenario(&self, point: &[toml::Value]) -> Result<Scenario, SweepError> {
        let mut sets = self.fixed.clone();
        sets.extend(self.axes.iter().zip(point).map(|(a, v)| (a.key.clone(), v.clone())));
        variant(&self.text, &self.origin, &sets)
    }

    /// Runs every point × seed on up to `workers` threads; `done` is called after each run
    /// (for a progress bar). Rows come in grid order, seeds innermost, whatever the timing.
    pub fn run(&self, workers: usize, interrupt: Option<Arc<AtomicBool>>, done: &(dyn Fn() + Sync)) -> Vec<Row> {
        let points = self.points();
        let seeds = self.seeds.max(1);
        let n = points.len() * seeds as usize;
        parallel_map(n, workers, |k| {
            let (p, seed) = (&points[k / seeds as usize], self.seed0 + (k as u64 % seeds));
            let outcome = self.scenario(p).map_err(|e| e.to_string()).and_then(|s| {
                let opts = RunOptions { seed: Some(seed), interrupt: interrupt.clone(), ..Default::default() };
                crate::run(&s, opts).map_err(|e| e.to_string())
            });
            done();
            Row { values: p.clone(), seed, outcome }
        })
    }
}

/// The CSV columns after the axis keys.
pub const COLUMNS: [&str; 17] = [
    "seed",
    "verdict",
    "time_to_consensus_s",
    "final_spread_m",
    "min_point_clearance_m",
    "min_hull_clearance_m",
    "closest_hull_pair_m",
    "violations",
    "first_violation_kind",
    "first_violation_t_s",
    "saturation_fraction",
    "law_saturation_fraction",
    "comms_loss_fraction",
    "comms_max_age_s",
    "comms_mean_age_s",
    "duration_s",
    "error",
];

fn min_over(s: &Summary, f: impl Fn(&crate::sim::summary::ObstacleSummary) -> Option<f64>) -> Option<f64> {
    s.obstacles.iter().filter_map(f).reduce(f64::min)
}

/// Writes `rows` as CSV: one column per axis (named by its key), then [`COLUMNS`].
pub fn write_csv(w: impl std::io::Write, axes: &[Axis], rows: &[Row]) -> csv::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    out.write_record(axes.iter().map(|a| a.key.as_str()).chain(COLUMNS))?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for r in rows {
        let mut rec: Vec<String> = r.values.iter().map(|v| v.to_string()).collect();
        rec.push(r.seed.to_string());
        match &r.outcome {
            Ok(s) => {
                let first = s.violations.first();
                rec.extend([
                    s.verdict.as_str().to_string(),
                    opt(s.consensus.time_to_consensus_s),
                    s.consensus.spread_m.to_string(),
                    opt(min_over(s, |o| o.min_point_clearance_m)),
                    opt(min_over(s, |o| o.min_hull_clearance_m)),
                    opt(s.separation.as_ref().and_then(|p| p.closest_m)),
                    s.violations.len().to_string(),
                    first.map_or(String::new(), |v| v.kind.clone()),
                    opt(first.map(|v| v.t)),
                    s.saturation_fraction.to_string(),
                    opt(s.rigid.as_ref().map(|r| r.law_saturation_fraction)),
                    opt(s.comms.as_ref().map(|c| c.loss_fraction)),
                    opt(s.comms.as_ref().map(|c| c.max_age_s)),
                    opt(s.comms.as_ref().and_then(|c| c.mean_age_s)),
                    s.duration_s.to_string(),
                    String::new(),
                ]);
            }
            Err(e) => {
                rec.push("error".into());
                rec.extend((0..COLUMNS.len() - 3).map(|_| String::new()));
                rec.push(e.clone());
            }
        }
        out.write_record(&rec)?;
    }
    out.flush()?;
    Ok(())
}

/// The median of `v` (NaN-free; `None` values count as +∞, e.g. "never gathered").
pub fn median(mut v: Vec<Option<f64>>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.unwrap_or(f64::INFINITY).total_cmp(&b.unwrap_or(f64::INFINITY)));
    let n = v.len();
    let at = |k: usize| v[k].unwrap_or(f64::INFINITY);
    let m = if n % 2 == 1 { at(n / 2) } else { 0.5 * (at(n / 2 - 1) + at(n / 2)) };
    m.is_finite().then_some(m)
}

/// Per grid point over its seeds: (values, runs, passes, median time to consensus, median min
/// hull clearance).
pub type PointSummary = (Vec<toml::Value>, usize, usize, Option<f64>, Option<f64>);

/// Groups `rows` by grid point (they come in grid order, seeds innermost).
pub fn by_point(rows: &[Row]) -> Vec<PointSummary> {
    rows.chunk_by(|a, b| a.values == b.values)
        .map(|group| {
            let ok: Vec<&Summary> = group.iter().filter_map(|r| r.outcome.as_ref().ok()).collect();
            let passes = ok.iter().filter(|s| s.verdict == crate::Verdict::Pass).count();
            let ttc = median(ok.iter().map(|s| s.consensus.time_to_consensus_s).collect());
            let hull = median(ok.iter().map(|s| min_over(s, |o| o.min_hull_clearance_m)).collect());
            (group[0].values.clone(), group.len(), passes, ttc, hull)
        })
        .collect()
}

/// Per grid point of a one-axis sweep: x, and (median, min, max) over seeds of the time to
/// consensus, of the smallest hull clearance to an obstacle, and of the closest hull pair.
type Band = (f64, Option<(f64, f64, f64)>, Option<(f64, f64, f64)>, Option<(f64, f64, f64)>);

fn bands(rows: &[Row]) -> Result<Vec<Band>, String> {
    let mut out = Vec::new();
    for group in rows.chunk_by(|a, b| a.values == b.values) {
        let x = match group[0].values.first() {
            Some(toml::Value::Float(f)) => *f,
            Some(toml::Value::Integer(i)) => *i as f64,
            v => return Err(format!("a plot needs a numeric axis, got {v:?}")),
        };
        let ok: Vec<&Summary> = group.iter().filter_map(|r| r.outcome.as_ref().ok()).collect();
        let band = |vals: Vec<Option<f64>>| {
            let m = median(vals.clone())?;
            let finite: Vec<f64> = vals.into_iter().flatten().collect();
            let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Some((m, lo, hi))
        };
        out.push((
            x,
            band(ok.iter().map(|s| s.consensus.time_to_consensus_s).collect()),
            band(ok.iter().map(|s| min_over(s, |o| o.min_hull_clearance_m)).collect()),
            band(ok.iter().filter_map(|s| s.separation.as_ref().map(|p| p.closest_m)).collect()),
        ));
    }
    Ok(out)
}

/// An SVG figure of a one-axis sweep: the time to consensus, the smallest hull clearance to an
/// obstacle and (with `[safety] min-separation-m`) the closest hull pair against the axis
/// (median over seeds, with the seeds' range as a bar; the clearance panels mark zero, where a
/// hull touches, and the minimum separation). A log x axis when the values span more than a
/// decade.
pub fn plot_svg(path: &Path, axis: &Axis, rows: &[Row], title: &str) -> Result<(), String> {
    use plotters::prelude::*;
    crate::plot::fonts()?;
    let b = bands(rows)?;
    let xs: Vec<f64> = b.iter().map(|p| p.0).collect();
    let (x0, x1) =
        (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    if !(x0.is_finite() && x1.is_finite()) {
        return Err("nothing to plot".into());
    }
    let log = x0 > 0.0 && x1 / x0 > 10.0;
    let pad = if log { 1.0 } else { 0.05 * (x1 - x0).max(1e-9) };
    let root = SVGBackend::new(path, (900, 700)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
    let min_sep = rows
        .iter()
        .find_map(|r| r.outcome.as_ref().ok().and_then(|s| s.separation.as_ref()).map(|p| p.min_separation_m));
    type Getter = Box<dyn Fn(&Band) -> Option<(f64, f64, f64)>>;
    let mut series: Vec<(&str, Getter, Option<f64>)> = vec![
        ("time to consensus (s)", Box::new(|p: &Band| p.1), None),
        ("min hull clearance to an obstacle (m)", Box::new(|p: &Band| p.2), Some(0.0)),
    ];
    if min_sep.is_some() {
        series.push(("closest hull pair (m)", Box::new(|p: &Band| p.3), min_sep));
    }
    let panels = root.split_evenly((series.len(), 1));
    for ((label, get, mark), area) in series.iter().zip(&panels) {
        let pts: Vec<(f64, (f64, f64, f64))> = b.iter().filter_map(|p| get(p).map(|v| (p.0, v))).collect();
        let lo = pts.iter().map(|p| p.1.1).fold(mark.map_or(f64::INFINITY, |m| m.min(0.0)), f64::min);
        let hi = pts.iter().map(|p| p.1.2).fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let margin = 0.08 * (hi - lo).max(1e-6);
        let mut builder = ChartBuilder::on(area);
        builder.margin(12).x_label_area_size(40).y_label_area_size(70);
        let y = (lo - margin)..(hi + margin);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart.map_err(|e| e.to_string())?;
                chart.configure_mesh().x_desc(axis.key.as_str()).y_desc(*label).draw().map_err(|e| e.to_string())?;
                for &(x, (_, l, h)) in &pts {
                    chart
                        .draw_series(LineSeries::new([(x, l), (x, h)], BLUE.mix(0.4).stroke_width(3)))
                        .map_err(|e| e.to_string())?;
                }
                chart
                    .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1.0)), BLUE.stroke_width(2)))
                    .map_err(|e| e.to_string())?;
                chart
                    .draw_series(pts.iter().map(|p| Circle::new((p.0, p.1.0), 4, BLUE.filled())))
                    .map_err(|e| e.to_string())?;
                if let Some(m) = mark {
                    let (a, c) = (
                        x0 / if log { 1.2 } else { 1.0 } - if log { 0.0 } else { pad },
                        x1 * if log { 1.2 } else { 1.0 } + if log { 0.0 } else { pad },
                    );
                    chart
                        .draw_series(LineSeries::new([(a, *m), (c, *m)], RED.stroke_width(1)))
                        .map_err(|e| e.to_string())?;
                }
            }};
        }
        if log {
            draw!(builder.build_cartesian_2d((x0 / 1.2..x1 * 1.2).log_scale(), y));
        } else {
            draw!(builder.build_cartesian_2d((x0 - pad)..(x1 + pad), y));
        }
    }
    root.present().map_err(e)?;
    Ok(())
}
