//! The file formats exactly as written: serde + JSON Schema, no checks beyond types.
//! Everything here converts once into the validated types of `crate::Scenario`.

use schemars::JsonSchema;
use serde::Deserialize;

pub(crate) use crate::MAX_FRAME_SIDE;

/// Largest coordinate of any position, m (a unit mistake, not a sea, beyond it).
pub(crate) const MAX_COORD_M: f64 = 1.0e7;
/// Longest simulated duration, s (a year).
pub(crate) const MAX_DURATION_S: f64 = 3.2e7;
/// Fastest current, m/s (beyond any sea).
pub(crate) const MAX_CURRENT_M_S: f64 = 10.0;
/// Largest obstacle radius, m.
pub(crate) const MAX_RADIUS_M: f64 = 1.0e5;
/// Largest dimension within a vehicle's body (hull, thruster arm, centre of buoyancy), m.
pub(crate) const MAX_BODY_M: f64 = 100.0;
/// Most vehicles in one scenario.
pub(crate) const MAX_VEHICLES: usize = crate::MAX_VEHICLES;

/// A shoal scenario: one trial of a fleet running the consensus law (SI units throughout).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawScenario {
    /// Short name, used in reports.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Simulated duration in seconds.
    #[schemars(range(min = 1e-3, max = MAX_DURATION_S))]
    pub duration_s: f64,
    /// Seed of every random stream of the run (default 0). `--seed` overrides it.
    #[schemars(range(min = 0, max = u64::MAX))]
    #[serde(default)]
    pub seed: Option<u64>,
    /// The plant that moves the vehicles (default "rigid"). `--plant` overrides it.
    #[serde(default)]
    pub plant: Option<RawPlantKind>,
    /// Settings of the ideal single-integrator plant.
    #[serde(default)]
    pub ideal: Option<RawIdeal>,
    /// Settings of the rigid-body plant: rates, command shaping, yaw.
    #[serde(default)]
    pub rigid: Option<RawRigid>,
    /// Water, gravity and current.
    #[serde(default)]
    pub environment: Option<RawEnvironment>,
    /// How neighbours' positions reach each vehicle (default ideal).
    #[serde(default)]
    pub comms: Option<RawComms>,
    /// Vehicles flown by an external controller over shared memory (`shoal run --controller
    /// external`), and what to do when it fails.
    #[serde(default)]
    pub bridge: Option<RawBridge>,
    /// The law's weights.
    pub law: RawLaw,
    /// The undirected communication graph.
    pub graph: RawGraph,
    /// The vehicles, in order (a ring or line topology follows this order).
    pub vehicles: Vec<RawVehicle>,
    /// Spherical obstacles (assumption A1).
    #[serde(default)]
    pub obstacles: Vec<RawObstacle>,
    /// When the fleet counts as gathered, and whether to stop then.
    #[serde(default)]
    pub consensus: Option<RawConsensus>,
    /// What the safety judge checks beyond the collision zones.
    #[serde(default)]
    pub safety: Option<RawSafety>,
    /// What the run directory receives.
    #[serde(default)]
    pub output: Option<RawOutput>,
    /// How `shoal run --video` and `shoal render` draw the trial.
    #[serde(default)]
    pub video: Option<RawVideo>,
    /// Bounds the run must meet; each is evaluated into the summary beside its measured value,
    /// and a failed one makes the verdict "fail".
    #[serde(default, rename = "assert")]
    pub assertions: Option<RawAssert>,
}

/// Which plant moves the vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawPlantKind {
    /// Exact single-integrator kinematics, ẋ_i = u_i (the paper's model).
    Ideal,
    /// Rigid bodies with added mass, drag, buoyancy and thrusters under a PD autopilot.
    Rigid,
}

/// How the autopilot steers yaw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawYaw {
    /// Hold the initial heading.
    Hold,
    /// Turn toward the horizontal direction of the commanded velocity.
    TowardTravel,
}

/// Settings of the rigid-body plant.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawRigid {
    /// Physics (and autopilot) rate, Hz (default 200). Must be a whole multiple of the control rate.
    #[schemars(range(min = 1.0, max = 1.0e5))]
    #[serde(default)]
    pub physics_rate_hz: Option<f64>,
    /// Rate at which each vehicle evaluates the law, Hz (default 10); the command is held between.
    #[schemars(range(min = 1e-3, max = 1.0e5))]
    #[serde(default)]
    pub control_rate_hz: Option<f64>,
    /// Speed limit applied to the law's command before the autopilot (norm clipped, direction
    /// kept), m/s (default: none). Reported as law-level saturation.
    #[schemars(range(min = 1e-3, max = 100.0))]
    #[serde(default)]
    pub speed_limit_m_s: Option<f64>,
    /// Yaw steering (default "hold").
    #[serde(default)]
    pub yaw: Option<RawYaw>,
}

