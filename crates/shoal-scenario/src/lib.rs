//! Scenario and vehicle-model files: TOML read with serde (`deny_unknown_fields`), converted once
//! into a validated [`Scenario`]. Nothing downstream re-checks. Every rejection names the file,
//! the key path, the line and column where the parser knows them, and the reason.
//!
//! ```
//! let text = r#"
//! name = "two"
//! plant = "ideal"
//! duration-s = 10.0
//! law = { w-p = 0.8, w-c = 4.0 }
//! graph = { topology = "line" }
//! vehicles = [ { id = "a", position-m = [0.0, 0.0, 0.0] },
//!              { id = "b", position-m = [4.0, 0.0, 0.0] } ]
//! "#;
//! let s = shoal_scenario::Scenario::from_toml_str(text, "inline.toml".as_ref()).unwrap();
//! assert_eq!(s.vehicles.len(), 2);
//! assert!(s.graph.is_connected());
//!
//! let err = shoal_scenario::Scenario::from_toml_str(&text.replace("w-c = 4.0", "w-c = 0.0"),
//!     "inline.toml".as_ref()).unwrap_err();
//! assert!(err.to_string().contains("law.w-c"));
//! ```
#![warn(missing_docs)]

mod exact;
mod overrides;
pub mod raw;
pub mod read;
mod validate;

use std::fmt;
use std::path::{Path, PathBuf};

use shoal_core::{HullShape, Obstacle, RigidModel, Vec3, VehicleId, YawMode};
use shoal_law::{Graph, LawParams};

pub use overrides::{BridgeOverrides, OverrideError};

/// Most vehicles in one scenario (checked before anything is built for them).
pub const MAX_VEHICLES: usize = 10_000;
/// Most obstacles in one scenario.
pub const MAX_OBSTACLES: usize = 10_000;
/// Most edges of the communication graph (a complete graph reaches it at 1 415 vehicles).
pub const MAX_EDGES: usize = 1_000_000;
/// Most integration or physics steps of one run: beyond it the step is too small for the
/// duration (a run that cannot finish), not a trial.
pub const MAX_STEPS: f64 = 1e9;
/// Most trajectory.csv rows of one run (about 10 GB).
pub const MAX_ROWS: f64 = 1e8;
/// Most acoustic broadcasts of one run (vehicles × duration / period).
pub const MAX_BROADCASTS: f64 = 1e10;
pub use validate::{Bounds, Range, SHIPPED_MODELS, SHIPPED_ORIGIN, key_positions, load_model, model_from_str};

/// One thing wrong with an input file.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The file it is in.
    pub file: PathBuf,
    /// Dotted key path, e.g. `obstacles[1].diagnostic-radius-m` (empty for the whole file).
    pub key: String,
    /// 1-based line and column, where the parser reports one.
    pub line_col: Option<(usize, usize)>,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.line_col {
            write!(f, ":{l}:{c}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": {}", self.key)?;
        }
        write!(f, ": {}", self.reason)
    }
}

/// A scenario or model file was rejected; it lists every problem found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ScenarioError {
    /// The problems, in file order where possible. Never empty.
    pub problems: Vec<Problem>,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, p) in self.problems.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            write!(f, "{p}")?;
        }
        Ok(())
    }
}

impl ScenarioError {
    pub(crate) fn one(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            problems: vec![Problem {
                file: file.to_path_buf(),
                key: key.into(),
                line_col: None,
                reason: reason.into(),
            }],
        }
    }
}

/// Which plant moves the vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantKind {
    /// Exact single-integrator kinematics (the paper's model).
    Ideal,
    /// Rigid bodies under a PD autopilot (shoal-plant).
    Rigid,
}

impl PlantKind {
    /// The name used in files and reports.
    pub fn name(&self) -> &'static str {
        match self {
            PlantKind::Ideal => "ideal",
            PlantKind::Rigid => "rigid",
        }
    }
}

/// Settings of the rigid-body plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidConfig {
    /// Physics rate, Hz.
    pub physics_rate_hz: f64,
    /// Control (law) rate, Hz; physics_rate_hz is a whole multiple of it.
    pub control_rate_hz: f64,
    /// Speed limit on the law's command, m/s.
    pub speed_limit: Option<f64>,
    /// Yaw steering.
    pub yaw: YawMode,
}

