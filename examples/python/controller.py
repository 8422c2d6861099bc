#!/usr/bin/env python3
"""The paper's consensus law as an external shoal controller, in Python with NumPy.

    shoal run scenarios/fleet-5-bluerov2-hull-aware.toml --controller external --run-id demo &
    python3 examples/python/controller.py --run-id demo

It waits for the run to appear, reads what the run publishes (vehicles and formation offsets,
graph, obstacles with the law's radii, weights), and answers every state, stamped with its tick,
with velocity commands u_i = -(w_p/w_c) sum_j a_ij (y_i - y_j) - grad m(x_i) / (2 w_c^2),
y = x - delta. It sleeps in an iceoryx2 listener between ticks and exits when the run ends.
"""
import argparse
import ctypes
import sys
import time

import iceoryx2 as iox2
import numpy as np

import shoal_wire as w


def open_services(node):
    """The run's services, opened with the settings the run created them with."""
    def ps(name, payload, header=None, history=0, buffer=4, pubs=1, subs=w.MAX_OBSERVERS + 2):
        b = node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(payload)
        if header is not None:
            b = b.user_header(header)
        if history:
            b = b.history_size(history)
        return b.subscriber_max_buffer_size(buffer).max_publishers(pubs).max_subscribers(subs).open()

    s = {
        "vehicles": ps("shoal/setup/vehicles", iox2.Slice[w.RosterVehicle], w.SetupHeader, history=1, buffer=1),
        "edges": ps("shoal/setup/edges", iox2.Slice[w.Edge], history=1, buffer=1),
        "obstacles": ps("shoal/setup/obstacles", iox2.Slice[w.Obstacle], history=1, buffer=1),
        "state": ps("shoal/state", iox2.Slice[w.VehicleState], w.StateHeader, buffer=4),
        "command": ps("shoal/command", iox2.Slice[w.Command], w.CommandHeader, buffer=16, pubs=2, subs=1),
    }
    s["to_controller"] = (node.service_builder(iox2.ServiceName.new("shoal/to-controller")).event()
                          .max_notifiers(1).max_listeners(w.MAX_OBSERVERS + 2).open())
    s["to_sim"] = (node.service_builder(iox2.ServiceName.new("shoal/to-sim")).event()
                   .max_notifiers(4).max_listeners(1).open())
    return s


STATE_DOUBLES = ctypes.sizeof(w.VehicleState) // 8  # position 3, attitude 4, velocity 3, commanded 3
COMMAND_DTYPE = np.dtype([("vehicle", "<u4"), ("kind", "<u4"), ("value", "<f8", (6,))])
assert COMMAND_DTYPE.itemsize == ctypes.sizeof(w.Command)


def positions(sl, count):
    """Positions of a state slice as a (count, 3) array, in one copy."""
    raw = ctypes.string_at(sl.as_ptr(), count * ctypes.sizeof(w.VehicleState))
    return np.frombuffer(raw, dtype="<f8").reshape(count, STATE_DOUBLES)[:, 0:3].copy()


def elements(sl, count):
    """The first `count` elements of an iceoryx2 Slice from a Rust publisher, copied. (The 0.10
    wheel's `len()` of such a slice counts bytes, not elements: the count comes from the run.)"""
    return [sl.contained_type.from_buffer_copy(sl[i]) for i in range(count)]


def receive_one(sub, deadline):
    """The first sample of a history service (the run publishes it once), copied out."""
    while time.monotonic() < deadline:
        smp = sub.receive()
        if smp is not None:
            return smp
        time.sleep(0.005)
    return None