/// Water, gravity and current.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawEnvironment {
    /// Water density, kg/m³ (default 1025, sea water).
    #[schemars(range(min = 500.0, max = 2000.0))]
    #[serde(default)]
    pub water_density_kg_m3: Option<f64>,
    /// Gravitational acceleration, m/s² (default 9.81).
    #[schemars(range(min = 0.1, max = 100.0))]
    #[serde(default)]
    pub gravity_m_s2: Option<f64>,
    /// Uniform current, world frame, m/s (default zero). Not with `current-profile`.
    #[schemars(inner(range(min = -MAX_CURRENT_M_S, max = MAX_CURRENT_M_S)))]
    #[serde(default)]
    #[serde(deserialize_with = "crate::exact::option")]
    pub current_m_s: Option<[f64; 3]>,
    /// A current that varies with depth (depth = −z, z up): points (depth, velocity), piecewise
    /// linear between them and constant beyond the first and the last. Not with `current-m-s`.
    #[serde(default)]
    pub current_profile: Option<Vec<RawCurrentPoint>>,
    /// A slowly varying part added to the current: a first-order Gauss–Markov process per axis,
    /// seeded, bounded.
    #[serde(default)]
    pub current_gauss_markov: Option<RawGaussMarkov>,
}

/// One point of a current depth profile.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawCurrentPoint {
    /// Depth below z = 0, m (depth = −z).
    #[schemars(range(min = -MAX_COORD_M, max = MAX_COORD_M))]
    pub depth_m: f64,
    /// Current there, world frame, m/s.
    #[schemars(inner(range(min = -MAX_CURRENT_M_S, max = MAX_CURRENT_M_S)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub velocity_m_s: [f64; 3],
}

/// dc/dt = −c/τ + σ√(2/τ)·w(t) per axis (stationary standard deviation σ), clamped to ±max.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawGaussMarkov {
    /// Correlation time τ, s.
    #[schemars(range(min = 1e-3, max = MAX_DURATION_S))]
    pub time_constant_s: f64,
    /// Stationary standard deviation σ per axis, m/s.
    #[schemars(range(min = 0.0, max = MAX_CURRENT_M_S))]
    pub sigma_m_s: f64,
    /// Bound on the deviation per axis, m/s (default 3σ).
    #[schemars(range(min = 1e-6, max = MAX_CURRENT_M_S))]
    #[serde(default)]
    pub max_deviation_m_s: Option<f64>,
}

/// How vehicles learn their neighbours' positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawCommsModel {
    /// Every vehicle knows every neighbour's true position at every control tick (the paper's
    /// assumption).
    Ideal,
    /// Acoustic modems: periodic broadcasts, sound-speed delay, loss, range limit, USBL-like
    /// position noise.
    Acoustic,
}

/// The communication links (each directed edge of the graph is one link).
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawComms {
    /// "ideal" (default) or "acoustic"; the keys below are for "acoustic" only.
    #[serde(default)]
    pub model: Option<RawCommsModel>,
    /// Each vehicle broadcasts its position every this many seconds, at a phase of its own
    /// (drawn once from its seeded stream).
    #[schemars(range(min = 1e-3, max = 3600.0))]
    #[serde(default)]
    pub period_s: Option<f64>,
    /// Fixed latency added to the propagation delay, s (default 0).
    #[schemars(range(min = 0.0, max = 3600.0))]
    #[serde(default)]
    pub latency_s: Option<f64>,
    /// Speed of sound, m/s (default 1500): the delay is range / sound speed + latency.
    #[schemars(range(min = 100.0, max = 10_000.0))]
    #[serde(default)]
    pub sound_speed_m_s: Option<f64>,
    /// Messages between vehicles farther apart than this are lost, m (default: no limit).
    #[schemars(range(min = 1e-3, max = MAX_COORD_M))]
    #[serde(default)]
    pub range_m: Option<f64>,
    /// Probability that a message is lost, independently (Bernoulli; default 0). Not with
    /// `burst`.
    #[schemars(range(min = 0.0, max = 1.0))]
    #[serde(default)]
    pub loss: Option<f64>,
    /// A two-state (Gilbert–Elliott) burst-loss model per link instead of `loss`.
    #[serde(default)]
    pub burst: Option<RawBurst>,
    /// Standard deviation of the position error on a received fix, per axis: a fixed part, m.
    #[schemars(range(min = 0.0, max = 1000.0))]
    #[serde(default)]
    pub noise_sigma_m: Option<f64>,
    /// …plus this fraction of the range (USBL fixes degrade with slant range; e.g. 0.002).
    #[schemars(range(min = 0.0, max = 1.0))]
    #[serde(default)]
    pub noise_per_m: Option<f64>,
    /// Standard deviation of a vehicle's error on its own position, per axis, m (default 0).
    #[schemars(range(min = 0.0, max = 1000.0))]
    #[serde(default)]
    pub nav_sigma_m: Option<f64>,
}

/// Gilbert–Elliott: a good and a bad state, each with its own loss probability.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawBurst {
    /// Probability of going from good to bad at a message.
    #[schemars(range(min = 0.0, max = 1.0))]
    pub p_good_to_bad: f64,
    /// Probability of going from bad to good at a message.
    #[schemars(range(min = 0.0, max = 1.0))]
    pub p_bad_to_good: f64,
    /// Loss probability in the good state (default 0).
    #[schemars(range(min = 0.0, max = 1.0))]
    #[serde(default)]
    pub loss_good: Option<f64>,
    /// Loss probability in the bad state (default 1).
    #[schemars(range(min = 0.0, max = 1.0))]
    #[serde(default)]
    pub loss_bad: Option<f64>,
}

