//! Bounded and exact input: what shoal refuses before it reads, builds or runs too much, and
//! the files it will not read. (Each case here was accepted, hung or exhausted memory before.)

use std::process::Command;

use crate::util::{root, shoal, temp_dir, write};

/// A scenario of `n` point vehicles on a line, with `topology`.
fn fleet(n: usize, topology: &str) -> String {
    let mut s = format!(
        "name = \"n{n}\"\nplant = \"ideal\"\nduration-s = 10.0\n\n[law]\nw-p = 0.8\nw-c = 4.0\n\n[graph]\n{topology}\n"
    );
    for i in 0..n {
        s += &format!("\n[[vehicles]]\nid = \"a{i}\"\nposition-m = [{i}.0, 0.0, 0.0]\n");
    }
    s
}

/// `shoal validate` on `path`: its exit code and stderr.
fn validate(path: &std::path::Path) -> (Option<i32>, String) {
    let out = shoal().arg("validate").arg(path).output().expect("shoal validate");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn fleets_and_graphs_beyond_their_bounds_are_refused_before_they_are_built() {
    let dir = temp_dir("input-sizes");
    // 10 001 vehicles: one more than a scenario may hold (84 000 in a complete graph aborted on
    // an 8 GiB allocation).
    let many = write(&dir, "many.toml", &fleet(10_001, "topology = \"ring\""));
    let (code, err) = validate(&many);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("vehicles: 10001 vehicles, more than the 10000 a scenario may have"), "{err}");
    // A complete graph of 1 415 vehicles has 1 000 405 edges, one graph's bound being 10^6; a
    // ring of as many is fine.
    let complete = write(&dir, "complete.toml", &fleet(1415, "topology = \"complete\""));
    let (code, err) = validate(&complete);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("graph: 1000405 edges over 1415 vehicles, more than the 1000000"), "{err}");
    let ring = write(&dir, "ring.toml", &fleet(1415, "topology = \"ring\""));
    let (code, err) = validate(&ring);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn only_regular_files_are_read_as_scenarios_models_or_meshes() {
    let dir = temp_dir("input-files");
    // Each of these hung (a FIFO) or grew until the kernel killed shoal (/dev/zero).
    let fifo = dir.join("fifo.toml");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(made.success());
    for (path, why) in [
        (fifo.as_path(), "not a regular file"),
        (std::path::Path::new("/dev/zero"), "not a regular file"),
        (dir.as_path(), "a directory, not a file"),
    ] {
        let (code, err) = validate(path);
        assert_eq!(code, Some(2), "{}: {err}", path.display());
        assert!(err.contains(&format!("{}: cannot read the scenario: it is {why}", path.display())), "{err}");
    }
    // A directory as a vehicle's model says so (it said "model file not found").
    let base = std::fs::read_to_string(root().join("tests/bad/bad-model-file.toml")).expect("base");
    let as_dir = write(&dir, "dir-model.toml", &base.replace("models/negative-radius.toml", "."));
    let (code, err) = validate(&as_dir);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("cannot read the model file: it is a directory, not a file"), "{err}");
    // A mesh that is a device.
    let model = std::fs::read_to_string(root().join("tests/bad/models/coplanar-mesh.toml")).expect("model");
    let mesh_key = model.lines().find(|l| l.starts_with("mesh")).expect("a mesh line").to_string();
    write(&dir, "zero-mesh.toml", &model.replace(&mesh_key, "mesh = \"/dev/zero\""));
    let with_mesh =
        write(&dir, "zero-mesh-scenario.toml", &base.replace("models/negative-radius.toml", "zero-mesh.toml"));
    let (code, err) = validate(&with_mesh);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("cannot read the mesh: it is not a regular file"), "{err}");
}

#[test]
fn a_bad_model_is_reported_once_naming_the_vehicle_that_uses_it() {
    let dir = temp_dir("input-model-once");
    let base = std::fs::read_to_string(root().join("tests/bad/bad-model-file.toml")).expect("base");
    // All three vehicles use the same invalid model.
    let model = format!("model = {:?}", root().join("tests/bad/models/negative-radius.toml"));
    let text = base
        .replace("model = \"models/negative-radius.toml\"\n", "")
        .replace("position-m = [0.0, 0.0, 0.0]\n", &format!("position-m = [0.0, 0.0, 0.0]\n{model}\n"))
        .replace("position-m = [10.0, 0.0, 0.0]\n", &format!("position-m = [10.0, 0.0, 0.0]\n{model}\n"))
        .replace("position-m = [0.0, 10.0, 0.0]\n", &format!("position-m = [0.0, 10.0, 0.0]\n{model}\n"));
    let f = write(&dir, "three.toml", &text);
    let (code, err) = validate(&f);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(err.matches("hull.radius-m").count(), 1, "the model's problem once, not once per vehicle: {err}");
    let first = err.lines().find(|l| l.contains("three.toml")).expect("a line naming the scenario");
    assert!(
        first.contains("vehicles[0].model") && first.contains("negative-radius.toml is not a valid model (1 problem"),
        "{err}"
    );
}

