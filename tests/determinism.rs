//! The determinism guard: every shipped scenario, and the variants in `tests/determinism/` that
//! reach the loops' other paths, give the same bytes as the digests recorded in
//! `tests/determinism/digests.txt` — every file of the run directory (trajectory.csv,
//! summary.json, trajectory.mcap) and the exit code. The digests were recorded from main before
//! the loop was restructured (issue 12) and are the contract for every change that claims "no
//! change in results". summary.json is compared with its two machine-dependent values masked:
//! `wall_s` (wall-clock time) and `scenario_file` (an absolute path, made relative to the
//! repository). trajectory.mcap is compared by content — its summary section, printed in id
//! order, and every message — because the mcap crate (0.24) writes the summary's schema and
//! channel records in a `HashMap`'s order, which changes from run to run (foxglove/mcap#1837).
//!
//! A deliberate change of results: run with `SHOAL_UPDATE_DIGESTS=1`, then explain the new
//! digests in the commit. `SHOAL_GUARD_BIN=path/to/shoal` runs another build (e.g. the last
//! commit's, to record its digests).

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::util::{root, shoal, temp_dir, toml_files};

const DIGESTS: &str = "tests/determinism/digests.txt";

/// One guarded run: a name, the scenario, and extra `shoal run` arguments.
struct Case {
    name: String,
    scenario: PathBuf,
    args: Vec<&'static str>,
}

fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for dir in ["scenarios", "tests/determinism"] {
        for p in toml_files(&root().join(dir)) {
            let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            cases.push(Case { name: stem, scenario: p, args: Vec::new() });
        }
    }
    // The hull-aware flagship on the ideal plant: hulls judged along a dopri5 run.
    cases.push(Case {
        name: "fleet-5-bluerov2-hull-aware@ideal".into(),
        scenario: root().join("scenarios/fleet-5-bluerov2-hull-aware.toml"),
        args: vec!["--plant", "ideal"],
    });
    // Another seed of the sea trial: the streams are seeded per run.
    cases.push(Case {
        name: "sea-trial@seed-7".into(),
        scenario: root().join("scenarios/sea-trial.toml"),
        args: vec!["--seed", "7"],
    });
    cases
}

/// summary.json with `wall_s` zeroed and `scenario_file` relative to the repository.
fn masked_summary(text: &str) -> String {
    let root = root().display().to_string();
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive('\n') {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        if trimmed.starts_with("\"wall_s\":") {
            let comma = if trimmed.trim_end().ends_with(',') { "," } else { "" };
            out.push_str(&format!("{indent}\"wall_s\": 0{comma}\n"));
        } else if trimmed.starts_with("\"scenario_file\":") {
            out.push_str(&line.replace(&format!("{root}/"), ""));
        } else {
            out.push_str(line);
        }
    }
    out
}

fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// What an MCAP file says, independent of the order of its summary records: the summary
/// (its `Debug` prints schemas and channels sorted by id), then every message.
fn mcap_content(bytes: &[u8]) -> Vec<u8> {
    let summary = mcap::Summary::read(bytes).expect("an MCAP summary");
    let mut out = format!("{summary:?}\n");
    for m in mcap::MessageStream::new(bytes).expect("an MCAP file") {
        let m = m.expect("a message");
        let (id, topic) = (m.channel.id, &m.channel.topic);
        out += &format!("{id} {topic} {} {} {} {}\n", m.sequence, m.log_time, m.publish_time, sha256(&m.data));
    }
    out.into_bytes()
}

/// The binary under test (or `SHOAL_GUARD_BIN`).
fn guarded_shoal() -> std::process::Command {
    match std::env::var_os("SHOAL_GUARD_BIN") {
        Some(bin) => std::process::Command::new(bin),
        None => shoal(),
    }
}

/// Runs one case and returns its digest lines (`name file sha256`, then `name exit N`).
fn digest_case(case: &Case, dir: &Path) -> Vec<String> {
    let out = dir.join(&case.name);
    let run = guarded_shoal()
        .arg("run")
        .arg(&case.scenario)
        .args(&case.args)
        .args(["--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("run shoal");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap_or_else(|e| {
            panic!("{}: no run directory ({e}); stderr: {}", case.name, String::from_utf8_lossy(&run.stderr))
        })
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let mut lines = Vec::new();
    for f in files {
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let bytes = std::fs::read(&f).expect("read output");
        let bytes = match name.as_str() {
            "summary.json" => masked_summary(&String::from_utf8_lossy(&bytes)).into_bytes(),
            "trajectory.mcap" => mcap_content(&bytes),
            _ => bytes,
        };
        lines.push(format!("{} {name} {}", case.name, sha256(&bytes)));
    }
    lines.push(format!("{} exit {}", case.name, run.status.code().map_or("signal".into(), |c| c.to_string())));
    lines
}

#[test]
fn every_shipped_scenario_gives_the_recorded_bytes() {
    let dir = temp_dir("determinism");
    let cases = cases();
    assert!(cases.len() >= 11, "the guard lost its scenarios: {} cases", cases.len());
    // Two runs at a time (the machine's cores); the order of the lines is the cases' order.
    let digests: Vec<Vec<String>> = std::thread::scope(|scope| {
        let chunks: Vec<_> = cases.chunks(cases.len().div_ceil(2)).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                let dir = &dir;
                scope.spawn(move || chunk.iter().map(|c| digest_case(c, dir)).collect::<Vec<_>>())
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("guard thread")).collect()
    });
    let got: String = digests.into_iter().flatten().map(|l| l + "\n").collect();
    let path = root().join(DIGESTS);
    if std::env::var_os("SHOAL_UPDATE_DIGESTS").is_some() {
        std::fs::write(&path, &got).expect("write digests");
        return;
    }
    let want = std::fs::read_to_string(&path).expect("tests/determinism/digests.txt");
    let differ: Vec<String> = want
        .lines()
        .zip(got.lines())
        .filter(|(w, g)| w != g)
        .map(|(w, g)| format!("  recorded {w}\n  now      {g}"))
        .collect();
    assert!(
        differ.is_empty() && want.lines().count() == got.lines().count(),
        "results changed ({} of {} lines; {} recorded, {} now):\n{}\n(run directories in {})",
        differ.len(),
        want.lines().count(),
        want.lines().count(),
        got.lines().count(),
        differ.join("\n"),
        dir.display()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
