//! The figure of a one-axis sweep (`shoal sweep --plot`).

use std::path::Path;

use plotters::prelude::*;
use shoal_sweep::{Axis, Band, RunStats, bands};

use super::{Format, PlotError, e, fonts};

/// One panel: its label, what it draws of a band, and a horizontal mark (zero, where a hull
/// touches, or the minimum separation).
type Panel<'a> = (&'a str, Box<dyn Fn(&Band) -> Option<(f64, f64, f64)>>, Option<f64>);

/// The figure of a one-axis sweep, as SVG, PNG or PDF by `path`'s extension (anything else is
/// [`PlotError::Format`]): the time to consensus, the smallest hull clearance to an
/// obstacle and (with `[safety] min-separation-m`) the closest hull pair against the axis
/// (median over seeds, with the seeds' range as a bar; the clearance panels mark zero, where a
/// hull touches, and the minimum separation). A log x axis when the values span more than a
/// decade.
pub fn sweep_figure(
    path: &Path,
    axis: &Axis,
    rows: &[RunStats],
    min_sep: Option<f64>,
    title: &str,
) -> Result<(), PlotError> {
    const SIZE: (u32, u32) = (900, 700);
    let format = sweep_format(path)?;
    fonts()?;
    let svg = super::svg_of(SIZE, |area| draw(area, axis, rows, min_sep, title))?;
    super::output::write(path, &svg, &super::Options { formats: vec![format], ..Default::default() })?;
    Ok(())
}

/// The format `path` asks for by its extension (case-insensitive), or why it cannot be drawn.
pub fn sweep_format(path: &Path) -> Result<Format, PlotError> {
    path.extension()
        .and_then(|x| x.to_str())
        .and_then(Format::from_extension)
        .ok_or_else(|| PlotError::Format(path.display().to_string()))
}

fn draw<DB: DrawingBackend<ErrorType: 'static>>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    axis: &Axis,
    rows: &[RunStats],
    min_sep: Option<f64>,
    title: &str,
) -> Result<(), PlotError> {
    fonts()?;
    let b = bands(rows)?;
    let xs: Vec<f64> = b.iter().map(|p| p.0).collect();
    let (x0, x1) =
        (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    if !(x0.is_finite() && x1.is_finite()) {
        return Err(PlotError::Empty);
    }
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
    let mut panels: Vec<Panel<'_>> = vec![
        ("time to consensus (s)", Box::new(|p: &Band| p.1), None),
        ("min hull clearance to an obstacle (m)", Box::new(|p: &Band| p.2), Some(0.0)),
    ];
    // The closest pair is always measured; the minimum separation is drawn when it is set.
    panels.push(("closest hull pair (m)", Box::new(|p: &Band| p.3), min_sep));
    let areas = root.split_evenly((panels.len(), 1));
    for (panel, area) in panels.iter().zip(&areas) {
        draw_panel(area, axis, &b, panel, (x0, x1))?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// One panel of the sweep figure on `area`.
fn draw_panel<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    axis: &Axis,
    b: &[Band],
    (label, get, mark): &Panel<'_>,
    (x0, x1): (f64, f64),
) -> Result<(), PlotError> {
    let log = x0 > 0.0 && x1 / x0 > 10.0;
    let pad = if log { 1.0 } else { 0.05 * (x1 - x0).max(1e-9) };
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
            let mut chart = $chart.map_err(e)?;
            chart.configure_mesh().x_desc(axis.key.as_str()).y_desc(*label).draw().map_err(e)?;
            for &(x, (_, l, h)) in &pts {
                chart.draw_series(LineSeries::new([(x, l), (x, h)], BLUE.mix(0.4).stroke_width(3))).map_err(e)?;
            }
            chart.draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1.0)), BLUE.stroke_width(2))).map_err(e)?;
            chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1.0), 4, BLUE.filled()))).map_err(e)?;
            if let Some(m) = mark {
                let (a, c) = (
                    x0 / if log { 1.2 } else { 1.0 } - if log { 0.0 } else { pad },
                    x1 * if log { 1.2 } else { 1.0 } + if log { 0.0 } else { pad },
                );
                chart.draw_series(LineSeries::new([(a, *m), (c, *m)], RED.stroke_width(1))).map_err(e)?;
            }
        }};
    }
    if log {
        draw!(builder.build_cartesian_2d((x0 / 1.2..x1 * 1.2).log_scale(), y));
    } else {
        draw!(builder.build_cartesian_2d((x0 - pad)..(x1 + pad), y));
    }
    Ok(())
}
