//! The `shoal` binary as a user drives it: exit codes, run directory, schema, JUnit.

use crate::util::{root, shoal, temp_dir, write};

#[test]
fn committed_schema_matches_what_shoal_schema_prints() {
    for (args, file) in [(vec!["schema"], "scenario.schema.json"), (vec!["schema", "--model"], "model.schema.json")] {
        let out = shoal().args(&args).output().expect("run shoal");
        assert!(out.status.success());
        let committed = std::fs::read_to_string(root().join("schema").join(file)).expect("schema file");
        assert!(
            String::from_utf8_lossy(&out.stdout) == committed,
            "schema/{file} is stale: regenerate with `cargo run -- {}`",
            args.join(" ")
        );
        let json: serde_json::Value = serde_json::from_str(&committed).expect("schema is JSON");
        assert_eq!(json["additionalProperties"], false, "unknown keys are rejected");
    }
}

#[test]
fn shipped_scenarios_point_at_the_schema() {
    for e in std::fs::read_dir(root().join("scenarios")).expect("dir").flatten() {
        let text = std::fs::read_to_string(e.path()).expect("read");
        assert!(
            text.starts_with("#:schema ../schema/scenario.schema.json\n"),
            "{} must start with the #:schema line",
            e.path().display()
        );
    }
}

#[test]
fn run_without_a_scenario_runs_the_builtin_flagship_on_the_rigid_plant() {
    let dir = temp_dir("cli-builtin");
    let out = shoal().current_dir(&dir).args(["run", "--quiet"]).output().expect("run shoal");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("runs/fleet-5-bluerov2-hull-aware/summary.json")).expect("summary"),
    )
    .expect("json");
    assert_eq!(summary["scenario"], "fleet-5-bluerov2-hull-aware");
    assert_eq!(summary["plant"], "rigid");
    // The hull-aware flagship passes: no hull touches anything, and it gathers.
    assert_eq!(summary["verdict"], "pass", "{}", summary["violations"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty(), "--quiet prints nothing");
    // Without --quiet it says where the failing twin is.
    let loud = shoal().current_dir(&dir).args(["run"]).output().expect("run shoal");
    assert!(String::from_utf8_lossy(&loud.stdout).contains("scenarios/fleet-5-bluerov2.toml"));
    for key in [
        "seed",
        "duration_s",
        "steps",
        "wall_s",
        "consensus",
        "obstacles",
        "violations",
        "saturation_fraction",
        "rigid",
    ] {
        assert!(!summary[key].is_null(), "summary lacks {key}");
    }
    assert!(summary["certificate"].is_null(), "the certificate is an ideal-plant figure");
    let traj =
        std::fs::read_to_string(dir.join("runs/fleet-5-bluerov2-hull-aware/trajectory.csv")).expect("trajectory");
    assert!(traj.starts_with(&shoal::sim::TRAJECTORY_COLUMNS.join(",")));
}

#[test]
fn the_paper_scenario_on_the_rigid_plant_is_refused_naming_the_models() {
    let out = shoal()
        .args(["run", "--plant", "rigid", "--quiet"])
        .arg(root().join("scenarios/paper-5-2.toml"))
        .output()
        .expect("run shoal");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("vehicles[0].model") && err.contains("rigid-body"), "{err}");
}

/// `tests/junit/read_report.py` on `report`: the XSD's verdict, then junitparser's reading.
fn read_junit(report: &std::path::Path) -> Result<serde_json::Value, String> {
    let out = std::process::Command::new(std::env::var("SHOAL_PYTHON").unwrap_or_else(|_| "python3".into()))
        .arg(root().join("tests/junit/read_report.py"))
        .arg(report)
        .output()
        .expect("python3 (pip install -r tests/requirements.txt; .ci/run does it)");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("ModuleNotFoundError"), "pip install -r tests/requirements.txt: {err}");
    if !out.status.success() {
        return Err(err);
    }
    Ok(serde_json::from_slice(&out.stdout).expect("JSON"))
}

