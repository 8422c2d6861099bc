#!/usr/bin/env python3
"""The paper's consensus law as an external shoal controller, in Python with NumPy, on the
package's bridge client (shoal.bridge).

    python3 -m pip install "./python[bridge]"
    shoal run scenarios/fleet-5-bluerov2-hull-aware.toml --controller external --run-id demo &
    python3 examples/python/controller.py --run-id demo

It waits for the run to appear, reads what the run publishes (vehicles and formation offsets,
graph, obstacles with the law's radii, weights), and answers every state, stamped with its tick,
with velocity commands u_i = -(w_p/w_c) sum_j a_ij (y_i - y_j) - grad m(x_i) / (2 w_c^2),
y = x - delta. It sleeps in an iceoryx2 listener between ticks and exits when the run ends.
"""
import argparse
import sys

import numpy as np

from shoal.bridge import BridgeError, Client


class Law:
    def __init__(self, setup):
        h = setup.header
        n = h.vehicles
        self.kp = h.w_p / h.w_c
        self.ka = 0.5 / (h.w_c * h.w_c)
        self.offsets = setup.offsets
        self.L = np.zeros((n, n))
        for a, b, weight in setup.edges:
            self.L[a, b] -= weight
            self.L[b, a] -= weight
            self.L[a, a] += weight
            self.L[b, b] += weight
        self.obstacles = [(np.array(list(o.centre)), o.law_collision_radius, o.diagnostic_radius, o.appear_at_s)
                          for o in setup.obstacles]

    def command(self, x, t):
        y = x - self.offsets
        u = -self.kp * (self.L @ y)
        for centre, r, big_r, appear in self.obstacles:
            if t < appear:
                continue
            dx = x - centre
            d2 = np.einsum("ij,ij->i", dx, dx)
            near = d2 <= big_r * big_r
            if not near.any():
                continue
            den = d2[near] - r * r
            if (den <= 0).any():
                raise RuntimeError("a vehicle is inside a collision zone: the law is undefined there")
            coef = -4.0 * (big_r * big_r - r * r) * (big_r * big_r - d2[near]) / den ** 3
            u[near] -= self.ka * coef[:, None] * dx[near]
        return u


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run-id", required=True, help="the id shoal run prints")
    ap.add_argument("--wait-s", type=float, default=30.0, help="how long to wait for the run and between ticks")
    ap.add_argument("--echo", action="store_true", help="answer zero velocities without the law (round-trip benchmark)")
    args = ap.parse_args()
    try:
        client = Client.connect(args.run_id, args.wait_s)
    except BridgeError as e:
        print(e, file=sys.stderr)
        return 1
    with client:
        law = Law(client.setup)
        mine = client.mine
        while True:
            state = client.next_state(args.wait_s)
            if state is None:
                if not client.ended:
                    print("the run stopped sending states", file=sys.stderr)
                    return 1
                return 0
            u = np.zeros((len(mine), 3)) if args.echo else law.command(state.positions, state.t)[mine]
            client.send(state.tick, u, mine)


if __name__ == "__main__":
    sys.exit(main())
