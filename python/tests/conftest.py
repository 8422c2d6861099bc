"""Shared paths: the repository, its scenarios, and the `shoal` command line to compare with."""
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
FLAGSHIP = SCENARIOS / "fleet-5-bluerov2-hull-aware.toml"


def shoal_bin() -> Path:
    """The CLI that `cargo build` made (SHOAL_BIN overrides)."""
    if "SHOAL_BIN" in os.environ:
        return Path(os.environ["SHOAL_BIN"])
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "shoal"
        if p.exists():
            return p
    pytest.fail("no shoal binary: run `cargo build` first or set SHOAL_BIN")


def cli(*args, **kw):
    return subprocess.run([str(shoal_bin()), *map(str, args)], capture_output=True, text=True, **kw)


def shortened(path: Path, duration: float) -> str:
    """The scenario's text with another duration and its model paths made absolute (so that the
    text reads the same from anywhere)."""
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith("duration-s"):
            line = f"duration-s = {duration}"
        lines.append(line.replace('"../models/', f'"{ROOT}/models/'))
    return "\n".join(lines) + "\n"


@pytest.fixture
def short_flagship(tmp_path):
    """The flagship cut to 20 s, as a file of its own."""
    p = tmp_path / "flagship-20s.toml"
    p.write_text(shortened(FLAGSHIP, 20.0))
    return p