#[test]
fn check_exits_0_1_2_and_writes_junit() {
    let dir = temp_dir("cli-check");
    let paper = root().join("scenarios/paper-5-2.toml");
    let text = std::fs::read_to_string(&paper).expect("read");
    let coarse = text
        .replace("name = \"paper-5-2\"", "name = \"coarse-euler\"")
        .replace("integrator = \"dopri5\"\nrtol = 1e-10\natol = 1e-10", "integrator = \"euler\"\nstep-s = 0.1");
    let failing = write(&dir, "coarse.toml", &coarse);
    let bad = write(&dir, "bad.toml", &text.replace("w-p = 0.8", "w-p = -0.8"));
    // The point-protecting flagship: two hull entries, and a bound on them.
    let fleet = std::fs::read_to_string(root().join("scenarios/fleet-5-bluerov2.toml")).expect("read");
    let fleet = write(
        &dir,
        "fleet.toml",
        &(fleet
            .replace("\"../models/bluerov2-heavy.toml\"", &format!("{:?}", root().join("models/bluerov2-heavy.toml")))
            + "\n[assert]\nno-contacts = true\nmax-saturation-fraction = 0.05\n"),
    );

    let pass = shoal().args(["check", "--quiet"]).arg(&paper).output().expect("run");
    assert_eq!(pass.status.code(), Some(0));

    let junit = dir.join("report.xml");
    let out =
        shoal().arg("check").arg(&paper).arg(&failing).arg(&fleet).arg("--junit").arg(&junit).output().expect("run");
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stdout));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("coarse-euler") && table.contains("fail"), "{table}");
    let r = read_junit(&junit).expect("the report matches tests/junit/junit.xsd");
    let names: Vec<&String> = r.as_object().expect("suites").keys().collect();
    assert_eq!(names.len(), 3, "one testsuite per scenario: {names:?}");
    let checks = ["violations.point", "violations.hull", "violations.contact", "violations.diverged", "run"];

    // The pass: one testcase per check, none failed, the measured clearance as a property.
    let p = &r["paper-5-2"];
    assert_eq!((p["tests"].as_u64(), p["failures"].as_u64(), p["errors"].as_u64()), (Some(5), Some(0), Some(0)), "{p}");
    for c in checks {
        assert_eq!(p["cases"][c]["result"], "pass", "{c}: {p}");
        assert_eq!(p["cases"][c]["classname"], "paper-5-2");
    }
    assert_eq!(p["file"], paper.display().to_string());
    assert_eq!(p["properties"]["verdict"], "pass");
    let clearance: f64 =
        p["properties"]["min_point_clearance_m"].as_str().and_then(|v| v.parse().ok()).expect("a number");
    assert!((clearance - 0.2497).abs() < 1e-3, "{clearance}");

    // The coarse Euler step jumps auv1 into obstacle 3's zone at its 6th step (as in
    // must-fail-coarse-euler.toml): the point check fails saying who, where, when and what.
    let c = &r["coarse-euler"];
    assert_eq!(c["failures"].as_u64(), Some(1), "{c}");
    let point = &c["cases"]["violations.point"];
    assert_eq!((&point["result"], &point["type"]), (&serde_json::json!("failure"), &serde_json::json!("point")));
    let msg = point["message"].as_str().expect("message");
    assert!(msg.starts_with("1 point entry, auv1 in obstacle-3 at "), "{msg}");
    let t: f64 = c["properties"]["violations.point.first_t_s"].as_str().and_then(|t| t.parse().ok()).expect("a time");
    assert!((t - 0.6).abs() <= 0.1 + 1e-9, "{t}");
    assert_eq!(c["properties"]["violations.point.count"], "1");
    let text = point["text"].as_str().expect("text");
    assert!(text.contains("the reference point of auv1 entered the collision zone of obstacle-3"), "{text}");
    assert_eq!(c["cases"]["violations.hull"]["result"], "pass");

    // Two hull entries are one failed testcase (today's reports put each in its own <failure> of
    // one testcase), each bound its own testcase with the measured value beside the bound.
    let f = &r["fleet-5-bluerov2"];
    let hull = &f["cases"]["violations.hull"];
    assert_eq!(hull["message"], "2 hull entries, first auv1 in obstacle-3 at 12.69 s", "{f}");
    assert_eq!(hull["text"].as_str().map(|t| t.lines().count()), Some(2), "{hull}");
    let bound = &f["cases"]["assert.no-contacts"];
    assert_eq!(bound["result"], "failure");
    assert!(bound["message"].as_str().is_some_and(|m| m.contains("measured 2, bound 0")), "{bound}");
    assert_eq!(f["properties"]["assert.no-contacts.measured"], "2");
    assert_eq!(f["cases"]["assert.max-saturation-fraction"]["result"], "pass", "{f}");
    assert_eq!((f["tests"].as_u64(), f["failures"].as_u64()), (Some(7), Some(2)), "{f}");

    // Bad input is an error, in the report too; the others still run.
    let out = shoal().arg("check").arg(&paper).arg(&bad).arg("--junit").arg(&junit).output().expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("law.w-p"));
    let r = read_junit(&junit).expect("the report matches tests/junit/junit.xsd");
    let e = &r[bad.display().to_string()];
    assert_eq!((e["errors"].as_u64(), &e["cases"]["run"]["result"]), (Some(1), &serde_json::json!("error")), "{e}");
    assert!(e["cases"]["run"]["message"].as_str().is_some_and(|m| m.contains("law.w-p")), "{e}");
    assert_eq!(r["paper-5-2"]["failures"].as_u64(), Some(0));

    // The schema is a real check: a testcase with two failures, as shoal wrote them before,
    // is rejected.
    let old = write(
        &dir,
        "old.xml",
        r#"<?xml version="1.0" encoding="UTF-8"?>
<testsuites><testsuite name="shoal check" tests="1" failures="1" errors="0">
<testcase classname="shoal" name="x" file="x.toml" time="0.1">
<failure message="a" type="hull">a</failure><failure message="b" type="hull">b</failure>
</testcase></testsuite></testsuites>
"#,
    );
    let why = read_junit(&old).expect_err("two failures in one testcase are not JUnit");
    assert!(why.contains("junit.xsd"), "{why}");
}

