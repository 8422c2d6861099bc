//! Parameter sweeps: a scenario, fixed overrides, a grid of values for some keys, and seeds; every
//! combination runs (in parallel, up to the cores) and gives one row.
//!
//! Keys are the scenario file's own key paths (`comms.period-s`, `environment.current-m-s[0]`),
//! values are TOML values; each variant is validated like a file, so a bad value is reported with
//! its key.
//!
//! ```
//! use shoal_sweep::{Axis, set_key};
//! let axis: Axis = "comms.period-s=0.5,2,8".parse().unwrap();
//! assert_eq!(axis.values.len(), 3);
//! let mut t: toml::Table = toml::from_str("[environment]\ncurrent-m-s = [0.0, 0.0, 0.0]").unwrap();
//! set_key(&mut t, "environment.current-m-s[1]", toml::Value::Float(0.4)).unwrap();
//! assert_eq!(t["environment"]["current-m-s"][1].as_float(), Some(0.4));
//! ```
#![warn(missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use shoal_scenario::{Scenario, ScenarioError};
use shoal_sim::{RunOptions, SimError, Summary};

pub mod plan;
mod rows;
pub mod slurm;
pub use rows::{
    BadRecord, Band, COLUMNS, NotNumeric, PointSummary, RunStats, bands, by_point, header, median, record, write_csv,
    write_header, write_records,
};

/// A bad sweep argument or scenario.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// An axis or override is not `KEY=V1,V2,…`.
    #[error("{arg}: expected KEY=V1,V2,…")]
    Shape {
        /// The argument as given.
        arg: String,
    },
    /// A value is not a TOML value.
    #[error("{arg}: value {value:?}: {source}")]
    Value {
        /// The argument as given.
        arg: String,
        /// The value.
        value: String,
        /// Why.
        source: ValueError,
    },
    /// A key cannot be set in the scenario's table.
    #[error("{arg}: {source}")]
    Key {
        /// `KEY=VALUE`.
        arg: String,
        /// Why.
        source: KeyError,
    },
    /// Any other bad argument (e.g. of the CLI: `--set` with several values).
    #[error("{arg}: {reason}")]
    Argument {
        /// The argument as given.
        arg: String,
        /// Why.
        reason: String,
    },
    /// The scenario file is not TOML.
    #[error("{}: {}", path.display(), source.message())]
    Toml {
        /// The file.
        path: PathBuf,
        /// Why.
        source: Box<toml::de::Error>,
    },
    /// An edited table could not be written back as TOML.
    #[error("scenario: {0}")]
    Write(#[source] toml::ser::Error),
    /// A variant did not validate.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The scenario file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: shoal_scenario::read::ReadError,
    },
    /// More runs than one sweep may hold.
    #[error(
        "the grid × seeds is {runs} runs, more than the {MAX_RUNS} one sweep may hold: fewer values or seeds, or several sweeps"
    )]
    TooLarge {
        /// Runs asked for (saturating).
        runs: usize,
    },
}

/// Most runs of one sweep (grid points × seeds): refused before the grid is built.
pub const MAX_RUNS: usize = 1_000_000;

/// A text that is not one TOML value.
#[derive(Debug, thiserror::Error)]
pub enum ValueError {
    /// Not TOML.
    #[error("{}", .0.message())]
    Toml(#[source] Box<toml::de::Error>),
    /// Nothing there.
    #[error("no value")]
    Empty,
}

/// Why a key cannot be set.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    /// The key is empty.
    #[error("empty key")]
    Empty,
    /// A segment on the way names something that is not a table.
    #[error("{0} is not a table")]
    NotATable(String),
    /// `name[k]` with a `k` that is not a number.
    #[error("bad index in {0}")]
    BadIndex(String),
    /// `name[k]` where `name` is not an array.
    #[error("{0} is not an array")]
    NotAnArray(String),
    /// `name[k]` past the array's end.
    #[error("{name} has {len} elements, no [{index}]")]
    NoElement {
        /// The array.
        name: String,
        /// Its length.
        len: usize,
        /// The index asked.
        index: usize,
    },
}

