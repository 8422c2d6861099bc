"""shoal.Sim: a run stepped one control tick at a time from Python."""
import json

import numpy as np
import pytest

import shoal
from conftest import FLAGSHIP, SCENARIOS, cli, shortened


def test_stepping_with_no_commands_writes_the_bytes_of_the_cli_run(tmp_path, short_flagship):
    sim = shoal.Sim(shoal.load(short_flagship), seed=4, out=tmp_path / "sim")
    ticks = 0
    while sim.step():
        ticks += 1
    assert sim.ended and ticks + 1 == 200
    out = cli("run", short_flagship, "--seed", 4, "--out", tmp_path / "cli")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "sim" / "trajectory.csv").read_bytes() == (tmp_path / "cli" / "trajectory.csv").read_bytes()
    a = json.loads((tmp_path / "sim" / "summary.json").read_text())
    b = json.loads((tmp_path / "cli" / "summary.json").read_text())
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b
    with pytest.raises(RuntimeError, match="has ended"):
        sim.step()


def fly(sim, ticks, rng, vehicles):
    """Random commands for `vehicles`, the rest on the law; the positions seen."""
    seen = []
    for _ in range(ticks):
        u = rng.uniform(-0.4, 0.4, size=(len(vehicles), 3))
        sim.step(velocity=u, vehicles=np.array(vehicles))
        seen.append(sim.positions)
    return np.array(seen)


def test_the_same_seed_and_commands_give_the_same_states_and_reset_starts_over(tmp_path):
    # The sea trial draws random streams (acoustic losses, navigation noise): a seed matters.
    p = tmp_path / "sea.toml"
    p.write_text(shortened(SCENARIOS / "sea-trial.toml", 60.0))
    s = shoal.load(p)
    a, b = shoal.Sim(s, seed=11), shoal.Sim(p, seed=11)
    xa = fly(a, 50, np.random.default_rng(5), [1])
    xb = fly(b, 50, np.random.default_rng(5), [1])
    assert np.array_equal(xa, xb)
    assert (a.tick, a.t, a.seed) == (50, 5.0, 11)
    a.reset()
    assert (a.tick, a.t, a.seed) == (0, 0.0, 11), "reset keeps the run's seed"
    assert np.array_equal(fly(a, 50, np.random.default_rng(5), [1]), xa)
    # Another seed, another sea; other commands, another path.
    assert not np.array_equal(fly(shoal.Sim(s, seed=12), 50, np.random.default_rng(5), [1]), xa)
    assert not np.array_equal(fly(shoal.Sim(s, seed=11), 50, np.random.default_rng(6), [1]), xa)


def test_the_state_arrays_commands_and_summary(short_flagship):
    sim = shoal.Sim(shoal.load(short_flagship))
    n = len(sim.ids)
    assert sim.positions.shape == sim.velocities.shape == sim.commanded.shape == (n, 3)
    assert np.allclose(np.linalg.norm(sim.attitudes, axis=1), 1.0)
    # A velocity for every vehicle: each is tracked (after the speed limit) and recorded.
    u = np.tile([0.2, -0.1, 0.0], (n, 1))
    for _ in range(30):
        sim.step(velocity=u)
    assert np.allclose(sim.commanded, u)
    assert np.all(sim.velocities[:, 0] > 0.1), sim.velocities
    # A wrench for one vehicle; the others on the law.
    sim.step(wrench=np.zeros((1, 6)), vehicles=np.array([0]))
    assert np.array_equal(sim.commanded[0], [0.0, 0.0, 0.0])
    idx, pos, age = sim.held(0)
    assert len(idx) > 0 and np.array_equal(pos, sim.positions[idx]) and np.all(age == 0.0)
    assert sim.clearances.shape == (n,) and np.all(sim.clearances > 0)
    s = sim.summary()
    assert s["verdict"] == "interrupted" and s["stop_reason"].startswith("still running at t = 3.1 s")
    final = sim.finish()
    assert "ended by the caller" in final["stop_reason"]


def test_acoustic_links_hold_old_fixes():
    text = shortened(SCENARIOS / "sea-trial.toml", 60.0)
    sim = shoal.Sim(shoal.load(text))
    for _ in range(100):
        sim.step()
    # The station (auv0) holds a fix of the moving auv1 from seconds ago.
    moved = []
    for i in range(len(sim.ids)):
        idx, pos, age = sim.held(i)
        assert len(idx) > 0 and np.all(age > 0.0), age
        moved.append(np.abs(pos - sim.positions[idx]).max())
    assert max(moved) > 0.1, "a fix is where the neighbour was when it was sent"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"velocity": np.zeros((4, 3))}, "rows"),
        ({"velocity": np.zeros((1, 2)), "vehicles": np.array([0])}, "columns"),
        ({"velocity": np.zeros((1, 3)), "vehicles": np.array([9])}, "vehicle index 9"),
        ({"velocity": np.array([[np.nan, 0, 0]]), "vehicles": np.array([0])}, "non-finite"),
        ({"velocity": np.array([[1e4, 0, 0]]), "vehicles": np.array([0])}, "limit"),
        ({"wrench": np.array([[1e9, 0, 0, 0, 0, 0]]), "vehicles": np.array([0])}, "limit"),
        ({"velocity": np.zeros((2, 3)), "vehicles": np.array([1, 1])}, "two commands"),
        ({"velocity": np.zeros((1, 3)), "wrench": np.zeros((1, 6)), "vehicles": np.array([2])}, "two commands"),
    ],
)
def test_bad_commands_raise_and_fly_nothing(short_flagship, kwargs, message):
    sim = shoal.Sim(shoal.load(short_flagship))
    with pytest.raises(ValueError, match=message):
        sim.step(**kwargs)
    assert sim.tick == 0


def test_lists_and_float32_are_taken_and_the_end_is_said_before_a_bad_command(short_flagship):
    sim = shoal.Sim(str(short_flagship))
    sim.step(velocity=[[0.1, 0.0, 0.0]], vehicles=[0])
    sim.step(velocity=np.zeros((5, 3), dtype=np.float32))
    assert sim.tick == 2
    while sim.step():
        pass
    with pytest.raises(RuntimeError, match="has ended"):
        sim.step(velocity=np.zeros((1, 3)), vehicles=[9])


def test_the_ideal_plant_is_refused():
    with pytest.raises(ValueError, match="rigid plant"):
        shoal.Sim(shoal.load(SCENARIOS / "paper-5-1.toml"))
