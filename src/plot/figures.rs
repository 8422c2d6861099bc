//! The figures of one run (or compare) directory, each with its units and a title that could
//! be its caption.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use shoal_core::{HullShape, Obstacle, Vec3};
use shoal_law::{ConsensusLaw, ObstacleField};

use super::run::{Run, hulls_of};
use super::{
    Key, Mark, Options, Panel, PlotError, Ref, Stroke, Trace, colour, draw_projection, draw_three_d, draw_time_figure,
    fonts, obstacle_colour, output, svg_of, vehicle_keys,
};
use crate::{RecordedViolation, Scenario};

/// The figures of every run, by file stem (each written in every format asked).
pub const FIGURES: [&str; 9] =
    ["trajectories-3d", "xy", "yz", "positions", "controls", "clearance", "separation", "spread", "formation-error"];
/// The figures of a rigid-plant run only (the ideal plant has no attitude and no thrusters).
pub const RIGID_FIGURES: [&str; 3] = ["attitude", "saturation", "thrust"];
/// The figures of a run with its optimality certificate (the ideal plant).
pub const CERTIFICATE_FIGURES: [&str; 1] = ["lyapunov"];

/// The figures of more than one panel, and how many they have (for a scenario of n vehicles).
type PanelCount = (&'static str, fn(&Scenario, usize) -> usize);
const PANELS: [PanelCount; 5] = [
    ("positions", |_, _| 3),
    ("controls", |_, _| 3),
    ("clearance", |s, _| s.obstacles.len().clamp(1, CLEARANCE_PANELS)),
    ("attitude", |_, _| 2),
    ("lyapunov", |_, _| 2),
];

/// Obstacles drawn in the clearance figure at most (those the fleet came closest to).
const CLEARANCE_PANELS: usize = 6;
/// Vehicles beyond which the closest-hull figure is not computed (all pairs at every sample).
const SEPARATION_MAX_VEHICLES: usize = 200;

/// Writes every figure of the run (or compare) directory `dir` into `out` as SVG and PNG;
/// returns their paths.
pub fn plot(dir: &Path, out: &Path) -> Result<Vec<PathBuf>, PlotError> {
    plot_with(dir, out, &Options::default())
}

/// Writes every figure of `dir` into `out` in the formats, size and resolution of `opts`, and
/// `report.html` beside them; returns the paths written.
pub fn plot_with(dir: &Path, out: &Path, opts: &Options) -> Result<Vec<PathBuf>, PlotError> {
    fonts()?;
    let compare = dir.join("compare.json").exists();
    let runs: Vec<Run> = if compare {
        vec![Run::read(&dir.join("ideal"))?, Run::read(&dir.join("rigid"))?]
    } else {
        vec![Run::read(dir)?]
    };
    let summary_dir = if compare { dir.join("rigid") } else { dir.to_path_buf() };
    let (s, summary) = crate::scenario_of_run(&summary_dir)?;
    std::fs::create_dir_all(out).map_err(|source| PlotError::Create { path: out.to_path_buf(), source })?;
    let name = summary["scenario"].as_str().unwrap_or("run").to_string();
    let last_n = runs[runs.len() - 1].n();
    let suffix = if compare { " — ideal dashed, rigid solid" } else { "" };
    let title = |what: &str| format!("{name}: {what}{suffix}");
    let mut written = Vec::new();
    // `--size` is every figure's size, but never less than 160 px a panel in height (a figure of
    // six panels at 400 px would have none left to draw in).
    let mut fig = |stem: &str, size: (u32, u32), svg: &dyn Fn((u32, u32)) -> Result<String, PlotError>| {
        let panels = u32::try_from(PANELS.iter().find(|p| p.0 == stem).map_or(1, |p| p.1(&s, last_n))).unwrap_or(1);
        let size = opts.size.map_or(size, |(w, h)| (w, h.max(100 + 160 * panels)));
        let doc = svg(size)?;
        written.extend(output::write(&out.join(stem), &doc, opts)?);
        Ok::<_, PlotError>(())
    };
    let last = &runs[runs.len() - 1];
    let keys = || vehicle_keys(&last.ids);
    let by_id: BTreeMap<&str, &HullShape> = s.vehicles.iter().map(|v| (v.id.as_str(), &v.model.hull)).collect();
    let violations = crate::recorded_violations(&summary);

    fig("trajectories-3d", (1100, 900), &|z| svg_of(z, |a| draw_three_d(a, &title("trajectories (m)"), &runs, &s)))?;
    let xy = ((0, 1), ("x (m)", "y (m)"));
    fig("xy", (1000, 800), &|z| svg_of(z, |a| draw_projection(a, &title("X–Y projection"), &runs, &s, xy.0, xy.1)))?;
    let yz = ((1, 2), ("y (m)", "z (m)"));
    fig("yz", (1000, 800), &|z| svg_of(z, |a| draw_projection(a, &title("Y–Z projection"), &runs, &s, yz.0, yz.1)))?;

    // Positions and the law's commands, a panel an axis.
    let per_axis = |f: &dyn Fn(&Run, usize, usize) -> Vec<f64>, unit: &str, sym: &str| -> Vec<Panel<'_>> {
        ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(k, ax)| Panel {
                y_desc: format!("{sym}{ax} ({unit})"),
                traces: traces(&runs, |_, r, i| f(r, i, k)),
                ..Default::default()
            })
            .collect()
    };
    let pos = per_axis(&|r, i, k| r.x[i].iter().map(|p| p[k]).collect(), "m", "");
    fig("positions", (1200, 900), &|z| svg_of(z, |a| draw_time_figure(a, &title("positions"), &pos, &keys())))?;
    let ctl = per_axis(&|r, i, k| r.u[i].iter().map(|p| p[k]).collect(), "m/s", "u_");
    let ctl_title = title("the law's velocity commands");
    fig("controls", (1200, 900), &|z| svg_of(z, |a| draw_time_figure(a, &ctl_title, &ctl, &keys())))?;

    // Hull clearance to the obstacles the fleet came closest to.
    let (panels, shown) = clearance_panels(&runs, &s, &by_id, &violations);
    let mut ckeys = keys();
    ckeys.push(Key { label: "hull clearance".into(), colour: BLACK, stroke: Stroke::Solid(2), marker: false });
    ckeys.push(Key { label: "point clearance".into(), colour: BLACK, stroke: Stroke::Dashed(1), marker: false });
    ckeys.push(Key { label: "violation".into(), colour: BLACK, stroke: Stroke::Solid(2), marker: true });
    let ctitle = if s.obstacles.is_empty() {
        title("no obstacles")
    } else if shown < s.obstacles.len() {
        title(&format!("hull clearance to the {shown} obstacles it came closest to (of {}), m", s.obstacles.len()))
    } else {
        title("hull clearance to each obstacle's collision sphere (m)")
    };
    let h = 120 + 260 * panels.len().max(1) as u32;
    fig("clearance", (1200, h), &|z| svg_of(z, |a| draw_time_figure(a, &ctitle, &panels, &ckeys)))?;

    // Each vehicle's closest other hull.
    let sep = separation_panel(&runs, &s, &by_id, &violations);
    let stitle = if last.n() > SEPARATION_MAX_VEHICLES {
        title(&format!("closest other hull: not computed for more than {SEPARATION_MAX_VEHICLES} vehicles"))
    } else {
        title("each vehicle's distance to the closest other hull (m)")
    };
    let mut skeys = keys();
    skeys.push(Key { label: "violation".into(), colour: BLACK, stroke: Stroke::Solid(2), marker: true });
    fig("separation", (1200, 420), &|z| {
        svg_of(z, |a| draw_time_figure(a, &stitle, std::slice::from_ref(&sep), &skeys))
    })?;

    // The spread, and each vehicle's formation error.
    let offsets = s.offsets();
    let errors: Vec<Vec<Vec<f64>>> = runs.iter().map(|r| r.formation_error(&offsets)).collect();
    let spread = Panel {
        y_desc: "spread (m, log)".into(),
        traces: runs
            .iter()
            .zip(&errors)
            .map(|(r, fe)| {
                let v = (0..r.t.len()).map(|k| fe.iter().map(|f| f[k]).fold(0.0, f64::max)).collect();
                Trace { t: &r.t, v, colour: BLACK, stroke: stroke_of(&runs, r) }
            })
            .collect(),
        refs: vec![Ref {
            y: s.consensus.tolerance,
            label: format!("consensus tolerance {} m", s.consensus.tolerance),
            colour: RGBColor(0x2E, 0x7D, 0x32),
        }],
        log: true,
        ..Default::default()
    };
    let sp_title = title("fleet spread max_i ‖(x_i − δ_i) − mean‖ (m, log scale)");
    let sp_keys = [
        Key { label: "spread".into(), colour: BLACK, stroke: Stroke::Solid(2), marker: false },
        Key { label: "tolerance".into(), colour: RGBColor(0x2E, 0x7D, 0x32), stroke: Stroke::Dashed(2), marker: false },
    ];
    fig("spread", (1200, 420), &|z| {
        svg_of(z, |a| draw_time_figure(a, &sp_title, std::slice::from_ref(&spread), &sp_keys))
    })?;
    let fe = Panel {
        y_desc: "formation error (m)".into(),
        traces: traces(&runs, |k, _, i| errors[k][i].clone()),
        ..Default::default()
    };
    let fe_title = title("formation error ‖(x_i − δ_i) − mean_j (x_j − δ_j)‖ per vehicle (m)");
    fig("formation-error", (1200, 420), &|z| {
        svg_of(z, |a| draw_time_figure(a, &fe_title, std::slice::from_ref(&fe), &keys()))
    })?;

    // The rigid plant's attitude, saturation and thrust.
    let rigid: Vec<&Run> =
        runs.iter().filter(|r| r.has_attitude() || r.thrust.iter().flatten().any(|f| *f != 0.0)).collect();
    if summary["plant"].as_str() == Some("rigid") && !rigid.is_empty() {
        let roll_pitch: Vec<(Vec<f64>, Vec<f64>)> = (0..last.n()).map(|i| last.roll_pitch_deg(i)).collect();
        let att = [
            Panel {
                y_desc: "roll φ (°)".into(),
                traces: vehicle_traces(last, |i| roll_pitch[i].0.clone()),
                ..Default::default()
            },
            Panel {
                y_desc: "pitch θ (°)".into(),
                traces: vehicle_traces(last, |i| roll_pitch[i].1.clone()),
                ..Default::default()
            },
        ];
        let at_title = title("attitude: roll and pitch per vehicle (°)");
        fig("attitude", (1200, 700), &|z| svg_of(z, |a| draw_time_figure(a, &at_title, &att, &keys())))?;
        let (sat, per_thruster) = last.saturation(5.0);
        let sat_panel = Panel {
            y_desc: if per_thruster { "thrusters at a limit (share)" } else { "steps at a limit (5 s share)" }.into(),
            traces: vehicle_traces(last, |i| sat[i].clone()),
            y_range: Some((-0.02, 1.02)),
            ..Default::default()
        };
        let sat_title = title(if per_thruster {
            "thruster saturation: share of each vehicle's thrusters at a limit"
        } else {
            "thruster saturation: share of each vehicle's samples with a thruster at a limit, last 5 s"
        });
        fig("saturation", (1200, 420), &|z| {
            svg_of(z, |a| draw_time_figure(a, &sat_title, std::slice::from_ref(&sat_panel), &keys()))
        })?;
        let thrust = Panel {
            y_desc: "Σ|f| (N)".into(),
            traces: vehicle_traces(last, |i| last.thrust[i].clone()),
            ..Default::default()
        };
        let th_title = title("total thrust per vehicle Σ|f| (N)");
        fig("thrust", (1200, 420), &|z| {
            svg_of(z, |a| draw_time_figure(a, &th_title, std::slice::from_ref(&thrust), &keys()))
        })?;
    }

    // V(t) and h(t), only where the run has its certificate (the ideal plant).
    let certified = if compare {
        crate::scenario_of_run(&dir.join("ideal")).is_ok_and(|(_, ideal)| !ideal["certificate"].is_null())
    } else {
        !summary["certificate"].is_null()
    };
    if certified {
        let ideal = &runs[0];
        let law = ConsensusLaw::new(s.law, s.graph.clone(), Some(offsets.clone()));
        let law_obstacles = s.law_obstacles();
        let vh: Vec<(f64, f64)> = (0..ideal.t.len())
            .map(|k| {
                let x: Vec<Vec3> = (0..ideal.n()).map(|j| ideal.x[j][k]).collect();
                law.cost_terms(&x, &ObstacleField::active_at(&law_obstacles, ideal.t[k]))
                    .map_or((f64::NAN, f64::NAN), |c| (c.v, c.h))
            })
            .collect();
        let one = |v: Vec<f64>| vec![Trace { t: &ideal.t, v, colour: BLACK, stroke: Stroke::Solid(2) }];
        let cert = [
            Panel { y_desc: "V (m²/s)".into(), traces: one(vh.iter().map(|p| p.0).collect()), ..Default::default() },
            Panel {
                y_desc: "h (m²/s²)".into(),
                traces: one(vh.iter().map(|p| p.1).collect()),
                refs: vec![Ref { y: 0.0, label: "h = 0 (Remark 3 needs h ≥ 0)".into(), colour: obstacle_colour() }],
                ..Default::default()
            },
        ];
        let ce_title = title("the certificate: V(t) and h(t) of the law along the run");
        fig("lyapunov", (1200, 700), &|z| svg_of(z, |a| draw_time_figure(a, &ce_title, &cert, &[])))?;
    }
    let report = super::report::write(out, &summary, &written, compare)?;
    written.push(report);
    Ok(written)
}

