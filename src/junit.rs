//! JUnit XML for `shoal check`, written with quick-xml: one `testcase` per scenario, a `failure`
//! per violation (its type the violation's kind), per failed `[assert]` bound and for an
//! interrupted run, an `error` for a scenario that could not run.

use std::io::Write;
use std::path::Path;

use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesText, Event};

use crate::{Summary, Verdict};

/// One scenario of the report.
pub struct Case<'a> {
    /// Its name (the scenario's, or the file's when it did not load).
    pub name: &'a str,
    /// The scenario file.
    pub file: &'a Path,
    /// Its summary, or why it could not run.
    pub outcome: Result<&'a Summary, &'a (dyn std::error::Error + 'a)>,
}

/// A `failure` element: message, type, text.
fn failure<W: Write>(w: &mut Writer<W>, message: &str, kind: &str, text: &str) -> std::io::Result<()> {
    w.create_element("failure")
        .with_attribute(("message", message))
        .with_attribute(("type", kind))
        .write_text_content(BytesText::new(text))?;
    Ok(())
}

/// The failures of one run that has a summary.
fn failures<W: Write>(w: &mut Writer<W>, s: &Summary) -> std::io::Result<()> {
    for v in &s.violations {
        let message = format!("{} in {} at t = {:.4} s ({})", v.vehicle, v.other, v.t, v.kind);
        failure(w, &message, v.kind.as_str(), &v.description())?;
    }
    for a in s.assertions.iter().filter(|a| !a.pass) {
        let measured = a.measured.map_or("nothing".to_string(), |m| m.to_string());
        let text = format!("{}: measured {measured}, bound {}", a.name, a.bound);
        failure(w, &format!("assert {} failed", a.name), "assertion", &text)?;
    }
    if s.verdict == Verdict::Interrupted {
        failure(w, "interrupted", "interrupted", &s.stop_reason)?;
    }
    Ok(())
}

fn case<W: Write>(w: &mut Writer<W>, c: &Case<'_>) -> std::io::Result<()> {
    let time = c.outcome.as_ref().map_or(0.0, |s| s.wall_s);
    let file = c.file.display().to_string();
    let time = format!("{time:.6}");
    let element = w
        .create_element("testcase")
        .with_attribute(("classname", "shoal"))
        .with_attribute(("name", c.name))
        .with_attribute(("file", file.as_str()))
        .with_attribute(("time", time.as_str()));
    element.write_inner_content(|w| match &c.outcome {
        Err(e) => {
            let text = e.to_string();
            w.create_element("error")
                .with_attribute(("message", "bad input"))
                .write_text_content(BytesText::new(&text))?;
            Ok(())
        }
        Ok(s) => failures(w, s),
    })?;
    Ok(())
}

/// Writes the report of `cases` (in their order) to `out`.
pub fn write(out: impl Write, cases: &[Case<'_>]) -> std::io::Result<()> {
    let failed = cases.iter().filter(|c| matches!(&c.outcome, Ok(s) if s.verdict != Verdict::Pass)).count();
    let errors = cases.iter().filter(|c| c.outcome.is_err()).count();
    let mut w = Writer::new_with_indent(out, b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let (tests, failed, errors) = (cases.len().to_string(), failed.to_string(), errors.to_string());
    w.create_element("testsuites").write_inner_content(|w| {
        w.create_element("testsuite")
            .with_attribute(("name", "shoal check"))
            .with_attribute(("tests", tests.as_str()))
            .with_attribute(("failures", failed.as_str()))
            .with_attribute(("errors", errors.as_str()))
            .write_inner_content(|w| cases.iter().try_for_each(|c| case(w, c)))?;
        Ok::<(), std::io::Error>(())
    })?;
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
        let e = std::io::Error::other("a <bad> & \"odd\" file");
        let file = Path::new("dir/x&y.toml");
        let cases = [Case { name: "scenario \"<1>\" & co", file, outcome: Err(&e) }];
        let mut out = Vec::new();
        write(&mut out, &cases).expect("write");
        let text = String::from_utf8(out).expect("utf-8");
        let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
        let suite = doc.descendants().find(|n| n.has_tag_name("testsuite")).expect("a suite");
        assert_eq!((suite.attribute("tests"), suite.attribute("errors")), (Some("1"), Some("1")));
        let case = doc.descendants().find(|n| n.has_tag_name("testcase")).expect("a case");
        assert_eq!(case.attribute("name"), Some("scenario \"<1>\" & co"));
        assert_eq!(case.attribute("file"), Some("dir/x&y.toml"));
        let error = case.children().find(|n| n.has_tag_name("error")).expect("an error");
        assert_eq!(error.text(), Some("a <bad> & \"odd\" file"));
    }
}