#[test]
fn validate_reports_file_key_and_reason_and_exits_2() {
    let dir = temp_dir("cli-validate");
    let text = std::fs::read_to_string(root().join("scenarios/paper-5-1.toml")).expect("read");
    let bad = write(&dir, "typo.toml", &text.replace("w-c = 4.0", "w-c = 4.0\nwc = 3.0"));
    let out = shoal().arg("validate").arg(&bad).output().expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("typo.toml:") && err.contains("law.wc") && err.contains("unknown field"), "{err}");
    let ok = shoal().arg("validate").arg(root().join("scenarios/paper-5-1.toml")).output().expect("run");
    assert_eq!(ok.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("ok (5 vehicles, 5 edges, 1 obstacles)"));
    let missing = shoal().args(["run", "/nonexistent/scenario.toml", "--quiet"]).output().expect("run");
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/scenario.toml"));
}

#[test]
fn compare_runs_both_plants_and_reports_the_deviation() {
    let dir = temp_dir("cli-compare");
    let out = shoal()
        .arg("compare")
        .arg(root().join("scenarios/fleet-5-bluerov2.toml"))
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).expect("compare.json")).expect("json");
    assert_eq!(c["ideal"]["plant"], "ideal");
    assert_eq!(c["rigid"]["plant"], "rigid");
    let (max, rms) = (c["max_deviation_m"].as_f64().expect("max"), c["rms_deviation_m"].as_f64().expect("rms"));
    // The speed-limited BlueROV2s lag far behind the 18 m/s the ideal vehicles fly at first.
    assert!(max > 5.0 && rms > 1.0 && rms <= max, "max {max}, rms {rms}");
    assert!(c["samples"].as_u64().expect("samples") > 100);
    assert!(c["rigid"]["thruster_energy_j"].as_f64().expect("energy") > 0.0);
    assert!(c["ideal"]["thruster_energy_j"].is_null());
    assert!(dir.join("ideal/summary.json").exists() && dir.join("rigid/trajectory.csv").exists());
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("consensus point shift") && table.contains("time to consensus"), "{table}");
}