/// Thin and dashed for a compare's ideal run, solid for the rest.
fn stroke_of(runs: &[Run], r: &Run) -> Stroke {
    if runs.len() > 1 && std::ptr::eq(r, &runs[0]) { Stroke::Dashed(1) } else { Stroke::Solid(2) }
}

/// One trace per vehicle of every run, in the vehicle's colour: `f(run index, run, vehicle)`.
fn traces<'a>(runs: &'a [Run], f: impl Fn(usize, &Run, usize) -> Vec<f64>) -> Vec<Trace<'a>> {
    runs.iter()
        .enumerate()
        .flat_map(|(k, r)| {
            let stroke = stroke_of(runs, r);
            let f = &f;
            (0..r.n()).map(move |i| Trace { t: &r.t, v: f(k, r, i), colour: colour(i, r.n()), stroke })
        })
        .collect()
}

/// One trace per vehicle of one run.
fn vehicle_traces(r: &Run, f: impl Fn(usize) -> Vec<f64>) -> Vec<Trace<'_>> {
    (0..r.n()).map(|i| Trace { t: &r.t, v: f(i), colour: colour(i, r.n()), stroke: Stroke::Solid(2) }).collect()
}

/// A violation's label in a figure: "auv1 × obstacle-3 (hull) at 12.7 s".
fn mark_label(v: &RecordedViolation) -> String {
    format!("{} × {} ({}) at {:.1} s", v.vehicle, v.other, v.kind, v.t)
}

