//! The bad-scenario corpus: every `tests/bad/*.toml` is a near-copy of a small valid scenario
//! with one defect, and `shoal validate` must reject it (exit 2) naming the file and the key.
//!
//! The corpus is data-driven: each file opens with comment lines saying what it expects.
//!
//! ```toml
//! # expect-key: obstacles[1].diagnostic-radius-m
//! # expect-file: models/negative-radius.toml   (optional: the file the problem names, when it is
//! #                                             not the scenario itself, e.g. a bad model file)
//! # expect-line-col: 10:7                       (optional: the parser's position, `LINE:COL`)
//! # expect-reason: must be within               (optional: words the reason must contain)
//! ```
//!
//! An empty `expect-key:` means the problem names no key (a TOML syntax error); such a file must
//! give `expect-line-col`. Messages follow `FILE[:LINE:COL]: KEY: REASON`, one problem per line.
//! Vehicle models under `tests/bad/models/` carry the same header and are checked with
//! `load_model` directly. `range/` in both holds one case per numeric key of the schema, that
//! value beyond its `minimum`/`maximum` (generated once from the schema; a test keeps the two in
//! step).

use std::path::Path;

use crate::util::{root, shoal, toml_files};

/// Fewest files the corpus may hold: a guard against the folder going missing or being emptied.
const MIN_CORPUS: usize = 15;