class Law:
    def __init__(self, header, vehicles, edges, obstacles):
        n = header.vehicles
        self.kp = header.w_p / header.w_c
        self.ka = 0.5 / (header.w_c * header.w_c)
        self.offsets = np.array([list(v.offset) for v in vehicles], dtype=float).reshape(n, 3)
        self.L = np.zeros((n, n))
        for e in edges:
            self.L[e.a, e.b] -= e.weight
            self.L[e.b, e.a] -= e.weight
            self.L[e.a, e.a] += e.weight
            self.L[e.b, e.b] += e.weight
        self.obstacles = [(np.array(list(o.centre)), o.law_collision_radius, o.diagnostic_radius, o.appear_at_s)
                          for o in obstacles]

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

    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(f"shoal_{args.run_id}_")
    node = (iox2.NodeBuilder.new().name(iox2.NodeName.new("shoal-python-controller")).config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc))
    deadline = time.monotonic() + args.wait_s
    services = None
    while services is None:
        try:
            services = open_services(node)
        except Exception:  # the run is not there yet
            if time.monotonic() > deadline:
                print(f"no shoal run with id {args.run_id!r} appeared within {args.wait_s} s", file=sys.stderr)
                return 1
            time.sleep(0.02)

    ports = []
    try:
        subs = {k: services[k].subscriber_builder().create() for k in ("vehicles", "edges", "obstacles", "state")}
        ports += list(subs.values())
        cmd_pub = (services["command"].publisher_builder().initial_max_slice_len(64)
                   .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo).create())
        notifier = services["to_sim"].notifier_builder().create()
        listener = services["to_controller"].listener_builder().create()
        ports += [cmd_pub, notifier, listener]

        setup = receive_one(subs["vehicles"], deadline)
        if setup is None:
            print("the run published no setup", file=sys.stderr)
            return 1
        header = w.SetupHeader.from_buffer_copy(setup.user_header().contents)
        roster = elements(setup.payload(), header.vehicles)
        setup.delete()
        edges, obstacles = [], []
        if header.edges:
            smp = receive_one(subs["edges"], deadline)
            edges = elements(smp.payload(), header.edges)
            smp.delete()
        if header.obstacles:
            smp = receive_one(subs["obstacles"], deadline)
            obstacles = elements(smp.payload(), header.obstacles)
            smp.delete()
        law = Law(header, roster, edges, obstacles)
        mine = [i for i, v in enumerate(roster) if v.external and not v.anchored]
        mine_idx = np.array(mine, dtype=np.int64)
        notifier.notify_with_custom_event_id(iox2.EventId.new(w.EVENT_HELLO))

        n = header.vehicles
        ticks = 0
        last_state = time.monotonic()
        while True:
            newest = None
            while True:
                smp = subs["state"].receive()
                if smp is None:
                    break
                h = smp.user_header().contents
                if h.flags & w.FLAG_FINAL:
                    smp.delete()
                    return 0
                x = positions(smp.payload(), n)
                newest = (h.tick, h.t, x)
                smp.delete()
            if newest is None:
                if time.monotonic() - last_state > args.wait_s:
                    print("the run stopped sending states", file=sys.stderr)
                    return 1
                for a in listener.timed_wait(iox2.Duration.from_millis(100)):
                    if a.id.as_value == w.EVENT_END:
                        return 0
                continue
            last_state = time.monotonic()
            tick, t, x = newest
            u = np.zeros((n, 3)) if args.echo else law.command(x, t)
            out = cmd_pub.loan_slice_uninit(len(mine))
            out.user_header().contents.tick = tick
            out.user_header().contents.count = len(mine)
            cmds = np.zeros(len(mine), dtype=COMMAND_DTYPE)
            cmds["vehicle"] = mine_idx
            cmds["kind"] = w.KIND_VELOCITY
            cmds["value"][:, 0:3] = u[mine_idx]
            ctypes.memmove(out.payload().as_ptr(), cmds.ctypes.data, cmds.nbytes)
            out.assume_init().send()
            notifier.notify_with_custom_event_id(iox2.EventId.new(w.EVENT_COMMAND))
            ticks += 1
    finally:
        # Samples are deleted as they are used; ports before the node, in reverse order.
        for p in reversed(ports):
            p.delete()


if __name__ == "__main__":
    sys.exit(main())