/// Why one run of the grid has no summary.
#[derive(Debug, thiserror::Error)]
pub enum RunFailure {
    /// Its variant did not validate.
    #[error(transparent)]
    Scenario(#[from] SweepError),
    /// The run could not be made or written.
    #[error(transparent)]
    Run(#[from] SimError),
}

/// One grid axis: a key and its values.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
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
pub fn parse_value(text: &str) -> Result<toml::Value, ValueError> {
    let t: toml::Table = toml::from_str(&format!("v = {}", text.trim())).map_err(|e| ValueError::Toml(Box::new(e)))?;
    t.get("v").cloned().ok_or(ValueError::Empty)
}

impl std::str::FromStr for Axis {
    type Err = SweepError;
    /// `KEY=V1,V2,…`.
    fn from_str(arg: &str) -> Result<Self, SweepError> {
        let shape = || SweepError::Shape { arg: arg.to_string() };
        let (key, values) = arg.split_once('=').ok_or_else(shape)?;
        let values = split_top(values)
            .into_iter()
            .map(|v| {
                parse_value(v).map_err(|source| SweepError::Value {
                    arg: arg.to_string(),
                    value: v.to_string(),
                    source,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        if key.trim().is_empty() || values.is_empty() {
            return Err(shape());
        }
        Ok(Self { key: key.trim().to_string(), values })
    }
}

/// Sets `key` (dotted path; a last segment may index an array, `name[2]`) in `table`, creating
/// tables on the way.
pub fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), KeyError> {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().ok_or(KeyError::Empty)?;
    let mut t = table;
    for p in path {
        let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().ok_or_else(|| KeyError::NotATable(p.to_string()))?;
    }
    match last.split_once('[') {
        None => {
            t.insert(last.to_string(), value);
        }
        Some((name, idx)) => {
            let k: usize = idx.trim_end_matches(']').parse().map_err(|_| KeyError::BadIndex(last.to_string()))?;
            let arr = t
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Array(vec![toml::Value::Float(0.0); 3]))
                .as_array_mut()
                .ok_or_else(|| KeyError::NotAnArray(name.to_string()))?;
            let len = arr.len();
            *arr.get_mut(k).ok_or_else(|| KeyError::NoElement { name: name.to_string(), len, index: k })? = value;
        }
    }
    Ok(())
}

/// The scenario at `origin` with `sets` applied (each validated as a file would be).
pub fn variant(text: &str, origin: &Path, sets: &[(String, toml::Value)]) -> Result<Scenario, SweepError> {
    let mut table: toml::Table =
        toml::from_str(text).map_err(|e| SweepError::Toml { path: origin.to_path_buf(), source: Box::new(e) })?;
    for (k, v) in sets {
        set_key(&mut table, k, v.clone()).map_err(|source| SweepError::Key { arg: format!("{k}={v}"), source })?;
    }
    let edited = toml::to_string(&table).map_err(SweepError::Write)?;
    Scenario::from_toml_str(&edited, origin).map_err(|e| SweepError::Scenario(in_users_file(e, text, origin, sets)))
}

/// A variant's problems as the user's file and flags say them: the validated text is the
/// table written back (its own layout), so a position is looked up again by key in the user's
/// text, and a problem with a key the sweep set says so.
fn in_users_file(mut e: ScenarioError, text: &str, origin: &Path, sets: &[(String, toml::Value)]) -> ScenarioError {
    let positions = shoal_scenario::key_positions(text);
    for p in e.problems.iter_mut().filter(|p| p.file == origin) {
        // The key's own line, or the nearest enclosing key that has one (`current-m-s[4]`).
        let mut key = p.key.as_str();
        p.line_col = loop {
            if let Some(k) = positions.iter().find(|k| k.0 == key) {
                break Some((k.1, k.2));
            }
            match key.rfind(['.', '[']) {
                Some(i) if i > 0 => key = &key[..i],
                _ => break None,
            }
        };
        let set = sets
            .iter()
            .find(|(k, _)| p.key == *k || p.key.starts_with(&format!("{k}.")) || p.key.starts_with(&format!("{k}[")));
        if let Some((k, v)) = set {
            p.reason = format!("{} (the sweep sets {k} = {v})", p.reason);
        }
    }
    e
}

/// One run of the grid.
#[derive(Debug)]
pub struct Row {
    /// The axis values of this run, in axis order.
    pub values: Vec<toml::Value>,
    /// The seed.
    pub seed: u64,
    /// The run's summary, or why it could not run.
    pub outcome: Result<Summary, RunFailure>,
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

/// Every combination of the axes' values, in row-major order (the last axis fastest).
pub fn points(axes: &[Axis]) -> Vec<Vec<toml::Value>> {
    let mut points = vec![Vec::new()];
    for a in axes {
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
        let text = shoal_scenario::read::read_text(path, shoal_scenario::read::MAX_TEXT_BYTES)
            .map_err(|source| SweepError::Read { path: path.into(), source })?;
        Ok(Self { text, origin: path.into(), fixed: Vec::new(), axes: Vec::new(), seeds: 1, seed0: 0 })
    }

    /// Every combination of axis values, in row-major order (the last axis fastest).
    pub fn points(&self) -> Vec<Vec<toml::Value>> {
        points(&self.axes)
    }

    /// Runs in the sweep: grid points × seeds (saturating; nothing is allocated).
    pub fn len(&self) -> usize {
        self.axes.iter().fold(self.seeds.max(1) as usize, |n, a| n.saturating_mul(a.values.len()))
    }

    /// Whether the sweep has no run (never: a grid has at least one point).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Validates every variant without running it (so a bad value stops the sweep up front).
    /// Refused before anything is built when it holds more than [`MAX_RUNS`] runs; stops
    /// early (Ok) once `interrupt` is raised, for the run that follows to notice.
    pub fn check(&self, interrupt: Option<&AtomicBool>) -> Result<(), SweepError> {
        self.check_each(interrupt, |_| {})
    }

    /// [`Sweep::check`], handing each validated variant to `f` (a planner collects the files
    /// they read).
    pub fn check_each(&self, interrupt: Option<&AtomicBool>, mut f: impl FnMut(&Scenario)) -> Result<(), SweepError> {
        if self.len() > MAX_RUNS {
            return Err(SweepError::TooLarge { runs: self.len() });
        }
        for p in self.points() {
            if interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
                break;
            }
            f(&self.scenario(&p)?);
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
        self.run_range(0..self.len(), workers, interrupt, done)
    }

    /// Runs `runs` of the sweep (indices into grid order × seeds, as [`Sweep::run`] numbers
    /// them): a cluster task's chunk. Rows come in index order.
    pub fn run_range(
        &self,
        runs: std::ops::Range<usize>,
        workers: usize,
        interrupt: Option<Arc<AtomicBool>>,
        done: &(dyn Fn() + Sync),
    ) -> Vec<Row> {
        let points = self.points();
        let seeds = self.seeds.max(1);
        let runs = runs.start.min(self.len())..runs.end.min(self.len());
        parallel_map(runs.len(), workers, |i| {
            let k = runs.start + i;
            let (p, seed) = (&points[k / seeds as usize], self.seed0 + (k as u64 % seeds));
            let outcome = self.scenario(p).map_err(RunFailure::from).and_then(|s| {
                let opts = RunOptions { seed: Some(seed), interrupt: interrupt.clone(), ..Default::default() };
                Ok(shoal_sim::run(&s, opts)?)
            });
            done();
            Row { values: p.clone(), seed, outcome }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_set_where_they_point_or_the_reason_is_named() {
        let mut t: toml::Table = toml::from_str("a = 1\n[b]\nc = [1.0, 2.0]\n").expect("toml");
        set_key(&mut t, "b.c[1]", toml::Value::Float(5.0)).expect("array element");
        set_key(&mut t, "d.e", toml::Value::Integer(3)).expect("new table");
        assert_eq!((t["b"]["c"][1].as_float(), t["d"]["e"].as_integer()), (Some(5.0), Some(3)));
        let v = || toml::Value::Integer(0);
        assert_eq!(set_key(&mut t, "a.x", v()), Err(KeyError::NotATable("a".into())));
        assert_eq!(set_key(&mut t, "b.c[x]", v()), Err(KeyError::BadIndex("c[x]".into())));
        assert_eq!(set_key(&mut t, "a[0]", v()), Err(KeyError::NotAnArray("a".into())));
        let e = set_key(&mut t, "b.c[7]", v()).expect_err("past the end");
        assert_eq!(e.to_string(), "c has 2 elements, no [7]");
    }

    #[test]
    fn axes_parse_values_with_commas_inside_brackets_and_quotes() {
        let a: Axis = r#"environment.current-m-s=[0.1, 0, 0],[0.2, 0, 0]"#.parse().expect("arrays");
        assert_eq!(a.values.len(), 2);
        let a: Axis = r#"comms.model="acoustic","ideal""#.parse().expect("strings");
        assert_eq!(a.values[1].as_str(), Some("ideal"));
        let e = "law.w-p=abc".parse::<Axis>().expect_err("not a value");
        assert!(e.to_string().starts_with("law.w-p=abc: value \"abc\": "), "{e}");
        assert_eq!("nokey".parse::<Axis>().expect_err("no =").to_string(), "nokey: expected KEY=V1,V2,…");
    }

    #[test]
    fn parallel_map_keeps_the_index_order_whatever_the_workers() {
        for workers in [1, 2, 7] {
            assert_eq!(parallel_map(20, workers, |k| k * k), (0..20).map(|k| k * k).collect::<Vec<_>>());
        }
        assert!(parallel_map(0, 3, |k| k).is_empty());
    }
}