/// How the ideal plant integrates ẋ = u(x).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawIntegrator {
    /// Adaptive Dormand–Prince 5(4) with dense output and zone-boundary event location.
    Dopri5,
    /// Fixed-step explicit Euler: the law sampled at each step and held (zero-order hold).
    Euler,
    /// Fixed-step classic Runge–Kutta 4 (the law evaluated at the four stages).
    Rk4,
}

/// Settings of the ideal plant.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawIdeal {
    /// Integrator (default "dopri5").
    #[serde(default)]
    pub integrator: Option<RawIntegrator>,
    /// Relative tolerance of dopri5 (default 1e-10).
    #[schemars(range(min = 1e-14, max = 0.1))]
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of dopri5, m (default 1e-10).
    #[schemars(range(min = 1e-14, max = 1.0))]
    #[serde(default)]
    pub atol: Option<f64>,
    /// Largest dopri5 step, s (default: no limit beyond the output interval).
    #[schemars(range(min = 1e-6, max = MAX_DURATION_S))]
    #[serde(default)]
    pub max_step_s: Option<f64>,
    /// Step of euler / rk4, s (default 0.01).
    #[schemars(range(min = 1e-6, max = MAX_DURATION_S))]
    #[serde(default)]
    pub step_s: Option<f64>,
}

/// The law's weights (Eq. 24): u = −(w_p/w_c)(L⊗I)X − g'(X)/(2 w_c²).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawLaw {
    /// Weight w_p of the consensus error (> 0).
    #[schemars(range(min = 1e-3, max = 1e3))]
    pub w_p: f64,
    /// Weight w_c of the control effort (> 0).
    #[schemars(range(min = 1e-3, max = 1e3))]
    pub w_c: f64,
    /// What the barrier protects (default "none": the reference point, as in the paper; "hull":
    /// every collision radius grows by the fleet's largest hull bounding radius, so the law keeps
    /// the hulls out — clearances are still reported against the true radii).
    #[serde(default)]
    pub inflate: Option<RawInflate>,
}

/// What the law's barrier protects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawInflate {
    /// The reference point (the paper).
    None,
    /// The hull: r_j + the largest hull bounding radius of the fleet.
    Hull,
}

/// The communication graph: a named topology or an explicit edge list.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(tag = "topology", rename_all = "kebab-case", rename_all_fields = "kebab-case", deny_unknown_fields)]
pub enum RawGraph {
    /// The cycle through the vehicles in file order (the paper's Eq. 45 for five vehicles).
    Ring {},
    /// The path through the vehicles in file order.
    Line {},
    /// Every vehicle linked to one hub.
    Star {
        /// Id of the hub vehicle.
        hub: String,
    },
    /// Every pair of vehicles linked.
    Complete {},
    /// Each vehicle linked to its k nearest at the initial positions (symmetrised).
    KNearest {
        /// Number of nearest vehicles each one links to.
        #[schemars(range(min = 1, max = MAX_VEHICLES))]
        k: usize,
    },
    /// An explicit list of undirected edges.
    Edges {
        /// Pairs of vehicle ids.
        #[serde(deserialize_with = "crate::exact::vec")]
        edges: Vec<[String; 2]>,
        /// Optional positive weight a_ij per edge (default 1).
        #[schemars(inner(range(min = 1e-6, max = 1e6)))]
        #[serde(default)]
        weights: Option<Vec<f64>>,
    },
}

/// One vehicle.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawVehicle {
    /// Unique id.
    pub id: String,
    /// Initial position of the reference point, m, world frame (z up).
    #[schemars(inner(range(min = -MAX_COORD_M, max = MAX_COORD_M)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub position_m: [f64; 3],
    /// Formation offset δ_i, m: consensus is reached on x_i − δ_i (default zero).
    #[schemars(inner(range(min = -MAX_COORD_M, max = MAX_COORD_M)))]
    #[serde(default)]
    #[serde(deserialize_with = "crate::exact::option")]
    pub offset_m: Option<[f64; 3]>,
    /// Initial heading, degrees from +x toward +y (default 0; the vehicle starts level).
    #[schemars(range(min = -360.0, max = 360.0))]
    #[serde(default)]
    pub heading_deg: Option<f64>,
    /// Vehicle model file, relative to this scenario file (default: a point, as in the paper).
    #[serde(default)]
    pub model: Option<String>,
}

/// One spherical obstacle with its collision radius r and diagnostic radius R.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawObstacle {
    /// Unique id.
    pub id: String,
    /// Centre O_j, m, world frame.
    #[schemars(inner(range(min = -MAX_COORD_M, max = MAX_COORD_M)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub centre_m: [f64; 3],
    /// Collision-zone radius r_j, m (> 0).
    #[schemars(range(min = 1e-3, max = MAX_RADIUS_M))]
    pub collision_radius_m: f64,
    /// Diagnostic-zone radius R_j, m (> r_j). The reaction zone is r_j < d <= R_j.
    #[schemars(range(min = 1e-3, max = MAX_RADIUS_M))]
    pub diagnostic_radius_m: f64,
    /// Time at which the obstacle appears, s (default 0: present from the start).
    #[schemars(range(min = 0.0, max = MAX_DURATION_S))]
    #[serde(default)]
    pub appear_at_s: Option<f64>,
}