#[test]
fn a_sweep_grid_beyond_its_bound_is_refused_before_it_is_built() {
    let dir = temp_dir("input-sweep");
    let values: Vec<String> = (0..210).map(|i| format!("{}", 0.5 + 0.001 * i as f64)).collect();
    let values = values.join(",");
    let seeds: Vec<String> = (0..210).map(|i| i.to_string()).collect();
    let out = shoal()
        .arg("sweep")
        .arg(root().join("scenarios/paper-5-2.toml"))
        .args(["--param", &format!("law.w-p={values}"), "--param", &format!("law.w-c={values}")])
        .args(["--param", &format!("seed={}", seeds.join(","))])
        .arg("--out")
        .arg(dir.join("s.csv"))
        .output()
        .expect("sweep");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("the grid × seeds is 9261000 runs, more than the 1000000 one sweep may hold"), "{err}");
    assert!(!dir.join("s.csv").exists());
}

#[test]
fn a_scenario_name_never_makes_a_directory_outside_runs() {
    let dir = temp_dir("input-name");
    let base = std::fs::read_to_string(root().join("tests/bad/bad-model-file.toml")).expect("base");
    let base = base.replace("model = \"models/negative-radius.toml\"\n", "");
    let outside = dir.join("outside");
    for (i, name) in ["../../escape", &outside.display().to_string(), "..", "a/b\\c d"].iter().enumerate() {
        let text = base.replace("name = \"bad-bad-model-file\"", &format!("name = {name:?}"));
        let work = dir.join(format!("w{i}"));
        std::fs::create_dir_all(&work).expect("dir");
        let f = write(&work, "s.toml", &text);
        let out = shoal().args(["run", "--quiet"]).arg(&f).current_dir(&work).output().expect("run");
        assert_eq!(out.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let made: Vec<_> = std::fs::read_dir(work.join("runs")).expect("runs/").flatten().collect();
        assert_eq!(made.len(), 1, "{name}");
        let d = made[0].path();
        assert!(d.is_dir() && d.join("summary.json").is_file(), "{name}: {}", d.display());
        let entries: Vec<_> = std::fs::read_dir(&work).expect("work").flatten().map(|e| e.file_name()).collect();
        assert_eq!(entries.len(), 2, "{name}: only s.toml and runs/ in {}: {entries:?}", work.display());
    }
    assert!(!outside.exists() && !dir.join("escape").exists() && !dir.parent().expect("tmp").join("escape").exists());
}

#[test]
fn a_shipped_model_is_found_by_name_wherever_the_scenario_is() {
    let dir = temp_dir("input-model-name");
    let text = std::fs::read_to_string(root().join("scenarios/fleet-5-bluerov2-hull-aware.toml")).expect("flagship");
    let by_name = write(&dir, "by-name.toml", &text.replace("\"../models/bluerov2-heavy.toml\"", "\"bluerov2-heavy\""));
    let s = shoal::Scenario::from_file(&by_name).expect("bluerov2-heavy by name");
    let file = crate::util::scenario("fleet-5-bluerov2-hull-aware.toml");
    let (mut a, mut b) = (s.vehicles[0].model.clone(), file.vehicles[0].model.clone());
    assert_eq!(a.source.as_deref(), Some(std::path::Path::new("<built-in>/models/bluerov2-heavy.toml")));
    (a.source, b.source) = (None, None);
    assert_eq!(a, b, "the built-in copy is models/bluerov2-heavy.toml");
    // A name that is no shipped model says which are.
    let unknown = write(&dir, "unknown.toml", &text.replace("\"../models/bluerov2-heavy.toml\"", "\"bluerov2-lite\""));
    let (code, err) = validate(&unknown);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("vehicles[0].model: model file not found") && err.contains("\"bluerov2-heavy\""), "{err}");
    assert_eq!(err.matches("model file not found").count(), 1, "once, not once per vehicle: {err}");
}

#[test]
fn shoal_model_characterises_a_vehicle_without_thrusters_without_panicking() {
    // (nalgebra's SVD panicked on the 6×0 thruster matrix.)
    let out = shoal()
        .args(["model", "tests/bad/valid-models/no-thrusters.toml"])
        .current_dir(root())
        .output()
        .expect("model");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("thrusters  0 (thruster matrix rank 0)"), "the report is printed: {text}");
    // It is still a model the rigid plant cannot move: bad input, saying why.
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("without thrusters (not anchored) cannot move"), "{err}");
}
