//! The shared-memory bridge: external controllers fly shoal's vehicles over iceoryx2 0.10.
//!
//! Every service of a run lives under its own iceoryx2 `global.prefix`, `shoal_<run id>_`, so two
//! runs on one machine never see each other's samples. Services:
//!
//! | service | pattern | from → to | payload |
//! |---|---|---|---|
//! | `shoal/setup/vehicles` | pub-sub, history 1 | sim → all | [`wire::SetupHeader`] + `[RosterVehicle]` |
//! | `shoal/setup/edges` | pub-sub, history 1 | sim → all | `[Edge]` |
//! | `shoal/setup/obstacles` | pub-sub, history 1 | sim → all | `[Obstacle]` |
//! | `shoal/state` | pub-sub | sim → all | [`wire::StateHeader`] + `[VehicleState]`, every control tick |
//! | `shoal/command` | pub-sub | controller → sim | [`wire::CommandHeader`] + `[Command]` |
//! | `shoal/to-controller` | event | sim → all | state ready, run ended |
//! | `shoal/to-sim` | event | controller → sim | command sent, hello; dead notifier |
//!
//! Nobody spins: each side sleeps in an event listener until the other notifies. Observers
//! subscribe to `shoal/state` and never answer; the sim never waits for them (a full observer
//! buffer drops its oldest sample).
#![warn(missing_docs)]

pub mod wire;

use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use shoal_core::{Obstacle, ObstacleId, Vec3};
use shoal_law::{ConsensusLaw, Graph, LawParams, ObstacleField};
use shoal_plant::Six;
use shoal_scenario::{BridgeMode, Scenario};
use shoal_sim::external::{Answer, Command, External, Fault, TickState};

/// What can go wrong setting the bridge up.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// An iceoryx2 call failed (its per-operation error is the source).
    #[error("iceoryx2: {0}")]
    Ipc(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The run did not appear (or vanished) within the wait.
    #[error("no shoal run with id \"{run_id}\" appeared within {wait:?} ({why})")]
    NoRun {
        /// The run id asked for.
        run_id: String,
        /// How long the client waited.
        wait: Duration,
        /// What was missing.
        #[source]
        why: Missing,
    },
    /// A run id that cannot be part of a file name.
    #[error("run id \"{0}\": use letters, digits, '-' and '_' only (at most 64)")]
    BadRunId(String),
}

/// What a client did not find of a run.
#[derive(Debug, thiserror::Error)]
pub enum Missing {
    /// Its services could not be opened.
    #[error("{0}")]
    Services(#[source] Box<BridgeError>),
    /// Its setup was never published.
    #[error("its setup was not published")]
    Setup,
    /// A part of its setup was never published (or disagrees with the header).
    #[error("its {0} were not published")]
    Part(&'static str),
}

fn ipc(e: impl std::error::Error + Send + Sync + 'static) -> BridgeError {
    BridgeError::Ipc(Box::new(e))
}

/// The iceoryx2 prefix of run `run_id`.
pub fn prefix_of(run_id: &str) -> String {
    format!("shoal_{run_id}_")
}

/// A fresh run id: the process id and the wall-clock nanoseconds (only to be unique; nothing of
/// the simulation depends on it).
pub fn fresh_run_id() -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    format!("{:x}{:x}", std::process::id(), nanos & 0xffff_ffff_ffff)
}

fn check_run_id(run_id: &str) -> Result<(), BridgeError> {
    let ok = !run_id.is_empty()
        && run_id.len() <= 64
        && run_id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok { Ok(()) } else { Err(BridgeError::BadRunId(run_id.into())) }
}

/// The iceoryx2 configuration of run `run_id`: its own prefix.
fn config_of(run_id: &str) -> Result<Config, BridgeError> {
    check_run_id(run_id)?;
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix_of(run_id).as_bytes()).map_err(ipc)?;
    Ok(config)
}

