"""shoal.env: the PettingZoo parallel environment."""
import importlib.util
import sys

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from conftest import FLAGSHIP, ROOT, SCENARIOS, shortened
from shoal.env import Reward, parallel_env

sys.path.insert(0, str(ROOT / "examples" / "python"))
import env_rollout  # noqa: E402


def test_the_environment_passes_pettingzoo_s_api_test(short_flagship):
    parallel_api_test(parallel_env(short_flagship), num_cycles=250)


def test_the_environment_passes_pettingzoo_s_seed_test(short_flagship):
    parallel_seed_test(lambda: parallel_env(short_flagship), num_cycles=50)


def test_the_paper_s_law_from_local_observations_gathers_the_fleet():
    last, summary = env_rollout.rollout(FLAGSHIP, seed=2)
    assert last["verdict"] == "pass" and last["stop_reason"].startswith("consensus")
    assert summary["consensus"]["spread_m"] < 0.05


def test_acoustic_observations_are_local_and_aged():
    env = parallel_env(shortened(SCENARIOS / "sea-trial.toml", 30.0))
    obs, _ = env.reset(seed=1)
    assert "station" not in " ".join(env.agents) or len(env.agents) < len(env.scenario.vehicles)
    for _ in range(50):
        obs, *_ = env.step({})
    a = env.agents[0]
    slot = obs[a][6:12]
    assert slot[5] == 1.0 and slot[4] > 0.0, "a held fix, with its age"


def test_rewards_follow_the_documented_terms(short_flagship):
    w = Reward(formation=0.0, effort=1.0, clearance=0.0, violation=0.0)
    env = parallel_env(short_flagship, reward=w)
    env.reset(seed=0)
    a = env.agents[0]
    _, rewards, *_ = env.step({a: np.array([0.3, 0.0, 0.4])})
    assert rewards[a] == pytest.approx(-0.25)
    assert all(r == 0.0 for k, r in rewards.items() if k != a)


def test_the_duration_truncates_and_a_violation_terminates(tmp_path):
    env = parallel_env(shortened(FLAGSHIP, 2.0))
    env.reset()
    while env.agents:
        _, _, term, trunc, infos = env.step({})
    assert all(trunc.values()) and not any(term.values())
    # Flown straight into the first obstacle: a violation ends every agent's episode.
    env = parallel_env(shortened(FLAGSHIP, 240.0), reward=Reward(violation=100.0))
    env.reset()
    centre = np.array(env.scenario.describe()["obstacles"][0]["centre"])
    total = {a: 0.0 for a in env.agents}
    while env.agents:
        x = env.sim.positions
        actions = {a: (centre - x[i]) for i, a in enumerate(env.agents)}
        _, rewards, term, trunc, infos = env.step(actions)
        for a, r in rewards.items():
            total[a] += r
    assert all(term.values()) and not any(trunc.values())
    assert next(iter(infos.values()))["verdict"] == "fail"
    assert all(t < -100.0 for t in total.values())
