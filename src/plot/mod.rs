//! `shoal plot RUN_DIR`: the figures of a run, as SVG and PNG (plotters): the paper's Figures 3–6
//! analogues — 3-D trajectories with the obstacles, X–Y and Y–Z projections, positions and
//! control inputs against time — plus the clearance to each obstacle, the fleet's spread (log
//! scale), V(t) and h(t) of the law, and the thrust. A `shoal compare` directory (ideal/ and
//! rigid/) is drawn overlaid: ideal dashed, rigid solid.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use shoal_core::Vec3;
use shoal_law::{ConsensusLaw, ObstacleField};
use shoal_sim::{TrajectoryError, TrajectoryReader};

use crate::{RunDirError, Scenario};

mod maneuver;
mod sweep;
pub use maneuver::maneuver_figure;
pub use sweep::{Format, sweep_figure, sweep_format};

/// Why the figures could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The embedded font did not load.
    #[error("the built-in font is unreadable")]
    Font,
    /// trajectory.csv cannot be read.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// trajectory.csv has no rows.
    #[error("{}: no rows", .0.display())]
    NoRows(PathBuf),
    /// The run's scenario cannot be found again.
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// The output folder cannot be made.
    #[error("{}: {source}", path.display())]
    Create {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A sweep figure needs one numeric axis.
    #[error(transparent)]
    NotNumeric(#[from] shoal_sweep::NotNumeric),
    /// Nothing to draw.
    #[error("nothing to plot")]
    Empty,
    /// A figure format shoal does not write.
    #[error("{0}: a sweep figure is .svg or .png")]
    Format(String),
    /// plotters could not draw or write a figure.
    #[error("{0}")]
    Draw(#[source] Box<dyn std::error::Error + Send + Sync>),
}

/// The figures written, by file name (each also as `.png`).
pub const FIGURES: [&str; 9] = [
    "trajectories-3d.svg",
    "xy.svg",
    "yz.svg",
    "positions.svg",
    "controls.svg",
    "clearance.svg",
    "spread.svg",
    "lyapunov.svg",
    "thrust.svg",
];

/// Draws one figure twice, as `path` (SVG) and beside it as PNG, with the same drawing
/// function (generic over plotters' backend).
macro_rules! figure {
    ($path:expr, $size:expr, $draw:ident($($arg:expr),* $(,)?)) => {{
        let path: &Path = $path;
        $draw(SVGBackend::new(path, $size).into_drawing_area(), $($arg),*)?;
        let png = path.with_extension("png");
        $draw(BitMapBackend::new(&png, $size).into_drawing_area(), $($arg),*)?;
    }};
}

/// DejaVu Sans (assets/fonts, Bitstream Vera licence): plotters lays out and draws the text of
/// every figure with it, so figures look the same on every machine.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the figures' font with plotters, once (every figure with text needs it first).
fn fonts() -> Result<(), PlotError> {
    static READY: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = READY.get_or_init(|| plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if *ok { Ok(()) } else { Err(PlotError::Font) }
}

/// One recorded run: per vehicle, its samples (t, x, u, thrust).
struct Run {
    label: String,
    ids: Vec<String>,
    t: Vec<f64>,
    x: Vec<Vec<Vec3>>,
    /// Attitudes (w, x, y, z) as written.
    q: Vec<Vec<[f64; 4]>>,
    u: Vec<Vec<Vec3>>,
    thrust: Vec<Vec<f64>>,
    saturated: Vec<Vec<f64>>,
}

fn read_run(dir: &Path, label: &str) -> Result<Run, PlotError> {
    let path = dir.join("trajectory.csv");
    let mut by: BTreeMap<String, usize> = BTreeMap::new();
    let mut run = Run {
        label: label.into(),
        ids: Vec::new(),
        t: Vec::new(),
        x: Vec::new(),
        q: Vec::new(),
        u: Vec::new(),
        thrust: Vec::new(),
        saturated: Vec::new(),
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
    let n = run.t.len();
    for x in &mut run.x {
        x.truncate(n);
    }
    Ok(run)
}

/// One series of a time panel: per vehicle of a run, its values at the run's sample times.
type Series<'a> = dyn Fn(&Run, usize) -> Vec<f64> + 'a;

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = Palette99::pick(i).to_rgba().rgb();
    RGBColor(r, g, b)
}

/// plotters' error, kept as the cause.
fn e<E: std::error::Error + Send + Sync + 'static>(x: E) -> PlotError {
    PlotError::Draw(Box::new(x))
}

fn bounds(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        vals.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

/// Lines against time in one panel per series: `series(run, vehicle) -> values`.
/// A figure of time panels, one per series, as SVG and PNG.
fn time_panels(
    path: &Path,
    title: &str,
    runs: &[Run],
    panels: &[(&str, &Series<'_>)],
    log_y: bool,
) -> Result<(), PlotError> {
    figure!(path, (1100, 300 * panels.len() as u32), draw_time_panels(title, runs, panels, log_y));
    Ok(())
}

fn draw_time_panels<DB: DrawingBackend<ErrorType: 'static>>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    runs: &[Run],
    panels: &[(&str, &Series<'_>)],
    log_y: bool,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
    let areas = root.split_evenly((panels.len(), 1));
    let t1 = runs.iter().filter_map(|r| r.t.last().copied()).fold(0.0, f64::max).max(1e-9);
    for ((label, f), area) in panels.iter().zip(&areas) {
        let all: Vec<(usize, usize, Vec<f64>)> =
            runs.iter().enumerate().flat_map(|(k, r)| (0..r.ids.len()).map(move |i| (k, i, f(r, i)))).collect();
        let vals = all.iter().flat_map(|a| a.2.iter().copied()).filter(|v| !log_y || *v > 0.0);
        let (lo, hi) = bounds(vals);
        let mut b = ChartBuilder::on(area);
        b.margin(10).x_label_area_size(35).y_label_area_size(70);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart.map_err(e)?;
                chart.configure_mesh().x_desc("t (s)").y_desc(*label).draw().map_err(e)?;
                for (k, i, v) in all.iter().filter(|a| a.2.iter().any(|y| y.is_finite())) {
                    let r = &runs[*k];
                    let style = colour(*i).stroke_width(if runs.len() > 1 && *k == 0 { 1 } else { 2 });
                    let pts =
                        r.t.iter()
                            .zip(v)
                            .filter(|(_, y)| y.is_finite() && (!log_y || **y > 0.0))
                            .map(|(t, y)| (*t, *y));
                    let s = chart.draw_series(LineSeries::new(pts, style)).map_err(e)?;
                    // A fleet-level series (drawn once, as vehicle 0's) is labelled as the fleet.
                    let fleet = all.iter().filter(|a| a.0 == *k && a.2.iter().any(|y| y.is_finite())).count() == 1;
                    if *k + 1 == runs.len() {
                        s.label(if fleet { "fleet".to_string() } else { r.ids[*i].clone() })
                            .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], colour(*i)));
                    }
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(e)?;
            }};
        }
        if log_y {
            let lo = lo.max(hi * 1e-12).max(1e-300);
            draw!(b.build_cartesian_2d(0.0..t1, (lo..hi).log_scale()));
        } else {
            draw!(b.build_cartesian_2d(0.0..t1, lo..hi));
        }
    }
    root.present().map_err(e)
}

/// A projection on two axes with the obstacles' collision (solid) and diagnostic (thin) circles.
fn draw_projection<DB: DrawingBackend<ErrorType: 'static>>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    runs: &[Run],
    s: &Scenario,
    axes: (usize, usize),
    names: (&str, &str),
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let scenario = s;
    let pts = runs.iter().flat_map(|r| r.x.iter().flatten());
    let (a0, a1) = bounds(pts.clone().map(|p| p[axes.0]).chain(s.obstacles.iter().map(|o| o.centre[axes.0])));
    let (b0, b1) = bounds(pts.map(|p| p[axes.1]).chain(s.obstacles.iter().map(|o| o.centre[axes.1])));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(a0..a1, b0..b1)
        .map_err(e)?;
    chart.configure_mesh().x_desc(names.0).y_desc(names.1).draw().map_err(e)?;
    for o in &s.obstacles {
        for (r, w, a) in [(o.collision_radius, 2, 1.0), (o.diagnostic_radius, 1, 0.5)] {
            let circle = (0..=72).map(|k| {
                let th = k as f64 * std::f64::consts::TAU / 72.0;
                (o.centre[axes.0] + r * th.cos(), o.centre[axes.1] + r * th.sin())
            });
            chart.draw_series(LineSeries::new(circle, RED.mix(a).stroke_width(w))).map_err(e)?;
        }
    }
    for (k, r) in runs.iter().enumerate() {
        for (i, x) in r.x.iter().enumerate() {
            let style = colour(i).stroke_width(if runs.len() > 1 && k == 0 { 1 } else { 2 });
            let s = chart.draw_series(LineSeries::new(x.iter().map(|p| (p[axes.0], p[axes.1])), style)).map_err(e)?;
            if k + 1 == runs.len() {
                s.label(format!("{} ({})", r.ids[i], r.label))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], colour(i)));
            }
            if let Some(p) = x.first() {
                chart.draw_series([Circle::new((p[axes.0], p[axes.1]), 4, colour(i).filled())]).map_err(e)?;
            }
            // The hull at its true size in its attitude, at the start and at the end.
            let hull = scenario.vehicles.iter().find(|v| v.id.as_str() == r.ids[i]).map(|v| &v.model.hull);
            for k in [0, x.len().saturating_sub(1)] {
                let (Some(hull), Some(p), Some(q)) = (hull, x.get(k), r.q[i].get(k)) else { continue };
                let outline = hull_outline(hull, p, q, axes);
                if outline.len() >= 3 {
                    chart.draw_series([Polygon::new(outline, colour(i).mix(0.6).filled())]).map_err(e)?;
                }
            }
        }
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(e)?;
    root.present().map_err(e)
}

