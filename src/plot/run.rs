//! A recorded run read back from trajectory.csv (and thrusters.csv where it was written), and
//! what the figures derive from it: hull and point clearances, the closest other hull, the
//! formation error, roll and pitch, thruster saturation.

use std::collections::BTreeMap;
use std::path::Path;

use shoal_core::{HullShape, Obstacle, Quat, Vec3};
use shoal_safety::{Hull, hull_clearance, hull_separation};
use shoal_sim::TrajectoryReader;

use super::PlotError;

/// One recorded run: per vehicle, its samples.
pub(crate) struct Run {
    pub ids: Vec<String>,
    pub t: Vec<f64>,
    pub x: Vec<Vec<Vec3>>,
    /// Attitudes (w, x, y, z) as written.
    pub q: Vec<Vec<[f64; 4]>>,
    pub u: Vec<Vec<Vec3>>,
    pub thrust: Vec<Vec<f64>>,
    /// Per vehicle and sample, 1 when a thruster was at its limit.
    pub saturated: Vec<Vec<f64>>,
    /// Per vehicle and sample, the share of its thrusters at a limit (from thrusters.csv).
    pub thrusters_at_limit: Option<Vec<Vec<f64>>>,
}

impl Run {
    pub fn read(dir: &Path) -> Result<Self, PlotError> {
        let path = dir.join("trajectory.csv");
        let mut by: BTreeMap<String, usize> = BTreeMap::new();
        let mut run = Run {
            ids: Vec::new(),
            t: Vec::new(),
            x: Vec::new(),
            q: Vec::new(),
            u: Vec::new(),
            thrust: Vec::new(),
            saturated: Vec::new(),
            thrusters_at_limit: None,
        };
        let reader = TrajectoryReader::open(&path)?;
        if reader.torn_tail() {
            eprintln!(
                "warning: {}: its last line is incomplete (the run was killed while writing it); it is left out",
                path.display()
            );
        }
        for row in reader {
            let row = row?;
            let i = match by.get(&row.vehicle) {
                Some(&i) => i,
                None => {
                    by.insert(row.vehicle.clone(), run.ids.len());
                    run.ids.push(row.vehicle);
                    run.x.push(Vec::new());
                    run.q.push(Vec::new());
                    run.u.push(Vec::new());
                    run.thrust.push(Vec::new());
                    run.saturated.push(Vec::new());
                    run.ids.len() - 1
                }
            };
            if i == 0 {
                run.t.push(row.t);
            }
            run.x[i].push(row.position);
            run.q[i].push(row.attitude);
            run.u[i].push(row.command);
            run.thrust[i].push(row.thrust);
            run.saturated[i].push(if row.saturated { 1.0 } else { 0.0 });
        }
        if run.t.is_empty() {
            return Err(PlotError::NoRows(path));
        }
        // A sample cut short by a kill: every vehicle keeps the samples all of them have.
        let n = run.x.iter().map(Vec::len).min().unwrap_or(0).min(run.t.len());
        run.t.truncate(n);
        for v in [&mut run.thrust, &mut run.saturated] {
            v.iter_mut().for_each(|s| s.truncate(n));
        }
        run.x.iter_mut().for_each(|s| s.truncate(n));
        run.q.iter_mut().for_each(|s| s.truncate(n));
        run.u.iter_mut().for_each(|s| s.truncate(n));
        run.thrusters_at_limit = thrusters_at_limit(&dir.join("thrusters.csv"), &by, n);
        Ok(run)
    }

    pub fn n(&self) -> usize {
        self.ids.len()
    }

    pub fn attitude(&self, i: usize, k: usize) -> Quat {
        let q = self.q[i][k];
        Quat::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
    }

    /// Whether any attitude is other than level and north (the ideal plant writes none).
    pub fn has_attitude(&self) -> bool {
        self.q.iter().flatten().any(|q| (q[0].abs() - 1.0).abs() > 1e-12)
    }

    /// Roll and pitch of vehicle `i` at every sample, degrees (Z-Y-X Euler angles).
    pub fn roll_pitch_deg(&self, i: usize) -> (Vec<f64>, Vec<f64>) {
        (0..self.t.len())
            .map(|k| {
                let (roll, pitch, _) = self.attitude(i, k).euler_angles();
                (roll.to_degrees(), pitch.to_degrees())
            })
            .unzip()
    }

    /// Per vehicle, its distance to `o`: (hull clearance, point clearance) at every sample, m
    /// (NaN before the obstacle appears; a point hull's hull clearance is its point clearance).
    pub fn clearances(&self, hulls: &[Option<Hull>], o: &Obstacle) -> Vec<(Vec<f64>, Vec<f64>)> {
        (0..self.n())
            .map(|i| {
                (0..self.t.len())
                    .map(|k| {
                        if !o.is_present(self.t[k]) {
                            return (f64::NAN, f64::NAN);
                        }
                        let p = self.x[i][k];
                        let point = o.point_clearance(&p);
                        let hull = hulls.get(i).and_then(Option::as_ref);
                        (hull.map_or(point, |h| hull_clearance(h, &p, &self.attitude(i, k), o)), point)
                    })
                    .unzip()
            })
            .collect()
    }

