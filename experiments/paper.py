#!/usr/bin/env python3
"""Regenerate every table of EXPERIMENTS.md: the paper's sections 5.1 and 5.2 against shoal.

Usage, from the repository root:

    cargo build --release && python3 experiments/paper.py [--section N] [--jobs N] [--keep DIR]

Python 3 standard library only. Every run is a variant of a shipped scenario
(scenarios/paper-5-1.toml, scenarios/paper-5-2.toml) made by text substitution and written to a
temporary directory (or --keep DIR, which keeps the variant files, their run directories and an
index.tsv); the release binary runs it as

    target/release/shoal run VARIANT.toml --out RUN_DIR --quiet

and the script reads RUN_DIR/summary.json (and RUN_DIR/trajectory.csv where a table needs it).
The Markdown of EXPERIMENTS.md's tables is printed on stdout, section by section.
"""

import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = ROOT / "target" / "release" / "shoal"
SCEN = {k: (ROOT / "scenarios" / f"paper-{k}.toml").read_text() for k in ("5-1", "5-2")}

PAPER = {"5-1": (15.59, 18.8, 15.59), "5-2": (15.28, 18.59, 15.69)}
STEPS = [0.001, 0.01, 0.05, 0.1]          # Euler steps of tables 1 and 2
RK4_STEPS = [0.01, 0.05, 0.1]             # RK4 steps of tables 1 and 2
SCAN_STEPS = [round(0.001 * k, 3) for k in range(5, 101)]   # table 2b
APPEAR_GRID = [0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]  # table 3a
APPEAR_FINE = [round(0.01 * k, 2) for k in range(0, 201)]     # table 3b
REFINE_O1 = [round(0.01 * k, 2) for k in range(75, 111)]      # table 3c
REFINE_O3 = [round(0.01 * k, 2) for k in range(40, 91)]
WP_GRID = [0.001, 0.002, 0.003, 0.004, 0.005, 0.0075, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.4,
           0.5, 0.6, 0.7, 0.8, 1.0, 1.5, 2.0, 4.0]                               # table 5a
WC_CHECK = [(wc, wp) for wc in (1.0, 16.0) for wp in (0.01, 0.1, 1.0)]          # table 5c
BISECT_REL = 1e-3


# ------------------------------------------------------------------------------------------------
# Scenario text


def obstacles_of(text):
    """[(id, centre, r, R, appear_at)] of a scenario text, in file order."""
    out = []
    for block in text.split("[[obstacles]]")[1:]:
        block = block.split("\n[")[0]
        get = lambda k: re.search(rf"(?m)^{k} = (.*?)\s*(?:#.*)?$", block)
        oid = get("id").group(1).strip('"')
        centre = tuple(float(v) for v in get("centre-m").group(1).strip("[]").split(","))
        r = float(get("collision-radius-m").group(1))
        big_r = float(get("diagnostic-radius-m").group(1))
        a = get("appear-at-s")
        out.append((oid, centre, r, big_r, float(a.group(1)) if a else 0.0))
    return out


def initial_positions(text):
    return [tuple(float(v) for v in m.group(1).split(","))
            for m in re.finditer(r"(?m)^position-m = \[(.*)\]", text)]


def variant(base, integrator=None, step=None, rtol=None, atol=None, max_step=None, wp=None,
            wc=None, appear=None, duration=None, rate=None):
    """Text of a shipped scenario with some settings replaced (None: as shipped)."""
    t = SCEN[base]
    if integrator is not None:
        lines = ["[ideal]", f'integrator = "{integrator}"']
        if integrator == "dopri5":
            lines += [f"rtol = {rtol if rtol is not None else 1e-10!r}",
                      f"atol = {atol if atol is not None else 1e-10!r}"]
            if max_step is not None:
                lines.append(f"max-step-s = {max_step!r}")
        else:
            lines.append(f"step-s = {step!r}")
        t, n = re.subn(r"\[ideal\]\n(?:[^\n\[]+\n)+", "\n".join(lines) + "\n", t, count=1)
        assert n == 1, "no [ideal] table"
    elif max_step is not None:
        t, n = re.subn(r"(?m)^(atol = .*)$", rf"\1\nmax-step-s = {max_step!r}", t)
        assert n == 1
    for key, val in (("w-p", wp), ("w-c", wc), ("duration-s", duration), ("rate-hz", rate)):
        if val is not None:
            t, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {float(val)!r}", t)
            assert n == 1, key
    for oid, ta in (appear or {}).items():
        t, n = re.subn(rf'(?m)^(id = "{oid}".*)$', rf"\1\nappear-at-s = {float(ta)!r}", t)
        assert n == 1, oid
    return t


