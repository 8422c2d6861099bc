//! Raw → validated conversion: every check of the scenario and model formats lives here, one
//! function per section of the format. [`scenario`] lists the sections in the order their
//! problems are reported; each section function takes its raw section (and what it needs from
//! sections already validated) plus the [`Checker`], and returns its validated part.
//!
//! - `top`: name, duration-s, plant;
//! - `plant`: `[rigid]`, `[environment]` (current, profile, Gauss–Markov), `[ideal]`;
//! - `links`: `[comms]`, `[bridge]`;
//! - `fleet`: `[law]`, `[[vehicles]]` and their model files, `[[obstacles]]`;
//! - `graph`: `[graph]`;
//! - `run`: `[video]`, `[assert]`, `[safety]`, `[consensus]`, `[output]`;
//! - `model`: vehicle-model files ([`load_model`]).

mod bounds;
mod fleet;
mod graph;
mod links;
mod model;
mod plant;
mod run;
mod top;
mod torpedo;

use std::path::Path;

use serde::de::DeserializeOwned;
use shoal_core::Vec3;

use crate::raw;
use crate::{Problem, Scenario, ScenarioError};

pub use bounds::{Bounds, Range};
pub use model::{SHIPPED_MODELS, SHIPPED_ORIGIN, load_model, model_from_str};

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.len(), |p| before.len() - p - 1) + 1;
    (line, col)
}

fn toml_problem(err: &toml::de::Error, path: &str, text: &str, origin: &Path) -> Problem {
    let message = err.message().trim().to_string();
    let mut key = if path == "." { String::new() } else { path.to_string() };
    // Name the key itself when the message is about one: the path may end at the table that
    // holds it (a missing key, or an unknown key of a tagged table) or already at the key.
    for prefix in ["unknown field `", "missing field `"] {
        if let Some(field) = message.strip_prefix(prefix).and_then(|rest| rest.split('`').next()) {
            let already = key == field || key.ends_with(&format!(".{field}"));
            if !already {
                key = if key.is_empty() { field.to_string() } else { format!("{key}.{field}") };
            }
        }
    }
    // The parser names no key for a duplicate: find it in the text (`graph.k`, `vehicles[2].id`).
    if key.is_empty()
        && message.starts_with("duplicate key")
        && let Some(span) = err.span()
    {
        key = key_at(text, span.start);
    }
    Problem { file: origin.to_path_buf(), key, line_col: err.span().map(|s| line_col(text, s.start)), reason: message }
}

/// The dotted path of the key (or table header) on the line of `offset` ("" when it cannot
/// tell).
fn key_at(text: &str, offset: usize) -> String {
    let (line, _) = line_col(text, offset);
    key_positions(text).into_iter().find(|k| k.1 == line).map(|k| k.0).unwrap_or_default()
}

/// Every key and table header of `text` with its line and column (1-based): the tables opened
/// above it (`[graph]`, the n-th `[[vehicles]]` as `vehicles[n]`) and the key before its `=`
/// (`graph.k`, `vehicles[2].id`). A reading of the common layout, for messages — not a TOML
/// parser (a key inside a multi-line string or an inline table is not found).
pub fn key_positions(text: &str) -> Vec<(String, usize, usize)> {
    let header = |l: &str| -> Option<(bool, String)> {
        let l = l.split('#').next().unwrap_or_default().trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            return Some((true, name.trim().to_string()));
        }
        l.strip_prefix('[').and_then(|r| r.strip_suffix(']')).map(|name| (false, name.trim().to_string()))
    };
    let mut counts: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let mut table = String::new();
    let mut out = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let col = raw.len() - raw.trim_start().len() + 1;
        let l = raw.trim();
        if l.starts_with('#') || l.is_empty() {
            continue;
        }
        if let Some((array, name)) = header(l) {
            table = if array {
                let k = counts.entry(name.clone()).or_insert(0);
                *k += 1;
                format!("{name}[{}]", *k - 1)
            } else {
                name.clone()
            };
            out.push((name, n + 1, col));
            continue;
        }
        let Some((k, _)) = l.split_once('=') else { continue };
        let k = k.trim().trim_matches('"');
        out.push((if table.is_empty() { k.to_string() } else { format!("{table}.{k}") }, n + 1, col));
    }
    out
}

/// Parses TOML into a raw type, reporting the key path and position of the first error.
pub(crate) fn parse_toml<T: DeserializeOwned>(text: &str, origin: &Path) -> Result<T, ScenarioError> {
    let de = toml::Deserializer::parse(text)
        .map_err(|e| ScenarioError { problems: vec![toml_problem(&e, "", text, origin)] })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        ScenarioError { problems: vec![toml_problem(e.inner(), &path, text, origin)] }
    })
}

/// Collects problems with the key paths they concern.
struct Checker<'a> {
    file: &'a Path,
    problems: Vec<Problem>,
    /// The format's numeric ranges (the scenario's or the model's).
    bounds: &'static Bounds,
}

/// `x` short: `0.001`, `1000`, `1e7`, `1e308` (Rust's `{}` writes all 309 digits of 1e308).
fn show(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e6 || x.abs() < 1e-3) { format!("{x:e}") } else { format!("{x}") }
}