/// A node of run `run_id` (its own prefix; iceoryx2's signal handling off — shoal has its own).
/// iceoryx2 creates the prefix's node counter (`/dev/shm/<prefix>…global_mgmt`) readable and
/// writable by everyone, for processes of any user to share a prefix; a run's controllers are
/// its own user's, so it is made owner-only (0600), as every other file of the run already is.
fn node_of(run_id: &str, name: &str) -> Result<Node<ipc::Service>, BridgeError> {
    let config = config_of(run_id)?;
    let node = NodeBuilder::new()
        .name(&NodeName::new(name).map_err(ipc)?)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ipc)?;
    owner_only_counter(run_id);
    Ok(node)
}

/// Makes run `run_id`'s node counters in /dev/shm owner-only (see [`node_of`]).
fn owner_only_counter(run_id: &str) {
    use std::os::unix::fs::PermissionsExt;
    for p in run_counters(run_id) {
        let _ = std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o600));
    }
}

/// The ids of the shoal runs with iceoryx2 nodes on this machine, dead or alive (from the
/// node records iceoryx2 keeps under /tmp/iceoryx2/nodes: `shoal_<id>_node.details`).
pub fn runs_on_machine() -> Vec<String> {
    let mut ids = std::collections::BTreeSet::new();
    let Ok(nodes) = std::fs::read_dir("/tmp/iceoryx2/nodes") else { return Vec::new() };
    for dir in nodes.flatten() {
        let Ok(files) = std::fs::read_dir(dir.path()) else { continue };
        for f in files.flatten() {
            let name = f.file_name().to_string_lossy().into_owned();
            if let Some(id) = name.strip_prefix("shoal_").and_then(|r| r.strip_suffix("_node.details"))
                && check_run_id(id).is_ok()
            {
                ids.insert(id.to_string());
            }
        }
    }
    ids.into_iter().collect()
}

/// What [`cleanup_dead_runs`] removed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Cleaned {
    /// The runs of which a dead node was cleaned.
    pub runs: Vec<String>,
    /// How many dead nodes.
    pub nodes: usize,
}

/// Removes what dead shoal runs left in shared memory (a run killed by SIGKILL with its
/// controllers): for every run on this machine none of whose nodes is alive, the stale
/// resources of its dead nodes (iceoryx2's dead-node cleanup) and its node counter. A run with
/// a live node is left alone, dead nodes included: its own sim notices a dead controller and
/// reports it.
pub fn cleanup_dead_runs() -> Cleaned {
    let mut cleaned = Cleaned::default();
    for id in runs_on_machine() {
        let Ok(config) = config_of(&id) else { continue };
        let (mut dead, mut other) = (0, 0);
        let _ = Node::<ipc::Service>::list(&config, |st| {
            match st {
                NodeState::Dead(_) => dead += 1,
                _ => other += 1,
            }
            CallbackProgression::Continue
        });
        if other > 0 || dead == 0 {
            continue;
        }
        let mut removed = 0;
        let _ = Node::<ipc::Service>::list(&config, |st| {
            if let NodeState::Dead(v) = st
                && v.try_remove_stale_resources().is_ok()
            {
                removed += 1;
            }
            CallbackProgression::Continue
        });
        remove_run_counter(&id);
        if removed > 0 {
            cleaned.nodes += removed;
            cleaned.runs.push(id);
        }
    }
    cleaned
}

fn service_name(s: &str) -> Result<ServiceName, BridgeError> {
    ServiceName::new(s).map_err(ipc)
}

/// The services, opened with the same settings on both sides (iceoryx2 compares them).
struct Services {
    vehicles: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        ipc::Service,
        [wire::RosterVehicle],
        wire::SetupHeader,
    >,
    edges: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [wire::Edge], ()>,
    obstacles: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [wire::Obstacle], ()>,
    state: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        ipc::Service,
        [wire::VehicleState],
        wire::StateHeader,
    >,
    command: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        ipc::Service,
        [wire::Command],
        wire::CommandHeader,
    >,
    to_controller: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
    to_sim: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
}

/// Observers a run admits on `state` besides its controller.
pub const MAX_OBSERVERS: usize = 16;