# ------------------------------------------------------------------------------------------------
# Running


class Runner:
    """Runs variants with the release binary, a few at a time, each text once."""

    def __init__(self, workdir, jobs, keep):
        self.dir = Path(workdir)
        self.jobs = jobs
        self.keep = keep
        self.cache = {}
        self.runs = 0

    def _one(self, text, post):
        key = hashlib.sha1(text.encode()).hexdigest()[:16]
        scen, out = self.dir / f"{key}.toml", self.dir / key
        scen.write_text(text)
        p = subprocess.run([str(BIN), "run", str(scen), "--out", str(out), "--quiet"],
                           capture_output=True, text=True)
        res = {"rc": p.returncode, "stderr": p.stderr.strip(), "key": key}
        sj = out / "summary.json"
        res["s"] = json.loads(sj.read_text()) if sj.exists() else None
        tj = out / "trajectory.csv"
        if post and tj.exists():
            res["post"] = post(tj, text)
        if not self.keep:
            shutil.rmtree(out, ignore_errors=True)
            scen.unlink()
        return res

    def many(self, texts, post=None):
        todo = [t for t in dict.fromkeys(texts) if (t, post) not in self.cache]
        with cf.ThreadPoolExecutor(self.jobs) as ex:
            for t, r in zip(todo, ex.map(lambda t: self._one(t, post), todo)):
                self.cache[(t, post)] = r
                self.runs += 1
                if r["s"] is None:
                    sys.exit(f"shoal wrote no summary (exit {r['rc']}): {r['stderr']}")
        return [self.cache[(t, post)] for t in texts]

    def one(self, text, post=None):
        return self.many([text], post)[0]


def read_rows(csv_path):
    """{vehicle: [(t, (x, y, z)), ...]} of a trajectory.csv."""
    rows = {}
    with open(csv_path) as f:
        next(f)
        for line in f:
            c = line.split(",", 5)
            rows.setdefault(c[1], []).append((float(c[0]), (float(c[2]), float(c[3]), float(c[4]))))
    return rows


def segment_check(csv_path, text):
    """For each obstacle: min over consecutive rows (one row per step in fixed-step runs) of the
    distance from the straight segment between them to the centre, minus r; and the number of
    segments that cross the collision zone while both their ends lie outside it (a step that
    jumps over a zone, which a check of the end points alone cannot see)."""
    obst = obstacles_of(text)
    res = {o[0]: [math.inf, 0] for o in obst}
    for traj in read_rows(csv_path).values():
        for (t0, q), (_t1, p) in zip(traj, traj[1:]):
            for oid, o, r, _big_r, ta in obst:
                if ta > t0 + 1e-9:
                    continue
                d = [p[k] - q[k] for k in range(3)]
                dd = sum(x * x for x in d)
                s = 0.0 if dd == 0 else max(0.0, min(1.0, sum(d[k] * (o[k] - q[k]) for k in range(3)) / dd))
                dist = math.dist([q[k] + s * d[k] for k in range(3)], o)
                res[oid][0] = min(res[oid][0], dist - r)
                if dist < r and math.dist(q, o) > r and math.dist(p, o) > r:
                    res[oid][1] += 1
    return res


def truncation_windows(csv_path, _text):
    """Per vehicle, the sample times at which its position truncated to 2 decimals equals the
    paper's 5.1 point."""
    target = tuple(round(v * 100) for v in PAPER["5-1"])
    out = {}
    for v, traj in read_rows(csv_path).items():
        out[v] = [t for t, p in traj if tuple(math.floor(x * 100 + 1e-9) for x in p) == target]
    return out


def closest_to_paper_52(csv_path, _text):
    """Per vehicle: (distance, t) of the sample closest to the paper's 5.2 point, and the fleet
    spread at that time."""
    rows = read_rows(csv_path)
    by_t = {}
    for traj in rows.values():
        for t, p in traj:
            by_t.setdefault(t, []).append(p)
    out = {}
    for v, traj in rows.items():
        d, t = min((math.dist(p, PAPER["5-2"]), t) for t, p in traj)
        ps = by_t[t]
        mean = [sum(p[k] for p in ps) / len(ps) for k in range(3)]
        out[v] = (d, t, max(math.dist(p, mean) for p in ps))
    return out


