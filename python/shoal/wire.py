"""ctypes mirrors of shoal-bridge's wire types (crates/shoal-bridge/src/wire.rs).

Each class gives the same `type_name()` as the Rust `#[type_name(...)]`, so iceoryx2 lets the two
sides open the same services; `cargo test` checks sizes and offsets against the Rust layout
(`python3 -m shoal.wire` prints them as JSON). docs/bridge-protocol.md describes the protocol.
"""
import ctypes
import json

NAME_LEN = 32
KIND_VELOCITY = 0
KIND_WRENCH = 1
FLAG_FINAL = 1
EVENT_STATE = 1
EVENT_END = 2
EVENT_COMMAND = 1
EVENT_HELLO = 3
EVENT_DEAD = 200
MAX_OBSERVERS = 16


def _named(name):
    def deco(cls):
        cls.type_name = staticmethod(lambda: name)
        return cls
    return deco


@_named("ShoalSetupHeader")
class SetupHeader(ctypes.Structure):
    _fields_ = [("vehicles", ctypes.c_uint32), ("obstacles", ctypes.c_uint32), ("edges", ctypes.c_uint32),
                ("mode", ctypes.c_uint32), ("w_p", ctypes.c_double), ("w_c", ctypes.c_double),
                ("control_rate_hz", ctypes.c_double), ("speed_limit_m_s", ctypes.c_double),
                ("duration_s", ctypes.c_double)]


@_named("ShoalRosterVehicle")
class RosterVehicle(ctypes.Structure):
    _fields_ = [("name", ctypes.c_uint8 * NAME_LEN), ("offset", ctypes.c_double * 3),
                ("external", ctypes.c_uint32), ("anchored", ctypes.c_uint32)]


@_named("ShoalEdge")
class Edge(ctypes.Structure):
    _fields_ = [("a", ctypes.c_uint32), ("b", ctypes.c_uint32), ("weight", ctypes.c_double)]


@_named("ShoalObstacle")
class Obstacle(ctypes.Structure):
    _fields_ = [("name", ctypes.c_uint8 * NAME_LEN), ("centre", ctypes.c_double * 3),
                ("collision_radius", ctypes.c_double), ("diagnostic_radius", ctypes.c_double),
                ("law_collision_radius", ctypes.c_double), ("appear_at_s", ctypes.c_double)]


@_named("ShoalStateHeader")
class StateHeader(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("t", ctypes.c_double), ("vehicles", ctypes.c_uint32),
                ("flags", ctypes.c_uint32)]


@_named("ShoalVehicleState")
class VehicleState(ctypes.Structure):
    _fields_ = [("position", ctypes.c_double * 3), ("attitude", ctypes.c_double * 4),
                ("velocity", ctypes.c_double * 3), ("commanded", ctypes.c_double * 3)]


@_named("ShoalCommandHeader")
class CommandHeader(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("count", ctypes.c_uint32), ("reserved", ctypes.c_uint32)]


@_named("ShoalCommand")
class Command(ctypes.Structure):
    _fields_ = [("vehicle", ctypes.c_uint32), ("kind", ctypes.c_uint32), ("value", ctypes.c_double * 6)]


TYPES = [SetupHeader, RosterVehicle, Edge, Obstacle, StateHeader, VehicleState, CommandHeader, Command]


def layouts():
    """[(type name, size, [(field, offset)])] — what the Rust side's `wire::layouts()` returns."""
    return [(t.type_name(), ctypes.sizeof(t), [(f, getattr(t, f).offset) for f, _ in t._fields_]) for t in TYPES]


def name_of(raw):
    return bytes(raw).split(b"\0", 1)[0].decode("utf-8", "replace")


if __name__ == "__main__":
    print(json.dumps(layouts()))
