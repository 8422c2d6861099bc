"""shoal.bridge: the package's iceoryx2 client against a `shoal run --controller external`."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, shoal_bin
from shoal.bridge import BridgeError, Client

sys.path.insert(0, str(ROOT / "examples" / "python"))
from controller import Law  # noqa: E402


def test_the_client_flies_the_flagship_in_lockstep(tmp_path, short_flagship):
    run_id = f"pytest{os.getpid()}lock"
    out = tmp_path / "run"
    run = subprocess.Popen(
        [str(shoal_bin()), "run", str(short_flagship), "--controller", "external", "--run-id", run_id, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with Client.connect(run_id, wait_s=30) as c:
            assert c.setup.names == ["auv1", "auv2", "auv3", "auv4", "auv5"]
            law, ticks, last = Law(c.setup), 0, -1
            while (state := c.next_state(10.0)) is not None:
                assert state.tick == last + 1, "lockstep: every tick, in order"
                last = state.tick
                assert state.positions.shape == (5, 3) and np.all(np.isfinite(state.positions))
                c.send(state.tick, law.command(state.positions, state.t)[c.mine])
                ticks += 1
            assert c.ended
        assert run.wait(timeout=60) == 0, run.stderr.read()
    finally:
        run.kill()
    s = json.loads((out / "summary.json").read_text())
    b = s["bridge"]
    assert (s["verdict"], b["faults_total"], b["answered_ticks"]) == ("pass", 0, b["ticks"])
    assert b["ticks"] == ticks


def test_no_run_says_what_to_start():
    with pytest.raises(BridgeError, match="no shoal run with id 'nobody-here' appeared within 0.2 s"):
        Client.connect("nobody-here", wait_s=0.2)