#[test]
fn assertions_are_evaluated_beside_their_measurements_and_reach_junit() {
    let dir = temp_dir("cli-assert");
    let text = std::fs::read_to_string(root().join("scenarios/paper-5-2.toml")).expect("read");
    // Paper 5.2 gathers by ~24 s with clearances ~0.25 m: the first two bounds hold, the third
    // (an impossible 10 s consensus) fails.
    let asserted = format!(
        "{text}\n[assert]\nmin-point-clearance-m = 0.2\nmax-final-spread-m = 1e-6\nmax-time-to-consensus-s = 10.0\n"
    )
    .replace("name = \"paper-5-2\"", "name = \"asserted\"");
    let file = write(&dir, "asserted.toml", &asserted);
    let junit = dir.join("report.xml");
    let out = shoal().arg("check").arg(&file).arg("--junit").arg(&junit).output().expect("run");
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(String::from_utf8_lossy(&out.stdout).contains("assert max-time-to-consensus-s failed"));
    let xml = std::fs::read_to_string(&junit).expect("junit");
    assert_eq!(xml.matches("type=\"assertion\"").count(), 1, "{xml}");
    assert!(xml.contains("assert max-time-to-consensus-s failed: measured 24.26"), "{xml}");
    assert_eq!(
        xml.matches("classname=\"asserted\" name=\"assert.").count(),
        3,
        "a testcase per bound, the held ones too: {xml}"
    );
    // The summary carries every bound with its measured value.
    let run_dir = dir.join("run");
    let status = shoal().args(["run", "--quiet"]).arg(&file).arg("--out").arg(&run_dir).status().expect("run");
    assert_eq!(status.code(), Some(1));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).expect("summary")).expect("json");
    let a = summary["assertions"].as_array().expect("assertions");
    assert_eq!(a.len(), 3);
    let by = |n: &str| a.iter().find(|x| x["name"] == n).expect(n).clone();
    assert_eq!(by("min-point-clearance-m")["pass"], true);
    assert!((by("min-point-clearance-m")["measured"].as_f64().expect("m") - 0.2497).abs() < 1e-3);
    assert_eq!(by("max-final-spread-m")["pass"], true);
    assert_eq!(by("max-time-to-consensus-s")["pass"], false);
    assert_eq!(summary["verdict"], "fail");
    assert!(summary["violations"].as_array().expect("v").is_empty(), "a failed bound, not a violation");
}

#[test]
fn sweep_runs_the_grid_times_the_seeds_into_one_csv_row_each_deterministically() {
    let dir = temp_dir("cli-sweep");
    let flagship = root().join("scenarios/fleet-5-bluerov2-hull-aware.toml");
    let sweep = |out: &std::path::Path| {
        shoal()
            .arg("sweep")
            .arg(&flagship)
            .args(["--set", "comms.model=\"acoustic\"", "--set", "comms.latency-s=0.1", "--set", "duration-s=30.0"])
            .args(["--param", "comms.period-s=0.5,4", "--param", "comms.loss=0.0,0.3", "--seeds", "2", "--quiet"])
            .arg("--out")
            .arg(out)
            .output()
            .expect("run")
    };
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    let out = sweep(&a);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(sweep(&b).status.code(), Some(0));
    let text = std::fs::read_to_string(&a).expect("csv");
    assert_eq!(text, std::fs::read_to_string(&b).expect("csv"), "same sweep, same bytes (whatever the thread timing)");
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let head: Vec<String> = r.headers().expect("header").iter().map(String::from).collect();
    assert_eq!(&head[..4], ["comms.period-s", "comms.loss", "seed", "verdict"]);
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.expect("row")).collect();
    assert_eq!(rows.len(), 2 * 2 * 2, "points × seeds");
    let col = |name: &str| head.iter().position(|h| h == name).expect(name);
    let cells: Vec<(String, String, String)> =
        rows.iter().map(|x| (x[0].to_string(), x[1].to_string(), x[2].to_string())).collect();
    assert_eq!(cells[0], ("0.5".into(), "0.0".into(), "0".into()));
    assert_eq!(cells[3], ("0.5".into(), "0.3".into(), "1".into()), "the last axis, then the seed, vary fastest");
    assert_eq!(cells[7], ("4".into(), "0.3".into(), "1".into()), "values as given");
    for x in &rows {
        let loss: f64 = x[col("comms_loss_fraction")].parse().expect("measured loss");
        let asked: f64 = x[1].parse().expect("loss");
        assert!((loss - asked).abs() < 0.2, "{x:?}");
        let age: f64 = x[col("comms_max_age_s")].parse().expect("age");
        let period: f64 = x[0].parse().expect("period");
        assert!(age >= period * 0.5, "{x:?}");
    }
    // Seeds matter with loss: the two seeds of a lossy point differ.
    assert_ne!(rows[2][col("comms_loss_fraction")], rows[3][col("comms_loss_fraction")]);
    // A bad value is refused before anything runs, naming its key.
    let bad = shoal()
        .arg("sweep")
        .arg(&flagship)
        .args([
            "--set",
            "comms.model=\"acoustic\"",
            "--set",
            "comms.period-s=1",
            "--param",
            "comms.loss=0.1,1.5",
            "--quiet",
            "--out",
        ])
        .arg(dir.join("bad.csv"))
        .output()
        .expect("run");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("comms.loss"), "{}", String::from_utf8_lossy(&bad.stderr));
    assert!(!dir.join("bad.csv").exists());
}