impl RigidConfig {
    /// Physics steps per control tick.
    pub fn steps_per_tick(&self) -> u64 {
        (self.physics_rate_hz / self.control_rate_hz).round() as u64
    }
}

/// Bounds a run must meet (`[assert]`); `None` = not asserted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Assertions {
    /// Minimum hull clearance, m.
    pub min_hull_clearance: Option<f64>,
    /// Minimum point clearance, m.
    pub min_point_clearance: Option<f64>,
    /// Latest time to consensus, s.
    pub max_time_to_consensus: Option<f64>,
    /// Largest final spread, m.
    pub max_final_spread: Option<f64>,
    /// Largest thruster saturation fraction.
    pub max_saturation_fraction: Option<f64>,
    /// No contact of any kind: no hull touching another or an obstacle's collision sphere, no
    /// reference point inside a collision zone.
    pub no_contacts: bool,
    /// No hull touching another hull (obstacles not counted).
    pub no_vehicle_contacts: bool,
    /// No separation violation.
    pub no_separation_violations: bool,
}

/// Water, gravity, current.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvironmentSpec {
    /// Water density, kg/m³.
    pub water_density: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Uniform current, world frame, m/s (zero when a profile is given).
    pub current: Vec3,
    /// Current depth profile: (depth m, velocity m/s), sorted by depth; empty when uniform.
    pub current_profile: Vec<(f64, Vec3)>,
    /// A Gauss–Markov deviation added to the current.
    pub current_gauss_markov: Option<GaussMarkov>,
}

impl EnvironmentSpec {
    /// Whether the current is zero everywhere and always.
    pub fn still_water(&self) -> bool {
        self.current == Vec3::zeros()
            && self.current_profile.iter().all(|p| p.1 == Vec3::zeros())
            && self.current_gauss_markov.is_none()
    }
}

/// A first-order Gauss–Markov process per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    /// Correlation time, s.
    pub time_constant: f64,
    /// Stationary standard deviation per axis, m/s.
    pub sigma: f64,
    /// Bound per axis, m/s.
    pub max_deviation: f64,
}

/// How neighbours' positions reach each vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommsSpec {
    /// True positions at every control tick.
    Ideal,
    /// Acoustic links.
    Acoustic(AcousticSpec),
}

/// Acoustic links: every directed edge of the graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcousticSpec {
    /// Broadcast period, s.
    pub period: f64,
    /// Fixed latency, s.
    pub latency: f64,
    /// Speed of sound, m/s.
    pub sound_speed: f64,
    /// Range limit, m (infinite: none).
    pub range: f64,
    /// Loss model.
    pub loss: LossModel,
    /// Fix noise, fixed part, m.
    pub noise_sigma: f64,
    /// Fix noise, fraction of range.
    pub noise_per_m: f64,
    /// Own-position noise, m.
    pub nav_sigma: f64,
}

/// Message loss.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LossModel {
    /// Independent, with this probability.
    Bernoulli(f64),
    /// Two-state burst model.
    GilbertElliott {
        /// Good → bad per message.
        p_good_to_bad: f64,
        /// Bad → good per message.
        p_bad_to_good: f64,
        /// Loss probability when good.
        loss_good: f64,
        /// Loss probability when bad.
        loss_bad: f64,
    },
}

/// How the ideal plant integrates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Adaptive Dormand–Prince 5(4).
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance, m.
        atol: f64,
        /// Largest step, s.
        max_step: f64,
    },
    /// Fixed-step Euler with the law held over the step (zero-order hold).
    Euler {
        /// Step, s.
        step: f64,
    },
    /// Fixed-step classic RK4.
    Rk4 {
        /// Step, s.
        step: f64,
    },
}

impl Integrator {
    /// The name used in files and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Dopri5 { .. } => "dopri5",
            Integrator::Euler { .. } => "euler",
            Integrator::Rk4 { .. } => "rk4",
        }
    }
}