/// External control over the shared-memory bridge.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawBridge {
    /// Ids of the vehicles the external controller flies (default: every driven vehicle).
    #[serde(default)]
    pub external: Option<Vec<String>>,
    /// "lockstep" (default: each control tick waits for the command stamped with it) or "free"
    /// (each tick takes the newest command and records its age).
    #[serde(default)]
    pub mode: Option<RawBridgeMode>,
    /// How long a lockstep tick waits for its command, ms of wall-clock time (default 1000).
    #[schemars(range(min = 1.0, max = 3.6e6))]
    #[serde(default)]
    pub timeout_ms: Option<f64>,
    /// How long the run waits for a controller to appear at the start, ms (default 10000).
    #[schemars(range(min = 1.0, max = 3.6e6))]
    #[serde(default)]
    pub connect_timeout_ms: Option<f64>,
    /// What a fault (timeout, dead controller, invalid or stale command) does: "hold" (default:
    /// the vehicle holds its position), "fallback" (the built-in law flies it), "abort" (the run
    /// ends).
    #[serde(default)]
    pub on_fault: Option<RawFaultPolicy>,
    /// A velocity command faster than this is invalid, m/s (default 100: garbage, not a fast
    /// law — the speed limit shapes valid commands as it shapes the built-in law's).
    #[schemars(range(min = 1e-3, max = 1e4))]
    #[serde(default)]
    pub max_velocity_m_s: Option<f64>,
    /// A wrench with a force or moment component larger than this is invalid, N or N·m
    /// (default 1000).
    #[schemars(range(min = 1e-3, max = 1e9))]
    #[serde(default)]
    pub max_wrench: Option<f64>,
    /// Whether a run whose controller never connected, died or stopped answering fails (a
    /// "controller" violation; default true). False: the policy flies the vehicles and the run
    /// is judged on what they did.
    #[serde(default)]
    pub require_controller: Option<bool>,
}

/// Lockstep or free-running.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawBridgeMode {
    /// Each control tick waits for the command stamped with it.
    Lockstep,
    /// Each control tick uses the newest command.
    Free,
}

/// What a bridge fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawFaultPolicy {
    /// Hold the vehicle's position.
    Hold,
    /// Fly it with the built-in law.
    Fallback,
    /// End the run.
    Abort,
}

/// What the safety judge checks beyond the collision zones.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawSafety {
    /// Smallest allowed distance between two hulls, m (default: none — not checked; on the rigid
    /// plant touching hulls are always a "contact" violation).
    #[schemars(range(min = 0.0, max = 1000.0))]
    #[serde(default)]
    pub min_separation_m: Option<f64>,
}

/// When the fleet counts as gathered.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawConsensus {
    /// Spread max_i ‖(x_i − δ_i) − mean‖ under which the fleet is gathered, m (default 0.01).
    #[schemars(range(min = 1e-9, max = MAX_COORD_M))]
    #[serde(default)]
    pub tolerance_m: Option<f64>,
    /// End the run once the spread has stayed under the tolerance for `hold-s` (default false).
    #[serde(default)]
    pub stop: Option<bool>,
    /// How long the spread must stay under the tolerance to stop, s (default 1).
    #[schemars(range(min = 0.0, max = MAX_DURATION_S))]
    #[serde(default)]
    pub hold_s: Option<f64>,
}

/// Bounds a run must meet (all optional).
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawAssert {
    /// Smallest hull clearance to any obstacle's collision sphere, m (point clearance for point
    /// hulls) must be at least this.
    #[schemars(range(min = 0.0, max = MAX_COORD_M))]
    #[serde(default)]
    pub min_hull_clearance_m: Option<f64>,
    /// Smallest point clearance to any collision sphere must be at least this, m.
    #[schemars(range(min = 0.0, max = MAX_COORD_M))]
    #[serde(default)]
    pub min_point_clearance_m: Option<f64>,
    /// The fleet must gather (spread under the consensus tolerance to the end) by this time, s.
    #[schemars(range(min = 1e-3, max = MAX_DURATION_S))]
    #[serde(default)]
    pub max_time_to_consensus_s: Option<f64>,
    /// The spread at the end must be at most this, m.
    #[schemars(range(min = 1e-9, max = MAX_COORD_M))]
    #[serde(default)]
    pub max_final_spread_m: Option<f64>,
    /// The thruster-level saturation fraction must be at most this (0–1).
    #[schemars(range(min = 0.0, max = 1.0))]
    #[serde(default)]
    pub max_saturation_fraction: Option<f64>,
    /// Nothing may touch anything, on either plant: no hull may touch another hull or an
    /// obstacle's collision sphere, and no reference point may enter a collision zone (the
    /// judge's "contact", "hull" and "point" violations; default false: not asserted).
    #[serde(default)]
    pub no_contacts: Option<bool>,
    /// No two hulls may touch (the judge's "contact" violations only; obstacles are
    /// `no-contacts`' business; default false: not asserted).
    #[serde(default)]
    pub no_vehicle_contacts: Option<bool>,
    /// No two hulls may come closer than `[safety] min-separation-m` (which it needs; default
    /// false: not asserted).
    #[serde(default)]
    pub no_separation_violations: Option<bool>,
}