# ------------------------------------------------------------------------------------------------
# Formatting


def table(headers, rows):
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def f(x, nd=4):
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, str):
        return x
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 10 ** (-nd):
        return f"{x:.{max(nd - 2, 1)}e}"
    return f"{x:.{nd}f}"


def pt(p, nd=4):
    return "(" + ", ".join(f"{v:.{nd}f}" for v in p) + ")"


def dist(p, q):
    return math.dist(p, q)


def first_violation(s):
    if not s["violations"]:
        return "none"
    v = s["violations"][0]
    return (f"{v['vehicle']} in {v['obstacle']} at t = {v['t']:.3f} s, depth {v['depth_m']:.3f} m "
            f"({v.get('kind', '?')})")


def warning_tags(s):
    """summary.json's warnings as short tags: step>r (a fixed step moved a vehicle further than the
    smallest collision radius), gap (certificate gap > 1e-3), other."""
    tags = []
    for w in s.get("warnings", []):
        tags.append("step>r" if "collision radius" in w else "gap" if w.startswith("certificate gap")
                    else "other")
    return ", ".join(tags) or "none"


def run_label(integrator, step=None):
    if integrator == "dopri5":
        return "dopri5, rtol = atol = 1e-10 (shipped)"
    return f"{integrator}, h = {step} s"


def out(*lines):
    print(*lines, sep="\n")
    sys.stdout.flush()


# ------------------------------------------------------------------------------------------------
# Sections


def section1(R):
    base = "5-1"
    centroid = tuple(sum(p[k] for p in initial_positions(SCEN[base])) / 5 for k in range(3))
    runs = [("dopri5", None, variant(base))]
    runs += [("euler", h, variant(base, integrator="euler", step=h)) for h in STEPS]
    runs += [("rk4", h, variant(base, integrator="rk4", step=h)) for h in RK4_STEPS]
    res = R.many([t for *_, t in runs])
    rows = [["paper, Sec. 5.1", *PAPER[base], "0", f(dist(PAPER[base], centroid)), "—", "—", "—", "—"],
            ["centroid of the initial positions (exact)", *(f"{v:.4f}" for v in centroid),
             f(dist(centroid, PAPER[base])), "0", "—", "—", "—", "—"]]
    for (integ, h, _), r in zip(runs, res):
        s = r["s"]
        p = s["consensus"]["point"]
        rows.append([run_label(integ, h), *(f"{v:.6f}" for v in p), f(dist(p, PAPER[base])),
                     f"{dist(p, centroid):.1e}", f"{s['consensus']['spread_m']:.1e}",
                     f(s["consensus"]["time_to_consensus_s"], 2), r["rc"], s["steps"]])
    out("### Table 1 — Sec. 5.1 consensus point", "",
        "Command: `python3 experiments/paper.py --section 1` (variants of `scenarios/paper-5-1.toml`: "
        "`[ideal]` replaced by `integrator = \"euler\"|\"rk4\"`, `step-s = h`; duration 80 s).", "",
        table(["run", "x", "y", "z", "‖Δ paper‖ (m)", "‖Δ centroid‖ (m)", "spread at 80 s (m)",
               "t to 1 cm (s)", "exit", "steps"], rows), "")
    # The truncation reading.
    r = R.one(variant(base), truncation_windows)
    rows = []
    for v, ts in sorted(r["post"].items()):
        if ts:
            rows.append([v, f"{min(ts):.1f}", f"{max(ts):.1f}", len(ts)])
        else:
            rows.append([v, "never", "—", 0])
    out("### Table 1b — when does a vehicle's position, truncated to 2 decimals, read (15.59, 18.80, 15.59)?", "",
        "Command: `python3 experiments/paper.py --section 1` (shipped 5.1 run, 10 Hz samples of trajectory.csv).", "",
        table(["vehicle", "first t (s)", "last t (s)", "samples"], rows), "")