    /// Per vehicle, the distance from its hull to the closest other hull at every sample, m
    /// (bounding spheres first, the exact distance only where it could be the closest).
    pub fn nearest_hull(&self, hulls: &[Option<Hull>]) -> Vec<Vec<f64>> {
        let n = self.n();
        let radius: Vec<f64> =
            (0..n).map(|i| hulls.get(i).and_then(Option::as_ref).map_or(0.0, Hull::bounding_radius)).collect();
        let mut out = vec![vec![f64::NAN; self.t.len()]; n];
        if n < 2 {
            return out;
        }
        let mut best = vec![f64::INFINITY; n];
        // One buffer of pairs for every sample.
        let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(n * (n - 1) / 2);
        for k in 0..self.t.len() {
            best.iter_mut().for_each(|b| *b = f64::INFINITY);
            // Nearest centres first, so the exact distances prune the rest.
            pairs.clear();
            for i in 0..n {
                for j in i + 1..n {
                    let lower = (self.x[i][k] - self.x[j][k]).norm() - radius[i] - radius[j];
                    pairs.push((lower, i, j));
                }
            }
            pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
            for &(lower, i, j) in &pairs {
                if lower >= best[i] && lower >= best[j] {
                    continue;
                }
                let d = match (hulls.get(i).and_then(Option::as_ref), hulls.get(j).and_then(Option::as_ref)) {
                    (Some(a), Some(b)) => {
                        hull_separation(a, &self.x[i][k], &self.attitude(i, k), b, &self.x[j][k], &self.attitude(j, k))
                    }
                    _ => lower,
                };
                best[i] = best[i].min(d);
                best[j] = best[j].min(d);
            }
            for i in 0..n {
                out[i][k] = best[i];
            }
        }
        out
    }

    /// Per vehicle, its formation error ‖(x_i − δ_i) − mean_j (x_j − δ_j)‖ at every sample, m.
    pub fn formation_error(&self, offsets: &[Vec3]) -> Vec<Vec<f64>> {
        let n = self.n();
        let d = |j: usize| offsets.get(j).copied().unwrap_or_default();
        let mut out = vec![Vec::with_capacity(self.t.len()); n];
        for k in 0..self.t.len() {
            let mean = (0..n).map(|j| self.x[j][k] - d(j)).sum::<Vec3>() / n as f64;
            for (i, o) in out.iter_mut().enumerate() {
                o.push((self.x[i][k] - d(i) - mean).norm());
            }
        }
        out
    }

    /// Per vehicle, the share of its thrusters at a limit at every sample (thrusters.csv), or
    /// where that file was not written, the share of the last `window_s` seconds' samples with
    /// any thruster at a limit (trajectory.csv's `saturated`). The second says which it is.
    pub fn saturation(&self, window_s: f64) -> (Vec<Vec<f64>>, bool) {
        if let Some(s) = &self.thrusters_at_limit {
            return (s.clone(), true);
        }
        let rolled = self
            .saturated
            .iter()
            .map(|s| {
                let mut out = Vec::with_capacity(s.len());
                let (mut start, mut sum) = (0usize, 0.0);
                for k in 0..s.len() {
                    sum += s[k];
                    while self.t[k] - self.t[start] > window_s {
                        sum -= s[start];
                        start += 1;
                    }
                    out.push(sum / (k + 1 - start) as f64);
                }
                out
            })
            .collect();
        (rolled, false)
    }
}

/// The judge's hull of each vehicle of the run, by id (None: a point).
pub(crate) fn hulls_of(run: &Run, by_id: &BTreeMap<&str, &HullShape>) -> Vec<Option<Hull>> {
    run.ids.iter().map(|id| by_id.get(id.as_str()).and_then(|h| Hull::new(h))).collect()
}

/// thrusters.csv read back: per vehicle and sample, the share of its thrusters at a limit.
/// None when the file is not there or cannot be read as written (the figure then falls back).
fn thrusters_at_limit(path: &Path, by: &BTreeMap<String, usize>, samples: usize) -> Option<Vec<Vec<f64>>> {
    let mut r = csv::Reader::from_path(path).ok()?;
    let header = r.headers().ok()?.clone();
    let col = |name: &str| header.iter().position(|h| h == name);
    let (ct, cv, cl) = (col("t_s")?, col("vehicle")?, col("at_limit")?);
    // Per vehicle: (at limit, thrusters) per sample, samples in order of their time.
    let mut per: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); by.len()];
    for rec in r.records() {
        let rec = rec.ok()?;
        let t: f64 = rec.get(ct)?.parse().ok()?;
        let i = *by.get(rec.get(cv)?)?;
        let at = if rec.get(cl)? == "1" { 1.0 } else { 0.0 };
        match per[i].last_mut() {
            Some(last) if last.0 == t => {
                last.1 += at;
                last.2 += 1.0;
            }
            _ => per[i].push((t, at, 1.0)),
        }
    }
    let out: Vec<Vec<f64>> = per.iter().map(|v| v.iter().take(samples).map(|s| s.1 / s.2).collect()).collect();
    out.iter().all(|v| v.len() == samples).then_some(out)
}