/// What the run directory receives.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawOutput {
    /// Rows per second of simulated time in trajectory.csv (default 10).
    #[schemars(range(min = 1e-3, max = 1.0e6))]
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// Also write `trajectory.mcap` (Foxglove: transforms and scene per sample; default false).
    #[serde(default)]
    pub mcap: Option<bool>,
    /// Also write `thrusters.csv` on the rigid plant: each thruster's commanded and actual thrust
    /// and whether it was at a limit, per output sample (default false).
    #[serde(default)]
    pub thrusters: Option<bool>,
}

/// How the camera moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawCamera {
    /// Circles the fleet, framed on where the vehicles are now and the obstacles near them (at
    /// least six hulls across; the frame grows at once and shrinks smoothly).
    Orbit,
    /// Rides behind and above one vehicle (`follow`), looking along its heading.
    Follow,
    /// Stands at `eye` looking at `target`.
    Fixed,
}

/// How a trial is drawn (`shoal run --video`, `shoal render`).
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawVideo {
    /// Frame width in pixels (default 1280; even, for H.264's yuv420p).
    #[schemars(range(min = 16, max = MAX_FRAME_SIDE))]
    #[serde(default)]
    pub width: Option<u32>,
    /// Frame height in pixels (default 720; even).
    #[schemars(range(min = 16, max = MAX_FRAME_SIDE))]
    #[serde(default)]
    pub height: Option<u32>,
    /// Frames per second of simulated time (default 30); a frame every 1/fps s of the run.
    #[schemars(range(min = 1e-3, max = 1000.0))]
    #[serde(default)]
    pub fps: Option<f64>,
    /// Camera motion (default "orbit").
    #[serde(default)]
    pub camera: Option<RawCamera>,
    /// The vehicle a "follow" camera rides with (default: the first).
    #[serde(default)]
    pub follow: Option<String>,
    /// Where a "fixed" camera stands, m, world frame.
    #[schemars(inner(range(min = -MAX_COORD_M, max = MAX_COORD_M)))]
    #[serde(default)]
    #[serde(deserialize_with = "crate::exact::option")]
    pub eye: Option<[f64; 3]>,
    /// What a "fixed" camera looks at, m (default: the centre of the scene).
    #[schemars(inner(range(min = -MAX_COORD_M, max = MAX_COORD_M)))]
    #[serde(default)]
    #[serde(deserialize_with = "crate::exact::option")]
    pub target: Option<[f64; 3]>,
    /// Vertical field of view, degrees (default 50).
    #[schemars(range(min = 1.0, max = 169.0))]
    #[serde(default)]
    pub fov_deg: Option<f64>,
    /// Seconds of simulated time a trail shows behind each vehicle (default 30; 0: none).
    #[schemars(range(min = 0.0, max = MAX_DURATION_S))]
    #[serde(default)]
    pub trail_s: Option<f64>,
    /// Seconds of simulated time per turn of the "orbit" camera (default 120).
    #[schemars(range(min = 1e-3, max = MAX_DURATION_S))]
    #[serde(default)]
    pub orbit_period_s: Option<f64>,
    /// "high" (default: 4× MSAA, x264 veryfast) or "draft" (no anti-aliasing, x264
    /// ultrafast: about 2.7× faster on a software adapter).
    #[serde(default)]
    pub quality: Option<RawQuality>,
}

/// How much effort a video takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawQuality {
    /// 4× MSAA, x264 "veryfast" at CRF 20.
    High,
    /// One sample per pixel, x264 "ultrafast" at CRF 23.
    Draft,
}

/// A vehicle model file.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawModel {
    /// Name of the vehicle class.
    pub name: String,
    /// Free text, with the sources of the numbers.
    #[serde(default)]
    pub description: Option<String>,
    /// Hull shape in the body frame (x forward), centred on the reference point.
    pub hull: RawHull,
    /// The vehicle rests on the sea floor and never moves (a station): a fixed body on the rigid
    /// plant, a node that does not move on the ideal plant (default false).
    #[serde(default)]
    pub anchored: Option<bool>,
    /// Mass, inertia and hydrodynamics (needed by the rigid plant).
    #[serde(default)]
    pub rigid_body: Option<RawRigidBody>,
    /// Thrusters (none: the vehicle never moves by command — a station).
    #[serde(default)]
    pub thrusters: Vec<RawThruster>,
    /// Autopilot gains (default: shoal's defaults, see ARCHITECTURE.md).
    #[serde(default)]
    pub autopilot: Option<RawAutopilot>,
    /// How it is driven: "thrusters" (default: fully actuated by its `[[thrusters]]` under the
    /// autopilot) or "torpedo" (one propeller and fins under a guidance layer: `[propeller]`,
    /// `[[fins]]`, `[cross-flow]`, `[guidance]`).
    #[serde(default)]
    pub kind: Option<RawKind>,
    /// A torpedo's propeller.
    #[serde(default)]
    pub propeller: Option<RawPropeller>,
    /// A torpedo's control fins.
    #[serde(default)]
    pub fins: Vec<RawFin>,
    /// A torpedo hull's cross-flow drag (strip theory).
    #[serde(default)]
    pub cross_flow: Option<RawCrossFlow>,
    /// A torpedo's guidance: speeds, turn, climb and its loops' gains.
    #[serde(default)]
    pub guidance: Option<RawGuidance>,
}

