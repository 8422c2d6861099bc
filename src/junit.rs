//! JUnit XML for `shoal check`, written with quick-xml.
//!
//! One `testsuite` per scenario (named by it, its file in `file`), and in it one `testcase` per
//! check the scenario is judged by: each class of violation its judge looks for
//! (`violations.point`, `violations.hull`, `violations.contact`, `violations.diverged`, and
//! `violations.margin`, `violations.stage`, `violations.separation` where the scenario asks for
//! them), each `[assert]` bound (`assert.<key>`), the bridge where a controller flew (`bridge`),
//! and the run itself (`run`, failed when it was interrupted). A testcase has at most one
//! `failure`: its message says how many and the first, its text lists them. The measured values
//! are the suite's `properties` (the JUnit schema Jenkins and GitLab read has properties on the
//! suite only). A scenario that could not load or run is a suite with one `run` testcase holding
//! an `error`. `tests/junit/junit.xsd` is the schema the output is tested against.

use std::io::Write;
use std::path::Path;

use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesText, Event};
use shoal_core::ViolationKind;

use crate::scenario::PlantKind;
use crate::sim::summary::round_t;
use crate::{Scenario, Summary, Verdict};

/// One scenario of the report.
pub struct Case<'a> {
    /// Its name (the scenario's, or the file's when it did not load).
    pub name: &'a str,
    /// The scenario file.
    pub file: &'a Path,
    /// The violation classes its judge checks ([`checks`]); empty when it did not load.
    pub checks: &'a [ViolationKind],
    /// Its summary, or why it could not run.
    pub outcome: Result<&'a Summary, &'a (dyn std::error::Error + 'a)>,
}

/// The violation classes a run of `s` is judged by, in report order: the point, hull, contact
/// and divergence checks always; the hull-aware barrier's margin with `law.inflate`; RK4's
/// stages on the ideal plant with `integrator = "rk4"`; separation with `min-separation-m`.
/// (A controller's failure is the `bridge` testcase's.)
pub fn checks(s: &Scenario) -> Vec<ViolationKind> {
    let mut k = vec![ViolationKind::Point, ViolationKind::Hull, ViolationKind::Contact, ViolationKind::Diverged];
    if s.law_inflation > 0.0 {
        k.push(ViolationKind::Margin);
    }
    if s.plant == PlantKind::Ideal && s.integrator.name() == "rk4" {
        k.push(ViolationKind::Stage);
    }
    if s.min_separation.is_some() {
        k.push(ViolationKind::Separation);
    }
    k
}

/// A testcase: its name, and its failure (message, type, text) if it failed.
struct Test {
    name: String,
    failure: Option<(String, String, String)>,
    time_s: f64,
}