def section2(R):
    base = "5-2"
    centroid = tuple(sum(p[k] for p in initial_positions(SCEN[base])) / 5 for k in range(3))
    runs = [("dopri5", None, variant(base))]
    runs += [("euler", h, variant(base, integrator="euler", step=h, rate=1 / h)) for h in STEPS]
    runs += [("rk4", h, variant(base, integrator="rk4", step=h, rate=1 / h)) for h in RK4_STEPS]
    res = [R.one(runs[0][2])] + R.many([t for *_, t in runs[1:]], segment_check)
    rows = [["paper, Sec. 5.2", *PAPER[base], "0", "—", "—", "—", "—", "—", "—", "—"],
            ["centroid of the initial positions", *(f"{v:.4f}" for v in centroid),
             f(dist(centroid, PAPER[base])), "—", "—", "—", "—", "—", "—", "—"]]
    dopri_point = res[0]["s"]["consensus"]["point"]
    crossings = 0
    for (integ, h, _), r in zip(runs, res):
        s = r["s"]
        p = s["consensus"]["point"]
        ob = {o["id"]: o for o in s["obstacles"]}
        seg = r.get("post")
        if seg:
            crossings += sum(v[1] for v in seg.values())
        clear = " / ".join(f"{ob[k]['min_point_clearance_m']:.3f}" for k in ("obstacle-1", "obstacle-3"))
        rows.append([run_label(integ, h), *(f"{v:.4f}" for v in p), f(dist(p, PAPER[base])),
                     f"{s['consensus']['spread_m']:.1e}", r["rc"], first_violation(s), clear,
                     f(s["certificate"]["gap_rel"], 3), warning_tags(s), f"{s['duration_s']:.3g} s"])
    out("### Table 2 — Sec. 5.2 consensus point (all obstacles present from t = 0)", "",
        "Command: `python3 experiments/paper.py --section 2` (variants of `scenarios/paper-5-2.toml`; "
        "fixed-step runs write one trajectory row per step, `rate-hz = 1/h`, for the segment check).", "",
        table(["run", "x", "y", "z", "‖Δ paper‖ (m)", "spread (m)", "exit", "first violation",
               "min clearance d−r, obst. 1 / 3 (m)", "gap_rel", "warnings", "ran to"], rows), "",
        "first violation: (point) at a position the vehicle occupied, (stage) at an intermediate "
        "RK4 stage only. warnings (summary.json): step>r, a fixed step moved a vehicle further than "
        "the smallest collision radius; gap, certificate gap > 1e-3.", "",
        f"Segment check (straight segment between consecutive steps against each collision sphere) "
        f"over the fixed-step runs of this table: {crossings} step(s) jump over a collision zone "
        f"undetected.", "")

    # Table 2b: step scans.
    bands = [(0.005, 0.025), (0.026, 0.035), (0.036, 0.050), (0.051, 0.075), (0.076, 0.100)]
    rows, best_rows, crossings = [], [], 0
    for integ in ("euler", "rk4"):
        res = R.many([variant(base, integrator=integ, step=h, rate=1 / h) for h in SCAN_STEPS],
                     segment_check)
        allr = list(zip(SCAN_STEPS, res))
        crossings += sum(v[1] for _, r in allr for v in r["post"].values())
        for lo, hi in bands:
            sel = [(h, r) for h, r in allr if lo - 1e-9 <= h <= hi + 1e-9]
            ok = [(h, r) for h, r in sel if r["rc"] == 0]
            dd = [(dist(r["s"]["consensus"]["point"], PAPER[base]), h) for h, r in ok]
            dev = [dist(r["s"]["consensus"]["point"], dopri_point) for _, r in ok]
            far = max((max(abs(v) for v in r["s"]["consensus"]["point"]) for _, r in ok), default=None)
            rows.append([integ, f"{lo:.3f}–{hi:.3f}", len(sel), len(sel) - len(ok),
                         sum(1 for d in dev if d > 0.1),
                         f(max(dev), 3) if dev else "—",
                         f(far, 1) if far is not None else "—",
                         f"{min(dd)[0]:.3f} (h = {min(dd)[1]})" if dd else "—",
                         f(statistics.median(d for d, _ in dd), 3) if dd else "—"])
        for d, h, r in sorted((dist(r["s"]["consensus"]["point"], PAPER[base]), h, r)
                              for h, r in allr if r["rc"] == 0)[:4]:
            best_rows.append([integ, h, pt(r["s"]["consensus"]["point"], 3), f(d, 3),
                              f(r["s"]["certificate"]["gap_rel"], 3)])
    out("### Table 2b — Sec. 5.2 with fixed steps h = 0.005, 0.006, …, 0.100 s", "",
        "Command: `python3 experiments/paper.py --section 2` (96 Euler and 96 RK4 runs, obstacles present from t = 0).", "",
        table(["integrator", "h (s)", "runs", "violations (exit 1)", "runs > 0.1 m from dopri5",
               "max ‖point − dopri5‖ (m)", "max |coordinate| of the point (m)",
               "min ‖Δ paper‖ (m)", "median ‖Δ paper‖ (m)"], rows), "",
        "Closest non-violating steps to the paper's point:", "",
        table(["integrator", "h (s)", "consensus point", "‖Δ paper‖ (m)", "gap_rel"], best_rows), "",
        f"Segment check over these 192 runs: {crossings} step(s) jump over a collision zone undetected.", "")