/// The outline of `hull` at position `p` and attitude `q` (w, x, y, z) projected on `axes`: the
/// 2-D convex hull of points on its surface (corners, or circles on its spheres).
fn hull_outline(hull: &shoal_core::HullShape, p: &Vec3, q: &[f64; 4], axes: (usize, usize)) -> Vec<(f64, f64)> {
    use shoal_core::HullShape;
    let rot = shoal_core::Quat::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    let ball = |c: Vec3, r: f64| {
        (0..24).flat_map(move |k| {
            let a = k as f64 * std::f64::consts::TAU / 24.0;
            let (s, co) = a.sin_cos();
            [Vec3::new(co, s, 0.0), Vec3::new(co, 0.0, s), Vec3::new(0.0, co, s)].map(|d| c + r * d)
        })
    };
    let body: Vec<Vec3> = match hull {
        HullShape::Point => Vec::new(),
        HullShape::Sphere { radius } => ball(Vec3::zeros(), *radius).collect(),
        HullShape::Capsule { radius, length } => {
            let h = Vec3::new(0.5 * length, 0.0, 0.0);
            ball(h, *radius).chain(ball(-h, *radius)).collect()
        }
        HullShape::Cuboid { half_extents: [a, b, c] } => (0..8)
            .map(|k| {
                let sign = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
                Vec3::new(sign(1) * a, sign(2) * b, sign(4) * c)
            })
            .collect(),
        HullShape::ConvexHull { points } => points.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect(),
    };
    let pts: Vec<(f64, f64)> = body
        .iter()
        .map(|b| {
            let w = p + rot * b;
            (w[axes.0], w[axes.1])
        })
        .collect();
    convex_hull_2d(pts)
}

