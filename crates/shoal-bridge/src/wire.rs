//! The wire types: `#[repr(C)]`, zero-copy, each with an explicit type name that the Python
//! ctypes mirrors (`examples/python/shoal_wire.py`) give too. Sizes and offsets are fixed by the
//! C layout; a test compares them with the Python side.

use iceoryx2::prelude::*;

/// Bytes of a name (vehicle or obstacle id), NUL-padded; longer ids are cut.
pub const NAME_LEN: usize = 32;

/// `command.kind`: a world-frame velocity in `value[0..3]`, m/s.
pub const KIND_VELOCITY: u32 = 0;
/// `command.kind`: a body wrench, force `value[0..3]` N and moment `value[3..6]` N·m.
pub const KIND_WRENCH: u32 = 1;

/// `StateHeader.flags`: this is the last state of the run; the controller may exit.
pub const FLAG_FINAL: u32 = 1;

/// Event ids on the `to-controller` service.
pub const EVENT_STATE: usize = 1;
/// The run has ended.
pub const EVENT_END: usize = 2;
/// Event ids on the `to-sim` service: a command was sent.
pub const EVENT_COMMAND: usize = 1;
/// A controller connected.
pub const EVENT_HELLO: usize = 3;
/// A notifier of the service died (iceoryx2 sends it once stale resources are removed).
pub const EVENT_DEAD: usize = 200;

/// Copies `s` into a NUL-padded name.
pub fn name_bytes(s: &str) -> [u8; NAME_LEN] {
    let mut out = [0u8; NAME_LEN];
    for (o, b) in out.iter_mut().zip(s.bytes().take(NAME_LEN - 1)) {
        *o = b;
    }
    out
}

/// The name in `b` (up to the first NUL).
pub fn name_str(b: &[u8; NAME_LEN]) -> String {
    let end = b.iter().position(|c| *c == 0).unwrap_or(NAME_LEN);
    String::from_utf8_lossy(&b[..end]).into_owned()
}

/// The header of the `setup/vehicles` sample: the run's constants.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalSetupHeader")]
pub struct SetupHeader {
    /// Vehicles in the run (the length of every state sample).
    pub vehicles: u32,
    /// Obstacles (the length of the `setup/obstacles` sample).
    pub obstacles: u32,
    /// Undirected edges of the graph (the length of the `setup/edges` sample).
    pub edges: u32,
    /// 0 lockstep, 1 free.
    pub mode: u32,
    /// The law's w_p.
    pub w_p: f64,
    /// The law's w_c.
    pub w_c: f64,
    /// Control ticks per second.
    pub control_rate_hz: f64,
    /// The speed limit applied to velocity commands, m/s (NaN: none).
    pub speed_limit_m_s: f64,
    /// Simulated duration asked for, s.
    pub duration_s: f64,
}

/// One vehicle of the run, in scenario order (its index is its number on the wire).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalRosterVehicle")]
pub struct RosterVehicle {
    /// Its id.
    pub name: [u8; NAME_LEN],
    /// Formation offset δ_i, m.
    pub offset: [f64; 3],
    /// 1 if the external controller flies it.
    pub external: u32,
    /// 1 if it is anchored (a station: never commanded).
    pub anchored: u32,
}

/// One undirected edge of the communication graph.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalEdge")]
pub struct Edge {
    /// One vehicle index.
    pub a: u32,
    /// The other.
    pub b: u32,
    /// Weight a_ij.
    pub weight: f64,
}

/// One obstacle.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalObstacle")]
pub struct Obstacle {
    /// Its id.
    pub name: [u8; NAME_LEN],
    /// Centre, m.
    pub centre: [f64; 3],
    /// Collision radius r, m.
    pub collision_radius: f64,
    /// Diagnostic radius R, m.
    pub diagnostic_radius: f64,
    /// The collision radius the built-in law's barrier uses (r plus `law.inflate`), m.
    pub law_collision_radius: f64,
    /// When it appears, s.
    pub appear_at_s: f64,
}

/// The header of a `state` sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalStateHeader")]
pub struct StateHeader {
    /// Control tick (0, 1, …): a lockstep command must carry it.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Vehicles in the sample.
    pub vehicles: u32,
    /// [`FLAG_FINAL`] on the last state.
    pub flags: u32,
}

