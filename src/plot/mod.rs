//! `shoal plot RUN_DIR`: the figures of a run, in SVG, PNG and PDF (plotters draws each once
//! as SVG; `output.rs` makes the rest), and `report.html`. The paper's Figures 3–6 analogues —
//! 3-D trajectories with the obstacles, X–Y and Y–Z projections, positions and control inputs
//! against time — and what a reviewer looks for: the hull clearance to the nearest obstacles
//! with the bounds and the violations marked, each vehicle's closest other hull, the spread and
//! each vehicle's formation error; on the rigid plant roll and pitch, thruster saturation and
//! thrust; V(t) and h(t) only where the run has its certificate. A `shoal compare` directory
//! (ideal/ and rigid/) is drawn overlaid: ideal dashed and thin, rigid solid. Every vehicle has
//! shoal-core's palette colour (the video's and the Foxglove scene's) and its id in a legend
//! beside the data.

use std::path::PathBuf;

use plotters::coord::Shift;
use plotters::prelude::*;
use shoal_core::Vec3;
use shoal_sim::TrajectoryError;

use crate::{RunDirError, Scenario};

mod figures;
mod maneuver;
pub(crate) mod output;
mod report;
mod run;
mod sweep;
pub use figures::{CERTIFICATE_FIGURES, FIGURES, RIGID_FIGURES, plot, plot_with};
pub use maneuver::maneuver_figure;
pub use output::{Format, Options, parse_formats, parse_size};
pub use report::REPORT;
pub use sweep::{sweep_figure, sweep_format};

use run::Run;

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
    /// A figure cannot be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A PNG larger than shoal draws.
    #[error("a {w} × {h} px PNG is larger than {} px a side (lower --dpi or --size)", output::MAX_PNG_SIDE)]
    TooLarge {
        /// Width, pixels.
        w: u32,
        /// Height, pixels.
        h: u32,
    },
    /// A sweep figure needs one numeric axis.
    #[error(transparent)]
    NotNumeric(#[from] shoal_sweep::NotNumeric),
    /// Nothing to draw.
    #[error("nothing to plot")]
    Empty,
    /// A figure format shoal does not write.
    #[error("{0}: a sweep figure is .svg, .png or .pdf")]
    Format(String),
    /// plotters could not draw or write a figure.
    #[error("{0}")]
    Draw(#[source] Box<dyn std::error::Error + Send + Sync>),
}

/// DejaVu Sans (assets/fonts, Bitstream Vera licence): plotters lays out the text of every
/// figure with it and resvg / svg2pdf draw it, so figures look the same on every machine.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the figures' font with plotters, once (every figure with text needs it first).
fn fonts() -> Result<(), PlotError> {
    static READY: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = READY.get_or_init(|| plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if *ok { Ok(()) } else { Err(PlotError::Font) }
}

/// A figure drawn by `draw` on an SVG canvas of `size` CSS pixels: the SVG document.
fn svg_of(
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    draw(SVGBackend::with_string(&mut svg, size).into_drawing_area())?;
    Ok(svg)
}

/// plotters' error, kept as the cause.
fn e<E: std::error::Error + Send + Sync + 'static>(x: E) -> PlotError {
    PlotError::Draw(Box::new(x))
}

/// Vehicle `i` of `n`'s colour: shoal-core's palette.
fn colour(i: usize, n: usize) -> RGBColor {
    let [r, g, b] = shoal_core::palette::vehicle_rgb(i, n);
    RGBColor(r, g, b)
}

/// `c` blended with white, `a` of it kept.
fn lighter(c: RGBColor, a: f64) -> RGBColor {
    let m = |v: u8| (f64::from(v) * a + 255.0 * (1.0 - a)).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

/// The obstacles' colour.
fn obstacle_colour() -> RGBColor {
    let [r, g, b] = shoal_core::palette::OBSTACLE_RGB;
    RGBColor(r, g, b)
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

/// A log axis' tick: plain decimals from 0.001 to 10^5, else 1e-7 style (never `9999999e-5`).
fn log_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() {
        return format!("{v}");
    }
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        return s.to_string();
    }
    let exp = a.log10().round() as i32;
    let mantissa = v / 10f64.powi(exp);
    if (mantissa.abs() - 1.0).abs() < 1e-6 { format!("1e{exp}") } else { format!("{mantissa:.1}e{exp}") }
}

/// How a line is drawn in a figure and its legend.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stroke {
    Solid(u32),
    Dashed(u32),
}