/// How a vehicle is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawKind {
    /// Fully actuated: thrusters under the velocity autopilot.
    Thrusters,
    /// One propeller, rudders and planes under the guidance: no hovering, no sidestep.
    Torpedo,
}

/// A torpedo's propeller: K_T(J) = kt0 + kt-slope·J, K_Q(J) = kq0 + kq-slope·J, J = (1 − w) u /
/// (n D); thrust ρ D⁴ K_T n² on the hull times (1 − t), shaft torque ρ D⁵ K_Q n² rolls the hull.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawPropeller {
    /// Diameter, m.
    #[schemars(range(min = 1e-3, max = MAX_BODY_M))]
    pub diameter_m: f64,
    /// Thrust coefficient K_T at J = 0.
    #[schemars(range(min = 1e-3, max = 10.0))]
    pub kt0: f64,
    /// dK_T/dJ (negative for a real propeller).
    #[schemars(range(min = -10.0, max = 10.0))]
    pub kt_slope: f64,
    /// Torque coefficient K_Q at J = 0.
    #[schemars(range(min = 0.0, max = 10.0))]
    pub kq0: f64,
    /// dK_Q/dJ.
    #[schemars(range(min = -10.0, max = 10.0))]
    pub kq_slope: f64,
    /// Wake fraction w.
    #[schemars(range(min = 0.0, max = 0.9))]
    pub wake_fraction: f64,
    /// Thrust deduction t.
    #[schemars(range(min = 0.0, max = 0.9))]
    pub thrust_deduction: f64,
    /// Largest rpm ahead.
    #[schemars(range(min = 1.0, max = 1e5))]
    pub max_rpm: f64,
    /// Largest rpm astern (default 0: it never reverses).
    #[schemars(range(min = 0.0, max = 1e5))]
    #[serde(default)]
    pub max_reverse_rpm: Option<f64>,
    /// Largest rate of change, rpm/s.
    #[schemars(range(min = 1e-3, max = 1e6))]
    pub max_rate_rpm_s: f64,
    /// First-order time constant of the motor, s.
    #[schemars(range(min = 0.0, max = 100.0))]
    pub time_constant_s: f64,
}

/// What a fin steers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawFinRole {
    /// Yaw.
    Rudder,
    /// Pitch, aft of the CG.
    SternPlane,
    /// Pitch, ahead of the CG.
    BowPlane,
}

/// One control fin.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawFin {
    /// Name (for reports).
    #[serde(default)]
    pub name: Option<String>,
    /// What it steers.
    pub role: RawFinRole,
    /// Centre of pressure relative to the CG, body frame, m.
    #[schemars(inner(range(min = -MAX_BODY_M, max = MAX_BODY_M)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub position_m: [f64; 3],
    /// Direction of its lift for a positive deflection in flow from ahead, body frame,
    /// perpendicular to x (normalised on load): [0, 1, 0] for a rudder, [0, 0, 1] for a plane.
    #[schemars(inner(range(min = -1e3, max = 1e3)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub lift_axis: [f64; 3],
    /// Planform area, m².
    #[schemars(range(min = 1e-6, max = 1e3))]
    pub area_m2: f64,
    /// Lift slope dC_L/dα below the stall, 1/rad.
    #[schemars(range(min = 1e-3, max = 10.0))]
    pub lift_slope_per_rad: f64,
    /// Stall angle of attack, degrees.
    #[schemars(range(min = 1.0, max = 60.0))]
    pub stall_deg: f64,
    /// Drag coefficient at zero lift (default 0).
    #[schemars(range(min = 0.0, max = 2.0))]
    #[serde(default)]
    pub drag_zero: Option<f64>,
    /// Induced-drag factor k in C_D = C_D0 + k C_L² (1/(π e AR)).
    #[schemars(range(min = 0.0, max = 10.0))]
    pub induced_drag: f64,
    /// Largest deflection, degrees.
    #[schemars(range(min = 0.1, max = 90.0))]
    pub max_deg: f64,
    /// Largest deflection rate, degrees/s.
    #[schemars(range(min = 1e-3, max = 1e4))]
    pub max_rate_deg_s: f64,
    /// First-order time constant of the servo, s.
    #[schemars(range(min = 0.0, max = 100.0))]
    pub time_constant_s: f64,
}

/// A slender hull's cross-flow drag.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawCrossFlow {
    /// Hull length, m (centred on the CG).
    #[schemars(range(min = 1e-3, max = MAX_BODY_M))]
    pub length_m: f64,
    /// Hull diameter, m.
    #[schemars(range(min = 1e-3, max = MAX_BODY_M))]
    pub diameter_m: f64,
    /// 2-D drag coefficient of a cross-section (Hoerner: about 1.2 for a circle).
    #[schemars(range(min = 0.0, max = 10.0))]
    pub drag_coefficient: f64,
}