/// The index of the sample nearest `at` (0 for no samples).
fn nearest(t: &[f64], at: f64) -> usize {
    let k = t.partition_point(|x| *x < at).min(t.len().saturating_sub(1));
    if k > 0 && (t[k] - at).abs() > (t[k - 1] - at).abs() { k - 1 } else { k }
}

/// The value of `v` at the sample nearest `t`.
fn at(t: &[f64], v: &[f64], at: f64) -> f64 {
    v.get(nearest(t, at)).copied().unwrap_or(f64::NAN)
}

/// The clearance panels: hull clearance solid and point clearance dashed per vehicle, the
/// obstacles the fleet came closest to first, each zoomed on its minimum, with contact, the
/// `[assert]` bounds and the violations; and how many obstacles they show.
fn clearance_panels<'a>(
    runs: &'a [Run],
    s: &Scenario,
    by_id: &BTreeMap<&str, &HullShape>,
    violations: &[RecordedViolation],
) -> (Vec<Panel<'a>>, usize) {
    let last = &runs[runs.len() - 1];
    let hulls = hulls_of(last, by_id);
    let radius = hulls.iter().flatten().map(shoal_safety::Hull::bounding_radius).fold(0.0, f64::max);
    // The obstacles the fleet came closest to, hull to sphere: a hull is never nearer than its
    // centre less its bounding radius, so only obstacles whose point clearance could beat the
    // sixth best need the hull distances; only the chosen ones get their traces.
    let point_min = |o: &Obstacle| {
        let mut m = f64::INFINITY;
        for (k, t) in last.t.iter().enumerate() {
            if o.is_present(*t) {
                m = (0..last.n()).map(|i| o.point_clearance(&last.x[i][k])).fold(m, f64::min);
            }
        }
        m
    };
    let mut order: Vec<(f64, &Obstacle)> = s.obstacles.iter().map(|o| (point_min(o) - radius, o)).collect();
    order.retain(|(lower, _)| lower.is_finite());
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Each kept with the last run's clearances, which its traces then reuse.
    type Clearances = Vec<(Vec<f64>, Vec<f64>)>;
    let mut best: Vec<(f64, &Obstacle, Clearances)> = Vec::new();
    for (lower, o) in order {
        if best.len() == CLEARANCE_PANELS && lower >= best[CLEARANCE_PANELS - 1].0 {
            break;
        }
        let clearances = last.clearances(&hulls, o);
        let min = clearances
            .iter()
            .flat_map(|(h, _)| h.iter().copied())
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min);
        best.push((min, o, clearances));
        best.sort_by(|a, b| a.0.total_cmp(&b.0));
        best.truncate(CLEARANCE_PANELS);
    }
    let mut per: Vec<(f64, Panel<'a>)> = Vec::new();
    for (min, o, mut of_last) in best {
        let mut traces = Vec::new();
        for r in runs {
            let stroke = stroke_of(runs, r);
            let clearances =
                if std::ptr::eq(r, last) { std::mem::take(&mut of_last) } else { r.clearances(&hulls_of(r, by_id), o) };
            for (i, (hull, point)) in clearances.into_iter().enumerate() {
                let c = colour(i, r.n());
                let w = match stroke {
                    Stroke::Solid(w) | Stroke::Dashed(w) => w,
                };
                traces.push(Trace { t: &r.t, v: point, colour: c, stroke: Stroke::Dashed(1) });
                traces.push(Trace {
                    t: &r.t,
                    v: hull,
                    colour: c,
                    stroke: if runs.len() > 1 && !std::ptr::eq(r, last) { Stroke::Dashed(w) } else { Stroke::Solid(w) },
                });
            }
        }
        let mut refs = vec![Ref { y: 0.0, label: "contact".into(), colour: obstacle_colour() }];
        let a = &s.assertions;
        if let Some(b) = a.min_hull_clearance {
            refs.push(Ref {
                y: b,
                label: format!("[assert] min-hull-clearance-m {b} m"),
                colour: RGBColor(0x6A, 0x1B, 0x9A),
            });
        }
        if let Some(b) = a.min_point_clearance {
            refs.push(Ref {
                y: b,
                label: format!("[assert] min-point-clearance-m {b} m"),
                colour: RGBColor(0x6A, 0x1B, 0x9A),
            });
        }
        let marks = violations
            .iter()
            .filter(|v| v.other == o.id.as_str() && matches!(v.kind.as_str(), "hull" | "point" | "stage" | "margin"))
            .filter_map(|v| {
                let i = last.ids.iter().position(|id| *id == v.vehicle)?;
                let hull = hulls.get(i).and_then(Option::as_ref);
                let k = nearest(&last.t, v.t);
                let p = last.x[i][k];
                let y = hull
                    .map_or(o.point_clearance(&p), |h| shoal_safety::hull_clearance(h, &p, &last.attitude(i, k), o));
                Some(Mark { t: v.t, y, label: mark_label(v) })
            })
            .collect();
        if !min.is_finite() {
            continue;
        }
        // Zoomed on the minimum: from below zero (or the minimum) to a few hull sizes above it.
        let bound = refs.iter().map(|r| r.y).fold(0.0, f64::max);
        let lo = min.min(0.0);
        let hi = min.max(bound) + (4.0 * radius).max(2.0).max(0.25 * min.abs());
        let pad = 0.05 * (hi - lo);
        per.push((
            min,
            Panel {
                y_desc: format!("to {} (m)", o.id),
                traces,
                refs,
                marks,
                log: false,
                y_range: Some((lo - pad, hi)),
            },
        ));
    }
    per.sort_by(|a, b| a.0.total_cmp(&b.0));
    per.truncate(CLEARANCE_PANELS);
    let n = per.len();
    (per.into_iter().map(|p| p.1).collect(), n)
}

