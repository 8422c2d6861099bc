"""shoal from Python: scenarios, whole runs, sweeps, and a run stepped one control tick at a time.

    import shoal
    s = shoal.load("scenarios/fleet-5-bluerov2-hull-aware.toml")
    r = shoal.run(s, seed=3)
    r.verdict, r.summary["consensus"]["spread_m"], r.trajectory["x_m"]

    sim = shoal.Sim(s)
    while sim.step():          # no commands: every vehicle flies the built-in law
        sim.positions          # (n, 3) NumPy array, m

The simulation is the Rust library itself (the native module ``shoal._shoal``): the same
scenario, seed and commands give the same bytes as the ``shoal`` command line. Units are SI;
the world frame is x east, y north, z up. ``shoal.env`` is a PettingZoo environment,
``shoal.bridge`` the client of a run flown by an external controller.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from . import _shoal
from .errors import ScenarioError

__all__ = ["Scenario", "ScenarioError", "Sim", "RunResult", "SweepResult", "load", "run", "sweep"]
__version__ = _shoal.__version__

Scenario = _shoal.Scenario
Sim = _shoal.Sim

PathOrText = Union[str, "os.PathLike[str]"]


def load(source: PathOrText) -> Scenario:
    """A validated scenario from a file path, or from TOML text.

    A string is read as TOML text when it holds a newline or an ``=`` and names no file;
    models named in text resolve against the working directory. Bad input raises
    :class:`ScenarioError` with file, key path, line/column and reason.
    """
    if isinstance(source, os.PathLike):
        return _shoal.load(os.fspath(source), False)
    if not isinstance(source, str):
        raise TypeError(f"load() takes a path or TOML text, not {type(source).__name__}")
    is_text = ("\n" in source or "=" in source) and not os.path.isfile(source)
    return _shoal.load(source, is_text)


def _scenario(s: Union[Scenario, PathOrText]) -> Scenario:
    return s if isinstance(s, Scenario) else load(s)


@dataclass
class RunResult:
    """One run: its verdict, its summary.json as a dict, and trajectory.csv by column.

    ``trajectory`` maps each column of trajectory.csv (``t_s``, ``x_m``, ``qw``, ``ux_m_s``,
    ``thrust_n``, ``saturated``, …) to a float array with one entry per row, and ``vehicle``
    to an array of ids; ``positions(id)`` picks one vehicle's (T, 3) positions.
    """

    summary: dict
    trajectory: dict
    out: Optional[Path] = None

    @property
    def verdict(self) -> str:
        """"pass", "fail" or "interrupted"."""
        return self.summary["verdict"]

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    def rows(self, vehicle: str) -> np.ndarray:
        """A boolean mask of one vehicle's rows."""
        return self.trajectory["vehicle"] == vehicle

    def positions(self, vehicle: str) -> np.ndarray:
        m = self.rows(vehicle)
        return np.stack([self.trajectory[c][m] for c in ("x_m", "y_m", "z_m")], axis=1)


def run(
    scenario: Union[Scenario, PathOrText],
    *,
    seed: Optional[int] = None,
    plant: Optional[str] = None,
    out: Optional[PathOrText] = None,
) -> RunResult:
    """Runs a scenario to its end (the GIL is released; Ctrl-C stops the run, which leaves
    its summary marked interrupted, then raises KeyboardInterrupt).

    ``seed`` overrides the scenario's, ``plant`` ("ideal" or "rigid") its plant, and ``out``
    is a run directory for summary.json and trajectory.csv (without one nothing is kept).
    """
    s = _scenario(scenario)
    summary, cols = _shoal.run(s, seed, plant, None if out is None else os.fspath(out))
    cols["vehicle"] = np.array(cols["vehicle"])
    return RunResult(summary=summary, trajectory=cols, out=None if out is None else Path(out))


def _number(text: str) -> Any:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


@dataclass
class SweepResult:
    """A sweep: the sweep CSV's rows (axis values, seed, verdict and figures; numbers parsed),
    each run's summary (None for a run that could not start), and the CSV text itself."""

    rows: list
    summaries: list
    csv: str
    columns: list = field(default_factory=list)

    def write(self, path: PathOrText) -> None:
        Path(path).write_text(self.csv)


def sweep(
    scenario: Union[Scenario, PathOrText],
    axes: Mapping[str, Sequence[Any]],
    *,
    fixed: Optional[Mapping[str, Any]] = None,
    seeds: int = 1,
    seed0: int = 0,
    jobs: Optional[int] = None,
    out: Optional[PathOrText] = None,
) -> SweepResult:
    """Runs the grid of ``axes`` (scenario key path → values, as ``shoal sweep --axis``) ×
    ``seeds`` seeds from ``seed0`` (0 by default, as on the command line), with ``fixed`` keys set in
    every run, on ``jobs`` threads (all cores by default). Every variant is validated before
    the first run. ``out`` writes the sweep CSV there, as ``shoal sweep --out`` does.
    """
    s = _scenario(scenario)
    for k, v in axes.items():
        if isinstance(v, (str, bytes)):
            raise TypeError(f"the values of axis {k!r} must be a list, not the string {v!r}")
    text, summaries = _shoal.sweep(
        s,
        [(k, list(v)) for k, v in axes.items()],
        list((fixed or {}).items()),
        int(seeds),
        seed0,
        jobs,
    )
    reader = csv.DictReader(io.StringIO(text))
    rows = [{k: _number(v) for k, v in r.items()} for r in reader]
    result = SweepResult(
        rows=rows,
        summaries=[None if j is None else json.loads(j) for j in summaries],
        csv=text,
        columns=list(reader.fieldnames or []),
    )
    if out is not None:
        result.write(out)
    return result