/// A torpedo's guidance and its loops.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawGuidance {
    /// Slowest speed through the water it flies at (the fins steer down to it), m/s.
    #[schemars(range(min = 1e-3, max = 100.0))]
    pub min_speed_m_s: f64,
    /// Fastest speed it is asked for, m/s.
    #[schemars(range(min = 1e-3, max = 100.0))]
    pub max_speed_m_s: f64,
    /// Radius of the loiter circle it flies when the command is slower than its minimum speed, m
    /// (at least the turn radius).
    #[schemars(range(min = 1e-2, max = 1e4))]
    pub loiter_radius_m: f64,
    /// The tightest turn the heading loop asks for, m: a turn the rudders make with margin.
    #[schemars(range(min = 1e-2, max = 1e4))]
    pub turn_radius_m: f64,
    /// Largest climb or dive angle, degrees (default 30).
    #[schemars(range(min = 0.1, max = 80.0))]
    #[serde(default)]
    pub max_flight_path_deg: Option<f64>,
    /// Largest pitch the pitch loop asks for, degrees (default 30).
    #[schemars(range(min = 0.1, max = 80.0))]
    #[serde(default)]
    pub max_pitch_deg: Option<f64>,
    /// Heading loop: yaw rate asked per rad of heading error, 1/s (default 0.5).
    #[schemars(range(min = 1e-3, max = 100.0))]
    #[serde(default)]
    pub heading_p: Option<f64>,
    /// Yaw-rate loop P: yaw acceleration per rad/s of rate error, 1/s (default 2).
    #[schemars(range(min = 1e-3, max = 1e3))]
    #[serde(default)]
    pub yaw_rate_p: Option<f64>,
    /// Yaw-rate loop I, 1/s² (default 0.5).
    #[schemars(range(min = 0.0, max = 1e3))]
    #[serde(default)]
    pub yaw_rate_i: Option<f64>,
    /// Pitch loop P: pitch acceleration per rad of error, 1/s² (default 4: ω_n = 2 rad/s).
    #[schemars(range(min = 1e-3, max = 1e3))]
    #[serde(default)]
    pub pitch_p: Option<f64>,
    /// Pitch loop D: per rad/s of pitch rate, 1/s (default 4: ζ = 1).
    #[schemars(range(min = 0.0, max = 1e3))]
    #[serde(default)]
    pub pitch_d: Option<f64>,
    /// Pitch loop I, 1/s³ (default 0.2).
    #[schemars(range(min = 0.0, max = 1e3))]
    #[serde(default)]
    pub pitch_i: Option<f64>,
    /// Speed loop P: rpm per m/s of speed error, on top of the steady-speed rpm (default 300).
    #[schemars(range(min = 0.0, max = 1e6))]
    #[serde(default)]
    pub speed_p_rpm: Option<f64>,
    /// Speed loop I: rpm per m of accumulated speed error (default 10).
    #[schemars(range(min = 0.0, max = 1e6))]
    #[serde(default)]
    pub speed_i_rpm: Option<f64>,
}

/// Mass properties and Fossen coefficients, body frame x forward, y left, z up, origin at the
/// centre of gravity. Coefficients are positive magnitudes (−X_u̇ etc.).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawRigidBody {
    /// Dry mass, kg.
    #[schemars(range(min = 1e-3, max = 1e7))]
    pub mass_kg: f64,
    /// Principal moments of inertia about the CG (I_xx, I_yy, I_zz), kg·m².
    #[schemars(inner(range(min = 1e-6, max = 1e10)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub inertia_kg_m2: [f64; 3],
    /// Displaced volume ∇, m³ (buoyancy = water density × g × ∇).
    #[schemars(range(min = 1e-6, max = 1e4))]
    pub displaced_volume_m3: f64,
    /// Centre of buoyancy relative to the CG, m (z up: positive = above the CG).
    #[schemars(inner(range(min = -MAX_BODY_M, max = MAX_BODY_M)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub centre_of_buoyancy_m: [f64; 3],
    /// Added mass (X_u̇, Y_v̇, Z_ẇ in kg; K_ṗ, M_q̇, N_ṙ in kg·m²), as positive numbers.
    #[schemars(inner(range(min = 0.0, max = 1e10)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub added_mass: [f64; 6],
    /// Linear damping (N·s/m ×3; N·m·s ×3), positive.
    #[schemars(inner(range(min = 0.0, max = 1e10)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub linear_damping: [f64; 6],
    /// Quadratic damping (N·s²/m² ×3; N·m·s² ×3), positive.
    #[schemars(inner(range(min = 0.0, max = 1e10)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub quadratic_damping: [f64; 6],
}

