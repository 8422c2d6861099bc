#!/usr/bin/env python3
"""Reads a `shoal check --junit` report as CI servers do, and prints what it found as JSON.

Usage: python3 tests/junit/read_report.py REPORT.xml

The report is validated against tests/junit/junit.xsd (xmlschema), then read with junitparser
(the reader many CI tools use). Exit 1 with the reason when the schema rejects it; otherwise
print {suite name: {"file", "properties", "tests", "failures", "errors",
"cases": {name: {"result": "pass"|"failure"|"error", "type", "message", "text"}}}}.
"""
import json
import pathlib
import sys

import junitparser
import xmlschema

HERE = pathlib.Path(__file__).resolve().parent


def main(path):
    schema = xmlschema.XMLSchema(str(HERE / "junit.xsd"))
    errors = [str(e) for e in schema.iter_errors(path)]
    if errors:
        print("the report does not match junit.xsd:\n" + "\n".join(errors), file=sys.stderr)
        return 1
    xml = junitparser.JUnitXml.fromfile(path)
    out = {}
    for suite in xml:
        cases = {}
        for case in suite:
            if case.name in cases:
                print(f"suite {suite.name}: testcase {case.name} twice", file=sys.stderr)
                return 1
            results = list(case.result)
            if len(results) > 1:
                print(f"{suite.name}/{case.name}: {len(results)} results", file=sys.stderr)
                return 1
            r = results[0] if results else None
            kind = {junitparser.Failure: "failure", junitparser.Error: "error"}.get(type(r), "pass")
            cases[case.name] = {
                "result": kind,
                "classname": case.classname,
                "type": r.type if r is not None else None,
                "message": r.message if r is not None else None,
                "text": r.text if r is not None else None,
            }
        out[suite.name] = {
            "file": suite._elem.get("file"),
            "properties": {p.name: p.value for p in suite.properties()},
            "tests": suite.tests,
            "failures": suite.failures,
            "errors": suite.errors,
            "cases": cases,
        }
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