/// The testcases and properties of one run that has a summary.
fn tests_of(s: &Summary, checks: &[ViolationKind]) -> (Vec<Test>, Vec<(String, String)>) {
    let mut tests = Vec::new();
    let mut props: Vec<(String, String)> = vec![
        ("verdict".into(), s.verdict.as_str().into()),
        ("stop_reason".into(), s.stop_reason.clone()),
        ("plant".into(), s.plant.clone()),
        ("seed".into(), s.seed.to_string()),
        ("simulated_s".into(), round_t(s.duration_s).to_string()),
    ];
    let mut opt = |name: &str, v: Option<f64>| {
        if let Some(v) = v {
            props.push((name.into(), v.to_string()));
        }
    };
    opt("min_hull_clearance_m", s.min_hull_clearance());
    opt("min_point_clearance_m", s.min_point_clearance());
    opt("closest_pair_m", s.separation.closest_m);
    opt("time_to_consensus_s", s.consensus.time_to_consensus_s);
    opt("final_spread_m", Some(s.consensus.spread_m));
    // Every class checked, and any other that happened (none is ever left out).
    let mut kinds: Vec<ViolationKind> = checks.to_vec();
    for v in &s.violations {
        if !kinds.contains(&v.kind) && v.kind != ViolationKind::Controller {
            kinds.push(v.kind);
        }
    }
    for k in kinds {
        let of_kind: Vec<_> = s.violations.iter().filter(|v| v.kind == k).collect();
        props.push((format!("violations.{k}.count"), of_kind.len().to_string()));
        if let Some(first) = of_kind.first() {
            props.push((format!("violations.{k}.first_t_s"), round_t(first.t).to_string()));
        }
        let failure = s.kind_reason(k).map(|message| {
            let text: Vec<String> = of_kind.iter().map(|v| v.description()).collect();
            (message, k.as_str().to_string(), text.join("\n"))
        });
        tests.push(Test { name: format!("violations.{k}"), failure, time_s: 0.0 });
    }
    for a in &s.assertions {
        let key = format!("assert.{}", a.name);
        props.push((format!("{key}.bound"), a.bound.to_string()));
        if let Some(m) = a.measured {
            props.push((format!("{key}.measured"), m.to_string()));
        }
        let failure = (!a.pass).then(|| (a.reason(), "assertion".to_string(), a.reason()));
        tests.push(Test { name: key, failure, time_s: 0.0 });
    }
    let controller: Vec<_> = s.violations.iter().filter(|v| v.kind == ViolationKind::Controller).collect();
    if s.bridge.is_some() || !controller.is_empty() {
        if let Some(b) = &s.bridge {
            props.push(("bridge.mode".into(), b.mode.clone()));
            props.push(("bridge.ticks".into(), b.ticks.to_string()));
            props.push(("bridge.answered_ticks".into(), b.answered_ticks.to_string()));
            props.push(("bridge.faults".into(), b.faults_total.to_string()));
        }
        let failure = s.kind_reason(ViolationKind::Controller).map(|message| {
            let gone = s.bridge.as_ref().and_then(|b| b.gone.clone());
            let text =
                gone.unwrap_or_else(|| controller.iter().map(|v| v.description()).collect::<Vec<_>>().join("\n"));
            (message, "controller".to_string(), text)
        });
        tests.push(Test { name: "bridge".into(), failure, time_s: 0.0 });
    }
    let failure = (s.verdict == Verdict::Interrupted)
        .then(|| ("interrupted".to_string(), "interrupted".to_string(), s.stop_reason.clone()));
    tests.push(Test { name: "run".into(), failure, time_s: s.wall_s });
    (tests, props)
}

/// Counts of a suite: tests, failures, errors.
struct Counts {
    tests: usize,
    failures: usize,
    errors: usize,
    time_s: f64,
}

impl Counts {
    fn attributes(&self) -> [(&'static str, String); 5] {
        [
            ("tests", self.tests.to_string()),
            ("failures", self.failures.to_string()),
            ("errors", self.errors.to_string()),
            ("skipped", "0".into()),
            ("time", format!("{:.6}", self.time_s)),
        ]
    }
}

/// One suite as written, with its counts.
struct Suite<'a> {
    case: &'a Case<'a>,
    tests: Vec<Test>,
    props: Vec<(String, String)>,
    error: Option<String>,
}

impl<'a> Suite<'a> {
    fn of(case: &'a Case<'a>) -> Self {
        match &case.outcome {
            Ok(s) => {
                let (tests, props) = tests_of(s, case.checks);
                Suite { case, tests, props, error: None }
            }
            Err(e) => Suite {
                case,
                tests: vec![Test { name: "run".into(), failure: None, time_s: 0.0 }],
                props: vec![("verdict".into(), "bad-input".into())],
                error: Some(e.to_string()),
            },
        }
    }

    fn counts(&self) -> Counts {
        Counts {
            tests: self.tests.len(),
            failures: self.tests.iter().filter(|t| t.failure.is_some()).count(),
            errors: usize::from(self.error.is_some()),
            time_s: self.tests.iter().map(|t| t.time_s).sum(),
        }
    }