impl Services {
    fn open(node: &Node<ipc::Service>, create: bool) -> Result<Self, BridgeError> {
        macro_rules! finish {
            ($b:expr) => {
                if create { $b.create().map_err(ipc)? } else { $b.open().map_err(ipc)? }
            };
        }
        let setup = |name: &str| service_name(name);
        let vehicles = finish!(
            node.service_builder(&setup("shoal/setup/vehicles")?)
                .publish_subscribe::<[wire::RosterVehicle]>()
                .user_header::<wire::SetupHeader>()
                .history_size(1)
                .subscriber_max_buffer_size(1)
                .max_publishers(1)
                .max_subscribers(MAX_OBSERVERS + 2)
        );
        let edges = finish!(
            node.service_builder(&setup("shoal/setup/edges")?)
                .publish_subscribe::<[wire::Edge]>()
                .history_size(1)
                .subscriber_max_buffer_size(1)
                .max_publishers(1)
                .max_subscribers(MAX_OBSERVERS + 2)
        );
        let obstacles = finish!(
            node.service_builder(&setup("shoal/setup/obstacles")?)
                .publish_subscribe::<[wire::Obstacle]>()
                .history_size(1)
                .subscriber_max_buffer_size(1)
                .max_publishers(1)
                .max_subscribers(MAX_OBSERVERS + 2)
        );
        let state = finish!(
            node.service_builder(&setup("shoal/state")?)
                .publish_subscribe::<[wire::VehicleState]>()
                .user_header::<wire::StateHeader>()
                .subscriber_max_buffer_size(4)
                .max_publishers(1)
                .max_subscribers(MAX_OBSERVERS + 2)
        );
        let command = finish!(
            node.service_builder(&setup("shoal/command")?)
                .publish_subscribe::<[wire::Command]>()
                .user_header::<wire::CommandHeader>()
                .subscriber_max_buffer_size(16)
                .max_publishers(2)
                .max_subscribers(1)
        );
        let to_controller = finish!(
            node.service_builder(&setup("shoal/to-controller")?)
                .event()
                .max_notifiers(1)
                .max_listeners(MAX_OBSERVERS + 2)
        );
        let to_sim = finish!(
            node.service_builder(&setup("shoal/to-sim")?)
                .event()
                .max_notifiers(4)
                .max_listeners(1)
                .notifier_dead_event(EventId::new(wire::EVENT_DEAD))
        );
        Ok(Self { vehicles, edges, obstacles, state, command, to_controller, to_sim })
    }
}

type SetupPublishers = (
    Publisher<ipc::Service, [wire::RosterVehicle], wire::SetupHeader>,
    Publisher<ipc::Service, [wire::Edge], ()>,
    Publisher<ipc::Service, [wire::Obstacle], ()>,
);

/// The sim's side of the bridge: an [`External`] the rigid loop calls at every control tick.
pub struct Server {
    run_id: String,
    mode: BridgeMode,
    timeout: Duration,
    connect_timeout: Duration,
    node: Node<ipc::Service>,
    services: Services,
    setup: SetupPublishers,
    state: Publisher<ipc::Service, [wire::VehicleState], wire::StateHeader>,
    commands: Subscriber<ipc::Service, [wire::Command], wire::CommandHeader>,
    notify: Notifier<ipc::Service>,
    listen: Listener<ipc::Service>,
    n: usize,
    connected: bool,
    /// The nodes of the controller (its command publishers' nodes): only their death counts.
    controllers: Vec<iceoryx2::identifiers::UniqueNodeId>,
    interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

fn command_of(c: &wire::Command) -> Option<Command> {
    let v = c.value;
    match c.kind {
        wire::KIND_VELOCITY => Some(Command::Velocity(Vec3::new(v[0], v[1], v[2]))),
        wire::KIND_WRENCH => Some(Command::Wrench(Six::new(Vec3::new(v[0], v[1], v[2]), Vec3::new(v[3], v[4], v[5])))),
        _ => None,
    }
}

impl Server {
    /// The bridge of run `run_id` for scenario `s` (its `[bridge]` mode and timeouts).
    pub fn new(run_id: &str, s: &Scenario) -> Result<Self, BridgeError> {
        let node = node_of(run_id, "shoal-sim")?;
        let services = Services::open(&node, true)?;
        let n = s.vehicles.len();
        let pb = |len: usize| len.max(1);
        let setup = (
            services.vehicles.publisher_builder().initial_max_slice_len(pb(n)).create().map_err(ipc)?,
            services.edges.publisher_builder().initial_max_slice_len(pb(s.graph.edge_count())).create().map_err(ipc)?,
            services
                .obstacles
                .publisher_builder()
                .initial_max_slice_len(pb(s.obstacles.len()))
                .create()
                .map_err(ipc)?,
        );
        let state = services
            .state
            .publisher_builder()
            .initial_max_slice_len(pb(n))
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(ipc)?;
        let commands = services.command.subscriber_builder().create().map_err(ipc)?;
        let notify = services.to_controller.notifier_builder().create().map_err(ipc)?;
        let listen = services.to_sim.listener_builder().create().map_err(ipc)?;
        Ok(Self {
            run_id: run_id.into(),
            mode: s.bridge.mode,
            timeout: Duration::from_secs_f64(s.bridge.timeout),
            connect_timeout: Duration::from_secs_f64(s.bridge.connect_timeout),
            node,
            services,
            setup,
            state,
            commands,
            notify,
            listen,
            n,
            connected: false,
            controllers: Vec::new(),
            interrupt: None,
        })
    }