/// The path from the repository root, for messages.
fn shown(path: &Path) -> String {
    path.strip_prefix(root()).unwrap_or(path).display().to_string()
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// What a corpus file says it expects, from its leading comment lines.
#[derive(Debug)]
struct Expect {
    /// The key path the problem must name ("" for none).
    key: String,
    /// The file the problem must name, as a path suffix (default: the file's own name).
    file: Option<String>,
    /// The `LINE:COL` the problem must give, when the parser reports one.
    line_col: Option<(usize, usize)>,
    /// Words the reason must contain.
    reason: Option<String>,
}

fn parse_line_col(s: &str) -> Option<(usize, usize)> {
    let (l, c) = s.split_once(':')?;
    Some((l.trim().parse().ok()?, c.trim().parse().ok()?))
}

fn parse_header(text: &str) -> Result<Expect, String> {
    let mut key = None;
    let mut file = None;
    let mut line_col = None;
    let mut reason = None;
    for line in text.lines().take_while(|l| l.starts_with('#')) {
        let body = line.trim_start_matches('#').trim();
        if let Some(v) = body.strip_prefix("expect-key:") {
            if key.replace(v.trim().to_string()).is_some() {
                return Err("more than one `# expect-key:` line".into());
            }
        } else if let Some(v) = body.strip_prefix("expect-reason:") {
            reason = Some(v.trim().to_string());
        } else if let Some(v) = body.strip_prefix("expect-file:") {
            file = Some(v.trim().to_string());
        } else if let Some(v) = body.strip_prefix("expect-line-col:") {
            line_col = Some(
                parse_line_col(v).ok_or_else(|| format!("bad `# expect-line-col: {}` (want LINE:COL)", v.trim()))?,
            );
        }
    }
    let key = key.ok_or("no `# expect-key: <key path>` line at the top of the file")?;
    if key.is_empty() && line_col.is_none() {
        return Err("an empty expect-key needs `# expect-line-col: LINE:COL`".into());
    }
    Ok(Expect { key, file, line_col, reason })
}

/// Splits what follows the file name in a problem line into its position and the rest:
/// `:12:5: key: reason` gives `(Some((12, 5)), "key: reason")`; `: key: reason` gives
/// `(None, "key: reason")`. `None` when the text does not continue the file name.
fn after_file(rest: &str) -> Option<(Option<(usize, usize)>, &str)> {
    if let Some(body) = rest.strip_prefix(": ") {
        return Some((None, body));
    }
    let rest = rest.strip_prefix(':')?;
    let (l, rest) = rest.split_once(':')?;
    let (c, rest) = rest.split_once(':')?;
    let body = rest.strip_prefix(' ')?;
    Some((Some((l.parse().ok()?, c.parse().ok()?)), body))
}

/// Whether one stderr line is the problem the header describes.
fn line_matches(line: &str, file: &str, want: &Expect) -> bool {
    let Some(at) = line.find(file) else {
        return false;
    };
    let Some((line_col, body)) = after_file(&line[at + file.len()..]) else {
        return false;
    };
    if want.line_col.is_some() && line_col != want.line_col {
        return false;
    }
    if want.reason.as_ref().is_some_and(|r| !body.contains(r.as_str())) {
        return false;
    }
    if want.key.is_empty() { line_col.is_some() } else { body.starts_with(&format!("{}: ", want.key)) }
}

fn shoal_validate(path: &Path) -> std::process::Output {
    shoal().arg("validate").arg(path).current_dir(root()).output().expect("run shoal validate")
}

/// Checks one corpus file; the error says what went wrong and what shoal printed.
fn check_bad(path: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read: {e}"))?;
    let want = parse_header(&text)?;
    let out = shoal_validate(path);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let printed = format!("\n    stdout: {stdout:?}\n    stderr: {stderr:?}");
    let mut why = Vec::new();
    if out.status.code() != Some(2) {
        why.push(format!("exit code {:?}, want 2", out.status.code()));
    }
    if stderr.contains("panicked") {
        why.push("shoal panicked".to_string());
    }
    let file = want.file.clone().unwrap_or_else(|| file_name(path));
    if !stderr.contains(&file) {
        why.push(format!("stderr does not name the file `{file}`"));
    }
    if !want.key.is_empty() && !stderr.contains(&want.key) {
        why.push(format!("stderr does not mention the key `{}`", want.key));
    }
    if !stderr.lines().any(|l| line_matches(l, &file, &want)) {
        let pos = want.line_col.map_or("[:LINE:COL]".to_string(), |(l, c)| format!(":{l}:{c}"));
        let key = if want.key.is_empty() { String::new() } else { format!(" {}:", want.key) };
        let reason = want.reason.as_ref().map_or("REASON".to_string(), |r| format!("…{r}…"));
        why.push(format!("no stderr line of the form `{file}{pos}:{key} {reason}`"));
    }
    if why.is_empty() { Ok(()) } else { Err(format!("{}{printed}", why.join("; "))) }
}

#[test]
fn every_bad_scenario_is_rejected_naming_its_key() {
    let dir = root().join("tests").join("bad");
    let mut files = toml_files(&dir);
    files.extend(toml_files(&dir.join("range")));
    assert!(
        files.len() >= MIN_CORPUS,
        "{} holds {} *.toml files, want at least {MIN_CORPUS}",
        dir.display(),
        files.len()
    );
    let failures: Vec<String> =
        files.iter().filter_map(|f| check_bad(f).err().map(|e| format!("{}: {e}", shown(f)))).collect();
    assert!(
        failures.is_empty(),
        "{} of {} bad scenarios were not rejected as expected:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn bad_model_files_are_rejected_by_load_model_naming_their_key() {
    let dir = root().join("tests").join("bad").join("models");
    let mut files = toml_files(&dir);
    files.extend(toml_files(&dir.join("range")));
    assert!(!files.is_empty(), "tests/bad/models/ holds no bad model file");
    let mut failures = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("read model file");
        let want = match parse_header(&text) {
            Ok(w) => w,
            Err(e) => {
                failures.push(format!("{}: {e}", shown(f)));
                continue;
            }
        };
        match shoal::scenario::load_model(f) {
            Ok(m) => failures.push(format!("{}: accepted (model {:?})", shown(f), m.name)),
            Err(e) => {
                let hit = e.problems.iter().any(|p| {
                    p.key == want.key
                        && p.file == *f
                        && want.line_col.is_none_or(|lc| p.line_col == Some(lc))
                        && want.reason.as_ref().is_none_or(|r| p.reason.contains(r.as_str()))
                });
                if !hit {
                    failures.push(format!(
                        "{}: no problem with key `{}` naming the file; got:\n{e}",
                        shown(f),
                        want.key
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_shipped_scenario_validates() {
    let dir = root().join("scenarios");
    let files = toml_files(&dir);
    assert!(!files.is_empty(), "{} holds no scenario", dir.display());
    let failures: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let out = shoal_validate(f);
            (out.status.code() != Some(0)).then(|| {
                format!(
                    "scenarios/{}: exit code {:?}, want 0\n    stderr: {}",
                    file_name(f),
                    out.status.code(),
                    String::from_utf8_lossy(&out.stderr)
                )
            })
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_shipped_model_loads() {
    let dir = root().join("models");
    let files = toml_files(&dir);
    if files.is_empty() {
        eprintln!("{} holds no model file; nothing to check", dir.display());
        return;
    }
    let failures: Vec<String> = files
        .iter()
        .filter_map(|f| shoal::scenario::load_model(f).err().map(|e| format!("models/{}:\n{e}", file_name(f))))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The `expect-key` of every file in `dir`, as a schema path (`[N]` → `[]`, no trailing `[]`).
fn expected_keys(dir: &Path) -> std::collections::BTreeSet<String> {
    toml_files(dir)
        .iter()
        .filter_map(|f| parse_header(&std::fs::read_to_string(f).ok()?).ok())
        .map(|e| schema_key(&e.key))
        .collect()
}

fn schema_key(key: &str) -> String {
    let k = shoal::scenario::Bounds::pattern(key);
    k.strip_suffix("[]").map_or(k.clone(), str::to_string)
}

#[test]
fn every_numeric_key_of_the_schemas_has_its_out_of_range_case() {
    let bad = root().join("tests").join("bad");
    for (what, bounds, dir) in [
        ("scenario", shoal::scenario::Bounds::scenario(), bad.join("range")),
        ("model", shoal::scenario::Bounds::model(), bad.join("models").join("range")),
    ] {
        let have = expected_keys(&dir);
        let missing: Vec<String> = bounds.iter().map(|(k, _)| schema_key(k)).filter(|k| !have.contains(k)).collect();
        assert!(missing.is_empty(), "{what} keys with no case in {}: {missing:?}", dir.display());
    }
}