/// One vehicle's state in a `state` sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalVehicleState")]
pub struct VehicleState {
    /// Position, m, world frame (z up).
    pub position: [f64; 3],
    /// Attitude, body to world, as (w, x, y, z).
    pub attitude: [f64; 4],
    /// Velocity, m/s, world frame.
    pub velocity: [f64; 3],
    /// The velocity command it tracked since the last tick, m/s.
    pub commanded: [f64; 3],
}

/// The header of a `command` sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalCommandHeader")]
pub struct CommandHeader {
    /// The tick these commands answer.
    pub tick: u64,
    /// Commands in the sample.
    pub count: u32,
    /// Reserved (0).
    pub reserved: u32,
}

/// One vehicle's command.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("ShoalCommand")]
pub struct Command {
    /// Vehicle index.
    pub vehicle: u32,
    /// [`KIND_VELOCITY`] or [`KIND_WRENCH`].
    pub kind: u32,
    /// The velocity (first three) or the wrench (all six).
    pub value: [f64; 6],
}

/// (type name, size, [(field, offset)]) of one wire type.
pub type Layout = (&'static str, usize, Vec<(&'static str, usize)>);

/// The layout of every wire type: what the Python mirrors must match.
pub fn layouts() -> Vec<Layout> {
    use std::mem::{offset_of, size_of};
    vec![
        (
            "ShoalSetupHeader",
            size_of::<SetupHeader>(),
            vec![
                ("vehicles", offset_of!(SetupHeader, vehicles)),
                ("obstacles", offset_of!(SetupHeader, obstacles)),
                ("edges", offset_of!(SetupHeader, edges)),
                ("mode", offset_of!(SetupHeader, mode)),
                ("w_p", offset_of!(SetupHeader, w_p)),
                ("w_c", offset_of!(SetupHeader, w_c)),
                ("control_rate_hz", offset_of!(SetupHeader, control_rate_hz)),
                ("speed_limit_m_s", offset_of!(SetupHeader, speed_limit_m_s)),
                ("duration_s", offset_of!(SetupHeader, duration_s)),
            ],
        ),
        (
            "ShoalRosterVehicle",
            size_of::<RosterVehicle>(),
            vec![
                ("name", offset_of!(RosterVehicle, name)),
                ("offset", offset_of!(RosterVehicle, offset)),
                ("external", offset_of!(RosterVehicle, external)),
                ("anchored", offset_of!(RosterVehicle, anchored)),
            ],
        ),
        (
            "ShoalEdge",
            size_of::<Edge>(),
            vec![("a", offset_of!(Edge, a)), ("b", offset_of!(Edge, b)), ("weight", offset_of!(Edge, weight))],
        ),
        (
            "ShoalObstacle",
            size_of::<Obstacle>(),
            vec![
                ("name", offset_of!(Obstacle, name)),
                ("centre", offset_of!(Obstacle, centre)),
                ("collision_radius", offset_of!(Obstacle, collision_radius)),
                ("diagnostic_radius", offset_of!(Obstacle, diagnostic_radius)),
                ("law_collision_radius", offset_of!(Obstacle, law_collision_radius)),
                ("appear_at_s", offset_of!(Obstacle, appear_at_s)),
            ],
        ),
        (
            "ShoalStateHeader",
            size_of::<StateHeader>(),
            vec![
                ("tick", offset_of!(StateHeader, tick)),
                ("t", offset_of!(StateHeader, t)),
                ("vehicles", offset_of!(StateHeader, vehicles)),
                ("flags", offset_of!(StateHeader, flags)),
            ],
        ),
        (
            "ShoalVehicleState",
            size_of::<VehicleState>(),
            vec![
                ("position", offset_of!(VehicleState, position)),
                ("attitude", offset_of!(VehicleState, attitude)),
                ("velocity", offset_of!(VehicleState, velocity)),
                ("commanded", offset_of!(VehicleState, commanded)),
            ],
        ),
        (
            "ShoalCommandHeader",
            size_of::<CommandHeader>(),
            vec![
                ("tick", offset_of!(CommandHeader, tick)),
                ("count", offset_of!(CommandHeader, count)),
                ("reserved", offset_of!(CommandHeader, reserved)),
            ],
        ),
        (
            "ShoalCommand",
            size_of::<Command>(),
            vec![
                ("vehicle", offset_of!(Command, vehicle)),
                ("kind", offset_of!(Command, kind)),
                ("value", offset_of!(Command, value)),
            ],
        ),
    ]
}
