//! The rows of a sweep: its CSV, and summaries per grid point.

use shoal_sim::{Summary, Verdict};

use crate::{Axis, Row};

/// The CSV columns after the axis keys.
pub const COLUMNS: [&str; 19] = [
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
    "violation_kinds",
    "failed_asserts",
    "saturation_fraction",
    "law_saturation_fraction",
    "comms_loss_fraction",
    "comms_max_age_s",
    "comms_mean_age_s",
    "duration_s",
    "error",
];

/// The cells after the seed of a run that has a summary.
fn summary_cells(s: &Summary) -> [String; 18] {
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let first = s.violations.first();
    // "hull:2;contact:1": each class of violation with its count, in the order first seen.
    let mut kinds: Vec<(&str, usize)> = Vec::new();
    for v in &s.violations {
        match kinds.iter_mut().find(|(k, _)| *k == v.kind.as_str()) {
            Some((_, n)) => *n += 1,
            None => kinds.push((v.kind.as_str(), 1)),
        }
    }
    let kinds: Vec<String> = kinds.iter().map(|(k, n)| format!("{k}:{n}")).collect();
    let failed: Vec<&str> = s.assertions.iter().filter(|a| !a.pass).map(|a| a.name.as_str()).collect();
    [
        s.verdict.as_str().to_string(),
        opt(s.consensus.time_to_consensus_s),
        s.consensus.spread_m.to_string(),
        opt(s.min_point_clearance()),
        opt(s.min_hull_clearance()),
        opt(s.separation.closest_m),
        s.violations.len().to_string(),
        first.map_or(String::new(), |v| v.kind.as_str().to_string()),
        opt(first.map(|v| v.t)),
        kinds.join(";"),
        failed.join(";"),
        s.saturation_fraction.to_string(),
        opt(s.rigid.as_ref().map(|r| r.law_saturation_fraction)),
        opt(s.comms.as_ref().map(|c| c.loss_fraction)),
        opt(s.comms.as_ref().map(|c| c.max_age_s)),
        opt(s.comms.as_ref().and_then(|c| c.mean_age_s)),
        s.duration_s.to_string(),
        String::new(),
    ]
}

/// The CSV's header record: one column per axis (named by its key), then [`COLUMNS`].
pub fn header(axes: &[Axis]) -> Vec<&str> {
    axes.iter().map(|a| a.key.as_str()).chain(COLUMNS).collect()
}

/// One run's CSV record: its axis values, its seed, then its summary's cells (or `error` and
/// why it could not run).
pub fn record(r: &Row) -> Vec<String> {
    let mut rec: Vec<String> = r.values.iter().map(|v| v.to_string()).collect();
    rec.push(r.seed.to_string());
    match &r.outcome {
        Ok(s) => rec.extend(summary_cells(s)),
        Err(e) => {
            rec.push("error".into());
            rec.extend((0..COLUMNS.len() - 3).map(|_| String::new()));
            rec.push(e.to_string());
        }
    }
    rec
}

/// Writes `rows` as CSV records without a header: a part of a sweep's CSV (a cluster task's
/// chunk). The header then the parts in order are, byte for byte, what [`write_csv`] writes.
pub fn write_records(w: impl std::io::Write, rows: &[Row]) -> csv::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    for r in rows {
        out.write_record(record(r))?;
    }
    out.flush()?;
    Ok(())
}

/// Writes the CSV's [`header`] record.
pub fn write_header(w: impl std::io::Write, axes: &[Axis]) -> csv::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    out.write_record(header(axes))?;
    out.flush()?;
    Ok(())
}

/// Writes `rows` as CSV: the [`header`], then one [`record`] per run.
pub fn write_csv(mut w: impl std::io::Write, axes: &[Axis], rows: &[Row]) -> csv::Result<()> {
    write_header(&mut w, axes)?;
    write_records(w, rows)
}

/// What the per-point table and the sweep figure read of one run: from its summary, or back
/// from its CSV record (a collected cluster sweep has no summaries).
#[derive(Debug, Clone, PartialEq)]
pub struct RunStats {
    /// The axis values, in axis order.
    pub values: Vec<toml::Value>,
    /// Whether it ran (false: the error column says why not).
    pub ran: bool,
    /// Whether its verdict is pass.
    pub pass: bool,
    /// Time to consensus, s (None: never gathered).
    pub time_to_consensus_s: Option<f64>,
    /// Smallest hull clearance to an obstacle, m.
    pub min_hull_clearance_m: Option<f64>,
    /// Closest vehicle pair, hull to hull, m.
    pub closest_hull_pair_m: Option<f64>,
}