def appear_point_rows(res):
    return [r["s"]["consensus"]["point"] for r in res if r["rc"] == 0]


def section3(R):
    base = "5-2"
    G = APPEAR_GRID
    keys = [(a, b) for a in G for b in G]
    res = R.many([variant(base, appear={"obstacle-1": a, "obstacle-3": b}) for a, b in keys])
    grid = dict(zip(keys, res))
    distinct = {}
    rows = []
    for a in G:
        row = [f"**{a}**"]
        for b in G:
            r = grid[(a, b)]
            if r["rc"]:
                row.append("viol.")
                continue
            p = r["s"]["consensus"]["point"]
            row.append(f"{dist(p, PAPER[base]):.3f}")
            distinct.setdefault(tuple(round(v, 3) for v in p), []).append((a, b))
        rows.append(row)
    viol = [(a, b, r) for (a, b), r in grid.items() if r["rc"]]
    ok = [((a, b), r) for (a, b), r in grid.items() if r["rc"] == 0]
    (ba, bb), br = min(ok, key=lambda kr: (round(dist(kr[1]["s"]["consensus"]["point"], PAPER[base]), 8), kr[0]))
    out("### Table 3a — ‖consensus point − paper‖ (m) against appear times (dopri5)", "",
        "Command: `python3 experiments/paper.py --section 3` (variants of `scenarios/paper-5-2.toml` "
        "with `appear-at-s` added to obstacle-1 and obstacle-3; obstacle-2 present from 0). "
        "Rows: obstacle-1 (23, 24, 22) appear time (s); columns: obstacle-3 (7, 7, 7) appear time (s).", "",
        table(["obst.-1 \\ obst.-3"] + [str(b) for b in G], rows), "",
        f"Closest: obstacle-1 at {ba} s, obstacle-3 at {bb} s: {pt(br['s']['consensus']['point'])}, "
        f"{dist(br['s']['consensus']['point'], PAPER[base]):.4f} m from the paper "
        f"({sum(1 for _, r in ok if abs(dist(r['s']['consensus']['point'], PAPER[base]) - dist(br['s']['consensus']['point'], PAPER[base])) < 1e-8)} cells tie within 1e-8 m; the earliest is named). "
        f"Violations: {len(viol)} of {len(keys)} cells.", "")
    rows = []
    for p, cells in sorted(distinct.items(), key=lambda kv: dist(kv[0], PAPER[base])):
        o1 = sorted({a for a, _ in cells})
        o3 = sorted({b for _, b in cells})
        rows.append([pt(p, 3), f(dist(p, PAPER[base]), 3), len(cells),
                     ", ".join(map(str, o1)), ", ".join(map(str, o3))])
    out("Distinct outcomes of the grid (points rounded to 1 mm):", "",
        table(["consensus point", "‖Δ paper‖ (m)", "cells", "obstacle-1 times", "obstacle-3 times"], rows), "")

    # 3b: 1-D scans.
    rows, all_points = [], appear_point_rows(res)
    for oid, who in (("obstacle-1", "auv2"), ("obstacle-3", "auv1")):
        rs = R.many([variant(base, appear={oid: a}) for a in APPEAR_FINE])
        all_points += appear_point_rows(rs)
        vt = [a for a, r in zip(APPEAR_FINE, rs) if r["rc"]]
        okr = [(a, r) for a, r in zip(APPEAR_FINE, rs) if r["rc"] == 0]
        dd = [(dist(r["s"]["consensus"]["point"], PAPER[base]), a, r) for a, r in okr]
        d0, a0, r0 = min(dd, key=lambda x: (round(x[0], 8), x[1]))
        jumps = [(r["s"]["certificate"]["V_jumps"], a) for a, r in okr]
        rows.append([oid, f"{vt[0]:.2f}–{vt[-1]:.2f} ({len(vt)} times)" if vt else "none",
                     f"{d0:.4f} at {a0:.2f} s", pt(r0["s"]["consensus"]["point"], 3),
                     f"{max(d for d, _, _ in dd):.4f}", f"{max(jumps)[0]:.1f} at {max(jumps)[1]:.2f} s"])
    out("### Table 3b — one obstacle's appear time scanned, 0 to 2 s by 0.01 s (the other two present from 0)", "",
        "Command: `python3 experiments/paper.py --section 3`.", "",
        table(["scanned", "appear times with a violation (s)", "min ‖Δ paper‖ (m)", "its point",
               "max ‖Δ paper‖ (m)", "largest V jump"], rows), "")

    # 3c: 2-D refinement where the appear time matters.
    keys = [(a, b) for a in REFINE_O1 for b in REFINE_O3]
    rs = R.many([variant(base, appear={"obstacle-1": a, "obstacle-3": b}) for a, b in keys])
    all_points += appear_point_rows(rs)
    okr = [(k, r) for k, r in zip(keys, rs) if r["rc"] == 0]
    (ba, bb), br = min(okr, key=lambda kr: (round(dist(kr[1]["s"]["consensus"]["point"], PAPER[base]), 8), kr[0]))
    lo = [min(p[k] for p in all_points) for k in range(3)]
    hi = [max(p[k] for p in all_points) for k in range(3)]
    out("### Table 3c — 2-D refinement: obstacle-1 at 0.75–1.10 s × obstacle-3 at 0.40–0.90 s, by 0.01 s", "",
        "Command: `python3 experiments/paper.py --section 3`.", "",
        table(["runs", "violations", "closest (obst.-1, obst.-3) (s)", "its point", "‖Δ paper‖ (m)"],
              [[len(keys), len(keys) - len(okr), f"({ba}, {bb})", pt(br["s"]["consensus"]["point"]),
                f"{dist(br['s']['consensus']['point'], PAPER[base]):.4f}"]]), "",
        f"Range of each coordinate of the consensus point over all {len(all_points)} non-violating "
        f"appear-time runs of tables 3a–3c:", "",
        table(["", "x", "y", "z"],
              [["min", *(f"{v:.3f}" for v in lo)], ["max", *(f"{v:.3f}" for v in hi)],
               ["paper", *PAPER[base]]]), "")

    # 3d: the appear-time grid again with a fixed step.
    rows = []
    for integ, h in (("euler", 0.01), ("euler", 0.05)):
        keys = [(a, b) for a in G for b in G]
        rs = R.many([variant(base, integrator=integ, step=h, appear={"obstacle-1": a, "obstacle-3": b})
                     for a, b in keys])
        okr = [(k, r) for k, r in zip(keys, rs) if r["rc"] == 0]
        (ba, bb), br = min(okr, key=lambda kr: (round(dist(kr[1]["s"]["consensus"]["point"], PAPER[base]), 8), kr[0]))
        rows.append([f"{integ}, h = {h} s", len(keys) - len(okr), f"({ba}, {bb})",
                     pt(br["s"]["consensus"]["point"], 3),
                     f"{dist(br['s']['consensus']['point'], PAPER[base]):.3f}"])
    out("### Table 3d — the grid of table 3a with a fixed-step integrator", "",
        "Command: `python3 experiments/paper.py --section 3`.", "",
        table(["integrator", "violations (of 81)", "closest (obst.-1, obst.-3) (s)", "its point",
               "‖Δ paper‖ (m)"], rows), "")

    # 3e: closest approach of each vehicle's path to the paper's point.
    r = R.one(variant(base, rate=100.0), closest_to_paper_52)
    rows = [[v, f"{d:.4f}", f"{t:.2f}", f"{sp:.2f}"] for v, (d, t, sp) in sorted(r["post"].items())]
    out("### Table 3e — closest approach of each vehicle's path to (15.28, 18.59, 15.69) (dopri5, 100 Hz samples)", "",
        "Command: `python3 experiments/paper.py --section 3`.", "",
        table(["vehicle", "min distance (m)", "at t (s)", "fleet spread then (m)"], rows), "")


