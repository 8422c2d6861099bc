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

/// Writes `rows` as CSV: one column per axis (named by its key), then [`COLUMNS`].
pub fn write_csv(w: impl std::io::Write, axes: &[Axis], rows: &[Row]) -> csv::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    out.write_record(axes.iter().map(|a| a.key.as_str()).chain(COLUMNS))?;
    for r in rows {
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

/// The summaries of a group of rows (those that ran).
fn ran(group: &[Row]) -> Vec<&Summary> {
    group.iter().filter_map(|r| r.outcome.as_ref().ok()).collect()
}

/// Groups `rows` by grid point (they come in grid order, seeds innermost).
pub fn by_point(rows: &[Row]) -> Vec<PointSummary> {
    rows.chunk_by(|a, b| a.values == b.values)
        .map(|group| {
            let ok = ran(group);
            let passes = ok.iter().filter(|s| s.verdict == Verdict::Pass).count();
            let ttc = median(ok.iter().map(|s| s.consensus.time_to_consensus_s).collect());
            let hull = median(ok.iter().map(|s| s.min_hull_clearance()).collect());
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
pub fn bands(rows: &[Row]) -> Result<Vec<Band>, NotNumeric> {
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
            band(ok.iter().map(|s| s.consensus.time_to_consensus_s).collect()),
            band(ok.iter().map(|s| s.min_hull_clearance()).collect()),
            band(ok.iter().map(|s| s.separation.closest_m).collect()),
        ));
    }
    Ok(out)
}