/// A CSV record that is not one of a sweep's rows.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct BadRecord(pub String);

impl RunStats {
    /// The figures of a run that has a summary (or none, for a run that could not run).
    pub fn of(r: &Row) -> Self {
        let s = r.outcome.as_ref().ok();
        Self {
            values: r.values.clone(),
            ran: s.is_some(),
            pass: s.is_some_and(|s| s.verdict == Verdict::Pass),
            time_to_consensus_s: s.and_then(|s| s.consensus.time_to_consensus_s),
            min_hull_clearance_m: s.and_then(Summary::min_hull_clearance),
            closest_hull_pair_m: s.and_then(|s| s.separation.closest_m),
        }
    }

    /// The figures read back from a record [`record`] wrote for a run at `values` (the numbers
    /// round-trip exactly: they are written shortest-exact).
    pub fn from_record(values: Vec<toml::Value>, rec: &csv::StringRecord) -> Result<Self, BadRecord> {
        let n = values.len();
        if rec.len() != n + COLUMNS.len() {
            return Err(BadRecord(format!("{} fields, expected {}", rec.len(), n + COLUMNS.len())));
        }
        let cell = |name: &str| {
            let k = COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
            rec.get(n + k).unwrap_or_default()
        };
        let num = |name: &str| -> Result<Option<f64>, BadRecord> {
            match cell(name) {
                "" => Ok(None),
                t => t.parse().map(Some).map_err(|_| BadRecord(format!("{name}: {t:?} is not a number"))),
            }
        };
        let verdict = cell("verdict");
        Ok(Self {
            values,
            ran: verdict != "error",
            pass: verdict == Verdict::Pass.as_str(),
            time_to_consensus_s: num("time_to_consensus_s")?,
            min_hull_clearance_m: num("min_hull_clearance_m")?,
            closest_hull_pair_m: num("closest_hull_pair_m")?,
        })
    }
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

/// The runs of a group that ran.
fn ran(group: &[RunStats]) -> Vec<&RunStats> {
    group.iter().filter(|r| r.ran).collect()
}

/// Groups `rows` by grid point (they come in grid order, seeds innermost).
pub fn by_point(rows: &[RunStats]) -> Vec<PointSummary> {
    rows.chunk_by(|a, b| a.values == b.values)
        .map(|group| {
            let ok = ran(group);
            let passes = ok.iter().filter(|s| s.pass).count();
            let ttc = median(ok.iter().map(|s| s.time_to_consensus_s).collect());
            let hull = median(ok.iter().map(|s| s.min_hull_clearance_m).collect());
            (group[0].values.clone(), group.len(), passes, ttc, hull)
        })
        .collect()
}

/// Per grid point of a one-axis sweep: x, and (median, min, max) over seeds of the time to
/// consensus, of the smallest hull clearance to an obstacle, and of the closest hull pair.
pub type Band = (f64, Option<(f64, f64, f64)>, Option<(f64, f64, f64)>, Option<(f64, f64, f64)>);

/// A grid point whose axis value is not a number (a band needs a numeric axis).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("a plot needs a numeric axis, got {0:?}")]
pub struct NotNumeric(pub Option<toml::Value>);

/// (median, min, max) of the values that exist; None without a median.
fn band(vals: Vec<Option<f64>>) -> Option<(f64, f64, f64)> {
    let m = median(vals.clone())?;
    let finite: Vec<f64> = vals.into_iter().flatten().collect();
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((m, lo, hi))
}

/// The bands of a one-axis sweep, one per grid point.
pub fn bands(rows: &[RunStats]) -> Result<Vec<Band>, NotNumeric> {
    let mut out = Vec::new();
    for group in rows.chunk_by(|a, b| a.values == b.values) {
        let x = match group[0].values.first() {
            Some(toml::Value::Float(f)) => *f,
            Some(toml::Value::Integer(i)) => *i as f64,
            v => return Err(NotNumeric(v.cloned())),
        };
        let ok = ran(group);
        out.push((
            x,
            band(ok.iter().map(|s| s.time_to_consensus_s).collect()),
            band(ok.iter().map(|s| s.min_hull_clearance_m).collect()),
            band(ok.iter().map(|s| s.closest_hull_pair_m).collect()),
        ));
    }
    Ok(out)
}
