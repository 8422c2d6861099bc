//! The figures and report.html of a failing rigid run, as a reviewer reads them: the violations
//! marked and labelled, the bounds drawn, the formats and sizes asked for, the palette the
//! video uses, and the page loaded in a real headless browser (Chromium). Under
//! SHOAL_REQUIRE_BROWSER (CI) a missing Chromium fails the browser test instead of skipping it.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::{failing_flagship, shoal, temp_dir};

/// The failing flagship plotted in every format at 120 dpi into a folder of the test's own.
fn failing_run_plotted(name: &str) -> (PathBuf, serde_json::Value) {
    let (run, summary) = failing_flagship();
    let figures = temp_dir(name);
    let plot = shoal()
        .arg("plot")
        .arg(run)
        .arg("--out")
        .arg(&figures)
        .args(["--format", "svg,png,pdf", "--dpi", "120"])
        .output()
        .expect("plot");
    assert_eq!(plot.status.code(), Some(0), "{}", String::from_utf8_lossy(&plot.stderr));
    (figures, summary.clone())
}

fn texts(path: &Path) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    doc.descendants().filter_map(|n| n.text()).map(|t| t.trim().to_string()).filter(|t| !t.is_empty()).collect()
}

/// The numbers of the y axes' tick labels (plotters right-aligns them to the axis).
fn y_ticks(path: &Path) -> Vec<f64> {
    let svg = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc = roxmltree::Document::parse(&svg).expect("svg");
    doc.descendants()
        .filter(|n| n.has_tag_name("text") && n.attribute("text-anchor") == Some("end"))
        .filter_map(|n| n.text()?.trim().parse().ok())
        .collect()
}

fn png_size(path: &Path) -> (u32, u32) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let info = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("a PNG").info().clone();
    (info.width, info.height)
}

#[test]
fn a_failing_run_s_figures_mark_every_violation_with_its_vehicle_obstacle_and_time() {
    let (figures, summary) = failing_run_plotted("figures-failing");
    for f in shoal::plot::FIGURES.iter().chain(&shoal::plot::RIGID_FIGURES) {
        for ext in ["svg", "png", "pdf"] {
            let p = figures.join(format!("{f}.{ext}"));
            assert!(p.exists(), "{} missing", p.display());
        }
        assert!(std::fs::read(figures.join(format!("{f}.pdf"))).expect("pdf").starts_with(b"%PDF-"));
    }
    // The rigid plant has no certificate: no V/h figure.
    assert!(summary["certificate"].is_null());
    assert!(!figures.join("lyapunov.svg").exists());
    // 120 dpi: the 1200 px wide spread figure is 1500 pixels wide as PNG.
    assert_eq!(png_size(&figures.join("spread.png")).0, 1500);

    // Every hull violation against an obstacle is labelled with its vehicle, obstacle and time.
    let clearance = texts(&figures.join("clearance.svg"));
    let hull: Vec<&serde_json::Value> =
        summary["violations"].as_array().expect("violations").iter().filter(|v| v["kind"] == "hull").collect();
    assert!(!hull.is_empty(), "the flagship's hulls touch its obstacles");
    for v in hull.iter().take(6) {
        let label = format!(
            "{} × {} (hull) at {:.1} s",
            v["vehicle"].as_str().expect("vehicle"),
            v["obstacle"].as_str().expect("obstacle"),
            v["t"].as_f64().expect("t")
        );
        assert!(clearance.iter().any(|t| t == &label), "no label {label:?} in {clearance:?}");
    }
    assert!(clearance.iter().any(|t| t == "contact"), "the contact line is drawn and named");
    for id in ["auv1", "auv2", "auv3", "auv4", "auv5", "hull clearance", "point clearance"] {
        assert!(clearance.iter().any(|t| t == id), "the legend lacks {id}: {clearance:?}");
    }
    // The panels are zoomed on the minimum: their y ticks (right-aligned to the axis) run from
    // zero to a few metres, though the run's clearances reach ~30 m.
    let near = y_ticks(&figures.join("clearance.svg"));
    assert!(near.iter().any(|t| *t <= 0.0), "zero is on the axis: {near:?}");
    assert!(near.iter().all(|t| *t <= 10.0), "not zoomed: {near:?}");

    // The spread's log axis: readable ticks, the tolerance line named.
    let spread = texts(&figures.join("spread.svg"));
    assert!(spread.iter().any(|t| t.starts_with("consensus tolerance")), "{spread:?}");
    assert!(!spread.iter().any(|t| t.contains("9999") || t.contains("e-1")), "unreadable ticks: {spread:?}");
    // The log axis spans the data (from ~0.01 m to ~30 m), not decades below them.
    let ticks = y_ticks(&figures.join("spread.svg"));
    let (lo, hi) = ticks.iter().fold((f64::INFINITY, 0.0f64), |(a, b), t| (a.min(*t), b.max(*t)));
    assert!(lo >= 1e-3 && (10.0..=100.0).contains(&hi), "spread ticks {ticks:?}");

    // Roll and pitch in degrees, per vehicle; saturation per vehicle.
    let attitude = texts(&figures.join("attitude.svg"));
    assert!(attitude.iter().any(|t| t == "roll φ (°)") && attitude.iter().any(|t| t == "pitch θ (°)"));

    // Vehicle 1 has the palette's first colour, the video's and the Foxglove scene's.
    let [r, g, b] = shoal::core::palette::vehicle_rgb(0, 5);
    let hex = format!("#{r:02X}{g:02X}{b:02X}");
    let svg = std::fs::read_to_string(figures.join("xy.svg")).expect("xy").to_uppercase();
    assert!(svg.contains(&hex), "auv1's colour {hex} is not in xy.svg");
}

