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
    env = parallel_env(shortened(SCENARIOS / "sea-trial.toml", 60.0))
    obs, _ = env.reset(seed=1)
    assert env.agents == [i for i, d in zip(env.sim.ids, env.sim.driven) if d] and "auv0" not in env.agents
    ages = []
    for _ in range(200):
        obs, *_ = env.step({})
        ages.append(obs["auv1"][6 + 4])
    # auv1's one neighbour is the station: its fix is refreshed (the age falls back) as messages
    # arrive, so the age is not the time since the start.
    assert all(a >= 0 for a in ages) and min(ages[100:]) < 19.0 and max(ages) > 0.0, ages


def test_rewards_follow_the_documented_terms(short_flagship):
    w = Reward(formation=0.0, effort=1.0, clearance=0.0, violation=0.0)
    env = parallel_env(short_flagship, reward=w)
    env.reset(seed=0)
    a = env.agents[0]
    _, rewards, *_ = env.step({a: np.array([0.3, 0.0, 0.4])})
    assert rewards[a] == pytest.approx(-0.25)
    assert all(r == 0.0 for k, r in rewards.items() if k != a)
    # Clipped to the speed limit before it is flown and paid for.
    _, rewards, *_ = env.step({a: np.array([6.0, 0.0, 8.0])})
    assert rewards[a] == pytest.approx(-env.speed**2)
    # The formation term: the weighted mean squared consensus error over the graph neighbours.
    env = parallel_env(short_flagship, reward=Reward(formation=1.0, effort=0.0, clearance=0.0))
    env.reset(seed=0)
    _, rewards, *_ = env.step({})
    d = env.scenario.describe()
    y = env.sim.positions - np.array([v["offset"] for v in d["vehicles"]])
    for i, a in enumerate(env.agents):
        nb = [(b if a_ == i else a_, wt) for a_, b, wt in d["edges"] if i in (a_, b)]
        expected = sum(wt * np.sum((y[j] - y[i]) ** 2) for j, wt in nb) / sum(wt for _, wt in nb)
        assert rewards[a] == pytest.approx(-expected)


def test_a_contact_terminates_every_agent_at_the_step_it_is_found(short_flagship):
    env = parallel_env(short_flagship, reward=Reward(violation=100.0))
    env.reset()
    ticks = 0
    while env.agents:
        x = env.sim.positions
        # auv1 and auv2 flown at each other.
        _, rewards, term, trunc, infos = env.step({"auv1": x[1] - x[0], "auv2": x[0] - x[1]})
        ticks += 1
    assert all(term.values()) and not any(trunc.values())
    assert infos["auv1"]["verdict"] == "fail" and "auv1" in infos["auv1"]["stop_reason"]
    assert all(r < -100.0 for r in rewards.values())
    assert ticks < 199, "ended at the violation, not at the duration"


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
        actions = {a: (centre - x[env.sim.ids.index(a)]) for a in env.agents}
        _, rewards, term, trunc, infos = env.step(actions)
        for a, r in rewards.items():
            total[a] += r
    assert all(term.values()) and not any(trunc.values())
    assert next(iter(infos.values()))["verdict"] == "fail"
    assert all(t < -100.0 for t in total.values())


def test_an_unseeded_reset_draws_a_new_episode_from_the_seeded_one():
    env = parallel_env(shortened(SCENARIOS / "sea-trial.toml", 30.0))
    env.reset(seed=5)
    first = env.sim.seed
    env.reset()
    second = env.sim.seed
    env.reset(seed=5)
    env.reset()
    assert first == 5 and second != 5 and env.sim.seed == second