/// A vehicle model.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleModel {
    /// Name of the vehicle class.
    pub name: String,
    /// Hull shape.
    pub hull: HullShape,
    /// Mass, hydrodynamics, thrusters, autopilot (`None`: the model only suits the ideal plant).
    pub rigid: Option<RigidModel>,
    /// Rests on the sea floor and never moves (a station).
    pub anchored: bool,
    /// The file it came from (`None` for the built-in point).
    pub source: Option<PathBuf>,
}

impl VehicleModel {
    /// The paper's vehicle: a point.
    pub fn point() -> Self {
        Self { name: "point".into(), hull: HullShape::Point, rigid: None, anchored: false, source: None }
    }
}

/// One vehicle of a validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSpec {
    /// Unique id.
    pub id: VehicleId,
    /// Initial position, m.
    pub position: Vec3,
    /// Formation offset δ_i, m.
    pub offset: Vec3,
    /// Initial heading, rad.
    pub heading: f64,
    /// Its model.
    pub model: VehicleModel,
}

/// When the fleet counts as gathered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConsensusSpec {
    /// Spread tolerance, m.
    pub tolerance: f64,
    /// Stop once gathered for `hold` seconds.
    pub stop: bool,
    /// Hold time, s.
    pub hold: f64,
}

/// A scenario that has passed every check: safe to simulate.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file it came from.
    pub source: PathBuf,
    /// Simulated duration, s.
    pub duration: f64,
    /// Seed.
    pub seed: u64,
    /// Plant.
    pub plant: PlantKind,
    /// Ideal-plant integrator.
    pub integrator: Integrator,
    /// Rigid-plant settings.
    pub rigid: RigidConfig,
    /// Water, gravity, current.
    pub environment: EnvironmentSpec,
    /// Communication links.
    pub comms: CommsSpec,
    /// Law weights.
    pub law: LawParams,
    /// How much the law's barrier inflates every collision radius, m (0: the paper's point).
    pub law_inflation: f64,
    /// The graph over vehicle indices (connected).
    pub graph: Graph,
    /// How the graph was given, e.g. "ring" or "k-nearest (k = 6)".
    pub topology: String,
    /// Vehicles in file order.
    pub vehicles: Vec<VehicleSpec>,
    /// Obstacles in file order (pairwise-disjoint diagnostic zones).
    pub obstacles: Vec<Obstacle>,
    /// Consensus tolerance and stop rule.
    pub consensus: ConsensusSpec,
    /// Trajectory rows per second of simulated time.
    pub output_rate_hz: f64,
    /// Whether the run directory also gets `trajectory.mcap`.
    pub output_mcap: bool,
    /// Whether the run directory also gets `thrusters.csv` (rigid plant).
    pub output_thrusters: bool,
    /// Bounds the run must meet (`[assert]`).
    pub assertions: Assertions,
    /// Smallest allowed hull-to-hull distance, m (`[safety] min-separation-m`; None: not checked).
    pub min_separation: Option<f64>,
    /// External control over the bridge (used only when a run is given a controller).
    pub bridge: BridgeSpec,
    /// How the trial is drawn (`[video]`).
    pub video: VideoSpec,
}

/// The camera of a video.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraSpec {
    /// Circles the fleet once per `period` s, framed on the vehicles now and the obstacles near them.
    Orbit {
        /// Seconds per turn.
        period: f64,
    },
    /// Rides behind vehicle index `vehicle`.
    Follow {
        /// The vehicle's index.
        vehicle: usize,
    },
    /// Stands still.
    Fixed {
        /// Eye, m.
        eye: Vec3,
        /// Look-at point, m (None: the centre of the scene).
        target: Option<Vec3>,
    },
}

/// Largest video frame side, pixels (H.264 level 6.2: 8192 wide).
pub const MAX_FRAME_SIDE: u32 = 8192;
/// Most pixels in a video frame: 8192×4320, H.264 level 6.2's largest frame.
pub const MAX_FRAME_AREA: u64 = 8192 * 4320;

/// Why a video frame side of `v` pixels cannot be encoded, if it cannot.
pub fn frame_side_problem(v: u32) -> Option<String> {
    if !(16..=MAX_FRAME_SIDE).contains(&v) {
        Some(format!("must be within 16..={MAX_FRAME_SIDE} pixels, got {v}"))
    } else if v % 2 == 1 {
        Some(format!("must be even (H.264 yuv420p halves the colour planes), got {v}"))
    } else {
        None
    }
}