    fn write<W: Write>(&self, w: &mut Writer<W>) -> std::io::Result<()> {
        let file = self.case.file.display().to_string();
        let counts = self.counts().attributes();
        let mut el = w.create_element("testsuite").with_attribute(("name", self.case.name));
        for (k, v) in &counts {
            el = el.with_attribute((*k, v.as_str()));
        }
        el.with_attribute(("file", file.as_str())).write_inner_content(|w| {
            w.create_element("properties").write_inner_content(|w| {
                for (name, value) in &self.props {
                    w.create_element("property")
                        .with_attribute(("name", name.as_str()))
                        .with_attribute(("value", value.as_str()))
                        .write_empty()?;
                }
                Ok(())
            })?;
            for t in &self.tests {
                let time = format!("{:.6}", t.time_s);
                let el = w
                    .create_element("testcase")
                    .with_attribute(("classname", self.case.name))
                    .with_attribute(("name", t.name.as_str()))
                    .with_attribute(("time", time.as_str()));
                match (&t.failure, &self.error) {
                    (_, Some(e)) => el.write_inner_content(|w| {
                        let first = e.lines().next().unwrap_or_default();
                        w.create_element("error")
                            .with_attribute(("message", first))
                            .with_attribute(("type", "bad-input"))
                            .write_text_content(BytesText::new(e))?;
                        Ok(())
                    })?,
                    (Some((message, kind, text)), None) => el.write_inner_content(|w| {
                        w.create_element("failure")
                            .with_attribute(("message", message.as_str()))
                            .with_attribute(("type", kind.as_str()))
                            .write_text_content(BytesText::new(text))?;
                        Ok(())
                    })?,
                    (None, None) => el.write_empty()?,
                };
            }
            Ok(())
        })?;
        Ok(())
    }
}

/// Writes the report of `cases` (in their order) to `out`.
pub fn write(out: impl Write, cases: &[Case<'_>]) -> std::io::Result<()> {
    let suites: Vec<Suite<'_>> = cases.iter().map(Suite::of).collect();
    let total =
        suites.iter().map(Suite::counts).fold(Counts { tests: 0, failures: 0, errors: 0, time_s: 0.0 }, |a, c| {
            Counts {
                tests: a.tests + c.tests,
                failures: a.failures + c.failures,
                errors: a.errors + c.errors,
                time_s: a.time_s + c.time_s,
            }
        });
    let mut w = Writer::new_with_indent(out, b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let mut el = w.create_element("testsuites").with_attribute(("name", "shoal check"));
    let attributes = total.attributes();
    for (k, v) in &attributes {
        el = el.with_attribute((*k, v.as_str()));
    }
    el.write_inner_content(|w| suites.iter().try_for_each(|s| s.write(w)))?;
    let mut out = w.into_inner();
    out.write_all(b"\n")?;
    // A buffered writer's last write happens here: its error must not be lost in a drop.
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_messages_are_escaped_and_read_back() {
        let e = std::io::Error::other("a <bad> & \"odd\" file\nand a second problem");
        let file = Path::new("dir/x&y.toml");
        let cases = [Case { name: "scenario \"<1>\" & co", file, checks: &[], outcome: Err(&e) }];
        let mut out = Vec::new();
        write(&mut out, &cases).expect("write");
        let text = String::from_utf8(out).expect("utf-8");
        let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
        let suite = doc.descendants().find(|n| n.has_tag_name("testsuite")).expect("a suite");
        assert_eq!((suite.attribute("tests"), suite.attribute("errors")), (Some("1"), Some("1")));
        assert_eq!(suite.attribute("name"), Some("scenario \"<1>\" & co"));
        assert_eq!(suite.attribute("file"), Some("dir/x&y.toml"));
        let case = doc.descendants().find(|n| n.has_tag_name("testcase")).expect("a case");
        assert_eq!(case.attribute("classname"), Some("scenario \"<1>\" & co"));
        let error = case.children().find(|n| n.has_tag_name("error")).expect("an error");
        assert_eq!(error.attribute("message"), Some("a <bad> & \"odd\" file"));
        assert_eq!(error.text(), Some("a <bad> & \"odd\" file\nand a second problem"));
    }
}