#[test]
fn plot_writes_every_figure_for_the_paper_scenarios_and_each_svg_parses() {
    for name in ["paper-5-1", "paper-5-2"] {
        let dir = temp_dir(&format!("plot-{name}"));
        let run = shoal()
            .args(["run", &format!("{}/scenarios/{name}.toml", root().display()), "--quiet", "--out"])
            .arg(&dir)
            .output()
            .expect("run");
        assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
        let out = shoal().arg("plot").arg(&dir).output().expect("plot");
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        // The ideal plant has its certificate and no attitude or thrusters.
        let figures = dir.join("figures");
        for f in shoal::plot::FIGURES.iter().chain(&shoal::plot::CERTIFICATE_FIGURES) {
            let path = figures.join(format!("{f}.svg"));
            let svg = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(doc.root_element().tag_name().name(), "svg");
            // Something was drawn: lines (polylines/paths) beyond the frame.
            let lines = doc.descendants().filter(|n| n.has_tag_name("polyline") || n.has_tag_name("path")).count();
            assert!(lines >= 5, "{}: {lines} lines", path.display());
            // Every vehicle is named in the legend by its id alone.
            let texts: Vec<&str> = doc.descendants().filter_map(|n| n.text()).map(str::trim).collect();
            if *f != "spread" && *f != "lyapunov" {
                for id in ["auv1", "auv5"] {
                    assert!(texts.contains(&id), "{}: no legend entry {id}: {texts:?}", path.display());
                }
            }
            let png = std::fs::read(path.with_extension("png")).expect("the PNG beside it");
            assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000, "{}", path.display());
        }
        for f in shoal::plot::RIGID_FIGURES {
            assert!(!figures.join(format!("{f}.svg")).exists(), "{f} drawn for the ideal plant");
        }
        assert!(figures.join(shoal::plot::REPORT).exists());
    }
    // A compare directory is drawn overlaid; a directory without a run is bad input.
    let dir = temp_dir("plot-compare");
    let c = shoal().args(["compare", "--out"]).arg(&dir).output().expect("compare");
    assert_eq!(c.status.code(), Some(0), "{}", String::from_utf8_lossy(&c.stderr));
    assert_eq!(shoal().arg("plot").arg(&dir).output().expect("plot").status.code(), Some(0));
    assert!(dir.join("figures/xy.svg").exists());
    let empty = temp_dir("plot-empty");
    let bad = shoal().arg("plot").arg(&empty).output().expect("plot");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("trajectory.csv"));
}

#[test]
fn the_mcap_log_reads_back_with_one_transform_per_vehicle_per_recorded_tick() {
    let path = root().join("scenarios/fleet-5-bluerov2-hull-aware.toml");
    let text = std::fs::read_to_string(&path)
        .expect("read")
        .replace("[output]\nrate-hz = 10.0", "[output]\nrate-hz = 10.0\nmcap = true");
    let s = shoal::Scenario::from_toml_str(&text, &path).expect("valid");
    assert!(s.output_mcap);
    let dir = temp_dir("mcap");
    shoal::run(&s, shoal::RunOptions { out_dir: Some(dir.clone()), ..Default::default() }).expect("run");
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let rows: Vec<Vec<String>> = csv.lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect();
    let samples = rows.len() / s.vehicles.len();
    assert!(samples > 100 && rows.len().is_multiple_of(s.vehicles.len()));
    let bytes = std::fs::read(dir.join("trajectory.mcap")).expect("mcap");
    let (mut tf, mut scene) = (Vec::new(), 0usize);
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a message");
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
        match m.channel.topic.as_str() {
            "/tf" => {
                assert_eq!(m.channel.schema.as_ref().map(|s| s.name.as_str()), Some("foxglove.FrameTransform"));
                tf.push((m.log_time, v));
            }
            "/scene" => {
                assert_eq!(m.channel.schema.as_ref().map(|s| s.name.as_str()), Some("foxglove.SceneUpdate"));
                let entities = v["entities"].as_array().expect("entities");
                assert_eq!(entities.len(), s.vehicles.len() + s.obstacles.len(), "every vehicle and obstacle");
                scene += 1;
            }
            other => panic!("unexpected topic {other}"),
        }
    }
    assert_eq!(tf.len(), rows.len(), "one transform per vehicle per recorded tick");
    assert_eq!(scene, samples, "one scene per recorded tick");
    // The transforms are the CSV's poses, stamped with simulated time.
    for ((ns, v), row) in tf.iter().zip(&rows) {
        let t: f64 = row[0].parse().expect("t");
        assert_eq!(*ns, (t * 1e9).round() as u64);
        assert_eq!(v["child_frame_id"], row[1].as_str());
        let x: f64 = row[2].parse().expect("x");
        // (serde_json parses floats to within an ulp unless built with float_roundtrip.)
        let got = v["translation"]["x"].as_f64().expect("x");
        assert!((got - x).abs() <= 1e-12 * x.abs().max(1.0), "{got} vs {x}");
    }
}