/// Andrew's monotone chain: the convex hull of `pts`, counter-clockwise.
fn convex_hull_2d(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let chain = |it: &mut dyn Iterator<Item = (f64, f64)>| {
        let mut h: Vec<(f64, f64)> = Vec::new();
        for p in it {
            while h.len() >= 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
        h
    };
    let mut lower = chain(&mut pts.iter().copied());
    lower.extend(chain(&mut pts.iter().rev().copied()));
    lower
}

fn draw_three_d<DB: DrawingBackend<ErrorType: 'static>>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    runs: &[Run],
    s: &Scenario,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let pts = runs.iter().flat_map(|r| r.x.iter().flatten()).copied().chain(s.obstacles.iter().map(|o| o.centre));
    let pts: Vec<Vec3> = pts.collect();
    let (x0, x1) = bounds(pts.iter().map(|p| p.x));
    let (y0, y1) = bounds(pts.iter().map(|p| p.y));
    let (z0, z1) = bounds(pts.iter().map(|p| p.z));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(20)
        .build_cartesian_3d(x0..x1, z0..z1, y0..y1)
        .map_err(e)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.6;
        p.pitch = 0.35;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart.configure_axes().draw().map_err(e)?;
    for o in &s.obstacles {
        // The collision sphere as three great circles.
        let r = o.collision_radius;
        for plane in 0..3 {
            let circle = (0..=48).map(|k| {
                let th = k as f64 * std::f64::consts::TAU / 48.0;
                let (a, b) = (r * th.cos(), r * th.sin());
                let d = match plane {
                    0 => Vec3::new(a, b, 0.0),
                    1 => Vec3::new(a, 0.0, b),
                    _ => Vec3::new(0.0, a, b),
                };
                let p = o.centre + d;
                (p.x, p.z, p.y)
            });
            chart.draw_series(LineSeries::new(circle, RED.stroke_width(1))).map_err(e)?;
        }
    }
    for (k, r) in runs.iter().enumerate() {
        for (i, x) in r.x.iter().enumerate() {
            let style = colour(i).stroke_width(if runs.len() > 1 && k == 0 { 1 } else { 2 });
            chart.draw_series(LineSeries::new(x.iter().map(|p| (p.x, p.z, p.y)), style)).map_err(e)?;
        }
    }
    root.present().map_err(e)
}