/// One legend row: a line or a marker, and its label.
struct Key {
    label: String,
    colour: RGBColor,
    stroke: Stroke,
    marker: bool,
}

/// The vehicles' legend rows: each id, or past twenty vehicles each colour group's first and
/// last id (so every vehicle is in it).
fn vehicle_keys(ids: &[String]) -> Vec<Key> {
    let n = ids.len();
    (0..shoal_core::palette::group_count(n))
        .map(|g| {
            let m = shoal_core::palette::group_members(g, n);
            let label = match m.len() {
                1 => ids[m.start].clone(),
                k => format!("{}–{} ({k})", ids[m.start], ids[m.end - 1]),
            };
            Key { label, colour: colour(m.start, n), stroke: Stroke::Solid(2), marker: false }
        })
        .collect()
}

const KEY_ROW: i32 = 20;
const KEY_FONT: u32 = 14;

/// The legend's width for `keys` in an area `height` pixels high: one column, or more when the
/// rows do not fit.
fn legend_width(keys: &[Key], height: u32) -> u32 {
    if keys.is_empty() {
        return 0;
    }
    let rows = ((height as i32 - 40) / KEY_ROW).max(1) as usize;
    let cols = keys.len().div_ceil(rows);
    let chars = keys.iter().map(|k| k.label.chars().count()).max().unwrap_or(0) as u32;
    cols as u32 * (chars * 8 + 48)
}

/// The legend in its own column beside the data (never over it).
fn draw_legend<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    keys: &[Key],
) -> Result<(), PlotError> {
    let (_, h) = area.dim_in_pixel();
    let rows = ((h as i32 - 40) / KEY_ROW).max(1) as usize;
    let col_w = if keys.is_empty() { 0 } else { legend_width(keys, h) as i32 / keys.len().div_ceil(rows) as i32 };
    let font = ("sans-serif", KEY_FONT).into_font().color(&BLACK);
    for (k, key) in keys.iter().enumerate() {
        let (c, r) = ((k / rows) as i32, (k % rows) as i32);
        let (x, y) = (8 + c * col_w, 30 + r * KEY_ROW);
        let mid = y + KEY_ROW / 2 - 3;
        if key.marker {
            area.draw(&Cross::new((x + 14, mid), 5, key.colour.stroke_width(2))).map_err(e)?;
        } else {
            match key.stroke {
                Stroke::Solid(w) => {
                    area.draw(&PathElement::new([(x, mid), (x + 28, mid)], key.colour.stroke_width(w.max(2))))
                        .map_err(e)?;
                }
                Stroke::Dashed(w) => {
                    for s in [0, 11, 22] {
                        area.draw(&PathElement::new(
                            [(x + s, mid), (x + s + 6, mid)],
                            key.colour.stroke_width(w.max(2)),
                        ))
                        .map_err(e)?;
                    }
                }
            }
        }
        area.draw(&Text::new(key.label.clone(), (x + 36, y), font.clone())).map_err(e)?;
    }
    Ok(())
}

/// Splits a figure into the data (left) and its legend (right), after the title.
fn with_legend<DB: DrawingBackend<ErrorType: 'static>>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    keys: &[Key],
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let inner = root.titled(title, ("sans-serif", 20)).map_err(e)?;
    let (w, h) = inner.dim_in_pixel();
    let lw = legend_width(keys, h).min(w / 2);
    let (data, legend) = inner.split_horizontally(w - lw);
    draw_legend(&legend, keys)?;
    Ok(data)
}

/// One line of a time panel.
struct Trace<'a> {
    t: &'a [f64],
    v: Vec<f64>,
    colour: RGBColor,
    stroke: Stroke,
}

