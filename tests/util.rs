//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::Command;

use shoal::Scenario;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `shoal` binary of this build.
pub fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

/// A shipped scenario (`scenarios/NAME`), validated.
pub fn scenario(name: &str) -> Scenario {
    Scenario::from_file(&root().join("scenarios").join(name)).expect("shipped scenario validates")
}

/// A fresh, empty directory for one test's run directory.
/// A shipped scenario with its text edited (it resolves its models where the original does).
pub fn edited(name: &str, edit: impl Fn(String) -> String) -> Scenario {
    let path = root().join("scenarios").join(name);
    let text = std::fs::read_to_string(&path).expect("read");
    Scenario::from_toml_str(&edit(text), &path).expect("edited scenario validates")
}

pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

/// The `*.toml` files directly in `dir`, sorted; empty when `dir` does not exist.
pub fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> =
        entries.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|e| e == "toml")).collect();
    v.sort();
    v
}

/// The flagship (`scenarios/fleet-5-bluerov2.toml`: its hulls touch two obstacles, verdict
/// fail) run once for every test that reads a failing run: its run directory and summary.
/// Readers copy what they write elsewhere (their own figures folder, their own video).
pub fn failing_flagship() -> &'static (PathBuf, serde_json::Value) {
    static RUN: std::sync::OnceLock<(PathBuf, serde_json::Value)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = temp_dir("failing-flagship");
        let run = shoal()
            .arg("run")
            .arg(root().join("scenarios/fleet-5-bluerov2.toml"))
            .args(["--quiet", "--out"])
            .arg(&dir)
            .output()
            .expect("run");
        assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
        let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary");
        (dir, serde_json::from_str(&text).expect("json"))
    })
}
