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
            f'[[vehicles]]\nid = "v{i}"\nposition-m = [{5 * (i % 10)}.0, {5 * (i // 10)}.0, -10.0]\n'
            f"offset-m = [{5 * (i % 10)}.0, {5 * (i // 10)}.0, 0.0]\n"
            'model = "../models/bluerov2-heavy.toml"\n'
        )
    return t


def ticks_of(sim, f, ticks):
    """(median µs per tick seen from Python, median µs of it outside the simulation): each
    tick's time from Python less the time its step spent in Rust (Sim.last_step_s), so the
    binding's overhead is measured on the same tick, not as a difference of two noisy runs."""
    for _ in range(ticks // 10):
        f()
    whole, over = [], []
    for _ in range(ticks):
        t0 = time.perf_counter_ns()
        f()
        dt = time.perf_counter_ns() - t0
        whole.append(dt)
        over.append(dt - 1e9 * sim.last_step_s)
    return statistics.median(whole) / 1e3, statistics.median(over) / 1e3


def cli_run(path, n, ticks, bridged):
    """Per tick of a `shoal run` of `ticks` ticks (its own wall time over its ticks): alone, or
    in lockstep answered at once with zero velocities by shoal.bridge in this process."""
    text = fleet_text(n).replace("duration-s = 36000.0", f"duration-s = {ticks / 10.0}")
    p = path.with_name(f"cli-{n}.toml")
    p.write_text(text)
    run_id = f"pystep{os.getpid()}n{n}"
    out = Path(tempfile.mkdtemp(prefix="shoal-pystep-"))
    binary = os.environ.get("SHOAL_BIN", str(ROOT / "target" / "release" / "shoal"))
    extra = ["--controller", "external", "--run-id", run_id] if bridged else []
    run = subprocess.Popen([binary, "run", str(p), "--out", str(out), "--quiet", *extra],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if bridged:
        with Client.connect(run_id, wait_s=30) as c:
            zero = np.zeros((len(c.mine), 3))
            while (st := c.next_state(10.0)) is not None:
                c.send(st.tick, zero, c.mine)
    assert run.wait(600) == 0, run.stderr.read()
    s = json.loads((out / "summary.json").read_text())
    p.unlink()
    return 1e6 * s["wall_s"] / (ticks)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=3000)
    args = ap.parse_args()
    path = ROOT / "benches" / "step-bench.toml"
    print(f"{'vehicles':>8} {'Sim.step()':>18} {'Sim.step(u)+read':>18} {'shoal run':>10} {'bridged run':>12}")
    print(f"{'':>8} {'tick (outside)':>18} {'tick (outside)':>18} {'per tick':>10} {'per tick':>12}   µs")
    for n in (5, 100):
        cwd = os.getcwd()
        os.chdir(ROOT / "benches")  # the text's model path is relative to benches/
        try:
            s = shoal.load(fleet_text(n))
        finally:
            os.chdir(cwd)
        sim = shoal.Sim(s)
        bare = ticks_of(sim, sim.step, args.ticks)
        sim = shoal.Sim(s)
        u = np.tile([0.1, 0.0, 0.0], (n, 1))

        def commanded():
            sim.step(velocity=u)
            return sim.positions

        with_u = ticks_of(sim, commanded, args.ticks)
        alone = cli_run(path, n, args.ticks, False)
        bridge = cli_run(path, n, args.ticks, True)
        print(f"{n:>8} {bare[0]:>9.1f} ({bare[1]:>5.2f}) {with_u[0]:>9.1f} ({with_u[1]:>5.2f}) {alone:>10.1f} {bridge:>12.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