/// Writes every figure of the run (or compare) directory `dir` into `out`; returns their paths.
pub fn plot(dir: &Path, out: &Path) -> Result<Vec<PathBuf>, PlotError> {
    fonts()?;
    let compare = dir.join("compare.json").exists();
    let runs: Vec<Run> = if compare {
        vec![read_run(&dir.join("ideal"), "ideal")?, read_run(&dir.join("rigid"), "rigid")?]
    } else {
        vec![read_run(dir, "run")?]
    };
    let summary_dir = if compare { dir.join("rigid") } else { dir.to_path_buf() };
    let (s, summary) = crate::scenario_of_run(&summary_dir)?;
    std::fs::create_dir_all(out).map_err(|source| PlotError::Create { path: out.to_path_buf(), source })?;
    let name = summary["scenario"].as_str().unwrap_or("run").to_string();
    let title = |what: &str| format!("{name}: {what}{}", if compare { " (ideal thin, rigid thick)" } else { "" });
    let p = |f: &str| out.join(f);
    figure!(&p(FIGURES[0]), (1000, 900), draw_three_d(&title("trajectories"), &runs, &s));
    let xy = ((0, 1), ("x (m)", "y (m)"));
    figure!(&p(FIGURES[1]), (900, 800), draw_projection(&title("X–Y projection"), &runs, &s, xy.0, xy.1));
    let yz = ((1, 2), ("y (m)", "z (m)"));
    figure!(&p(FIGURES[2]), (900, 800), draw_projection(&title("Y–Z projection"), &runs, &s, yz.0, yz.1));
    let coord = |k: usize| move |r: &Run, i: usize| r.x[i].iter().map(|p| p[k]).collect::<Vec<f64>>();
    let (cx, cy, cz) = (coord(0), coord(1), coord(2));
    time_panels(&p(FIGURES[3]), &title("positions"), &runs, &[("x (m)", &cx), ("y (m)", &cy), ("z (m)", &cz)], false)?;
    let ctrl = |k: usize| move |r: &Run, i: usize| r.u[i].iter().map(|p| p[k]).collect::<Vec<f64>>();
    let (ux, uy, uz) = (ctrl(0), ctrl(1), ctrl(2));
    time_panels(
        &p(FIGURES[4]),
        &title("control inputs"),
        &runs,
        &[("u_x (m/s)", &ux), ("u_y (m/s)", &uy), ("u_z (m/s)", &uz)],
        false,
    )?;
    // Clearance: per vehicle, to each obstacle (one panel per obstacle).
    let clearances: Vec<Box<Series<'static>>> = s
        .obstacles
        .iter()
        .map(|o| {
            let o = o.clone();
            Box::new(move |r: &Run, i: usize| {
                r.x[i]
                    .iter()
                    .zip(&r.t)
                    .map(|(p, t)| if o.is_present(*t) { o.point_clearance(p) } else { f64::NAN })
                    .collect()
            }) as Box<Series<'static>>
        })
        .collect();
    let labels: Vec<String> = s.obstacles.iter().map(|o| format!("clearance to {} (m)", o.id)).collect();
    let panels: Vec<(&str, &Series<'_>)> =
        labels.iter().zip(&clearances).map(|(l, f)| (l.as_str(), f.as_ref())).collect();
    if panels.is_empty() {
        let none = |_: &Run, _: usize| vec![f64::NAN];
        time_panels(&p(FIGURES[5]), &title("no obstacles"), &runs, &[("clearance (m)", &none)], false)?;
    } else {
        time_panels(&p(FIGURES[5]), &title("point clearance per obstacle"), &runs, &panels, false)?;
    }
    // Spread of x − δ about its mean (the same for every vehicle: drawn once per run, as vehicle 0).
    let offsets = s.offsets();
    let spread = |r: &Run, i: usize| -> Vec<f64> {
        if i != 0 {
            return vec![f64::NAN; r.t.len()];
        }
        let d: Vec<Vec3> = (0..r.ids.len()).map(|j| offsets.get(j).copied().unwrap_or_default()).collect();
        (0..r.t.len())
            .map(|k| {
                let x: Vec<Vec3> = (0..r.ids.len()).map(|j| r.x[j][k]).collect();
                shoal_sim::spread(&x, &d).0
            })
            .collect()
    };
    time_panels(
        &p(FIGURES[6]),
        &title("fleet spread max |y_i − mean| (log)"),
        &runs,
        &[("spread (m)", &spread)],
        true,
    )?;
    // V(t) and h(t) of the law along the recorded positions.
    let law = ConsensusLaw::new(s.law, s.graph.clone(), Some(offsets.clone()));
    let law_obstacles = s.law_obstacles();
    // (V, h) at every sample, once per run (NaN where the law is undefined).
    let vh: BTreeMap<&str, Vec<(f64, f64)>> = runs
        .iter()
        .map(|r| {
            let vals = (0..r.t.len())
                .map(|k| {
                    let x: Vec<Vec3> = (0..r.ids.len()).map(|j| r.x[j][k]).collect();
                    law.cost_terms(&x, &ObstacleField::active_at(&law_obstacles, r.t[k]))
                        .map_or((f64::NAN, f64::NAN), |c| (c.v, c.h))
                })
                .collect();
            (r.label.as_str(), vals)
        })
        .collect();
    let fleet_only = |r: &Run, i: usize, f: fn(&(f64, f64)) -> f64| -> Vec<f64> {
        if i == 0 { vh[r.label.as_str()].iter().map(f).collect() } else { vec![f64::NAN; r.t.len()] }
    };
    let v_of = |r: &Run, i: usize| fleet_only(r, i, |p| p.0);
    let h_of = |r: &Run, i: usize| fleet_only(r, i, |p| p.1);
    time_panels(&p(FIGURES[7]), &title("V(t) and h(t) of the law"), &runs, &[("V", &v_of), ("h", &h_of)], false)?;
    let thrust = |r: &Run, i: usize| r.thrust[i].clone();
    // The share of the fleet at a thruster limit, sample by sample.
    let share = |r: &Run, i: usize| -> Vec<f64> {
        (0..r.t.len())
            .map(|k| {
                if i != 0 {
                    return f64::NAN;
                }
                let n = r.ids.len() as f64;
                r.saturated.iter().map(|s| s.get(k).copied().unwrap_or(0.0)).sum::<f64>() / n
            })
            .collect()
    };
    time_panels(
        &p(FIGURES[8]),
        &title("thrust and thruster saturation"),
        &runs,
        &[("total thrust Σ|f| (N)", &thrust), ("share of the fleet saturated", &share)],
        false,
    )?;
    Ok(FIGURES.iter().map(|f| out.join(f)).collect())
}

#[cfg(test)]
mod hull_tests {
    use super::*;

    #[test]
    fn a_capsule_seen_from_above_is_its_stadium_and_turns_with_its_heading() {
        let capsule = shoal_core::HullShape::Capsule { radius: 0.095, length: 1.41 };
        let level = hull_outline(&capsule, &Vec3::new(10.0, 0.0, 0.0), &[1.0, 0.0, 0.0, 0.0], (0, 1));
        let span = |o: &[(f64, f64)], k: usize| {
            let v: Vec<f64> = o.iter().map(|p| if k == 0 { p.0 } else { p.1 }).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        assert!((span(&level, 0) - 1.6).abs() < 1e-9 && (span(&level, 1) - 0.19).abs() < 1e-9, "{level:?}");
        // Turned 90° to port: long across y.
        let h = std::f64::consts::FRAC_PI_4;
        let turned = hull_outline(&capsule, &Vec3::zeros(), &[h.cos(), 0.0, 0.0, h.sin()], (0, 1));
        assert!((span(&turned, 1) - 1.6).abs() < 1e-9 && (span(&turned, 0) - 0.19).abs() < 1e-9);
        // The convex hull of a square and its centre is the square, counter-clockwise.
        let sq = convex_hull_2d(vec![(0.0, 0.0), (1.0, 0.0), (0.5, 0.5), (1.0, 1.0), (0.0, 1.0)]);
        assert_eq!(sq, vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    }
}