/// Why a `width`×`height` video frame is too large for H.264, if it is.
pub fn frame_area_problem(width: u32, height: u32) -> Option<String> {
    (width as u64 * height as u64 > MAX_FRAME_AREA)
        .then(|| format!("a {width}×{height} frame is more than H.264 allows (8192×4320 pixels in all)"))
}

/// How a trial is drawn (`[video]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VideoSpec {
    /// Frame size in pixels (both even).
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Frames per second of simulated time.
    pub fps: f64,
    /// The camera.
    pub camera: CameraSpec,
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    /// Trail length, s of simulated time.
    pub trail_s: f64,
    /// Draft quality (no anti-aliasing, fastest encoder) instead of high.
    pub draft: bool,
}

impl Default for VideoSpec {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            fps: 30.0,
            camera: CameraSpec::Orbit { period: 120.0 },
            fov_deg: 50.0,
            trail_s: 30.0,
            draft: false,
        }
    }
}

/// Lockstep or free-running external control.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BridgeMode {
    /// Each control tick waits for the command stamped with it.
    Lockstep,
    /// Each control tick uses the newest command.
    Free,
}

/// What a bridge fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultPolicy {
    /// Hold the vehicle's position.
    Hold,
    /// Fly it with the built-in law.
    Fallback,
    /// End the run.
    Abort,
}

impl FaultPolicy {
    /// The name used in files.
    pub fn as_str(&self) -> &'static str {
        match self {
            FaultPolicy::Hold => "hold",
            FaultPolicy::Fallback => "fallback",
            FaultPolicy::Abort => "abort",
        }
    }
}