    /// Makes every wait give up when `flag` is set (Ctrl-C), as a transport fault.
    pub fn with_interrupt(mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Self {
        self.interrupt = Some(flag);
        self
    }

    /// Subscribers to the run's state: the controller and any observers.
    pub fn state_subscribers(&self) -> usize {
        self.services.state.dynamic_config().number_of_subscribers()
    }

    fn interrupted(&self) -> bool {
        self.interrupt.as_ref().is_some_and(|f| f.load(std::sync::atomic::Ordering::SeqCst))
    }

    fn publish_setup(&self, s: &Scenario, external: &[bool]) -> Result<(), BridgeError> {
        let law_obstacles = s.law_obstacles();
        let offsets = s.offsets();
        let edges: Vec<(usize, usize, f64)> = s.graph.edges().collect();
        let mut v = self.setup.0.loan_slice_uninit(self.n).map_err(ipc)?;
        *v.user_header_mut() = wire::SetupHeader {
            vehicles: self.n as u32,
            obstacles: s.obstacles.len() as u32,
            edges: edges.len() as u32,
            mode: u32::from(self.mode == BridgeMode::Free),
            w_p: s.law.w_p,
            w_c: s.law.w_c,
            control_rate_hz: s.rigid.control_rate_hz,
            speed_limit_m_s: s.rigid.speed_limit.unwrap_or(f64::NAN),
            duration_s: s.duration,
        };
        let v = v.write_from_fn(|i| wire::RosterVehicle {
            name: wire::name_bytes(s.vehicles[i].id.as_str()),
            offset: offsets[i].into(),
            external: u32::from(external[i]),
            anchored: u32::from(s.vehicles[i].model.anchored),
        });
        v.send().map_err(ipc)?;
        let e = self.setup.1.loan_slice_uninit(edges.len()).map_err(ipc)?;
        let e = e.write_from_fn(|k| wire::Edge { a: edges[k].0 as u32, b: edges[k].1 as u32, weight: edges[k].2 });
        e.send().map_err(ipc)?;
        let o = self.setup.2.loan_slice_uninit(s.obstacles.len()).map_err(ipc)?;
        let o = o.write_from_fn(|j| {
            let ob = &s.obstacles[j];
            wire::Obstacle {
                name: wire::name_bytes(ob.id.as_str()),
                centre: ob.centre.into(),
                collision_radius: ob.collision_radius,
                diagnostic_radius: ob.diagnostic_radius,
                law_collision_radius: law_obstacles[j].collision_radius,
                appear_at_s: ob.appear_at,
            }
        });
        o.send().map_err(ipc)?;
        Ok(())
    }

    /// Whether a controller has gone: its node dead (then its stale resources are removed, which
    /// also wakes the listener with [`wire::EVENT_DEAD`]) or its command publisher gone.
    fn controller_gone(&self) -> Option<String> {
        let mut dead = None;
        let _ = self.services.to_sim.nodes(|st| {
            if let NodeState::Dead(v) = st {
                let name = v.details().as_ref().map(|d| d.name().as_str().to_string()).unwrap_or_default();
                // An observer's death is cleaned up too, but only the controller's is a fault.
                let mine = self.controllers.iter().any(|id| id == v.id());
                let _ = v.try_remove_stale_resources();
                if mine {
                    dead = Some(format!("controller node \"{name}\" died (its process is gone)"));
                }
            }
            CallbackProgression::Continue
        });
        if dead.is_none() && self.connected && self.services.command.dynamic_config().number_of_publishers() == 0 {
            dead = Some("the controller closed its command port (it exited)".into());
        }
        dead
    }

    /// Sleeps in the listener until an event or `until`; returns false at the deadline.
    fn wait_until(&self, until: Instant) -> Result<bool, Fault> {
        let now = Instant::now();
        if now >= until {
            return Ok(false);
        }
        // Wake at least every 50 ms to look for a dead controller — only then: listing the
        // service's nodes costs more than the round trip itself, so a wake-up by an event skips it
        // (a dead notifier's event, EVENT_DEAD, is one such event and is checked at once).
        if self.interrupted() {
            return Err(Fault::Interrupted);
        }
        let slice = (until - now).min(Duration::from_millis(50));
        let (mut any, mut dead) = (false, false);
        self.listen
            .timed_wait(
                |a| {
                    any = true;
                    dead |= a.id.as_value() == wire::EVENT_DEAD;
                },
                slice,
            )
            .map_err(|e| Fault::transport("waiting for the controller's events", e))?;
        if (!any || dead)
            && let Some(why) = self.controller_gone()
        {
            return Err(Fault::Dead(why));
        }
        Ok(true)
    }
}

impl External for Server {
    fn start(&mut self, s: &Scenario, external: &[bool]) -> Result<(), Fault> {
        self.publish_setup(s, external).map_err(|e| Fault::transport("publishing the setup", e))?;
        // A subscriber that joins later gets the setup (history) when the publishers update
        // their connections: keep doing so until the controller says hello, which it does once
        // it has read the setup and opened its command port. (The hello is looked for in every
        // wake-up: it can come at any time.)
        let until = Instant::now() + self.connect_timeout;
        let mut hello = false;
        while !hello {
            let _ = self.setup.0.update_connections();
            let _ = self.setup.1.update_connections();
            let _ = self.setup.2.update_connections();
            if Instant::now() >= until {
                return Err(Fault::Timeout);
            }
            if self.interrupted() {
                return Err(Fault::Interrupted);
            }
            self.listen
                .timed_wait(|a| hello |= a.id.as_value() == wire::EVENT_HELLO, Duration::from_millis(20))
                .map_err(|e| Fault::transport("waiting for the controller's hello", e))?;
        }
        let mut controllers = Vec::new();
        self.services.command.dynamic_config().list_publishers(|p| {
            controllers.push(p.node_id);
            CallbackProgression::Continue
        });
        self.controllers = controllers;
        self.connected = true;
        Ok(())
    }