def cert_rows(summaries, extra):
    keys = ["J", "J1", "J2", "J3", "V0", "V_end", "V_jumps", "gap_rel", "h_min", "h_min_t",
            "h_min_vehicle", "h_nonnegative"]
    rows = []
    for k in keys:
        rows.append([k] + [f(s["certificate"][k], 6) if isinstance(s["certificate"][k], float)
                           else f(s["certificate"][k]) for s in summaries])
    rows.append(["J2 + J3 − J1"] + [f"{s['certificate']['J2'] + s['certificate']['J3'] - s['certificate']['J1']:.2e}" for s in summaries])
    rows.append(["J1 − (V0 − V_end)/2"] + [
        "—" if s["certificate"]["V_end"] is None else
        f"{s['certificate']['J1'] - (s['certificate']['V0'] - s['certificate']['V_end']) / 2:.2e}"
        for s in summaries])
    rows += extra
    return rows


def section4(R):
    s1, s2 = R.one(variant("5-1"))["s"], R.one(variant("5-2"))["s"]
    d1, d2 = (R.one(variant(b, max_step=1e-3))["s"] for b in ("5-1", "5-2"))
    entries = []
    for s in (s1, s2):
        ev = [e for e in s["zone_events"] if e["event"] == "enter-reaction"]
        entries.append("; ".join(f"{e['vehicle']} → {e['obstacle']} at {e['t']:.4f} s" for e in ev) or "none")
    extra = [["h_min with max-step-s = 1e-3 (denser sampling of h)", f(d1["certificate"]["h_min"], 6),
              f"{d2['certificate']['h_min']:.6f} at {d2['certificate']['h_min_t']:.4f} s"],
             ["reaction-zone entries", *entries]]
    out("### Table 4 — optimality certificate at the paper's weights (w_p = 0.8, w_c = 4; dopri5, rtol = atol = 1e-10)", "",
        "Command: `python3 experiments/paper.py --section 4` (the shipped scenarios as they are, "
        "plus the same with `max-step-s = 1e-3`).", "",
        table(["figure", "Sec. 5.1", "Sec. 5.2"], cert_rows([s1, s2], extra)), "")