/// External control settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeSpec {
    /// Per vehicle: whether the external controller flies it.
    pub external: Vec<bool>,
    /// Lockstep or free.
    pub mode: BridgeMode,
    /// Lockstep wait per tick, s (wall clock).
    pub timeout: f64,
    /// Wait for a controller at the start, s (wall clock).
    pub connect_timeout: f64,
    /// What a fault does.
    pub on_fault: FaultPolicy,
    /// Fastest valid velocity command, m/s.
    pub max_velocity: f64,
    /// Largest valid wrench component, N or N·m.
    pub max_wrench: f64,
    /// A controller that never connected, died or stopped answering fails the run.
    pub require_controller: bool,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = read::read_text(path, read::MAX_TEXT_BYTES)
            .map_err(|e| ScenarioError::one(path, "", format!("cannot read the scenario: {e}")))?;
        Self::from_toml_str(&text, path)
    }

    /// Validates scenario text; `origin` names it in messages and anchors relative model paths.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, ScenarioError> {
        let raw: raw::RawScenario = validate::parse_toml(text, origin)?;
        let s = validate::scenario(raw, origin)?;
        s.check_plant(s.plant)?;
        Ok(s)
    }

    /// Checks that the scenario can run on `plant` (the rigid plant needs a rigid-body model or
    /// an anchored one for every vehicle), naming each vehicle that cannot.
    pub fn check_plant(&self, plant: PlantKind) -> Result<(), ScenarioError> {
        let size = self.size_problems(plant);
        if !size.is_empty() {
            return Err(ScenarioError { problems: size });
        }
        if plant == PlantKind::Ideal {
            if matches!(self.comms, CommsSpec::Acoustic(_)) {
                return Err(ScenarioError {
                    problems: vec![Problem {
                        file: self.source.clone(),
                        key: "comms.model".into(),
                        line_col: None,
                        reason: "acoustic links need the rigid plant (the ideal plant's integrators assume every vehicle sees its neighbours' true positions); use plant = \"rigid\" or comms model = \"ideal\"".into(),
                    }],
                });
            }
            return Ok(());
        }
        let problems: Vec<Problem> = self
            .vehicles
            .iter()
            .enumerate()
            .filter(|(_, v)| v.model.rigid.is_none() && !v.model.anchored)
            .map(|(i, v)| Problem {
                file: self.source.clone(),
                key: format!("vehicles[{i}].model"),
                line_col: None,
                reason: format!(
                    "vehicle \"{}\" uses model \"{}\", which has no [rigid-body] table (and is not anchored): the rigid plant cannot move it; give it a rigid model or run with --plant ideal",
                    v.id, v.model.name
                ),
            })
            .collect();
        let mut problems = problems;
        problems.extend(self.unmovable());
        let steps = self.duration * self.rigid.physics_rate_hz;
        if (steps - steps.round()).abs() > 1e-6 * steps.max(1.0) {
            problems.push(Problem {
                file: self.source.clone(),
                key: "duration-s".into(),
                line_col: None,
                reason: format!(
                    "{} s is not a whole number of rigid-plant physics steps (1/{} s)",
                    self.duration, self.rigid.physics_rate_hz
                ),
            });
        }
        // The restoring moment is integrated explicitly: its natural frequency must be well
        // resolved by the physics step, or the roll/pitch motion gains energy each step.
        let dt = 1.0 / self.rigid.physics_rate_hz;
        let env = &self.environment;
        for (i, v) in self.vehicles.iter().enumerate() {
            let Some(r) = &v.model.rigid else { continue };
            let h = &r.hydro;
            for (axis, k) in [("roll", 3), ("pitch", 4)] {
                let omega = h.restoring_frequency(k, env.water_density, env.gravity).unwrap_or(0.0);
                if omega * dt > 0.5 {
                    problems.push(Problem {
                        file: self.source.clone(),
                        key: format!("vehicles[{i}].model"),
                        line_col: None,
                        reason: format!(
                            "model \"{}\": its {axis} restoring frequency {omega:.1} rad/s is too fast for the {} Hz physics rate (ω·dt = {:.2} > 0.5); raise rigid.physics-rate-hz or check the inertia",
                            v.model.name, self.rigid.physics_rate_hz, omega * dt
                        ),
                    });
                }
            }
        }
        if problems.is_empty() { Ok(()) } else { Err(ScenarioError { problems }) }
    }

    /// Whether a run on `plant` can finish: at most [`MAX_STEPS`] steps, [`MAX_ROWS`] rows of
    /// trajectory.csv and [`MAX_BROADCASTS`] acoustic broadcasts (each key in range can still
    /// multiply into a run of years, e.g. `step-s = 1e-6` for `duration-s = 3e7`).
    fn size_problems(&self, plant: PlantKind) -> Vec<Problem> {
        let n = self.vehicles.len() as f64;
        let mut checks = vec![(
            "output.rate-hz",
            n * self.duration * self.output_rate_hz,
            MAX_ROWS,
            "trajectory.csv rows (vehicles × duration-s × rate-hz)",
        )];
        match (plant, &self.integrator) {
            (PlantKind::Ideal, Integrator::Euler { step } | Integrator::Rk4 { step }) => {
                checks.push(("ideal.step-s", self.duration / step, MAX_STEPS, "steps (duration-s / step-s)"));
            }
            (PlantKind::Ideal, Integrator::Dopri5 { max_step, .. }) => checks.push((
                "ideal.max-step-s",
                self.duration / max_step,
                MAX_STEPS,
                "steps at least (duration-s / max-step-s)",
            )),
            (PlantKind::Rigid, _) => checks.push((
                "rigid.physics-rate-hz",
                self.duration * self.rigid.physics_rate_hz,
                MAX_STEPS,
                "physics steps (duration-s × physics-rate-hz)",
            )),
        }
        if let CommsSpec::Acoustic(a) = &self.comms {
            checks.push((
                "comms.period-s",
                n * self.duration / a.period,
                MAX_BROADCASTS,
                "acoustic broadcasts (vehicles × duration-s / period-s)",
            ));
        }
        checks
            .into_iter()
            .filter(|(_, count, max, _)| count > max)
            .map(|(key, count, max, what)| Problem {
                file: self.source.clone(),
                key: key.into(),
                line_col: None,
                reason: format!(
                    "the run would take {count:.3e} {what}, more than the {max:e} one run may: shorten duration-s or coarsen {key}"
                ),
            })
            .collect()
    }

    /// The rigid vehicles (not anchored) whose thrusters cannot produce a force or moment the
    /// law's commands need: surge, heave and yaw always, and sway while `rigid.yaw = "hold"`
    /// keeps the heading (a vehicle that turns toward its travel reaches sideways by turning).
    fn unmovable(&self) -> Vec<Problem> {
        let hold = self.rigid.yaw == YawMode::Hold;
        let need: Vec<usize> = [0, 1, 2, 5].into_iter().filter(|&k| k != 1 || hold).collect();
        let listed = |axes: &[&str], conj: &str| match axes {
            [] => String::new(),
            [one] => one.to_string(),
            [rest @ .., last] => format!("{} {conj} {last}", rest.join(", ")),
        };
        let mut problems = Vec::new();
        for (i, v) in self.vehicles.iter().enumerate() {
            // A torpedo flies the law's commands through its guidance, which says what it could not.
            let Some(r) = v.model.rigid.as_ref().filter(|r| !v.model.anchored && r.torpedo.is_none()) else { continue };
            let actuated = shoal_core::actuated_axes(&r.thrusters);
            let missing: Vec<&str> = need.iter().filter(|&&k| !actuated[k]).map(|&k| shoal_core::AXES[k]).collect();
            if missing.is_empty() {
                continue;
            }
            let what = if r.thrusters.is_empty() {
                "has no thrusters".to_string()
            } else {
                format!("has {} thrusters that produce no {}", r.thrusters.len(), listed(&missing, "or"))
            };
            problems.push(Problem {
                file: self.source.clone(),
                key: format!("vehicles[{i}].model"),
                line_col: None,
                reason: format!(
                    "vehicle \"{}\" (model \"{}\") {what}, which the law's velocity commands need on the rigid plant (rigid.yaw = \"{}\"): give it thrusters for {}, set anchored = true, or run with --plant ideal",
                    v.id,
                    v.model.name,
                    if hold { "hold" } else { "toward-travel" },
                    listed(&missing, "and")
                ),
            });
        }
        problems
    }

    /// The name as one safe path component, for the default run directory (`runs/<this>`):
    /// every character but ASCII letters, digits, `-`, `_` and `.` becomes `_`, and a leading
    /// `.` too, so `../../etc` or `/tmp/x` never leaves `runs/`.
    pub fn dir_name(&self) -> String {
        let mut d: String =
            self.name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
        if d.starts_with('.') {
            d.replace_range(..1, "_");
        }
        if d.is_empty() { "_".into() } else { d }
    }

    /// The same scenario on another plant, checked.
    pub fn with_plant(mut self, plant: PlantKind) -> Result<Self, ScenarioError> {
        self.check_plant(plant)?;
        self.plant = plant;
        Ok(self)
    }

    /// The obstacles as the law sees them: collision radii grown by `law_inflation`.
    pub fn law_obstacles(&self) -> Vec<Obstacle> {
        self.obstacles
            .iter()
            .cloned()
            .map(|mut o| {
                o.collision_radius += self.law_inflation;
                o
            })
            .collect()
    }

    /// Formation offsets δ_i in vehicle order.
    pub fn offsets(&self) -> Vec<Vec3> {
        self.vehicles.iter().map(|v| v.offset).collect()
    }

    /// Initial positions in vehicle order.
    pub fn initial_positions(&self) -> Vec<Vec3> {
        self.vehicles.iter().map(|v| v.position).collect()
    }
}

/// The JSON Schema of the scenario format (its `minimum`/`maximum` are what validation enforces).
pub fn json_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(raw::RawScenario)).unwrap_or_default()
}

/// The JSON Schema of the vehicle-model format.
pub fn model_json_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(raw::RawModel)).unwrap_or_default()
}

fn pretty(schema: &schemars::Schema) -> String {
    // Straight from the schema, which keeps the fields' order (a `Value` would sort them).
    let mut s = serde_json::to_string_pretty(schema).unwrap_or_default();
    s.push('\n');
    s
}

/// The JSON Schema of the scenario format, pretty-printed (what `shoal schema` prints).
pub fn scenario_schema_json() -> String {
    pretty(&schemars::schema_for!(raw::RawScenario))
}

/// The JSON Schema of the vehicle-model format, pretty-printed.
pub fn model_schema_json() -> String {
    pretty(&schemars::schema_for!(raw::RawModel))
}