#[test]
fn sweep_plot_draws_an_svg_a_png_or_a_pdf_by_its_extension() {
    let dir = temp_dir("cli-sweep-plot");
    let sweep = |csv: &str, plot: &str| {
        shoal()
            .arg("sweep")
            .arg(root().join("scenarios/paper-5-2.toml"))
            .args(["--param", "law.w-p=0.8,1.0", "--quiet", "--out"])
            .arg(dir.join(csv))
            .arg("--plot")
            .arg(dir.join(plot))
            .output()
            .expect("run")
    };
    let out = sweep("w.csv", "w.svg");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.join("w.svg")).expect("svg");
    let doc = roxmltree::Document::parse(&text).expect("the SVG parses");
    assert!(doc.descendants().any(|n| n.has_tag_name("text")), "the figure has its labels");
    // A .png is a PNG (it was SVG text in a file named .png), and decodes at the figure's size.
    let out = sweep("p.csv", "w.png");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let file = std::fs::File::open(dir.join("w.png")).expect("png");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("a PNG");
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).expect("its pixels");
    assert_eq!((info.width, info.height), (900, 700));
    assert!(pixels.iter().any(|&b| b < 128), "something is drawn on the white");
    // A .pdf is a PDF; any other extension is bad input, before anything runs.
    let out = sweep("d.csv", "w.pdf");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::read(dir.join("w.pdf")).expect("pdf").starts_with(b"%PDF-"));
    let out = sweep("x.csv", "w.jpeg");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--plot") && err.contains(".svg, .png or .pdf"), "{err}");
    assert!(!dir.join("x.csv").exists(), "nothing ran");
}

#[test]
fn model_characterises_a_vehicle_against_its_closed_forms() {
    let out =
        shoal().args(["model", "models/bluerov2-heavy.toml", "--json"]).current_dir(root()).output().expect("model");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!((r["thrusters"].as_u64(), r["rank"].as_u64()), (Some(8), Some(6)));
    // Surge: the four vectored thrusters at 45°, the rear pair reverse-limited at 28.64 N.
    let surge = 4.0 * 28.64 * std::f64::consts::FRAC_1_SQRT_2;
    let got = r["limits"][0]["positive"].as_f64().expect("surge limit");
    assert!((got - surge).abs() < 1e-9, "{got} vs {surge}");
    // Terminal surge speed: X_u U + X_u|u| U² = F_max with X_u = 13.7, X_u|u| = 141.
    let u = r["terminal_speeds"][0]["positive"].as_f64().expect("terminal speed");
    assert!((13.7 * u + 141.0 * u * u - surge).abs() < 1e-9 && (u - 0.711).abs() < 1e-3, "{u}");
    // Net buoyancy ρ g ∇ − m g in sea water (1025 kg/m³).
    let net = r["net_buoyancy_n"].as_f64().expect("buoyancy");
    assert!((net - (1025.0 * 9.81 * 0.0134 - 13.5 * 9.81)).abs() < 1e-9);
    // The model promises a velocity step settles within 3 s to 2 %.
    let steps = r["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), 6);
    assert!(steps[..3].iter().all(|s| s["settling_s"].as_f64().is_some_and(|t| t <= 3.0)), "{steps:?}");
}

#[test]
fn a_layout_without_pitch_authority_is_accepted_only_when_buoyancy_holds_pitch() {
    let dir = temp_dir("model-pitch");
    let bad = root().join("tests/bad/models/pitch-held-by-nothing.toml");
    let text = std::fs::read_to_string(&bad).expect("bad model");
    // The same six thrusters with the centre of buoyancy 1 cm above the CG.
    let held = write(
        &dir,
        "held.toml",
        &text.replace("centre-of-buoyancy-m = [0.0, 0.0, 0.0]", "centre-of-buoyancy-m = [0.0, 0.0, 0.01]"),
    );
    let out = shoal().arg("model").arg(&held).arg("--json").output().expect("model");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(r["rank"].as_u64(), Some(5));
    assert_eq!(r["limits"][4]["axis"], "pitch");
    assert_eq!(r["limits"][4]["actuated"], false);
    assert!(r["pitch_restoring_rad_s"].as_f64().is_some_and(|w| w > 0.0));
    let out = shoal().arg("model").arg(&bad).output().expect("model");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("thrusters: the thrusters cannot produce a pitch moment"), "{err}");
    // `shoal validate` takes model files too.
    let out = shoal().arg("validate").arg(&held).arg(root().join("models/station.toml")).output().expect("validate");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("ok (vehicle model \"pitch-held-by-nothing\", 6 thrusters"));
}