def wp_run(R, wp, wc=4.0, horizon="80"):
    if horizon == "80":
        return R.one(variant("5-2", wp=wp, wc=wc))
    # Horizon scaled with the consensus time constant: at least the 80 s of (0.8, 4) in units of
    # w_c / w_p, with the same number of samples.
    dur = max(80.0, 80.0 * (0.8 / 4.0) / (wp / wc))
    return R.one(variant("5-2", wp=wp, wc=wc, duration=dur, rate=10.0 * 80.0 / dur))


def first_entry(s):
    ev = [e["t"] for e in s["zone_events"] if e["event"] == "enter-reaction"]
    return min(ev) if ev else None


def section5(R):
    rows, ok80, okscaled = [], [], []
    R.many([variant("5-2", wp=w) for w in WP_GRID])  # in parallel; wp_run reads the cache
    for wp in WP_GRID:
        a, b = wp_run(R, wp)["s"], wp_run(R, wp, horizon="scaled")["s"]
        ok80.append(a["certificate"]["h_nonnegative"])
        okscaled.append(b["certificate"]["h_nonnegative"])
        te = first_entry(b)
        rows.append([wp, f(a["certificate"]["h_nonnegative"]), f(a["certificate"]["h_min"], 4),
                     f(a["certificate"]["h_min_t"], 3), f(first_entry(a), 4) if first_entry(a) else "none",
                     f"{a['consensus']['spread_m']:.2g}",
                     f"{b['duration_s']:.0f}", f(b["certificate"]["h_nonnegative"]),
                     f(b["certificate"]["h_min"], 4), f(te, 4) if te else "none",
                     f"{wp * te:.6f}" if te else "—", f"{b['consensus']['spread_m']:.2g}"])
    out("### Table 5a — Remark 3's condition h ≥ 0 along the Sec. 5.2 trajectory against w_p (w_c = 4, dopri5)", "",
        "Command: `python3 experiments/paper.py --section 5` (variants of `scenarios/paper-5-2.toml` with `w-p` "
        "replaced; \"scaled\": `duration-s` = max(80, 16·w_c/w_p) and `rate-hz` = 800/duration, i.e. the same "
        "span in units of the consensus time constant w_c/w_p as the paper's 80 s at w_p = 0.8).", "",
        table(["w_p", "h ≥ 0 (80 s)", "h_min (80 s)", "t of h_min (s)", "first reaction entry (s)",
               "spread at 80 s (m)", "scaled duration (s)", "h ≥ 0 (scaled)", "h_min (scaled)",
               "first entry t_e (s)", "w_p·t_e", "final spread (m)"], rows), "")

    def interval(flags):
        # True on a prefix of the grid only?
        seen_false = False
        for x in flags:
            if not x:
                seen_false = True
            elif seen_false:
                return False
        return True

    lines = []
    for name, flags, hz in (("80 s horizon", ok80, "80"), ("scaled horizon", okscaled, "scaled")):
        good = [w for w, x in zip(WP_GRID, flags) if x]
        bad = [w for w, x in zip(WP_GRID, flags) if not x]
        if not good:
            lines.append([name, "none of the grid", "—", "—", "—", "—", "—"])
            continue
        lo = max(good)
        hi = min(w for w in bad if w > lo) if any(w > lo for w in bad) else None
        if hi is None:
            lines.append([name, f"all of the grid", "—", "—", "—", "—", "—"])
            continue
        n = 0
        while (hi - lo) / hi > BISECT_REL:
            mid = 0.5 * (lo + hi)
            n += 1
            if wp_run(R, mid, horizon=hz)["s"]["certificate"]["h_nonnegative"]:
                lo = mid
            else:
                hi = mid
        lines.append([name, "yes" if interval(flags) else "**no**", f"{lo:.6g}", f"[{lo:.6g}, {hi:.6g}]",
                      f"{(hi - lo) / hi:.1e}", n, ", ".join(map(str, good))])
    te08 = first_entry(R.one(variant("5-2"))["s"])
    out("### Table 5b — largest w_p with h ≥ 0 along the trajectory, by bisection (w_c = 4)", "",
        "Command: `python3 experiments/paper.py --section 5` (each bisection point is a new run).", "",
        table(["horizon", "grid set {h ≥ 0} an interval (0, w*]?", "largest w_p with h ≥ 0", "bracket",
               "relative width", "bisection runs", "grid points with h ≥ 0"], lines), "",
        f"Prediction from time scaling (before its first reaction-zone entry the fleet moves on the "
        f"obstacle-free path, traversed at a speed ∝ w_p): the first entry happens at "
        f"t_e(w_p) = 0.8·{te08:.6f}/w_p s, inside 80 s iff w_p > 0.8·{te08:.6f}/80 = "
        f"{0.8 * te08 / 80:.6g}.", "")

    rows = []
    for wc, wp in WC_CHECK:
        s = wp_run(R, wp, wc=wc, horizon="scaled")["s"]
        rows.append([wc, wp, f"{s['duration_s']:.0f}", f(s["certificate"]["h_nonnegative"]),
                     f(s["certificate"]["h_min"], 4), f(first_entry(s), 4) if first_entry(s) else "none",
                     f"{s['consensus']['spread_m']:.2g}", s["verdict"]])
    out("### Table 5c — the same with other w_c (scaled horizon)", "",
        "Command: `python3 experiments/paper.py --section 5`.", "",
        table(["w_c", "w_p", "duration (s)", "h ≥ 0", "h_min", "first reaction entry (s)",
               "final spread (m)", "verdict"], rows), "")


