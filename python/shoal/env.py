"""A PettingZoo parallel environment over a stepped shoal run (the rigid plant).

    from shoal.env import parallel_env
    env = parallel_env("scenarios/fleet-5-bluerov2-hull-aware.toml")
    obs, infos = env.reset(seed=1)
    while env.agents:
        actions = {a: policy(obs[a]) for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

Agents are the vehicle ids the plant drives (anchored stations are not agents). One env step is
one control tick (``1 / control-rate-hz`` s of physics). Everything an agent observes is local:

* its own position (3, m) and velocity (3, m/s), world frame (x east, y north, z up);
* for each of its graph neighbours (``max_degree`` slots, in the graph's order, padded with
  zeros): the formation-corrected relative position ``(x_j - d_j) - (x_i - d_i)`` of the newest
  fix it holds (under acoustic links a fix is old; with ideal links it is the neighbour's true
  position), the edge weight a_ij, the fix's age (s) and 1 for a filled slot;
* for each obstacle of the scenario (one slot each, in file order): the centre relative to the
  vehicle, the law's collision radius r, the diagnostic (reaction) radius R, and 1 when the
  obstacle exists and the vehicle is within R of its centre; zeros otherwise.

So ``observation = [pos 3, vel 3, max_degree x 6, obstacles x 6]``, float32. The action is a
velocity through the water to track (3, m/s, world frame), in a box of +-``speed`` per axis,
its norm then clipped to ``speed`` (the scenario's speed limit, or the bridge's velocity bound
over sqrt 3, whichever is smaller); the autopilot tracks it as it tracks the built-in law's. An
agent left out of an action dict flies the built-in law for that tick (and pays no effort).

The reward of agent i at each step, with weights :class:`Reward`, is

    - formation * sum_j a_ij |e_ij|^2 / sum_j a_ij        (e_ij from the true positions)
    - effort * |action_i|^2                               (the action as flown: after clipping)
    - clearance * max(0, margin - clearance_i)^2          (clearance_i: hull to nearest zone, m)
    - violation                                           (at the step a violation is found)

A violation (a zone entered, a hull contact, a separation breach, a diverged run: each entry of
the summary's ``violations``) terminates every agent at the step it is found, with the penalty;
so does the scenario's consensus stop rule (the fleet gathered; no penalty). Reaching
``duration-s`` truncates every agent. ``infos[a]`` carries the tick, the time and the agent's
clearance; at the end, the run's verdict and stop reason.

``reset(seed=s)`` starts the run with seed s (every random stream: acoustic losses, navigation
noise, the current's wander) and seeds a generator from which each later ``reset()`` without a
seed draws the next episode's seed, as Gymnasium does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import Scenario, Sim, load

__all__ = ["Reward", "ShoalParallelEnv", "parallel_env"]

NEIGHBOUR_WIDTH = 6
OBSTACLE_WIDTH = 6


@dataclass(frozen=True)
class Reward:
    """Weights of the reward (see the module's documentation)."""

    formation: float = 1.0
    effort: float = 0.1
    clearance: float = 10.0
    margin: float = 1.0
    violation: float = 100.0


class ShoalParallelEnv(ParallelEnv):
    metadata = {"name": "shoal_v0", "render_modes": []}

    def __init__(self, scenario, *, seed: Optional[int] = None, reward: Reward = Reward(), out=None):
        self.scenario: Scenario = scenario if isinstance(scenario, Scenario) else load(scenario)
        if self.scenario.plant != "rigid":
            raise ValueError("shoal.env steps the rigid plant; this scenario has plant = \"ideal\"")
        self.reward_weights = reward
        self._out = out
        info = self.scenario.describe()
        self._info = info
        ids = [v["id"] for v in info["vehicles"]]
        self._index = {v: i for i, v in enumerate(ids)}
        self.possible_agents = [v["id"] for v in info["vehicles"] if v["driven"]]
        self.agents = []
        self._offsets = np.array([v["offset"] for v in info["vehicles"]], dtype=float)
        n = len(ids)
        self._weights = np.zeros((n, n))
        for a, b, w in info["edges"]:
            self._weights[a, b] = self._weights[b, a] = w
        self.max_degree = int(max(1, (self._weights > 0).sum(axis=1).max()))
        self._obstacles = info["obstacles"]
        bound = info["max_velocity"] / np.sqrt(3.0)
        limit = info["speed_limit"]
        self.speed = float(bound if limit is None else min(limit, bound))
        self._obs_dim = 6 + self.max_degree * NEIGHBOUR_WIDTH + len(self._obstacles) * OBSTACLE_WIDTH
        self._seed = seed
        self._episodes: Optional[np.random.Generator] = None
        self._sim: Optional[Sim] = None
        self._observation_spaces = {
            a: spaces.Box(-np.inf, np.inf, shape=(self._obs_dim,), dtype=np.float32) for a in self.possible_agents
        }
        self._action_spaces = {
            a: spaces.Box(-self.speed, self.speed, shape=(3,), dtype=np.float32) for a in self.possible_agents
        }

    def observation_space(self, agent):
        return self._observation_spaces[agent]

    def action_space(self, agent):
        return self._action_spaces[agent]

    @property
    def sim(self) -> Sim:
        """The stepped run under the environment (after ``reset``)."""
        if self._sim is None:
            raise RuntimeError("call reset() first")
        return self._sim

    @property
    def law_gains(self):
        """(w_p / w_c, 1 / (2 w_c^2)): the paper's law, for a policy that flies it."""
        return self._info["consensus_gain"], self._info["avoidance_gain"]

    def reset(self, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        if seed is not None:
            self._episodes = np.random.default_rng(seed)
        elif self._episodes is not None:
            seed = int(self._episodes.integers(0, 2**63))
        else:
            seed = self._seed if self._seed is not None else self.scenario.seed
        if self._sim is None:
            self._sim = Sim(self.scenario, seed=seed, out=self._out)
        else:
            self._sim.reset(seed=seed)
        self.agents = list(self.possible_agents)
        self._violations = 0
        clear = self._sim.clearances
        return self._observations(), {a: self._agent_info(a, clear) for a in self.agents}

    def _observations(self) -> Dict[str, np.ndarray]:
        sim = self.sim
        x, v, t = sim.positions, sim.velocities, sim.t
        out = {}
        for a in self.agents:
            i = self._index[a]
            o = np.zeros(self._obs_dim, dtype=np.float32)
            o[0:3], o[3:6] = x[i], v[i]
            idx, pos, age = sim.held(i)
            yi = x[i] - self._offsets[i]
            for k, (j, p, s) in enumerate(zip(idx, pos, age)):
                base = 6 + k * NEIGHBOUR_WIDTH
                o[base:base + 3] = (p - self._offsets[j]) - yi
                o[base + 3], o[base + 4], o[base + 5] = self._weights[i, j], s, 1.0
            base = 6 + self.max_degree * NEIGHBOUR_WIDTH
            for k, ob in enumerate(self._obstacles):
                rel = np.asarray(ob["centre"]) - x[i]
                if t >= ob["appear_at"] and rel @ rel <= ob["diagnostic_radius"] ** 2:
                    s = base + k * OBSTACLE_WIDTH
                    o[s:s + 3] = rel
                    o[s + 3], o[s + 4], o[s + 5] = ob["law_collision_radius"], ob["diagnostic_radius"], 1.0
            out[a] = o
        return out

    def _agent_info(self, a: str, clear: np.ndarray) -> Dict[str, Any]:
        sim = self.sim
        return {"tick": sim.tick, "t": sim.t, "clearance": float(clear[self._index[a]])}

    def step(self, actions: Dict[str, np.ndarray]):
        sim = self.sim
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset()")
        live = set(self.agents)
        picked = [(self._index[a], np.asarray(u, dtype=float).reshape(3)) for a, u in actions.items() if a in live]
        vehicles = np.array([i for i, _ in picked], dtype=np.int64)
        velocity = np.zeros((len(picked), 3))
        for k, (_, u) in enumerate(picked):
            norm = np.linalg.norm(u)
            velocity[k] = u if not norm > self.speed else u * (self.speed / norm)
        flown = {i: velocity[k] for k, (i, _) in enumerate(picked)}
        going = sim.step(velocity=velocity, vehicles=vehicles) if picked else sim.step()
        x = sim.positions
        y = x - self._offsets
        clear = sim.clearances
        w = self.reward_weights
        rewards = {}
        for a in self.agents:
            i = self._index[a]
            row = self._weights[i]
            e2 = ((y - y[i]) ** 2).sum(axis=1)
            formation = float(row @ e2 / row.sum()) if row.sum() > 0 else 0.0
            u = flown.get(i)
            effort = float(u @ u) if u is not None else 0.0
            short = max(0.0, w.margin - float(clear[i])) if np.isfinite(clear[i]) else 0.0
            rewards[a] = -(w.formation * formation + w.effort * effort + w.clearance * short * short)
        infos = {a: self._agent_info(a, clear) for a in self.agents}
        violated = sim.violations > self._violations
        self._violations = sim.violations
        done = violated or not going
        terminations = {a: False for a in self.agents}
        truncations = {a: False for a in self.agents}
        if done:
            summary = sim.summary()
            by_duration = not going and summary["stop_reason"].startswith("reached duration-s")
            verdict, reason = summary["verdict"], summary["stop_reason"]
            if violated:
                v = summary["violations"][-1]
                other = f" and {v['obstacle']}" if v.get("obstacle") else ""
                verdict, reason = "fail", f"a {v['kind']} violation of {v['vehicle']}{other} at t = {v['t']} s"
            for a in self.agents:
                if violated:
                    rewards[a] -= w.violation
                terminations[a] = violated or not by_duration
                truncations[a] = not terminations[a]
                infos[a]["verdict"] = verdict
                infos[a]["stop_reason"] = reason
        observations = self._observations()
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def render(self):
        return None

    def close(self):
        if self._sim is not None:
            self._sim.finish()
            self._sim = None


def parallel_env(scenario, **kwargs) -> ShoalParallelEnv:
    """The environment of a scenario (a :class:`shoal.Scenario`, a path, or TOML text)."""
    return ShoalParallelEnv(scenario, **kwargs)