/// A horizontal reference line (a bound, a tolerance, contact) with its label.
struct Ref {
    y: f64,
    label: String,
    colour: RGBColor,
}

/// A marked event (a violation): where, and what to write beside it.
struct Mark {
    t: f64,
    y: f64,
    label: String,
}

/// One panel of a figure against time.
#[derive(Default)]
struct Panel<'a> {
    y_desc: String,
    traces: Vec<Trace<'a>>,
    refs: Vec<Ref>,
    marks: Vec<Mark>,
    log: bool,
    /// The y range shown (None: all the data); data outside are cut at its edges.
    y_range: Option<(f64, f64)>,
}

/// The runs of points inside `lo..=hi` of the line (t, v), cut where it leaves the range
/// (interpolated to the edge) and at non-finite values.
fn clipped(t: &[f64], v: &[f64], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let inside = |y: f64| y.is_finite() && y >= lo && y <= hi;
    let edge = |y0: f64, y1: f64| if y1 > hi || y0 > hi { hi } else { lo };
    for k in 0..t.len().min(v.len()) {
        let (tk, vk) = (t[k], v[k]);
        let prev = (k > 0).then(|| (t[k - 1], v[k - 1]));
        match (prev, inside(vk)) {
            (Some((tp, vp)), true) if !inside(vp) && vp.is_finite() => {
                let y = edge(vp, vk);
                cur.push((tp + (tk - tp) * (y - vp) / (vk - vp), y));
                cur.push((tk, vk));
            }
            (_, true) => cur.push((tk, vk)),
            (Some((tp, vp)), false) if inside(vp) && vk.is_finite() => {
                let y = edge(vp, vk);
                cur.push((tp + (tk - tp) * (y - vp) / (vk - vp), y));
                out.push(std::mem::take(&mut cur));
            }
            // From above the range to below it (or back) in one step: the piece across it.
            (Some((tp, vp)), false) if vp.is_finite() && vk.is_finite() && (vp > hi) != (vk > hi) => {
                let cross = |y: f64| (tp + (tk - tp) * (y - vp) / (vk - vp), y);
                let (a, b) = if vp > hi { (hi, lo) } else { (lo, hi) };
                out.push(vec![cross(a), cross(b)]);
            }
            _ => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// A figure of time panels, one above the other, sharing the time axis and one legend.
fn draw_time_figure<DB: DrawingBackend<ErrorType: 'static>>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel<'_>],
    keys: &[Key],
) -> Result<(), PlotError> {
    let data = with_legend(&root, title, keys)?;
    let areas = data.split_evenly((panels.len().max(1), 1));
    let t1 = panels.iter().flat_map(|p| p.traces.iter().filter_map(|tr| tr.t.last().copied())).fold(1e-9, f64::max);
    for (panel, area) in panels.iter().zip(&areas) {
        let vals = panel.traces.iter().flat_map(|tr| tr.v.iter().copied()).filter(|v| !panel.log || *v > 0.0);
        let refs = panel.refs.iter().map(|r| r.y).filter(|y| !panel.log || *y > 0.0);
        let (lo, hi) = match panel.y_range {
            Some(r) => r,
            None if panel.log => {
                // A quarter of a decade beyond the data each way: never an axis running to
                // 1e-10 for data above 1e-2.
                let (lo, hi) = vals
                    .chain(refs)
                    .filter(|v| v.is_finite())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
                let (lo, hi) = if lo.is_finite() { (lo.max(hi * 1e-12), hi) } else { (0.1, 10.0) };
                let hi = hi.max(lo * 10.0);
                (lo / 10f64.powf(0.25), hi * 10f64.powf(0.25))
            }
            None => bounds(vals.chain(refs)),
        };
        let mut b = ChartBuilder::on(area);
        b.margin(10).margin_right(20).x_label_area_size(40).y_label_area_size(80);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart.map_err(e)?;
                let mut mesh = chart.configure_mesh();
                mesh.x_desc("t (s)").y_desc(panel.y_desc.as_str()).label_style(("sans-serif", 13));
                if panel.log {
                    mesh.y_label_formatter(&|v| log_tick(*v));
                }
                mesh.draw().map_err(e)?;
                for r in &panel.refs {
                    if r.y < lo || r.y > hi {
                        continue;
                    }
                    let line = [(0.0, r.y), (t1, r.y)];
                    chart.draw_series(DashedLineSeries::new(line, 8, 8, r.colour.stroke_width(2))).map_err(e)?;
                    let font = ("sans-serif", 13).into_font().color(&r.colour);
                    chart.draw_series([Text::new(r.label.clone(), (t1 * 0.01, r.y), font)]).map_err(e)?;
                }
                for tr in &panel.traces {
                    for seg in clipped(tr.t, &tr.v, lo, hi) {
                        match tr.stroke {
                            Stroke::Solid(w) => {
                                chart.draw_series(LineSeries::new(seg, tr.colour.stroke_width(w))).map_err(e)?;
                            }
                            Stroke::Dashed(w) => {
                                chart
                                    .draw_series(DashedLineSeries::new(seg, 6, 4, tr.colour.stroke_width(w)))
                                    .map_err(e)?;
                            }
                        }
                    }
                }
                for (k, m) in panel.marks.iter().enumerate() {
                    let y = m.y.clamp(lo, hi);
                    chart.draw_series([Cross::new((m.t, y), 7, BLACK.stroke_width(3))]).map_err(e)?;
                    // Label the first few, above and right of the mark; the rest are marked.
                    if k < 6 {
                        let font = ("sans-serif", 13).into_font().color(&BLACK);
                        let label =
                            EmptyElement::at((m.t, y)) + Text::new(m.label.clone(), (6, -22 - 16 * k as i32), font);
                        chart.draw_series([label]).map_err(e)?;
                    }
                }
            }};
        }
        if panel.log {
            draw!(b.build_cartesian_2d(0.0..t1, (lo..hi).log_scale()));
        } else {
            draw!(b.build_cartesian_2d(0.0..t1, lo..hi));
        }
    }
    root.present().map_err(e)
}