/// A long rigid run (it never stops on its own within the test), started in `dir`.
fn long_run(dir: &std::path::Path) -> std::process::Child {
    let text = std::fs::read_to_string(root().join("scenarios/fleet-5-bluerov2-hull-aware.toml")).expect("flagship");
    let text = text
        .replace("duration-s = 240.0", "duration-s = 20000.0")
        .replace("stop = true", "stop = false")
        .replace("../models/", &format!("{}/models/", root().display()));
    let scenario = write(dir, "long.toml", &text);
    let child = shoal()
        .arg("run")
        .arg(&scenario)
        .args(["--quiet", "--out"])
        .arg(dir)
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("run");
    // Wait for rows and a checkpoint past t = 0.
    let start = std::time::Instant::now();
    while start.elapsed() < std::time::Duration::from_secs(60) {
        let rows = std::fs::metadata(dir.join("trajectory.csv")).map_or(0, |m| m.len());
        let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap_or_default();
        if rows > 100_000 && !summary.contains("still running at t = 0 s") && summary.contains("still running") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child
}

#[test]
fn sigterm_and_sighup_stop_a_run_as_ctrl_c_does_and_sigkill_leaves_whole_rows() {
    for signal in ["TERM", "HUP"] {
        let dir = temp_dir(&format!("signal-{signal}"));
        let child = long_run(&dir);
        let sent = std::process::Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status();
        assert!(sent.expect("kill").success());
        let out = child.wait_with_output().expect("wait");
        assert_eq!(out.status.code(), Some(130), "SIG{signal}: exit {:?}", out.status);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("json");
        assert_eq!(summary["verdict"], "interrupted", "SIG{signal}");
        let reason = summary["stop_reason"].as_str().expect("reason");
        assert!(reason.contains(&format!("SIG{signal}")), "{reason}");
        assert!(summary["duration_s"].as_f64().expect("duration") > 0.0);
        let traj = std::fs::read(dir.join("trajectory.csv")).expect("trajectory");
        assert_eq!(traj.last(), Some(&b'\n'), "the last row is whole");
    }
    // SIGKILL cannot be handled: what is on disk is whole rows and the last checkpoint.
    let dir = temp_dir("signal-KILL");
    let mut child = long_run(&dir);
    child.kill().expect("SIGKILL");
    child.wait().expect("wait");
    let traj = std::fs::read(dir.join("trajectory.csv")).expect("trajectory");
    assert_eq!(traj.last(), Some(&b'\n'), "SIGKILL left a torn row");
    let rows = shoal::sim::TrajectoryReader::open(&dir.join("trajectory.csv")).expect("open");
    assert!(!rows.torn_tail());
    assert!(rows.read_all().expect("every row reads").len() > 100);
}

#[test]
fn plot_reads_a_trajectory_whose_last_line_a_killed_writer_tore() {
    let dir = temp_dir("torn-plot");
    let run = dir.join("run");
    let st =
        shoal().args(["run", "scenarios/paper-5-1.toml", "--quiet", "--out"]).arg(&run).current_dir(root()).status();
    assert_eq!(st.expect("run").code(), Some(0));
    let mut traj = std::fs::read_to_string(run.join("trajectory.csv")).expect("trajectory");
    traj.push_str("80.1,auv1,15.59,18.8");
    std::fs::write(run.join("trajectory.csv"), traj).expect("tear it");
    let out = shoal().arg("plot").arg(&run).output().expect("plot");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("its last line is incomplete"));
}

