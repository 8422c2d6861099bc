"""The client of a shoal run flown by an external controller, over iceoryx2 shared memory.

    shoal run scenarios/fleet-5-bluerov2-hull-aware.toml --controller external --run-id demo &

    from shoal.bridge import Client
    with Client.connect("demo") as c:          # waits for the run, reads its setup
        while (state := c.next_state()) is not None:
            u = my_law(state.positions, state.t)  # (n, 3) m/s, world frame
            c.send(state.tick, u[c.mine], c.mine)

The protocol (services, payloads, events, lockstep and free ticks, faults) is
docs/bridge-protocol.md; the ctypes mirrors of the payloads are :mod:`shoal.wire`. Needs the
``iceoryx2==0.10.0`` wheel (``pip install "./python[bridge]"``). Every sample is deleted once
read and every port before the node when the client closes.
"""

from __future__ import annotations

import ctypes
import time
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from . import wire as w

try:
    import iceoryx2 as iox2
except ImportError as e:  # pragma: no cover - said once, at import
    raise ImportError('shoal.bridge needs the iceoryx2 wheel: pip install "iceoryx2==0.10.0"') from e

__all__ = ["BridgeError", "Client", "Setup", "State"]

STATE_DOUBLES = ctypes.sizeof(w.VehicleState) // 8  # position 3, attitude 4, velocity 3, commanded 3
COMMAND_DTYPE = np.dtype([("vehicle", "<u4"), ("kind", "<u4"), ("value", "<f8", (6,))])
assert COMMAND_DTYPE.itemsize == ctypes.sizeof(w.Command)


class BridgeError(RuntimeError):
    """The run could not be reached or spoke otherwise than this client; the message says what
    to check."""


# What an iceoryx2 open error means for a user of this client.
_HINTS = {
    "DoesNotExist": "no run with this id is up: start `shoal run … --controller external --run-id ID` "
    "(the id it prints) and pass the same id",
    "DoesNotSupportRequestedAmountOf": "the run created its services with other port counts than this "
    "client opens them with: the client and the shoal binary are from different versions",
    "IncompatibleTypes": "the run's payload types differ from this client's (shoal.wire): the client and "
    "the shoal binary are from different versions",
    "IncompatibleMessagingPattern": "a service of this name is not what shoal creates: another program "
    "uses the same iceoryx2 prefix",
    "ExceedsMax": "the run already has as many clients as it allows (one controller, "
    f"{w.MAX_OBSERVERS} observers)",
}


def _explain(what: str, e: Exception) -> BridgeError:
    text = f"{e!r}"
    hint = next((h for k, h in _HINTS.items() if k in text), None)
    return BridgeError(f"{what}: {text}" + (f" — {hint}" if hint else ""))


def _open_services(node):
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
    s["to_controller"] = (
        node.service_builder(iox2.ServiceName.new("shoal/to-controller")).event()
        .max_notifiers(1).max_listeners(w.MAX_OBSERVERS + 2).open()
    )
    s["to_sim"] = (
        node.service_builder(iox2.ServiceName.new("shoal/to-sim")).event().max_notifiers(4).max_listeners(1).open()
    )
    return s


def _elements(sl, count):
    """The first `count` elements of a Slice from the Rust publisher, copied (the 0.10 wheel's
    len() of such a slice counts bytes, not elements: the count comes from the run)."""
    return [sl.contained_type.from_buffer_copy(sl[i]) for i in range(count)]


@dataclass
class Setup:
    """What the run published at its start."""

    header: w.SetupHeader
    names: List[str]
    offsets: np.ndarray  # (n, 3) formation offsets, m
    external: np.ndarray  # (n,) bool: flown by the controller
    anchored: np.ndarray  # (n,) bool: stations
    edges: list  # [(a, b, weight)]
    obstacles: list  # [shoal.wire.Obstacle]


