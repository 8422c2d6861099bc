"""Scenarios, whole runs and sweeps from Python against the command line's bytes."""
import json
import os
import signal
import tempfile
from pathlib import Path
import threading
import time

import numpy as np
import pytest

import shoal
from conftest import FLAGSHIP, ROOT, SCENARIOS, cli, shortened


def test_a_file_and_its_text_load_the_same_scenario():
    a = shoal.load(FLAGSHIP)
    b = shoal.load(str(FLAGSHIP))
    c = shoal.load(shortened(FLAGSHIP, 240.0))
    assert a.vehicles == b.vehicles == c.vehicles == ["auv1", "auv2", "auv3", "auv4", "auv5"]
    assert (a.plant, a.duration, c.source.endswith("<string>")) == ("rigid", 240.0, True)
    d = a.describe()
    assert len(d["edges"]) > 0 and len(d["obstacles"]) == len(a.obstacles)


@pytest.mark.parametrize(
    "text, key, line, reason",
    [
        ("name = 'x'\nduration-s = [", "", 2, "unclosed array"),
        (shortened(FLAGSHIP, 240.0).replace("duration-s = 240.0", "duration-s = -1.0"), "duration-s", None, ""),
        (shortened(FLAGSHIP, 240.0).replace("[consensus]", "[consensus]\nbogus = 1"), "consensus.bogus", None, "unknown"),
    ],
)
def test_bad_input_raises_scenario_error_with_file_key_line_and_the_cli_s_text(tmp_path, text, key, line, reason):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(shoal.ScenarioError) as e:
        shoal.load(p)
    first = e.value.problems[0]
    assert first["file"] == str(p)
    assert first["key"] == key
    if line is not None:
        assert first["line"] == line and first["column"] >= 1
    assert reason in first["reason"]
    assert isinstance(e.value, ValueError)
    # The same text `shoal validate` prints.
    out = cli("validate", p)
    assert out.returncode == 2
    assert str(e.value) in out.stderr, (str(e.value), out.stderr)


def test_a_missing_file_names_the_file():
    with pytest.raises(shoal.ScenarioError) as e:
        shoal.load(ROOT / "no-such.toml")
    assert "no-such.toml" in str(e.value) and "cannot read" in str(e.value)


def test_a_run_writes_the_bytes_of_the_cli_and_returns_its_summary_and_columns(tmp_path, short_flagship):
    py, sh = tmp_path / "py", tmp_path / "cli"
    r = shoal.run(short_flagship, seed=7, out=py)
    out = cli("run", short_flagship, "--seed", 7, "--out", sh)
    assert out.returncode == 0, out.stderr
    assert (py / "trajectory.csv").read_bytes() == (sh / "trajectory.csv").read_bytes()
    on_disk = json.loads((sh / "summary.json").read_text())
    for s in (on_disk, r.summary):
        s.pop("wall_s")
    assert r.summary == on_disk
    assert r.verdict == "pass" and r.passed
    rows = (sh / "trajectory.csv").read_text().splitlines()
    assert len(r.trajectory["t_s"]) == len(rows) - 1
    first = rows[1].split(",")
    assert r.trajectory["vehicle"][0] == first[1]
    assert r.trajectory["x_m"][0] == float(first[2])
    assert r.positions("auv3").shape == (len(rows[1:]) // 5, 3)


def test_a_run_without_out_keeps_nothing_and_the_plant_can_be_changed():
    scratch = lambda: {p.name for p in Path(tempfile.gettempdir()).glob(f"shoal-py-{os.getpid()}-*")}
    before = scratch()
    r = shoal.run(SCENARIOS / "paper-5-1.toml", plant="ideal")
    assert scratch() == before, "the scratch run directory is removed"
    assert r.out is None and r.verdict == "pass"
    assert np.all(np.isfinite(r.trajectory["x_m"]))
    with pytest.raises(ValueError):
        shoal.run(SCENARIOS / "paper-5-1.toml", plant="sideways")


def test_ctrl_c_interrupts_a_run_which_leaves_its_summary_saying_so(tmp_path):
    long = tmp_path / "long.toml"
    # Hours of simulated time (minutes of wall time), the consensus stop rule off.
    long.write_text(shortened(FLAGSHIP, 36000.0).replace("stop = true", "stop = false"))
    out = tmp_path / "run"
    # Python turns SIGINT into KeyboardInterrupt only if SIGINT was not ignored when it started;
    # a job started in the background without job control (nohup …  &) inherits it ignored.
    # The test says what Ctrl-C does where it reaches the interpreter, so it installs that.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            shoal.run(long, out=out)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - t0 < 30
    s = json.loads((out / "summary.json").read_text())
    assert s["verdict"] == "interrupted" and "interrupted by a signal" in s["stop_reason"]
    assert 0 < s["duration_s"] < 36000.0


def test_a_sweep_gives_the_bytes_of_the_cli_s_sweep_csv(tmp_path, short_flagship):
    csv = tmp_path / "cli.csv"
    out = cli("sweep", short_flagship, "--param", "rigid.speed-limit-m-s=0.3,0.6", "--seeds", 2, "-q", "-o", csv)
    assert out.returncode == 0, out.stderr
    r = shoal.sweep(short_flagship, {"rigid.speed-limit-m-s": [0.3, 0.6]}, seeds=2, out=tmp_path / "py.csv")
    # The sweep CSV holds no clock: the same bytes.
    assert r.csv == csv.read_text()
    assert [(row["rigid.speed-limit-m-s"], row["seed"]) for row in r.rows] == [(0.3, 0), (0.3, 1), (0.6, 0), (0.6, 1)]
    assert all(s is not None and s["verdict"] == row["verdict"] for s, row in zip(r.summaries, r.rows))
    assert (tmp_path / "py.csv").read_text() == r.csv
    with pytest.raises(ValueError, match="no-such-key"):
        shoal.sweep(short_flagship, {"rigid.no-such-key": [1.0]})
