#!/usr/bin/env python3
"""Regenerate every table of EXPERIMENTS.md (paper sections 5.1 and 5.2 against shoal).

Usage (from the repository root):

    cargo build --release && python3 experiments/paper.py [--jobs N] [--keep DIR]

Python 3 standard library only. Every run is a variant of a shipped scenario
(scenarios/paper-5-1.toml, scenarios/paper-5-2.toml) made by text substitution and written
to a temporary directory; the release binary runs it (`shoal run FILE --out DIR --quiet`)
and this script reads DIR/summary.json (and, for fixed-step runs, DIR/trajectory.csv).
The Markdown tables are printed on stdout, in the order of EXPERIMENTS.md.
"""

import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = ROOT / "target" / "release" / "shoal"
SCEN = {k: (ROOT / "scenarios" / f"paper-{k}.toml").read_text() for k in ("5-1", "5-2")}

PAPER = {"5-1": (15.59, 18.8, 15.59), "5-2": (15.28, 18.59, 15.69)}
X0 = [(1, 2, 3), (30, 30, 30), (2, 14, 0), (15, 30, 25), (30, 18, 20)]
CENTROID = tuple(sum(p[k] for p in X0) / len(X0) for k in range(3))
# obstacle id -> (centre, r, R), as in the shipped 5.2 file
OBST = {
    "obstacle-1": ((23.0, 24.0, 22.0), 0.7, 1.5),
    "obstacle-2": ((14.0, 17.0, 20.0), 0.5, 1.0),
    "obstacle-3": ((7.0, 7.0, 7.0), 1.0, 2.5),
}
STEPS = [0.001, 0.01, 0.05, 0.1]
RK4_STEPS = [0.01, 0.1]
APPEAR_GRID = [0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]

# --------------------------------------------------------------------------------------------
# Scenario variants by text substitution


def variant(base, integrator=None, step=None, rtol=None, max_step=None, wp=None, wc=None,
            appear=None, duration=None, rate=None):
    """Text of a shipped scenario with some settings replaced."""
    t = SCEN[base]
    if integrator is not None:
        lines = ["[ideal]", f'integrator = "{integrator}"']
        if integrator == "dopri5":
            lines += [f"rtol = {rtol if rtol is not None else 1e-10!r}",
                      f"atol = {rtol if rtol is not None else 1e-10!r}"]
            if max_step is not None:
                lines.append(f"max-step-s = {max_step!r}")
        else:
            lines.append(f"step-s = {step!r}")
        t, n = re.subn(r"\[ideal\]\n(?:[^\n\[]+\n)+", "\n".join(lines) + "\n", t, count=1)
        assert n == 1, "no [ideal] table"
    if wp is not None:
        t, n = re.subn(r"(?m)^w-p = .*$", f"w-p = {wp!r}", t)
        assert n == 1
    if wc is not None:
        t, n = re.subn(r"(?m)^w-c = .*$", f"w-c = {wc!r}", t)
        assert n == 1
    for oid, ta in (appear or {}).items():
        t, n = re.subn(rf'(?m)^(id = "{oid}".*)$', rf"\1\nappear-at-s = {float(ta)!r}", t)
        assert n == 1, oid
    if duration is not None:
        t, n = re.subn(r"(?m)^duration-s = .*$", f"duration-s = {float(duration)!r}", t)
        assert n == 1
    if rate is not None:
        t, n = re.subn(r"(?m)^rate-hz = .*$", f"rate-hz = {float(rate)!r}", t)
        assert n == 1
    return t


# --------------------------------------------------------------------------------------------
# Running


class Runner:
    def __init__(self, workdir, jobs):
        self.dir = Path(workdir)
        self.jobs = jobs
        self.cache = {}
        self.count = 0

    def _one(self, text, want_traj):
        key = hashlib.sha1(text.encode()).hexdigest()[:16]
        scen = self.dir / f"{key}.toml"
        out = self.dir / key
        scen.write_text(text)
        p = subprocess.run([str(BIN), "run", str(scen), "--out", str(out), "--quiet"],
                           capture_output=True, text=True)
        res = {"rc": p.returncode, "stderr": p.stderr.strip(), "file": str(scen)}
        sj = out / "summary.json"
        res["summary"] = json.loads(sj.read_text()) if sj.exists() else None
        if want_traj and (out / "trajectory.csv").exists():
            res["segments"] = segment_clearance(out / "trajectory.csv", text)
        shutil.rmtree(out, ignore_errors=True)
        return res

    def run_many(self, texts, want_traj=False):
        todo = [t for t in dict.fromkeys(texts) if (t, want_traj) not in self.cache]
        with cf.ThreadPoolExecutor(self.jobs) as ex:
            for t, r in zip(todo, ex.map(lambda t: self._one(t, want_traj), todo)):
                self.cache[(t, want_traj)] = r
                self.count += 1
        return [self.cache[(t, want_traj)] for t in texts]

    def run(self, text, want_traj=False):
        return self.run_many([text], want_traj)[0]


def appear_times_of(text):
    """obstacle id -> appear time, read back from a variant's text."""
    out = {}
    for m in re.finditer(r'(?m)^id = "(obstacle-\d)".*\n(?:appear-at-s = (\S+))?', text):
        out[m.group(1)] = float(m.group(2)) if m.group(2) else 0.0
    return out


def segment_clearance(csv_path, text):
    """Min over consecutive trajectory rows of (distance from the straight segment to an
    obstacle centre) - r, per obstacle, and the number of segments that cross a collision zone
    while both their end points lie outside it (a fixed step jumping over the zone)."""
    appear = appear_times_of(text)
    last = {}
    res = {oid: [math.inf, 0] for oid in appear}
    with open(csv_path) as f:
        next(f)
        for line in f:
            c = line.split(",", 5)
            t, v, p = float(c[0]), c[1], (float(c[2]), float(c[3]), float(c[4]))
            if v in last:
                t0, q = last[v]
                for oid, ta in appear.items():
                    if ta > t0 + 1e-9:
                        continue
                    (o, r, _R) = OBST[oid]
                    d = [p[k] - q[k] for k in range(3)]
                    w = [o[k] - q[k] for k in range(3)]
                    dd = sum(x * x for x in d)
                    s = 0.0 if dd == 0 else max(0.0, min(1.0, sum(d[k] * w[k] for k in range(3)) / dd))
                    dist = math.dist([q[k] + s * d[k] for k in range(3)], o)
                    res[oid][0] = min(res[oid][0], dist - r)
                    if dist < r and math.dist(q, o) > r and math.dist(p, o) > r:
                        res[oid][1] += 1
            last[v] = (t, p)
    return res