@dataclass
class State:
    """The fleet at one control tick."""

    tick: int
    t: float
    positions: np.ndarray  # (n, 3) m
    attitudes: np.ndarray  # (n, 4) w, x, y, z
    velocities: np.ndarray  # (n, 3) m/s
    commanded: np.ndarray  # (n, 3) m/s


class Client:
    """A controller (or, with ``observer=True``, a read-only observer) of run ``run_id``."""

    def __init__(self, node, services, ports, setup: Setup, observer: bool):
        self._node, self._services, self._ports = node, services, ports
        self.setup, self.observer = setup, observer
        self._ended = False
        n = len(setup.names)
        #: The vehicles this controller flies (indices).
        self.mine = np.array(
            [i for i in range(n) if setup.external[i] and not setup.anchored[i]], dtype=np.int64
        )

    @classmethod
    def connect(cls, run_id: str, wait_s: float = 30.0, observer: bool = False) -> "Client":
        """Waits up to ``wait_s`` for the run and its setup; raises BridgeError saying why not."""
        try:
            config = iox2.config.default()
            config.global_cfg.prefix = iox2.FileName.new(f"shoal_{run_id}_")
            name = "shoal-python-observer" if observer else "shoal-python-controller"
            node = (
                iox2.NodeBuilder.new().name(iox2.NodeName.new(name)).config(config)
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc)
            )
        except Exception as e:
            raise _explain(
                f"cannot start an iceoryx2 node for run {run_id!r} (a run id is letters, digits, '-' and '_')", e
            ) from e
        deadline = time.monotonic() + wait_s
        services, last = None, None
        while services is None:
            try:
                services = _open_services(node)
            except Exception as e:  # the run is not up yet, or speaks otherwise
                last = e
                if "DoesNotExist" not in repr(e) and "InsufficientPermissions" not in repr(e):
                    raise _explain(f"cannot open the services of run {run_id!r}", e) from e
                if time.monotonic() > deadline:
                    raise _explain(f"no shoal run with id {run_id!r} appeared within {wait_s} s", last) from e
                time.sleep(0.02)
        ports = {}
        try:
            for k in ("vehicles", "edges", "obstacles", "state"):
                ports[k] = services[k].subscriber_builder().create()
            ports["listener"] = services["to_controller"].listener_builder().create()
            if not observer:
                ports["command"] = (
                    services["command"].publisher_builder().initial_max_slice_len(64)
                    .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo).create()
                )
                ports["notifier"] = services["to_sim"].notifier_builder().create()
            setup = cls._read_setup(ports, deadline, run_id)
        except BaseException as e:
            cls._close(node, ports)
            if isinstance(e, BridgeError) or not isinstance(e, Exception):
                raise  # a BridgeError says it already; Ctrl-C stays a KeyboardInterrupt
            raise _explain(f"cannot join run {run_id!r}", e) from e
        client = cls(node, services, ports, setup, observer)
        if not observer:
            client._notify(w.EVENT_HELLO)
        return client

    @staticmethod
    def _read_setup(ports, deadline, run_id) -> Setup:
        def first(sub, what):
            while time.monotonic() < deadline:
                smp = sub.receive()
                if smp is not None:
                    return smp
                time.sleep(0.005)
            raise BridgeError(f"run {run_id!r} is up but published no {what} (is it a shoal run of the same version?)")

        smp = first(ports["vehicles"], "setup")
        header = w.SetupHeader.from_buffer_copy(smp.user_header().contents)
        roster = _elements(smp.payload(), header.vehicles)
        smp.delete()
        edges, obstacles = [], []
        if header.edges:
            smp = first(ports["edges"], "graph")
            edges = [(e.a, e.b, e.weight) for e in _elements(smp.payload(), header.edges)]
            smp.delete()
        if header.obstacles:
            smp = first(ports["obstacles"], "obstacles")
            obstacles = _elements(smp.payload(), header.obstacles)
            smp.delete()
        return Setup(
            header=header,
            names=[w.name_of(v.name) for v in roster],
            offsets=np.array([list(v.offset) for v in roster], dtype=float).reshape(len(roster), 3),
            external=np.array([bool(v.external) for v in roster]),
            anchored=np.array([bool(v.anchored) for v in roster]),
            edges=edges,
            obstacles=obstacles,
        )

    @property
    def ended(self) -> bool:
        """Whether the run has said it ended (else a None from next_state was a quiet wait)."""
        return self._ended

    def _notify(self, event: int) -> None:
        self._ports["notifier"].notify_with_custom_event_id(iox2.EventId.new(event))

    def next_state(self, wait_s: float = 30.0) -> Optional[State]:
        """The newest state, waiting up to ``wait_s``; None once the run has ended (or sent
        nothing within ``wait_s``: in lockstep the run waits for its controller at every tick,
        so a quiet wait means it is gone). A reader that fell behind gets the newest state
        before it is told of the end."""
        if self._ended:
            return None
        deadline = time.monotonic() + wait_s
        while True:
            newest = self._drain()
            if newest is not None or self._ended:
                return newest
            if time.monotonic() > deadline:
                return None
            events = self._ports["listener"].timed_wait(iox2.Duration.from_millis(100))
            if any(e.id.as_value == w.EVENT_END for e in events):
                # The final sample may follow the event: look once more.
                newest = self._drain()
                self._ended = True
                return newest

    def _drain(self) -> Optional[State]:
        """Every state received, the newest kept; the final sample marks the end."""
        n = self.setup.header.vehicles
        newest = None
        while (smp := self._ports["state"].receive()) is not None:
            h = smp.user_header().contents
            if h.flags & w.FLAG_FINAL:
                smp.delete()
                self._ended = True
                return newest
            raw = ctypes.string_at(smp.payload().as_ptr(), n * ctypes.sizeof(w.VehicleState))
            a = np.frombuffer(raw, dtype="<f8").reshape(n, STATE_DOUBLES)
            newest = State(h.tick, h.t, a[:, 0:3].copy(), a[:, 3:7].copy(), a[:, 7:10].copy(), a[:, 10:13].copy())
            smp.delete()
        return newest

    def send(self, tick: int, velocities, vehicles=None, *, wrench: bool = False) -> None:
        """Answers ``tick``: velocities (k, 3) m/s world frame — or, with ``wrench=True``, body
        wrenches (k, 6) N, N·m — for ``vehicles`` (k indices; by default :attr:`mine`)."""
        if self.observer:
            raise BridgeError("an observer cannot send commands (connect with observer=False)")
        vehicles = self.mine if vehicles is None else np.asarray(vehicles, dtype=np.int64)
        values = np.asarray(velocities, dtype=float).reshape(len(vehicles), 6 if wrench else 3)
        try:
            self._send(tick, values, vehicles, wrench)
        except Exception as e:
            raise _explain(f"cannot send the commands of tick {tick} (has the run ended?)", e) from e

    def _send(self, tick, values, vehicles, wrench) -> None:
        out = self._ports["command"].loan_slice_uninit(len(vehicles))
        out.user_header().contents.tick = tick
        out.user_header().contents.count = len(vehicles)
        cmds = np.zeros(len(vehicles), dtype=COMMAND_DTYPE)
        cmds["vehicle"] = vehicles
        cmds["kind"] = w.KIND_WRENCH if wrench else w.KIND_VELOCITY
        cmds["value"][:, 0 : values.shape[1]] = values
        ctypes.memmove(out.payload().as_ptr(), cmds.ctypes.data, cmds.nbytes)
        out.assume_init().send()
        self._notify(w.EVENT_COMMAND)

    @staticmethod
    def _close(node, ports) -> None:
        # Ports before the node (dropped with its last reference), in reverse order of creation.
        for p in reversed(list(ports.values())):
            p.delete()
        ports.clear()

    def close(self) -> None:
        if self._node is not None:
            self._close(self._node, self._ports)
            self._services = None
            self._node = None

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