#[test]
fn plot_options_are_checked_before_anything_is_drawn() {
    let dir = temp_dir("figures-bad-options");
    for (args, what) in [
        (vec!["--format", "svg,jpeg"], "jpeg"),
        (vec!["--size", "12x800"], "WIDTHxHEIGHT"),
        (vec!["--dpi", "5"], "dpi"),
    ] {
        let out = shoal().arg("plot").arg(&dir).args(&args).output().expect("plot");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(what), "{args:?}: {err}");
    }
}

/// Chromium, or why not (None under SHOAL_REQUIRE_BROWSER fails).
fn chromium() -> Option<PathBuf> {
    for c in ["chromium", "chromium-browser", "google-chrome"] {
        if Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()) {
            return Some(PathBuf::from(c));
        }
    }
    assert!(
        std::env::var_os("SHOAL_REQUIRE_BROWSER").is_none(),
        "SHOAL_REQUIRE_BROWSER is set but there is no Chromium"
    );
    eprintln!("skipped: no Chromium");
    None
}

#[test]
fn the_report_loads_in_headless_chromium_with_every_figure_and_the_verdict() {
    let Some(browser) = chromium() else { return };
    let (figures, summary) = failing_run_plotted("figures-report");
    let report = figures.join(shoal::plot::REPORT);
    let profile = temp_dir("figures-chromium-profile");
    let out = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--enable-logging=stderr", "--v=0"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(["--virtual-time-budget=10000", "--dump-dom"])
        .arg(format!("file://{}", report.canonicalize().expect("path").display()))
        .output()
        .expect("chromium");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let dom = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    // No script error on the page.
    assert!(!err.contains("Uncaught"), "{err}");
    // The page's own check ran: every figure decoded (loaded / all), none broken.
    let figures = dom.matches("class=\"figure\"").count();
    assert!(figures >= 7, "{figures} figures on the page");
    assert!(dom.contains(&format!("data-figures=\"{figures}/{figures}\"")), "not every figure loaded");
    assert_eq!(dom.matches("data-state=\"loaded\"").count(), figures);
    assert!(!dom.contains("<p class=\"missing\""), "a figure is missing");
    // The verdict, and every violation in the table.
    assert!(dom.contains(">FAIL<"), "no verdict");
    let n = summary["violations"].as_array().expect("violations").len();
    assert!(dom.contains(&format!("Violations: {n}")));
    for id in ["fig-clearance", "fig-separation", "fig-spread", "fig-attitude", "fig-saturation"] {
        assert!(dom.contains(&format!("id=\"{id}\"")), "{id} missing");
    }
}
