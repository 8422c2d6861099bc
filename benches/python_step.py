#!/usr/bin/env python3
"""A control tick from Python: shoal.Sim.step for 5 and 100 BlueROV2 Heavy (20 physics steps per
tick; the fleet of benches/stepping.rs, the same text), beside the same ticks over the iceoryx2
lockstep bridge (`shoal run --controller external` answered by shoal.bridge in this process).
The run loop alone per tick is `cargo bench --bench stepping`; the Python-side overhead is the
difference. Medians of single ticks, microseconds.

    python3 -m pip install "./python[bridge]" && cargo build --release
    python3 benches/python_step.py [--ticks 3000]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import shoal
from shoal.bridge import Client

ROOT = Path(__file__).resolve().parents[1]


def fleet_text(n):
    """benches/stepping.rs's fleet_text(n)."""
    t = (
        'name = "step-bench"\nduration-s = 36000.0\nplant = "rigid"\n[rigid]\nphysics-rate-hz = 200.0\n'
        "control-rate-hz = 10.0\nspeed-limit-m-s = 0.6\n[law]\nw-p = 0.8\nw-c = 4.0\n[graph]\n"
        'topology = "ring"\n[consensus]\nstop = false\n'
    )
    for i in range(n):
        t += (
            f'[[vehicles]]\nid = "v{i}"\nposition-m = [{8 * (i % 10)}.0, {8 * (i // 10)}.0, -10.0]\n'
            f"offset-m = [{5 * (i % 10)}.0, {5 * (i // 10)}.0, 0.0]\n"
            'model = "../models/bluerov2-heavy.toml"\n'
        )
    return t


def ticks_of(f, ticks):
    for _ in range(ticks // 10):
        f()
    d = []
    for _ in range(ticks):
        t0 = time.perf_counter_ns()
        f()
        d.append(time.perf_counter_ns() - t0)
    return statistics.median(d) / 1e3


def over_bridge(path, n, ticks):
    """Per tick over the bridge: a lockstep run of `ticks` ticks answered with zero velocities
    at once from this process; the run's own wall time over its ticks."""
    text = fleet_text(n).replace("duration-s = 36000.0", f"duration-s = {ticks / 10.0}")
    p = path.with_name(f"bridge-{n}.toml")
    p.write_text(text)
    run_id = f"pystep{os.getpid()}n{n}"
    out = Path(tempfile.mkdtemp(prefix="shoal-pystep-"))
    binary = os.environ.get("SHOAL_BIN", str(ROOT / "target" / "release" / "shoal"))
    run = subprocess.Popen([binary, "run", str(p), "--controller", "external", "--run-id", run_id, "--out", str(out),
                            "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    with Client.connect(run_id, wait_s=30) as c:
        zero = np.zeros((len(c.mine), 3))
        while (st := c.next_state(10.0)) is not None:
            c.send(st.tick, zero, c.mine)
    assert run.wait(60) == 0, run.stderr.read()
    s = json.loads((out / "summary.json").read_text())
    return 1e6 * s["wall_s"] / s["bridge"]["ticks"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=3000)
    args = ap.parse_args()
    path = ROOT / "benches" / "step-bench.toml"
    print(f"{'vehicles':>8} {'Sim.step()':>12} {'Sim.step(u)+read':>17} {'bridge tick':>12}   (µs per tick, median)")
    for n in (5, 100):
        cwd = os.getcwd()
        os.chdir(ROOT / "benches")  # the text's model path is relative to benches/
        try:
            s = shoal.load(fleet_text(n))
        finally:
            os.chdir(cwd)
        sim = shoal.Sim(s)
        bare = ticks_of(sim.step, args.ticks)
        sim = shoal.Sim(s)
        u = np.tile([0.1, 0.0, 0.0], (n, 1))

        def commanded():
            sim.step(velocity=u)
            return sim.positions

        with_u = ticks_of(commanded, args.ticks)
        bridge = over_bridge(path, n, args.ticks)
        print(f"{n:>8} {bare:>12.1f} {with_u:>17.1f} {bridge:>12.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
