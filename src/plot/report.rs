//! `report.html`: one page to attach to a review — the verdict, the summary table, the
//! violations and the key figures, with the figures inside the file (data: URLs), so the page
//! is one file that opens anywhere without a network.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use serde_json::Value;

use super::PlotError;

/// The report's file name in the figures folder.
pub const REPORT: &str = "report.html";

/// The figures on the page, in order, with their captions (those the run has).
const KEY_FIGURES: [(&str, &str); 9] = [
    (
        "xy",
        "The fleet from above: tracks, hulls at the start and the end, obstacles' collision spheres and reaction zones.",
    ),
    (
        "clearance",
        "Hull clearance to the obstacles the fleet came closest to (point clearance dashed), with contact, the asserted bounds and every violation marked.",
    ),
    ("separation", "Each vehicle's distance to the closest other hull, with the minimum separation and contact."),
    ("spread", "The fleet's spread against the consensus tolerance (log scale)."),
    ("formation-error", "Each vehicle's distance from its place in the formation."),
    ("attitude", "Roll and pitch per vehicle."),
    ("saturation", "Thruster saturation per vehicle."),
    ("lyapunov", "The certificate: V(t) and h(t) of the law."),
    ("yz", "The fleet from the side."),
];

/// HTML-escaped text.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn num(v: &Value, unit: &str) -> String {
    if let Some(n) = v.as_u64().or_else(|| v.as_i64().map(|i| i.unsigned_abs())).filter(|_| v.is_i64() || v.is_u64()) {
        // Integers (seeds, counts) whole, never as 1.2e8.
        let sign = if v.as_i64().is_some_and(|i| i < 0) { "-" } else { "" };
        return format!("{sign}{n} {unit}").trim_end().to_string();
    }
    match v.as_f64() {
        Some(x) if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-3) => format!("{x:.3e} {unit}"),
        Some(x) => format!("{} {unit}", (x * 1e3).round() / 1e3),
        None if v.is_null() => "—".into(),
        None => esc(&v.to_string()),
    }
}

/// Writes `report.html` into `out` from the summary and the figures just written.
pub(crate) fn write(out: &Path, summary: &Value, figures: &[PathBuf], compare: bool) -> Result<PathBuf, PlotError> {
    let path = out.join(REPORT);
    let html = page(summary, figures, compare);
    std::fs::write(&path, html).map_err(|source| PlotError::Write { path: path.clone(), source })?;
    Ok(path)
}