/// Each vehicle's distance to the closest other hull, with `min-separation-m`, contact and
/// the contact and separation violations.
fn separation_panel<'a>(
    runs: &'a [Run],
    s: &Scenario,
    by_id: &BTreeMap<&str, &HullShape>,
    violations: &[RecordedViolation],
) -> Panel<'a> {
    let last = &runs[runs.len() - 1];
    let mut traces = Vec::new();
    if last.n() <= SEPARATION_MAX_VEHICLES {
        for r in runs {
            let near = r.nearest_hull(&hulls_of(r, by_id));
            let stroke = stroke_of(runs, r);
            traces.extend(near.into_iter().enumerate().map(|(i, v)| Trace {
                t: &r.t,
                v,
                colour: colour(i, r.n()),
                stroke,
            }));
        }
    }
    let mut refs = vec![Ref { y: 0.0, label: "contact".into(), colour: obstacle_colour() }];
    if let Some(m) = s.min_separation {
        refs.push(Ref { y: m, label: format!("[safety] min-separation-m {m} m"), colour: RGBColor(0x6A, 0x1B, 0x9A) });
    }
    let n = last.n();
    let marks = violations
        .iter()
        .filter(|v| matches!(v.kind.as_str(), "contact" | "separation"))
        .filter_map(|v| {
            let i = last.ids.iter().position(|id| *id == v.vehicle)?;
            // The last run's traces are the last n.
            let y =
                traces.len().checked_sub(n).and_then(|k| traces.get(k + i)).map_or(0.0, |tr| at(&last.t, &tr.v, v.t));
            Some(Mark { t: v.t, y, label: mark_label(v) })
        })
        .collect();
    // Zoomed on the closest approach: the whole run's distances would hide it.
    let min = traces.iter().flat_map(|t| t.v.iter().copied()).filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min);
    let y_range = min.is_finite().then(|| {
        let top = refs.iter().map(|r| r.y).fold(min, f64::max);
        let lo = min.min(0.0);
        let hi = top + (0.5 * top.abs()).max(2.0);
        (lo - 0.05 * (hi - lo), hi)
    });
    Panel { y_desc: "closest other hull (m)".into(), traces, refs, marks, log: false, y_range }
}
