#!/usr/bin/env python3
"""The paper's law flown through shoal's PettingZoo environment, from each agent's own
observation only (its neighbours' fixes and the obstacles within reach), until the fleet gathers.

    python3 -m pip install "./python[env]"
    python3 examples/python/env_rollout.py scenarios/fleet-5-bluerov2-hull-aware.toml

u_i = (w_p/w_c) sum_j a_ij e_ij - grad m(x_i) / (2 w_c^2), e_ij = (x_j - d_j) - (x_i - d_i);
it prints the verdict, the time and the spread at the end.
"""
import argparse
import sys

import numpy as np

from shoal.env import NEIGHBOUR_WIDTH, OBSTACLE_WIDTH, parallel_env


def paper_law(obs, env):
    """Eq. 24 for one agent from its observation vector."""
    kp, ka = env.law_gains
    u = np.zeros(3)
    for k in range(env.max_degree):
        s = obs[6 + k * NEIGHBOUR_WIDTH:6 + (k + 1) * NEIGHBOUR_WIDTH].astype(float)
        if s[5] > 0:
            u += kp * s[3] * s[0:3]
    base = 6 + env.max_degree * NEIGHBOUR_WIDTH
    for k in range((len(obs) - base) // OBSTACLE_WIDTH):
        s = obs[base + k * OBSTACLE_WIDTH:base + (k + 1) * OBSTACLE_WIDTH].astype(float)
        if s[5] > 0:
            dx, r, big_r = -s[0:3], s[3], s[4]
            d2 = dx @ dx
            coef = -4.0 * (big_r ** 2 - r ** 2) * (big_r ** 2 - d2) / (d2 - r ** 2) ** 3
            u -= ka * coef * dx
    return u


def rollout(scenario, seed=None):
    """Flies the law to the end; returns the final infos of one agent and the spread."""
    env = parallel_env(scenario)
    obs, infos = env.reset(seed=seed)
    last = None
    while env.agents:
        actions = {a: paper_law(obs[a], env) for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)
        last = next(iter(infos.values()))
    summary = env.sim.summary()
    env.close()
    return last, summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seed", type=int)
    args = ap.parse_args()
    last, summary = rollout(args.scenario, args.seed)
    print(f"verdict {last['verdict']} at t = {last['t']} s: {last['stop_reason']}")
    print(f"spread {summary['consensus']['spread_m']:.3f} m")
    return 0 if last["verdict"] == "pass" else 1


if __name__ == "__main__":
    sys.exit(main())