SECTIONS = {1: section1, 2: section2, 3: section3, 4: section4, 5: section5}


def main():
    global BIN
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--section", type=int, action="append", choices=sorted(SECTIONS),
                    help="only this section (repeatable; default: all)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2, help="parallel runs")
    ap.add_argument("--keep", metavar="DIR", help="keep variant files and run directories in DIR")
    args = ap.parse_args()
    if not BIN.exists():
        sys.exit(f"{BIN} not found: run `cargo build --release` first")
    version = subprocess.run([str(BIN), "--version"], capture_output=True, text=True).stdout.strip()
    if args.keep:
        Path(args.keep).mkdir(parents=True, exist_ok=True)
        work = args.keep
    else:
        work = tempfile.mkdtemp(prefix="shoal-paper-")
    # A private copy of the binary: a concurrent `cargo build` cannot swap it mid-run.
    binary = Path(work) / "shoal-bin"
    shutil.copy2(BIN, binary)
    BIN = binary
    sha = hashlib.sha256(binary.read_bytes()).hexdigest()[:12]
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip() or "?"
    R = Runner(work, args.jobs, bool(args.keep))
    out(f"<!-- generated by experiments/paper.py: {version}, binary sha256 {sha}…, "
        f"git HEAD {head} -->", "")
    try:
        for k in args.section or sorted(SECTIONS):
            SECTIONS[k](R)
    finally:
        if args.keep:
            with open(Path(work) / "index.tsv", "w") as fh:
                for (text, _), r in R.cache.items():
                    fh.write(f"{r['key']}\t{r['rc']}\t{r['s']['integrator'] if r['s'] else ''}\n")
        else:
            shutil.rmtree(work, ignore_errors=True)
    print(f"<!-- {R.runs} runs -->", file=sys.stderr)


if __name__ == "__main__":
    main()