    fn tick(&mut self, st: &TickState<'_>) -> Result<Answer, Fault> {
        let mut sample =
            self.state.loan_slice_uninit(self.n).map_err(|e| Fault::transport("loaning a state sample", e))?;
        *sample.user_header_mut() = wire::StateHeader { tick: st.tick, t: st.t, vehicles: self.n as u32, flags: 0 };
        let sample = sample.write_from_fn(|i| {
            let q = st.attitude[i].quaternion();
            wire::VehicleState {
                position: st.position[i].into(),
                attitude: [q.w, q.i, q.j, q.k],
                velocity: st.velocity[i].into(),
                commanded: st.commanded[i].into(),
            }
        });
        sample.send().map_err(|e| Fault::transport("sending the state", e))?;
        self.notify
            .notify_with_custom_event_id(EventId::new(wire::EVENT_STATE))
            .map_err(|e| Fault::transport("notifying the controller", e))?;
        let mut answer = Answer::default();
        let until = Instant::now() + self.timeout;
        loop {
            let mut answered = false;
            while let Some(c) = self.commands.receive().map_err(|e| Fault::transport("receiving commands", e))? {
                let stamp = c.user_header().tick;
                for w in c.payload() {
                    let Some(cmd) = command_of(w) else {
                        answer.unreadable.push((w.vehicle, stamp, format!("unknown command kind {}", w.kind)));
                        continue;
                    };
                    // Each command is handed over once; the loop keeps the newest valid one per
                    // vehicle (free mode reuses it) and judges the rest once.
                    answer.commands.push((w.vehicle, stamp, cmd));
                }
                answered |= stamp == st.tick;
            }
            if self.mode == BridgeMode::Free {
                if answer.commands.is_empty()
                    && let Some(why) = self.controller_gone()
                {
                    return Err(Fault::Dead(why));
                }
                return Ok(answer);
            }
            if answered {
                return Ok(answer);
            }
            if !self.wait_until(until)? {
                // Stamped commands that were not this tick's are reported (as stale); nothing at
                // all is a timeout.
                return if answer.commands.is_empty() { Err(Fault::Timeout) } else { Ok(answer) };
            }
        }
    }

