//! The seam for controllers outside the loop (shoal-bridge implements it over iceoryx2): at
//! every control tick the loop hands over the fleet's state and takes back commands for the
//! vehicles the controller flies. Whatever goes wrong on the other side comes back as a
//! [`Fault`]; the loop checks every command itself, applies the scenario's policy, and records
//! the event with its tick. Nothing here blocks forever or panics.

use shoal_core::{Quat, Vec3};
use shoal_plant::Six;
use shoal_scenario::Scenario;

/// A command for one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// A velocity to track, world frame, m/s (the seam the built-in law uses: the speed limit
    /// and the autopilot apply as for the law's command).
    Velocity(Vec3),
    /// A body wrench that replaces autopilot and thrusters (force N, moment N·m, body frame).
    Wrench(Six),
}

/// The fleet at one control tick.
#[derive(Debug, Clone, Copy)]
pub struct TickState<'a> {
    /// Control tick number (0, 1, …).
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Positions, m.
    pub position: &'a [Vec3],
    /// Attitudes.
    pub attitude: &'a [Quat],
    /// Velocities, world frame, m/s.
    pub velocity: &'a [Vec3],
    /// The velocity each vehicle was commanded at the last tick, m/s.
    pub commanded: &'a [Vec3],
}

/// The controller's answer to one tick: (vehicle index, the tick the command answers, command).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Answer {
    /// Commands as received (the loop checks them).
    pub commands: Vec<(u32, u64, Command)>,
    /// Commands the transport could not read, with why: (vehicle index, tick, reason). The loop
    /// records each as an invalid command.
    pub unreadable: Vec<(u32, u64, String)>,
}

/// What went wrong on the other side.
#[derive(Debug, Clone, thiserror::Error)]
pub enum Fault {
    /// No command for this tick within the timeout.
    #[error("no command within the timeout")]
    Timeout,
    /// The controller process is gone: which of its nodes, as the transport saw it.
    #[error("{0}")]
    Dead(String),
    /// A signal (SIGINT, SIGTERM, SIGHUP) came while waiting for the controller.
    #[error("interrupted while waiting for the controller")]
    Interrupted,
    /// Anything else the transport could not do: what it was doing, and its error.
    #[error("{during}: {source}")]
    Transport {
        /// The operation (e.g. "loaning a state sample").
        during: &'static str,
        /// The transport's own error.
        #[source]
        source: std::sync::Arc<dyn std::error::Error + Send + Sync>,
    },
}

impl Fault {
    /// A transport error met while `during`.
    pub fn transport(during: &'static str, e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self::Transport { during, source: std::sync::Arc::new(e) }
    }
}

/// A controller outside the loop.
pub trait External {
    /// The run is starting: publish what the controller needs, wait for it to appear. An error
    /// is a fault at tick 0.
    fn start(&mut self, s: &Scenario, external: &[bool]) -> Result<(), Fault>;
    /// Control tick: hand over the state, return the commands (lockstep: stamped with this tick,
    /// or a timeout; free: the newest ones).
    fn tick(&mut self, state: &TickState<'_>) -> Result<Answer, Fault>;
    /// The run ended (the controller may exit).
    fn end(&mut self, tick: u64, t: f64);
    /// The run's id (its shared-memory prefix), for the summary.
    fn run_id(&self) -> String;
    /// "lockstep" or "free".
    fn mode(&self) -> String;
}