/// One thruster.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawThruster {
    /// Name (for reports).
    #[serde(default)]
    pub name: Option<String>,
    /// Position relative to the CG, body frame, m.
    #[schemars(inner(range(min = -MAX_BODY_M, max = MAX_BODY_M)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub position_m: [f64; 3],
    /// Direction of positive thrust, body frame (normalised on load).
    #[schemars(inner(range(min = -1e3, max = 1e3)))]
    #[serde(deserialize_with = "crate::exact::array")]
    pub direction: [f64; 3],
    /// Largest forward thrust, N.
    #[schemars(range(min = 1e-3, max = 1e7))]
    pub max_forward_n: f64,
    /// Largest reverse thrust (a positive number), N.
    #[schemars(range(min = 1e-3, max = 1e7))]
    pub max_reverse_n: f64,
    /// First-order time constant of the thrust response, s (default 0.1).
    #[schemars(range(min = 0.0, max = 100.0))]
    #[serde(default)]
    pub time_constant_s: Option<f64>,
    /// Propeller disc diameter, m: thruster energy is estimated from it by ideal actuator-disc
    /// theory, P = |T|^1.5 / sqrt(2 ρ A) (a lower bound on shaft power). Without it the run
    /// reports no energy.
    #[schemars(range(min = 1e-3, max = MAX_BODY_M))]
    #[serde(default)]
    pub disc_diameter_m: Option<f64>,
}

/// Autopilot gains, normalised by the effective (rigid + added) inertia.
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawAutopilot {
    /// Velocity loop P gain, 1/s (default 2).
    #[schemars(range(min = 1e-3, max = 1e3))]
    #[serde(default)]
    pub velocity_p: Option<f64>,
    /// Velocity loop D gain on the measured acceleration, s (default 0.05).
    #[schemars(range(min = 0.0, max = 100.0))]
    #[serde(default)]
    pub velocity_d: Option<f64>,
    /// Attitude P gain, 1/s² (default 16).
    #[schemars(range(min = 1e-3, max = 1e4))]
    #[serde(default)]
    pub attitude_p: Option<f64>,
    /// Attitude D gain, 1/s (default 8).
    #[schemars(range(min = 0.0, max = 1e3))]
    #[serde(default)]
    pub attitude_d: Option<f64>,
    /// Velocity loop I gain, 1/s² (default 0.3; 0 turns it off).
    #[schemars(range(min = 0.0, max = 1e3))]
    #[serde(default)]
    pub velocity_i: Option<f64>,
    /// Attitude I gain, 1/s³ (default 8; 0 turns it off).
    #[schemars(range(min = 0.0, max = 1e4))]
    #[serde(default)]
    pub attitude_i: Option<f64>,
    /// Largest |integral| of the velocity loop, as a desired acceleration, m/s² (default 0.3).
    #[schemars(range(min = 0.0, max = 1e3))]
    #[serde(default)]
    pub integral_limit_m_s2: Option<f64>,
    /// Largest |integral| of the attitude loop, as a desired angular acceleration, rad/s²
    /// (default 2).
    #[schemars(range(min = 0.0, max = 1e3))]
    #[serde(default)]
    pub integral_limit_rad_s2: Option<f64>,
    /// Settling time (2 %) of a velocity step this model promises, s (default 3; tested).
    #[schemars(range(min = 1e-3, max = 1e4))]
    #[serde(default)]
    pub promised_settling_s: Option<f64>,
    /// Largest overshoot of a velocity step this model promises, fraction (default 0.02; tested).
    #[schemars(range(min = 0.0, max = 10.0))]
    #[serde(default)]
    pub promised_overshoot: Option<f64>,
    /// How the thrusters' limits are met (default "priority").
    #[serde(default)]
    pub allocation: Option<RawAllocation>,
}

/// How the thruster allocator meets the thrusters' limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RawAllocation {
    /// Roll and pitch first, then yaw, then heave, then horizontal translation: each group gets
    /// the share of its demand that the headroom the groups before it left allows (each thruster
    /// within its own forward and reverse limit).
    Priority,
    /// One factor scales the whole force vector so every thruster is within its limit: the
    /// wrench keeps its direction and shrinks.
    DirectionKeeping,
}

/// A hull shape.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(tag = "shape", rename_all = "kebab-case", rename_all_fields = "kebab-case", deny_unknown_fields)]
pub enum RawHull {
    /// A point (the paper's vehicle).
    Point {},
    /// A sphere.
    Sphere {
        /// Radius, m.
        #[schemars(range(min = 1e-3, max = MAX_BODY_M))]
        radius_m: f64,
    },
    /// A capsule along body x.
    Capsule {
        /// Radius, m.
        #[schemars(range(min = 1e-3, max = MAX_BODY_M))]
        radius_m: f64,
        /// Length of the cylindrical part, m.
        #[schemars(range(min = 0.0, max = MAX_BODY_M))]
        length_m: f64,
    },
    /// A box.
    Cuboid {
        /// Half extents along body x, y, z, m.
        #[schemars(inner(range(min = 1e-3, max = MAX_BODY_M)))]
        #[serde(deserialize_with = "crate::exact::array")]
        half_extents_m: [f64; 3],
    },
    /// The convex hull of a mesh's vertices (a Wavefront OBJ file; its `v x y z` lines are
    /// read, in metres, body frame x forward, y left, z up, origin at the CG).
    ConvexHull {
        /// The OBJ file, relative to the model file.
        mesh: String,
    },
}