/// A projection on two axes with the obstacles' collision (solid) and diagnostic (thin) circles
/// and each vehicle's hull at its true size at the start and at the end.
fn draw_projection<DB: DrawingBackend<ErrorType: 'static>>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    runs: &[Run],
    s: &Scenario,
    axes: (usize, usize),
    names: (&str, &str),
) -> Result<(), PlotError> {
    let ids = &runs[runs.len() - 1].ids;
    let mut keys = vehicle_keys(ids);
    keys.push(Key {
        label: "collision sphere".into(),
        colour: obstacle_colour(),
        stroke: Stroke::Solid(2),
        marker: false,
    });
    keys.push(Key {
        label: "reaction zone".into(),
        colour: lighter(obstacle_colour(), 0.5),
        stroke: Stroke::Solid(1),
        marker: false,
    });
    let data = with_legend(&root, title, &keys)?;
    let pts = runs.iter().flat_map(|r| r.x.iter().flatten());
    let (a0, a1) = bounds(pts.clone().map(|p| p[axes.0]).chain(s.obstacles.iter().map(|o| o.centre[axes.0])));
    let (b0, b1) = bounds(pts.map(|p| p[axes.1]).chain(s.obstacles.iter().map(|o| o.centre[axes.1])));
    let mut chart = ChartBuilder::on(&data)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(a0..a1, b0..b1)
        .map_err(e)?;
    chart.configure_mesh().x_desc(names.0).y_desc(names.1).label_style(("sans-serif", 13)).draw().map_err(e)?;
    for o in &s.obstacles {
        for (r, w, a) in [(o.collision_radius, 2, 1.0), (o.diagnostic_radius, 1, 0.5)] {
            let circle = (0..=72).map(|k| {
                let th = k as f64 * std::f64::consts::TAU / 72.0;
                (o.centre[axes.0] + r * th.cos(), o.centre[axes.1] + r * th.sin())
            });
            chart.draw_series(LineSeries::new(circle, obstacle_colour().mix(a).stroke_width(w))).map_err(e)?;
        }
    }
    for (k, r) in runs.iter().enumerate() {
        let n = r.n();
        for (i, x) in r.x.iter().enumerate() {
            let line = x.iter().map(|p| (p[axes.0], p[axes.1]));
            if runs.len() > 1 && k == 0 {
                chart.draw_series(DashedLineSeries::new(line, 6, 4, colour(i, n).stroke_width(1))).map_err(e)?;
            } else {
                chart.draw_series(LineSeries::new(line, colour(i, n).stroke_width(2))).map_err(e)?;
            }
            if let Some(p) = x.first() {
                chart.draw_series([Circle::new((p[axes.0], p[axes.1]), 4, colour(i, n).filled())]).map_err(e)?;
            }
            // The hull at its true size in its attitude, at the start and at the end.
            let hull = s.vehicles.iter().find(|v| v.id.as_str() == r.ids[i]).map(|v| &v.model.hull);
            for k in [0, x.len().saturating_sub(1)] {
                let (Some(hull), Some(p), Some(q)) = (hull, x.get(k), r.q[i].get(k)) else { continue };
                let outline = hull_outline(hull, p, q, axes);
                if outline.len() >= 3 {
                    chart.draw_series([Polygon::new(outline, colour(i, n).mix(0.6).filled())]).map_err(e)?;
                }
            }
        }
    }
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
    root: DrawingArea<DB, Shift>,
    title: &str,
    runs: &[Run],
    s: &Scenario,
) -> Result<(), PlotError> {
    let keys = vehicle_keys(&runs[runs.len() - 1].ids);
    let data = with_legend(&root, title, &keys)?;
    let pts = runs.iter().flat_map(|r| r.x.iter().flatten()).copied().chain(s.obstacles.iter().map(|o| o.centre));
    let pts: Vec<Vec3> = pts.collect();
    let (x0, x1) = bounds(pts.iter().map(|p| p.x));
    let (y0, y1) = bounds(pts.iter().map(|p| p.y));
    let (z0, z1) = bounds(pts.iter().map(|p| p.z));
    let mut chart = ChartBuilder::on(&data).margin(20).build_cartesian_3d(x0..x1, z0..z1, y0..y1).map_err(e)?;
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
            chart.draw_series(LineSeries::new(circle, obstacle_colour().stroke_width(1))).map_err(e)?;
        }
    }
    for (k, r) in runs.iter().enumerate() {
        for (i, x) in r.x.iter().enumerate() {
            let style = colour(i, r.n()).stroke_width(if runs.len() > 1 && k == 0 { 1 } else { 2 });
            chart.draw_series(LineSeries::new(x.iter().map(|p| (p.x, p.z, p.y)), style)).map_err(e)?;
        }
    }
    root.present().map_err(e)
}

#[cfg(test)]
mod hull_tests {
    use super::*;

    #[test]
    fn a_line_is_cut_at_the_range_s_edges() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        // Out of the top and back, a gap, then across the whole range in one step.
        let v = [0.0, 2.0, 0.0, f64::NAN, 0.0];
        assert_eq!(
            clipped(&t, &v, -1.0, 1.0),
            vec![vec![(0.0, 0.0), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.0)], vec![(4.0, 0.0)]]
        );
        let across = clipped(&[0.0, 1.0], &[3.0, -3.0], -1.0, 1.0);
        assert_eq!(across.len(), 1);
        let [(t0, y0), (t1, y1)] = [across[0][0], across[0][1]];
        assert!((t0 - 1.0 / 3.0).abs() < 1e-12 && y0 == 1.0 && (t1 - 2.0 / 3.0).abs() < 1e-12 && y1 == -1.0);
        // A log axis' tick reads as a number, never as `9999999e-5`.
        assert_eq!(
            [log_tick(0.01), log_tick(100.0), log_tick(1e-7), log_tick(0.099_999_999)],
            ["0.01", "100", "1e-7", "0.1"]
        );
    }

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
