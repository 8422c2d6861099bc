#!/usr/bin/env python3
"""The tables of EXPERIMENTS.md §7 from the CSVs experiments/sweeps.sh writes (standard library only).

Usage, from the repository root: python3 experiments/sweeps_table.py
"""
import csv
import statistics
import sys

LABELS = {"period": "send period (s)", "loss": "loss rate", "current": "cross-current (m/s, +y)"}


def med(values):
    v = sorted(values)
    return statistics.median(v) if v else None


def fmt(x, nd=3):
    return "—" if x is None else f"{x:.{nd}f}"


def table(name):
    rows = list(csv.DictReader(open(f"experiments/sweeps/{name}.csv")))
    key = list(rows[0].keys())[0]
    groups = {}
    for r in rows:
        groups.setdefault(r[key], []).append(r)
    out = [
        f"| {LABELS[name]} | pass | time to consensus, median [range] (s) | min hull clearance to an obstacle, median (m) "
        "| closest hull pair, median [min] (m) | failures (first violation) |",
        "|---:|---:|---|---:|---|---|",
    ]
    for value, g in groups.items():
        ttc = [float(r["time_to_consensus_s"]) for r in g if r["time_to_consensus_s"]]
        never = len(g) - len(ttc)
        ttc_txt = f"{fmt(med(ttc), 1)} [{fmt(min(ttc), 1)}–{fmt(max(ttc), 1)}]" if ttc else "—"
        if never:
            ttc_txt += f", {never} never" if ttc else f"never ({never})"
        hull = med([float(r["min_hull_clearance_m"]) for r in g if r["min_hull_clearance_m"]])
        pairs = [float(r["closest_hull_pair_m"]) for r in g if r["closest_hull_pair_m"]]
        far = len(g) - len(pairs)
        pair_txt = f"{fmt(med(pairs))} [{fmt(min(pairs))}]" if pairs else "—"
        if far:
            pair_txt += f"; {far} never within 0.83 m"
        kinds = {}
        for r in g:
            if r["first_violation_kind"]:
                kinds[r["first_violation_kind"]] = kinds.get(r["first_violation_kind"], 0) + 1
        fails = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) or "—"
        passes = sum(r["verdict"] == "pass" for r in g)
        out.append(f"| {value} | {passes}/{len(g)} | {ttc_txt} | {fmt(hull)} | {pair_txt} | {fails} |")
    return "\n".join(out)


if __name__ == "__main__":
    for name in sys.argv[1:] or ["period", "loss", "current"]:
        print(table(name))
        print()