#[test]
fn a_sweep_of_zero_seeds_is_bad_input() {
    let out = shoal()
        .args(["sweep", "scenarios/paper-5-1.toml", "--param", "law.w-p=0.5", "--seeds", "0", "--quiet"])
        .current_dir(root())
        .output()
        .expect("sweep");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seeds"));
}

#[test]
fn the_printout_and_the_check_table_say_why_with_hull_clearances_and_rounded_times() {
    // On a0dfcbd: "verdict fail — consensus: …" (the stop reason, not why), "min point clearance
    // 0.283018 m" for an obstacle a hull had entered, "worst clearance" of points in the table,
    // and times such as 50.105000000000004.
    let flagship = root().join("scenarios/fleet-5-bluerov2.toml");
    let out = shoal().arg("run").arg(&flagship).arg("--out").arg(temp_dir("cli-why")).output().expect("run");
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    let line = |start: &str| {
        text.lines().find(|l| l.starts_with(start)).unwrap_or_else(|| panic!("no `{start}` line:\n{text}"))
    };
    assert!(line("verdict ").ends_with("fail — 2 hull entries, first auv1 in obstacle-3 at 12.69 s"), "{text}");
    assert!(line("stopped ").contains("consensus: spread stayed under"), "{text}");
    for o in ["obstacle-1", "obstacle-3"] {
        let l = line(&format!("obstacle   {o}"));
        assert!(l.contains("hull clearance -0.000") && l.contains("point clearance 0."), "{l}");
    }
    assert!(line("closest ").starts_with("closest    auv1 and auv5, 0.18"), "{text}");
    for noise in ["000000000", "999999999"] {
        assert!(!text.contains(noise), "float noise `{noise}` in the printout:\n{text}");
    }
    let out = shoal().arg("check").arg(&flagship).output().expect("check");
    let table = String::from_utf8_lossy(&out.stdout);
    let mut rows = table.lines();
    let header = rows.next().expect("header");
    assert!(header.contains("hull clearance") && header.contains("point clearance") && header.contains("closest pair"));
    let row = rows.next().expect("row");
    assert!(row.contains("-0.0007 m") && row.contains("0.2830 m") && row.contains("2 hull entries"), "{table}");
}

#[test]
fn a_sweep_row_names_its_violation_classes_failed_bounds_and_closest_pair() {
    // On a0dfcbd the CSV had the first violation only, no failed bound, and an empty
    // closest_hull_pair_m without `[safety] min-separation-m`.
    let dir = temp_dir("cli-sweep-why");
    let text = std::fs::read_to_string(root().join("scenarios/fleet-5-bluerov2.toml"))
        .expect("read")
        .replace("[consensus]", "[assert]\nno-contacts = true\nno-vehicle-contacts = true\n\n[consensus]")
        .replace("../models/", &format!("{}/models/", root().display()));
    let file = write(&dir, "why.toml", &text);
    let csv_path = dir.join("why.csv");
    let out = shoal()
        .arg("sweep")
        .arg(&file)
        .args(["--param", "duration-s=30", "--quiet", "--out"])
        .arg(&csv_path)
        .output()
        .expect("sweep");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv_path).expect("csv");
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let head: Vec<String> = r.headers().expect("header").iter().map(String::from).collect();
    let row = r.records().next().expect("a row").expect("row");
    let cell = |name: &str| row[head.iter().position(|h| h == name).expect(name)].to_string();
    assert_eq!(cell("verdict"), "fail");
    assert_eq!(cell("violation_kinds"), "hull:2");
    assert_eq!(cell("failed_asserts"), "no-contacts");
    let closest: f64 = cell("closest_hull_pair_m").parse().expect("a closest pair");
    assert!(closest > 0.5 && closest < 5.0, "{closest} (1.89 m by t = 30 s)");
}

#[test]
fn a_closed_stdout_ends_the_printout_quietly_not_with_a_panic() {
    // `shoal run … | head -1`: the reader goes before the printout ends (println! panicked).
    let dir = temp_dir("cli-pipe");
    let mut child = shoal()
        .arg("run")
        .arg(root().join("scenarios/paper-5-2.toml"))
        .arg("--out")
        .arg(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(141), "128 + SIGPIPE: {err}");
    // The run's files are complete: the printout comes last.
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("JSON");
    assert_eq!(s["verdict"], "pass");
}