    fn end(&mut self, tick: u64, t: f64) {
        if let Ok(sample) = self.state.loan_slice_uninit(0) {
            let mut sample = sample.write_from_fn(|_| wire::VehicleState::default());
            *sample.user_header_mut() = wire::StateHeader { tick, t, vehicles: 0, flags: wire::FLAG_FINAL };
            let _ = sample.send();
        }
        let _ = self.notify.notify_with_custom_event_id(EventId::new(wire::EVENT_END));
        let _ = self.node.try_cleanup_dead_nodes();
    }

    fn run_id(&self) -> String {
        self.run_id.clone()
    }

    fn mode(&self) -> String {
        match self.mode {
            BridgeMode::Lockstep => "lockstep",
            BridgeMode::Free => "free",
        }
        .into()
    }
}

/// What a controller learns of the run when it connects.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The run's constants.
    pub header: wire::SetupHeader,
    /// Vehicle ids, in wire order.
    pub names: Vec<String>,
    /// Formation offsets, m.
    pub offsets: Vec<Vec3>,
    /// Which vehicles the controller flies.
    pub external: Vec<bool>,
    /// Anchored vehicles.
    pub anchored: Vec<bool>,
    /// Undirected edges (a, b, weight).
    pub edges: Vec<(usize, usize, f64)>,
    /// Obstacles with the radius the built-in law's barrier uses.
    pub law_obstacles: Vec<Obstacle>,
}

impl Setup {
    /// The built-in law of the run, to reproduce it (the paper's law from these constants).
    pub fn law(&self) -> Result<ConsensusLaw, shoal_law::GraphError> {
        let graph = Graph::from_edges(self.names.len(), &self.edges)?;
        Ok(ConsensusLaw::new(
            LawParams { w_p: self.header.w_p, w_c: self.header.w_c },
            graph,
            Some(self.offsets.clone()),
        ))
    }

    /// The obstacles present at `t`, as the law's field.
    pub fn field_at(&self, t: f64) -> ObstacleField {
        ObstacleField::active_at(&self.law_obstacles, t)
    }
}

/// One state sample as a controller sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// The tick to answer.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Per vehicle.
    pub vehicles: Vec<wire::VehicleState>,
}

/// A controller's (or an observer's) side of the bridge.
pub struct Client {
    _node: Node<ipc::Service>,
    /// What the run published at its start.
    pub setup: Setup,
    state: Subscriber<ipc::Service, [wire::VehicleState], wire::StateHeader>,
    commands: Option<Publisher<ipc::Service, [wire::Command], wire::CommandHeader>>,
    notify: Option<Notifier<ipc::Service>>,
    listen: Listener<ipc::Service>,
    /// The run's final sample was read behind a state not yet handed out.
    ended: bool,
}