fn page(s: &Value, figures: &[PathBuf], compare: bool) -> String {
    let name = s["scenario"].as_str().unwrap_or("run");
    let verdict = s["verdict"].as_str().unwrap_or("unknown");
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>shoal: {n} — {v}</title>\n<style>\n\
         body{{font-family:'DejaVu Sans',Arial,sans-serif;max-width:1200px;margin:1.5em auto;padding:0 1em;color:#222}}\n\
         h1{{font-size:1.5em}} table{{border-collapse:collapse;margin:0.5em 0}}\n\
         td,th{{border:1px solid #ccc;padding:0.25em 0.6em;text-align:left;font-size:0.92em}} th{{background:#f3f3f3}}\n\
         .verdict{{display:inline-block;padding:0.2em 0.8em;border-radius:0.3em;color:#fff;font-weight:bold}}\n\
         .pass{{background:#2e7d32}} .fail{{background:#c62828}} .interrupted,.unknown{{background:#ef6c00}}\n\
         figure{{margin:1.2em 0}} figure img{{max-width:100%;border:1px solid #ddd}} figcaption{{font-size:0.9em;color:#444}}\n\
         .missing{{color:#c62828;font-weight:bold}}\n</style></head>\n<body>\n",
        n = esc(name),
        v = esc(verdict)
    );
    let _ = writeln!(
        h,
        "<h1>{} <span class=\"verdict {}\" id=\"verdict\">{}</span></h1>",
        esc(name),
        esc(verdict),
        esc(&verdict.to_uppercase())
    );
    if compare {
        h.push_str(
            "<p>A comparison: the ideal plant dashed, the rigid plant solid; the table is the rigid run's.</p>\n",
        );
    }
    if let Some(d) = s["description"].as_str() {
        let _ = writeln!(h, "<p>{}</p>", esc(d));
    }
    // The summary table.
    let mut rows: Vec<(String, String)> = vec![
        (
            "plant / integrator".into(),
            format!("{} / {}", esc(s["plant"].as_str().unwrap_or("?")), esc(s["integrator"].as_str().unwrap_or("?"))),
        ),
        ("seed".into(), num(&s["seed"], "")),
        ("simulated".into(), format!("{} of {}", num(&s["duration_s"], "s"), num(&s["requested_duration_s"], "s"))),
        ("stop reason".into(), esc(s["stop_reason"].as_str().unwrap_or("?"))),
        (
            "vehicles / graph".into(),
            format!("{} / {}", num(&s["graph"]["vehicles"], ""), esc(s["graph"]["topology"].as_str().unwrap_or("?"))),
        ),
        ("time to consensus".into(), num(&s["consensus"]["time_to_consensus_s"], "s")),
        (
            "final spread (tolerance)".into(),
            format!("{} ({})", num(&s["consensus"]["spread_m"], "m"), num(&s["consensus"]["tolerance_m"], "m")),
        ),
        ("closest hull pair".into(), {
            let sep = &s["separation"];
            let pair = sep["closest_pair"]
                .as_array()
                .map(|p| p.iter().filter_map(Value::as_str).collect::<Vec<_>>().join(" – "));
            format!(
                "{} {} at {}",
                num(&sep["closest_m"], "m"),
                esc(&pair.unwrap_or_default()),
                num(&sep["closest_t_s"], "s")
            )
        }),
        ("largest command".into(), num(&s["max_command_m_s"], "m/s")),
        ("saturation fraction".into(), num(&s["saturation_fraction"], "")),
    ];
    if let Some(r) = s["rigid"].as_object() {
        rows.push(("law-level clipping".into(), num(&r["law_saturation_fraction"], "")));
        rows.push(("thruster energy".into(), num(&r["thruster_energy_j"], "J")));
    }
    h.push_str("<h2>Summary</h2>\n<table>\n");
    for (k, v) in &rows {
        let _ = writeln!(h, "<tr><th>{}</th><td>{v}</td></tr>", esc(k));
    }
    h.push_str("</table>\n");
    // Obstacles.
    if let Some(obs) = s["obstacles"].as_array().filter(|o| !o.is_empty()) {
        h.push_str("<h2>Obstacles</h2>\n<table><tr><th>obstacle</th><th>min hull clearance</th><th>vehicle, time</th><th>min point clearance</th><th>entries into the reaction zone</th></tr>\n");
        for o in obs {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{} at {}</td><td>{}</td><td>{}</td></tr>",
                esc(o["id"].as_str().unwrap_or("?")),
                num(&o["min_hull_clearance_m"], "m"),
                esc(o["min_hull_clearance_vehicle"].as_str().unwrap_or("—")),
                num(&o["min_hull_clearance_t_s"], "s"),
                num(&o["min_point_clearance_m"], "m"),
                num(&o["reaction_entries"], "")
            );
        }
        h.push_str("</table>\n");
    }
    // Assertions and violations.
    if let Some(a) = s["assertions"].as_array().filter(|a| !a.is_empty()) {
        h.push_str("<h2>Assertions</h2>\n<table><tr><th>bound</th><th>value</th><th>measured</th><th></th></tr>\n");
        for x in a {
            let ok = x["pass"].as_bool() == Some(true);
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td class=\"verdict {}\">{}</td></tr>",
                esc(x["name"].as_str().unwrap_or("?")),
                num(&x["bound"], ""),
                num(&x["measured"], ""),
                if ok { "pass" } else { "fail" },
                if ok { "held" } else { "broken" }
            );
        }
        h.push_str("</table>\n");
    }
    let v = s["violations"].as_array().map(Vec::as_slice).unwrap_or_default();
    let _ = writeln!(h, "<h2>Violations: {}</h2>", v.len());
    if !v.is_empty() {
        h.push_str(
            "<table id=\"violations\"><tr><th>t</th><th>kind</th><th>vehicle</th><th>other</th><th>depth</th></tr>\n",
        );
        for x in v.iter().take(50) {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                num(&x["t"], "s"),
                esc(x["kind"].as_str().unwrap_or("?")),
                esc(x["vehicle"].as_str().unwrap_or("?")),
                esc(x["obstacle"].as_str().unwrap_or("")),
                num(&x["depth_m"], "m")
            );
        }
        h.push_str("</table>\n");
        if v.len() > 50 {
            let _ = writeln!(h, "<p>… and {} more in summary.json.</p>", v.len() - 50);
        }
    }
    if let Some(w) = s["warnings"].as_array().filter(|w| !w.is_empty()) {
        h.push_str("<h2>Warnings</h2>\n<ul>\n");
        for x in w {
            let _ = writeln!(h, "<li>{}</li>", esc(x.as_str().unwrap_or("")));
        }
        h.push_str("</ul>\n");
    }
    // The figures, inside the page.
    h.push_str("<h2>Figures</h2>\n");
    for (stem, caption) in KEY_FIGURES {
        let pick = |ext: &str| {
            figures.iter().find(|p| {
                p.file_stem().and_then(|x| x.to_str()) == Some(stem)
                    && p.extension().and_then(|x| x.to_str()) == Some(ext)
            })
        };
        let (file, mime) = match (pick("png"), pick("svg")) {
            (Some(p), _) => (p, "image/png"),
            (None, Some(p)) => (p, "image/svg+xml"),
            (None, None) => continue,
        };
        let Ok(bytes) = std::fs::read(file) else {
            let _ = writeln!(h, "<p class=\"missing\">{stem}: its file could not be read back</p>");
            continue;
        };
        let data = base64::engine::general_purpose::STANDARD.encode(bytes);
        let _ = writeln!(
            h,
            "<figure id=\"fig-{stem}\"><img class=\"figure\" alt=\"{stem}\" src=\"data:{mime};base64,{data}\"><figcaption>{} ({})</figcaption></figure>",
            esc(caption),
            esc(&file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default())
        );
    }
    let _ = writeln!(
        h,
        "<p style=\"font-size:0.8em;color:#777\">shoal {} · summary.json and trajectory.csv are beside the figures' folder.</p>",
        esc(s["shoal_version"].as_str().unwrap_or("?"))
    );
    // Marks each figure loaded or broken (and says so on the page), and counts them on <body>.
    h.push_str(
        "<script>\nwindow.addEventListener('load', function () {\n  var figs = document.querySelectorAll('img.figure'), ok = 0;\n  \
         figs.forEach(function (img) {\n    var good = img.complete && img.naturalWidth > 0;\n    img.dataset.state = good ? 'loaded' : 'broken';\n    \
         if (good) { ok += 1; } else { var p = document.createElement('p'); p.className = 'missing'; p.textContent = img.alt + ': this figure did not load'; img.after(p); }\n  });\n  \
         document.body.dataset.figures = ok + '/' + figs.length;\n});\n</script>\n</body></html>\n",
    );
    h
}