impl<'a> Checker<'a> {
    fn new(file: &'a Path, bounds: &'static Bounds) -> Self {
        Self { file, problems: Vec::new(), bounds }
    }

    fn fail(&mut self, key: impl Into<String>, reason: impl Into<String>) {
        self.problems.push(Problem {
            file: self.file.to_path_buf(),
            key: key.into(),
            line_col: None,
            reason: reason.into(),
        });
    }

    /// Finite and within the key's range in the schema (`range_key`: the schema's path of the
    /// number, which for an array element ends in `[]`). True when it is.
    /// `what` names the number in the reason ("" for the key itself, "element [1] " for an
    /// element of an array).
    fn in_range(&mut self, key: &str, range_key: &str, what: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(key, format!("{what}must be a finite number, got {v}"));
            return false;
        }
        let Some(Range { min, max }) = self.bounds.get(range_key) else { return true };
        let (lo, hi) = (min.unwrap_or(f64::NEG_INFINITY), max.unwrap_or(f64::INFINITY));
        if (lo..=hi).contains(&v) {
            return true;
        }
        self.fail(key, format!("{what}must be within [{}, {}], got {}", show(lo), show(hi), show(v)));
        false
    }

    /// A number of the format: finite and within its schema range.
    fn num(&mut self, key: &str, v: f64) -> f64 {
        self.in_range(key, key, "", v);
        v
    }

    /// A fixed-size array of numbers, each element within the schema range of `key[]` (the
    /// first bad element is reported).
    fn array<const N: usize>(&mut self, key: &str, a: [f64; N]) -> [f64; N] {
        let range_key = format!("{key}[]");
        for (k, v) in a.iter().enumerate() {
            if !self.in_range(key, &range_key, &format!("element [{k}] "), *v) {
                break;
            }
        }
        a
    }

    /// A point, m (each coordinate within its schema range).
    fn point(&mut self, key: &str, p: [f64; 3]) -> Vec3 {
        Vec3::from(self.array(key, p))
    }

    /// The problems found, or `ok` when there are none.
    fn finish<T>(self, ok: T) -> Result<T, ScenarioError> {
        if self.problems.is_empty() { Ok(ok) } else { Err(ScenarioError { problems: self.problems }) }
    }
}

/// Validates a parsed scenario, section by section, in the order its problems are reported.
pub(crate) fn scenario(raw: raw::RawScenario, origin: &Path) -> Result<Scenario, ScenarioError> {
    let mut c = Checker::new(origin, Bounds::scenario());
    // Sizes first: nothing is built for a fleet or a field of obstacles beyond them.
    for (key, n, max) in [
        ("vehicles", raw.vehicles.len(), crate::MAX_VEHICLES),
        ("obstacles", raw.obstacles.len(), crate::MAX_OBSTACLES),
    ] {
        if n > max {
            c.fail(key, format!("{n} {key}, more than the {max} a scenario may have"));
        }
    }
    if !c.problems.is_empty() {
        return Err(ScenarioError { problems: c.problems });
    }
    top::name(&mut c, &raw.name);
    let duration = top::duration(&mut c, raw.duration_s);
    let plant = top::plant(raw.plant);
    let rigid = plant::rigid(&mut c, raw.rigid.unwrap_or_default());
    let environment = plant::environment(&mut c, raw.environment.unwrap_or_default());
    let comms = links::comms(&mut c, raw.comms.as_ref());
    let bridge = links::bridge(&mut c, raw.bridge.unwrap_or_default(), &raw.vehicles);
    let video = run::video(&mut c, raw.video, &raw.vehicles);
    let integrator = plant::integrator(&mut c, raw.ideal.unwrap_or_default(), duration);
    let law = fleet::law(&mut c, &raw.law);
    let (vehicle_ids, vehicles) = fleet::vehicles(&mut c, &raw.vehicles, origin);
    let obstacles = fleet::obstacles(&mut c, &raw.obstacles, &vehicles);
    let graph = graph::graph(&mut c, &raw.graph, &vehicle_ids, &vehicles);
    let law_inflation = fleet::law_inflation(&mut c, raw.law.inflate, &vehicles, &obstacles);
    let assertions = run::assertions(&mut c, raw.assertions.unwrap_or_default());
    let min_separation = run::safety(&mut c, raw.safety.as_ref(), &assertions);
    let consensus = run::consensus(&mut c, raw.consensus.unwrap_or_default());
    let (output_rate_hz, output_mcap, output_thrusters) = run::output(&mut c, raw.output.as_ref());

    let Some((graph, topology)) = graph else {
        if c.problems.is_empty() {
            c.fail("graph", "could not be built");
        }
        return Err(ScenarioError { problems: c.problems });
    };
    c.finish(Scenario {
        name: raw.name,
        description: raw.description.unwrap_or_default(),
        source: origin.to_path_buf(),
        duration,
        seed: raw.seed.unwrap_or(0),
        plant,
        integrator,
        rigid,
        environment,
        comms,
        bridge,
        law,
        law_inflation,
        graph,
        topology,
        vehicles,
        obstacles,
        consensus,
        output_rate_hz,
        output_mcap,
        output_thrusters,
        assertions,
        min_separation,
        video,
    })
}