impl Client {
    /// Connects to run `run_id`, waiting up to `wait` for it to appear. A controller
    /// (`observer = false`) opens the command port; an observer only reads.
    pub fn connect(run_id: &str, wait: Duration, observer: bool) -> Result<Self, BridgeError> {
        let node = node_of(run_id, if observer { "shoal-observer" } else { "shoal-controller" })?;
        let until = Instant::now() + wait;
        let services = loop {
            match Services::open(&node, false) {
                Ok(s) => break s,
                Err(_) if Instant::now() < until => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => {
                    return Err(BridgeError::NoRun {
                        run_id: run_id.into(),
                        wait,
                        why: Missing::Services(Box::new(e)),
                    });
                }
            }
        };
        let setup_sub = services.vehicles.subscriber_builder().history_request(1).create().map_err(ipc)?;
        let edge_sub = services.edges.subscriber_builder().history_request(1).create().map_err(ipc)?;
        let obst_sub = services.obstacles.subscriber_builder().history_request(1).create().map_err(ipc)?;
        let state = services.state.subscriber_builder().create().map_err(ipc)?;
        let listen = services.to_controller.listener_builder().create().map_err(ipc)?;
        let (commands, notify) = if observer {
            (None, None)
        } else {
            (
                Some(
                    services
                        .command
                        .publisher_builder()
                        .initial_max_slice_len(64)
                        .allocation_strategy(AllocationStrategy::PowerOfTwo)
                        .create()
                        .map_err(ipc)?,
                ),
                Some(services.to_sim.notifier_builder().create().map_err(ipc)?),
            )
        };
        // The setup samples are in the services' history.
        let (vehicles, header) = loop {
            if let Some(s) = setup_sub.receive().map_err(ipc)? {
                break (s.payload().to_vec(), *s.user_header());
            }
            if Instant::now() >= until {
                return Err(BridgeError::NoRun { run_id: run_id.into(), wait, why: Missing::Setup });
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let incomplete =
            |what: &'static str| BridgeError::NoRun { run_id: run_id.into(), wait, why: Missing::Part(what) };
        let edges = loop {
            if header.edges == 0 {
                break Vec::new();
            }
            if let Some(s) = edge_sub.receive().map_err(ipc)? {
                break s.payload().iter().map(|e| (e.a as usize, e.b as usize, e.weight)).collect::<Vec<_>>();
            }
            if Instant::now() >= until {
                return Err(incomplete("graph edges"));
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let obstacles = loop {
            if header.obstacles == 0 {
                break Vec::new();
            }
            if let Some(s) = obst_sub.receive().map_err(ipc)? {
                break s.payload().to_vec();
            }
            if Instant::now() >= until {
                return Err(incomplete("obstacles"));
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        if vehicles.len() != header.vehicles as usize
            || edges.len() != header.edges as usize
            || obstacles.len() != header.obstacles as usize
        {
            return Err(incomplete("setup samples (lengths disagree with the header)"));
        }
        let setup = Setup {
            header,
            names: vehicles.iter().map(|v| wire::name_str(&v.name)).collect(),
            offsets: vehicles.iter().map(|v| Vec3::from(v.offset)).collect(),
            external: vehicles.iter().map(|v| v.external != 0).collect(),
            anchored: vehicles.iter().map(|v| v.anchored != 0).collect(),
            edges,
            law_obstacles: obstacles
                .iter()
                .map(|o| {
                    let mut ob = Obstacle::new(
                        ObstacleId::new(wire::name_str(&o.name)),
                        Vec3::from(o.centre),
                        o.law_collision_radius,
                        o.diagnostic_radius,
                    );
                    ob.appear_at = o.appear_at_s;
                    ob
                })
                .collect(),
        };
        let client = Self { _node: node, setup, state, commands, notify, listen, ended: false };
        if let Some(n) = &client.notify {
            n.notify_with_custom_event_id(EventId::new(wire::EVENT_HELLO)).map_err(ipc)?;
        }
        Ok(client)
    }

    /// The next state, waiting up to `wait` for it; `Ok(None)` when the run has ended or sent no
    /// state within `wait` (a run waits for its controller at every lockstep tick, so a quiet
    /// `wait` means it is gone). A controller answers each state with one `send`. A reader that
    /// fell behind gets the newest state before it is told of the end.
    pub fn next_state(&mut self, wait: Duration) -> Result<Option<State>, BridgeError> {
        if self.ended {
            return Ok(None);
        }
        let until = Instant::now() + wait;
        loop {
            let mut newest = None;
            while let Some(s) = self.state.receive().map_err(ipc)? {
                let h = *s.user_header();
                if h.flags & wire::FLAG_FINAL != 0 {
                    self.ended = true;
                    return Ok(newest);
                }
                newest = Some(State { tick: h.tick, t: h.t, vehicles: s.payload().to_vec() });
            }
            if newest.is_some() {
                return Ok(newest);
            }
            let now = Instant::now();
            if now >= until {
                return Ok(None);
            }
            let mut ended = false;
            self.listen
                .timed_wait(
                    |a| ended |= a.id.as_value() == wire::EVENT_END,
                    (until - now).min(Duration::from_millis(100)),
                )
                .map_err(ipc)?;
            if ended {
                // The final sample may follow the event: look once more.
                self.ended = true;
                if let Some(s) = self.state.receive().map_err(ipc)? {
                    let h = *s.user_header();
                    if h.flags & wire::FLAG_FINAL == 0 {
                        return Ok(Some(State { tick: h.tick, t: h.t, vehicles: s.payload().to_vec() }));
                    }
                }
                return Ok(None);
            }
        }
    }

    /// Sends `commands` (vehicle index, command) as the answer to `tick`.
    pub fn send(&self, tick: u64, commands: &[(u32, Command)]) -> Result<(), BridgeError> {
        let (Some(p), Some(n)) = (&self.commands, &self.notify) else {
            return Err(BridgeError::Ipc("an observer cannot send commands".into()));
        };
        let mut s = p.loan_slice_uninit(commands.len()).map_err(ipc)?;
        *s.user_header_mut() = wire::CommandHeader { tick, count: commands.len() as u32, reserved: 0 };
        let s = s.write_from_fn(|k| {
            let (vehicle, c) = commands[k];
            match c {
                Command::Velocity(v) => {
                    wire::Command { vehicle, kind: wire::KIND_VELOCITY, value: [v.x, v.y, v.z, 0.0, 0.0, 0.0] }
                }
                Command::Wrench(w) => wire::Command { vehicle, kind: wire::KIND_WRENCH, value: w.to_array() },
            }
        });
        s.send().map_err(ipc)?;
        n.notify_with_custom_event_id(EventId::new(wire::EVENT_COMMAND)).map_err(ipc)?;
        Ok(())
    }
}

/// Shared-memory files of run `run_id` still present (in /dev/shm and iceoryx2's root under
/// /tmp/iceoryx2), except iceoryx2's one persistent per-prefix node counter: what a clean exit
/// must leave empty.
pub fn leftover_files(run_id: &str) -> Vec<std::path::PathBuf> {
    let prefix = prefix_of(run_id);
    let mut out = Vec::new();
    let mut walk = vec![std::path::PathBuf::from("/dev/shm"), std::path::PathBuf::from("/tmp/iceoryx2")];
    while let Some(dir) = walk.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk.push(p);
            } else if e.file_name().to_string_lossy().starts_with(&prefix)
                && !e.file_name().to_string_lossy().ends_with("global_mgmt")
            {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Cleans up after a run whose participants crashed when nobody was left to notice (a
/// controller killed after its run ended): removes the stale resources of every dead node under
/// the run's prefix, then the run's node counter. Returns how many dead nodes were cleaned.
pub fn cleanup_run(run_id: &str) -> Result<usize, BridgeError> {
    let cleaned = {
        let node = node_of(run_id, "shoal-cleanup")?;
        node.try_cleanup_dead_nodes().cleanups as usize
    };
    remove_run_counter(run_id);
    Ok(cleaned)
}

/// Removes iceoryx2's per-prefix node counter of run `run_id` (it outlives every node by design).
pub fn remove_run_counter(run_id: &str) {
    for p in run_counters(run_id) {
        let _ = std::fs::remove_file(p);
    }
}

/// iceoryx2's node counters of run `run_id` in /dev/shm (`<prefix>…global_mgmt`).
fn run_counters(run_id: &str) -> Vec<std::path::PathBuf> {
    let prefix = prefix_of(run_id);
    let Ok(entries) = std::fs::read_dir("/dev/shm") else { return Vec::new() };
    entries
        .flatten()
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with(&prefix) && name.ends_with("global_mgmt")
        })
        .map(|e| e.path())
        .collect()
}
