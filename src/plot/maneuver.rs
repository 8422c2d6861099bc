//! The figure of a manoeuvre (`shoal maneuver`): the track seen from above (equal axes, the
//! execute at the origin), and against time the heading change with the rudder (turning circle,
//! zig-zag), or the speed (speed run, surge step), or the course (course step).

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use shoal_plant::maneuver::{ManeuverReport, ManeuverSample, ManeuverTerms};

use super::{PlotError, bounds, e, fonts};

/// A series of the time panel: its label and what it reads of a sample.
type Line = (&'static str, fn(&ManeuverSample) -> f64);

/// Draws `report` as `path` (SVG) and beside it as PNG; the paths written.
pub fn maneuver_figure(
    path: &Path,
    model: &str,
    hull: &shoal_core::HullShape,
    report: &ManeuverReport,
) -> Result<Vec<PathBuf>, PlotError> {
    const SIZE: (u32, u32) = (1200, 560);
    fonts()?;
    let svg = super::svg_of(SIZE, |area| draw(area, model, hull, report))?;
    super::output::write(path, &svg, &super::Options::default())
}

fn draw<DB: DrawingBackend<ErrorType: 'static>>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    model: &str,
    hull: &shoal_core::HullShape,
    r: &ManeuverReport,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let title = format!("{model}: {} {}", r.maneuver.name(), caption(&r.terms));
    let root = root.titled(&title, ("sans-serif", 20)).map_err(e)?;
    let (left, right) = root.split_horizontally(540);
    let s = &r.samples;
    // The track, equal axes: x along the original course, y to port.
    let (x0, x1) = bounds(s.iter().map(|p| p.x_m));
    let (y0, y1) = bounds(s.iter().map(|p| p.y_m));
    let half = 0.5 * (x1 - x0).max(y1 - y0).max(1.0);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let mut track = ChartBuilder::on(&left)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .caption("track from above", ("sans-serif", 16))
        .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
        .map_err(e)?;
    track.configure_mesh().x_desc("x along the original course (m)").y_desc("y to port (m)").draw().map_err(e)?;
    track.draw_series(LineSeries::new(s.iter().map(|p| (p.x_m, p.y_m)), BLUE.stroke_width(2))).map_err(e)?;
    track.draw_series(std::iter::once(Circle::new((0.0, 0.0), 5, BLACK.filled()))).map_err(e)?;
    // The hull at its true size and heading, at a dozen instants along the track.
    let every = (s.len() / 12).max(1);
    for p in s.iter().step_by(every) {
        let yaw = -p.heading_change_deg.to_radians();
        let q = [(0.5 * yaw).cos(), 0.0, 0.0, (0.5 * yaw).sin()];
        let outline = super::hull_outline(hull, &shoal_core::Vec3::new(p.x_m, p.y_m, p.z_m), &q, (0, 1));
        if outline.len() >= 3 {
            track.draw_series([Polygon::new(outline, BLUE.mix(0.35).filled())]).map_err(e)?;
        }
    }
    // Against time.
    let ((label, value), second): (Line, Option<Line>) = match &r.terms {
        ManeuverTerms::TurningCircle { .. } | ManeuverTerms::Zigzag { .. } => {
            (("heading change to starboard (°)", |p| p.heading_change_deg), Some(("rudder (°)", |p| p.rudder_deg)))
        }
        ManeuverTerms::Step { quantity, .. } if quantity == "course" => {
            (("course change to starboard (°)", |p| p.heading_change_deg), Some(("rudder (°)", |p| p.rudder_deg)))
        }
        _ => (("speed (m/s)", |p| p.speed_m_s), None),
    };
    let t1 = s.last().map_or(1.0, |p| p.t_s).max(1e-9);
    let (lo, hi) = bounds(s.iter().map(value).chain(second.iter().flat_map(|(_, f)| s.iter().map(*f))));
    let mut chart = ChartBuilder::on(&right)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .caption("against time from the execute", ("sans-serif", 16))
        .build_cartesian_2d(0.0..t1, lo..hi)
        .map_err(e)?;
    chart.configure_mesh().x_desc("t (s)").y_desc(label).draw().map_err(e)?;
    chart
        .draw_series(LineSeries::new(s.iter().map(|p| (p.t_s, value(p))), BLUE.stroke_width(2)))
        .map_err(e)?
        .label(label)
        .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], BLUE));
    if let Some((name, f)) = second {
        chart
            .draw_series(LineSeries::new(s.iter().map(|p| (p.t_s, f(p))), RED.stroke_width(1)))
            .map_err(e)?
            .label(name)
            .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], RED));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// The manoeuvre's key terms in a few words, for the title.
fn caption(t: &ManeuverTerms) -> String {
    match t {
        ManeuverTerms::TurningCircle { advance_m, tactical_diameter_m, steady_diameter_m, .. } => format!(
            "— advance {advance_m:.1} m, tactical diameter {tactical_diameter_m:.1} m, steady diameter {steady_diameter_m:.1} m"
        ),
        ManeuverTerms::Zigzag { first_overshoot_deg, second_overshoot_deg, .. } => {
            format!("— overshoots {first_overshoot_deg:.1}° and {second_overshoot_deg:.1}°")
        }
        ManeuverTerms::Speed { steady_speed_m_s, t90_s, .. } => {
            format!("— steady {steady_speed_m_s:.3} m/s, 90 % at {t90_s:.1} s")
        }
        ManeuverTerms::Step { quantity, size, overshoot, .. } => {
            format!("— {quantity} step {size}, overshoot {:.1} %", 100.0 * overshoot)
        }
    }
}
