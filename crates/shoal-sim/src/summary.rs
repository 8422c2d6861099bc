//! `summary.json`: the verdict and every figure of a run, written atomically.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
pub use shoal_core::ViolationKind;

/// The outcome of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Ran to its end with no violation.
    Pass,
    /// A vehicle entered a collision zone (see `violations`).
    Fail,
    /// Stopped before its end (Ctrl-C, a crash, or still running when the file was read).
    Interrupted,
}

impl Verdict {
    /// The name written in the file.
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
            Verdict::Interrupted => "interrupted",
        }
    }
}

/// The communication graph.
#[derive(Debug, Clone, Serialize)]
pub struct GraphSummary {
    /// Number of vehicles.
    pub vehicles: usize,
    /// Number of undirected edges.
    pub edges: usize,
    /// How it was given.
    pub topology: String,
    /// Algebraic connectivity λ2 (null when too large to compute).
    pub lambda2: Option<f64>,
    /// "dense" or "lanczos".
    pub lambda2_method: Option<String>,
}

/// Where the fleet gathered.
#[derive(Debug, Clone, Serialize)]
pub struct ConsensusSummary {
    /// Mean of x_i − δ_i at the end, m.
    pub point: [f64; 3],
    /// max_i ‖(x_i − δ_i) − point‖ at the end, m.
    pub spread_m: f64,
    /// The tolerance that counts as gathered, m.
    pub tolerance_m: f64,
    /// Time after which the spread stayed under the tolerance to the end (null if it did not).
    pub time_to_consensus_s: Option<f64>,
}

/// Per-obstacle figures.
#[derive(Debug, Clone, Serialize)]
pub struct ObstacleSummary {
    /// Obstacle id.
    pub id: String,
    /// When it appeared, s.
    pub appear_at_s: f64,
    /// Smallest ‖x_i − O_j‖ − r_j over vehicles and samples while present, m (null if it never
    /// was present).
    pub min_point_clearance_m: Option<f64>,
    /// When that happened, s.
    pub min_point_clearance_t_s: Option<f64>,
    /// Which vehicle.
    pub min_point_clearance_vehicle: Option<String>,
    /// The same for the hull: the signed distance from the hull shape at its attitude to the
    /// collision sphere (shoal-safety / parry; negative = penetration depth), m.
    pub min_hull_clearance_m: Option<f64>,
    /// When, s.
    pub min_hull_clearance_t_s: Option<f64>,
    /// Which vehicle.
    pub min_hull_clearance_vehicle: Option<String>,
    /// Number of entries of a reference point into the collision zone.
    pub penetrations: u32,
    /// Number of entries into the reaction zone (information, not a violation).
    pub reaction_entries: u32,
}

/// A vehicle where it must never be.
#[derive(Debug, Clone, Serialize)]
pub struct Violation {
    /// Simulated time, s.
    pub t: f64,
    /// Vehicle id (empty for a controller fault, which concerns the run).
    pub vehicle: String,
    /// The obstacle's id; for `contact` and `separation` the other vehicle's id; empty for
    /// `diverged` and `controller`. Written as `obstacle` in summary.json.
    #[serde(rename = "obstacle")]
    pub other: String,
    /// What happened (see [`ViolationKind`]): the judge finds `point`, `hull`, `contact` and
    /// `separation` (on either plant); the loops add `stage` (an RK4 stage inside a zone),
    /// `margin` (inside the hull-aware barrier), `diverged` (a non-finite rigid state) and
    /// `controller` (an external controller's fault under the `abort` policy).
    pub kind: ViolationKind,
    /// How deep, m: r − ‖x − O‖ for a point (at the sample it was found), the deepest penetration
    /// of a hull while the entry lasted (or at the motion's closest approach when
    /// `between_samples`), the shortfall for a separation.
    pub depth_m: f64,
    /// True when both samples around it were clear and only the continuous check (the motion
    /// between two consecutive samples) found it; `t` is then the time of first contact.
    pub between_samples: bool,
}

impl Violation {
    /// A violation of the run at `t` that concerns no obstacle (`diverged` names the vehicle,
    /// `controller` none).
    pub fn of_run(t: f64, vehicle: &str, kind: ViolationKind) -> Self {
        Self { t, vehicle: vehicle.to_string(), other: String::new(), kind, depth_m: 0.0, between_samples: false }
    }

    /// One sentence saying what happened, for reports (JUnit, `shoal check`).
    pub fn description(&self) -> String {
        let (a, b) = (&self.vehicle, &self.other);
        let what = match self.kind {
            ViolationKind::Point => format!("the reference point of {a} entered the collision zone of {b}"),
            ViolationKind::Stage => format!("an RK4 stage of {a} fell inside the collision zone of {b}"),
            ViolationKind::Hull => format!("the hull of {a} touched the collision sphere of {b}"),
            ViolationKind::Margin => format!("{a} came inside the hull-aware barrier of {b}"),
            ViolationKind::Contact => format!("the hulls of {a} and {b} touched"),
            ViolationKind::Separation => format!("{a} and {b} came closer than the minimum separation"),
            ViolationKind::Diverged if a.is_empty() => "the integrator could not advance".into(),
            ViolationKind::Diverged => format!("the state of {a} became non-finite"),
            ViolationKind::Controller => "the external controller failed (see bridge.gone and bridge.faults)".into(),
        };
        let when = if self.between_samples { " between two samples" } else { "" };
        let depth = if self.kind.has_depth() { format!(", depth {:.6} m", self.depth_m) } else { String::new() };
        format!("t = {} s: {what}{when}{depth}", round_t(self.t))
    }

    /// Who and where, short: "auv1 in obstacle-3", "auv3 and auv4", "auv2", "".
    pub fn short(&self) -> String {
        match (self.vehicle.is_empty(), self.other.is_empty()) {
            (true, _) => String::new(),
            (false, true) => self.vehicle.clone(),
            (false, false) if self.kind.between_vehicles() => format!("{} and {}", self.vehicle, self.other),
            (false, false) => format!("{} in {}", self.vehicle, self.other),
        }
    }
}

/// "1 hull entry" / "2 hull entries": the words for `n` violations of `kind`.
fn counted(kind: ViolationKind, n: usize) -> String {
    let (one, many) = match kind {
        ViolationKind::Point => ("point entry", "point entries"),
        ViolationKind::Stage => ("RK4 stage inside a zone", "RK4 stages inside a zone"),
        ViolationKind::Hull => ("hull entry", "hull entries"),
        ViolationKind::Margin => ("hull-aware barrier entry", "hull-aware barrier entries"),
        ViolationKind::Contact => ("vehicle contact", "vehicle contacts"),
        ViolationKind::Separation => ("separation violation", "separation violations"),
        ViolationKind::Diverged => ("diverged plant", "diverged plants"),
        ViolationKind::Controller => ("controller failure", "controller failures"),
    };
    format!("{n} {}", if n == 1 { one } else { many })
}

impl Summary {
    /// Why the verdict is what it is, in one line: for a failure each class of violation with
    /// its count and first occurrence, then each failed `[assert]` bound ("2 hull entries, first
    /// auv1 in obstacle-3 at 12.78 s; assert no-contacts failed: measured 2, bound 0"); for an
    /// interrupted run the stop reason; for a pass "every check held".
    pub fn verdict_reason(&self) -> String {
        match self.verdict {
            Verdict::Pass => return "every check held".into(),
            Verdict::Interrupted => return self.stop_reason.clone(),
            Verdict::Fail => {}
        }
        let mut kinds: Vec<ViolationKind> = Vec::new();
        for v in &self.violations {
            if !kinds.contains(&v.kind) {
                kinds.push(v.kind);
            }
        }
        let mut parts: Vec<String> = kinds.iter().filter_map(|&k| self.kind_reason(k)).collect();
        parts.extend(self.assertions.iter().filter(|a| !a.pass).map(AssertionResult::reason));
        if parts.is_empty() { self.stop_reason.clone() } else { parts.join("; ") }
    }

    /// The smallest hull clearance to any obstacle over the run, m (None without obstacles).
    pub fn min_hull_clearance(&self) -> Option<f64> {
        self.obstacles.iter().filter_map(|o| o.min_hull_clearance_m).reduce(f64::min)
    }

    /// The smallest point clearance to any obstacle over the run, m (None without obstacles).
    pub fn min_point_clearance(&self) -> Option<f64> {
        self.obstacles.iter().filter_map(|o| o.min_point_clearance_m).reduce(f64::min)
    }

    /// The violations of kind `k` in a few words: how many, and the first ("2 hull entries,
    /// first auv1 in obstacle-3 at 12.78 s"); None when there are none.
    pub fn kind_reason(&self, k: ViolationKind) -> Option<String> {
        let of_kind: Vec<&Violation> = self.violations.iter().filter(|v| v.kind == k).collect();
        let first = of_kind.first()?;
        let who = first.short();
        let at = format!("{} s", round_t(first.t));
        let first = match (of_kind.len(), who.is_empty()) {
            (1, true) => format!("at {at}"),
            (1, false) => format!("{who} at {at}"),
            (_, true) => format!("first at {at}"),
            (_, false) => format!("first {who} at {at}"),
        };
        Some(format!("{}, {first}", counted(k, of_kind.len())))
    }
}

impl AssertionResult {
    /// What a bound measured against what it allows ("assert no-contacts failed: measured 2,
    /// bound 0"; "held" in place of "failed" when it held).
    pub fn reason(&self) -> String {
        let never =
            if self.name == "max-time-to-consensus-s" { "the fleet never gathered" } else { "nothing measured" };
        let measured = self.measured.map_or(never.to_string(), |m| format!("measured {}", round_t(m)));
        let how = if self.pass { "held" } else { "failed" };
        format!("assert {} {how}: {measured}, bound {}", self.name, self.bound)
    }
}

/// Counters over the whole run, in the style of the Robotarium simulator's.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SafetyCounters {
    /// Samples of the whole fleet the judge saw.
    pub observations: u64,
    /// Vehicle-pair samples closer than the minimum separation (or touching, without one).
    pub too_close_samples: u64,
    /// Vehicle–obstacle samples with the point or the hull inside a collision zone.
    pub inside_collision_samples: u64,
    /// Entries into collision zones, point or hull, at or between samples.
    pub collision_entries: u64,
    /// Of those, entries only the continuous check saw.
    pub between_samples_entries: u64,
    /// Entries into reaction zones (information, not violations).
    pub reaction_entries: u64,
    /// How often the judge's broad phase (its Verlet lists) was rebuilt.
    pub broad_phase_rebuilds: u64,
    /// Vehicle physics steps with a thruster at its limit (rigid plant; 0 on the ideal plant).
    pub actuator_limit_steps: u64,
    /// Vehicle control ticks whose command the speed limit clipped (rigid plant).
    pub speed_limited_ticks: u64,
}

/// A vehicle crossed a zone boundary.
#[derive(Debug, Clone, Serialize)]
pub struct ZoneEvent {
    /// Simulated time, s (located to the integrator's dense output for dopri5; the step end for
    /// fixed-step integrators).
    pub t: f64,
    /// Vehicle id.
    pub vehicle: String,
    /// Obstacle id.
    pub obstacle: String,
    /// "enter-reaction", "leave-reaction", "enter-collision" or "leave-collision".
    pub event: String,
}

/// The optimality certificate (DESIGN.md §1): J = J1 + J2 + J3 against V(X0) − V(X_T).
#[derive(Debug, Clone, Serialize)]
pub struct Certificate {
    /// J = J1 + J2 + J3 over the run.
    #[serde(rename = "J")]
    pub j: f64,
    /// ∫ UᵀR₁U dt (control effort).
    #[serde(rename = "J1")]
    pub j1: f64,
    /// ∫ X̂ᵀR₂X̂ dt (consensus).
    #[serde(rename = "J2")]
    pub j2: f64,
    /// ∫ h dt (obstacle avoidance).
    #[serde(rename = "J3")]
    pub j3: f64,
    /// V(X0).
    #[serde(rename = "V0")]
    pub v0: f64,
    /// V at the end of the run (null when a vehicle ended inside a collision zone, where V is
    /// undefined).
    #[serde(rename = "V_end")]
    pub v_end: Option<f64>,
    /// Sum of the jumps of V when obstacles appeared with a vehicle inside their reaction zone.
    #[serde(rename = "V_jumps")]
    pub v_jumps: f64,
    /// |J − (V0 + V_jumps − V_end)| / (V0 + V_jumps): zero for the exact optimal trajectory
    /// (null when V_end is undefined).
    pub gap_rel: Option<f64>,
    /// Smallest h(X) seen.
    pub h_min: f64,
    /// When, s.
    pub h_min_t: f64,
    /// Vehicle with the smallest contribution to h at that time.
    pub h_min_vehicle: String,
    /// Whether h ≥ 0 held at every evaluated state (Remark 3's condition).
    pub h_nonnegative: bool,
}

/// Everything `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// shoal's version.
    pub shoal_version: String,
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub scenario_file: String,
    /// "ideal" or "rigid".
    pub plant: String,
    /// "dopri5", "euler" or "rk4" (ideal); "rapier-symplectic-euler" (rigid).
    pub integrator: String,
    /// Seed of the random streams.
    pub seed: u64,
    /// pass / fail / interrupted.
    pub verdict: Verdict,
    /// Why the run ended.
    pub stop_reason: String,
    /// Simulated time reached, s.
    pub duration_s: f64,
    /// Simulated time asked for, s.
    pub requested_duration_s: f64,
    /// Accepted integration steps.
    pub steps: u64,
    /// Rejected steps (dopri5).
    pub rejected_steps: u64,
    /// Law evaluations: the integrator's stages plus output samples and step ends (ideal), or
    /// control ticks (rigid).
    pub law_evaluations: u64,
    /// Wall-clock time of the run, s (the only wall-clock figure; never used by the loop).
    pub wall_s: f64,
    /// The graph.
    pub graph: GraphSummary,
    /// Where the fleet gathered.
    pub consensus: ConsensusSummary,
    /// Per obstacle.
    pub obstacles: Vec<ObstacleSummary>,
    /// Every violation.
    pub violations: Vec<Violation>,
    /// Zone boundary crossings (at most the first 10 000).
    pub zone_events: Vec<ZoneEvent>,
    /// Crossings left out of `zone_events`.
    pub zone_events_dropped: u64,
    /// Largest commanded speed |u_i| seen at the evaluated states, m/s.
    pub max_command_m_s: f64,
    /// Figures that should not be trusted as they stand, in plain language.
    pub warnings: Vec<String>,
    /// The optimality certificate (null if the law could not be evaluated at the start).
    pub certificate: Option<Certificate>,
    /// Fraction of vehicle-steps with a saturated actuator (0 on the ideal plant: nothing
    /// saturates). On the rigid plant: thruster-level, as `rigid.thruster_saturation_fraction`.
    pub saturation_fraction: f64,
    /// Rigid-plant figures (null on the ideal plant).
    pub rigid: Option<RigidSummary>,
    /// The scenario's `[assert]` bounds, each beside the measured value.
    pub assertions: Vec<AssertionResult>,
    /// Vehicle–vehicle separation: the closest pair of hulls, always; the minimum and its
    /// counter with `[safety] min-separation-m`.
    pub separation: SeparationSummary,
    /// Safety counters.
    pub counters: SafetyCounters,
    /// Acoustic link figures (null with ideal links).
    pub comms: Option<CommsSummary>,
    /// External control over the bridge (null without an external controller).
    pub bridge: Option<BridgeSummary>,
}

/// What the external controller did.
#[derive(Debug, Clone, Serialize)]
pub struct BridgeSummary {
    /// The run id: the iceoryx2 global prefix every service of the run lives under.
    pub run_id: String,
    /// "lockstep" or "free".
    pub mode: String,
    /// What a fault did: "hold", "fallback" or "abort".
    pub on_fault: String,
    /// The vehicles it flew.
    pub external: Vec<String>,
    /// Control ticks handed to it.
    pub ticks: u64,
    /// Ticks it answered in full with valid commands.
    pub answered_ticks: u64,
    /// Faults, in order (at most the first 1000).
    pub faults: Vec<FaultRecord>,
    /// All faults, including those left out of `faults`.
    pub faults_total: u64,
    /// The tick at which the controller was found dead, if it was.
    pub dead_at_tick: Option<u64>,
    /// Free mode: the largest age of a command used, ticks.
    pub max_command_age_ticks: Option<u64>,
    /// What became of a controller that never connected, died or stopped answering, and of its
    /// vehicles, in words (null while it served).
    pub gone: Option<String>,
}

/// One bridge fault.
#[derive(Debug, Clone, Serialize)]
pub struct FaultRecord {
    /// Control tick.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// The vehicle it concerns (null: all external vehicles, e.g. a timeout).
    pub vehicle: Option<String>,
    /// What went wrong.
    pub kind: FaultKind,
    /// In words.
    pub detail: String,
    /// The policy applied.
    pub policy: String,
}

/// The kind of a bridge fault, as summary.json names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// No command within the lockstep timeout (or no controller appeared at the start).
    Timeout,
    /// The controller is gone (its process died, or it stopped answering).
    Dead,
    /// A command that could not be read, or a non-finite or oversized one.
    Invalid,
    /// A command stamped with another tick.
    Stale,
    /// A command for a vehicle the controller does not fly.
    UnknownVehicle,
    /// No command for a vehicle at this tick (lockstep).
    Missing,
    /// Anything else the transport could not do.
    Transport,
}

impl FaultKind {
    /// The name written in summary.json.
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::Timeout => "timeout",
            FaultKind::Dead => "dead",
            FaultKind::Invalid => "invalid",
            FaultKind::Stale => "stale",
            FaultKind::UnknownVehicle => "unknown-vehicle",
            FaultKind::Missing => "missing",
            FaultKind::Transport => "transport",
        }
    }
}

/// What the acoustic links did.
#[derive(Debug, Clone, Serialize)]
pub struct CommsSummary {
    /// Broadcast period, s.
    pub period_s: f64,
    /// Directed links (two per edge of the graph).
    pub links: usize,
    /// Copies sent (one per link per broadcast).
    pub sent: u64,
    /// Delivered.
    pub delivered: u64,
    /// Lost to the loss model.
    pub lost: u64,
    /// Lost beyond the range limit.
    pub out_of_range: u64,
    /// lost / sent.
    pub loss_fraction: f64,
    /// Largest propagation delay of a delivered fix, s.
    pub max_delay_s: f64,
    /// Largest age of a neighbour's fix the law used at a control tick, s.
    pub max_age_s: f64,
    /// Mean age of the fixes the law used, s.
    pub mean_age_s: Option<f64>,
}

/// A simulated time as reports print it: to the microsecond, so that a sum of steps reads
/// `50.105`, not `50.105000000000004` (the physics step is at least 10 µs).
pub fn round_t(t: f64) -> f64 {
    if t.is_finite() && t.abs() < 1e9 { (t * 1e6).round() / 1e6 } else { t }
}

/// Writes `summary` to `path` atomically (temporary file, then rename), so a reader never sees
/// a truncated file.
pub fn write_atomic(path: &Path, summary: &Summary) -> std::io::Result<()> {
    let mut tmp = PathBuf::from(path);
    tmp.set_extension("json.tmp");
    replace_atomically(path, &tmp, |f| {
        serde_json::to_writer_pretty(&mut *f, summary).map_err(std::io::Error::other)?;
        f.write_all(b"\n")
    })
}

/// Writes `path` whole or not at all: `write` fills the temporary file `tmp` (buffered), which
/// is synced and renamed over `path`; a write that fails (a full disk) leaves no temporary
/// behind.
pub fn replace_atomically(
    path: &Path,
    tmp: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let written = (|| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(tmp)?);
        write(&mut f)?;
        f.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    written
}

/// Vehicle–vehicle separation against `[safety] min-separation-m`.
#[derive(Debug, Clone, Serialize)]
pub struct SeparationSummary {
    /// The minimum allowed hull-to-hull distance, m (null: not set, only touching counts).
    pub min_separation_m: Option<f64>,
    /// The smallest hull-to-hull distance of any two vehicles over the run, m (exact; hull to
    /// hull, point to point for point vehicles; null with fewer than two vehicles).
    pub closest_m: Option<f64>,
    /// When, s.
    pub closest_t_s: Option<f64>,
    /// Which two vehicles.
    pub closest_pair: Option<[String; 2]>,
    /// Vehicle-pair samples closer than the minimum (touching, without one).
    pub too_close_samples: u64,
}

/// One `[assert]` bound, evaluated.
#[derive(Debug, Clone, Serialize)]
pub struct AssertionResult {
    /// The key, as in the scenario (e.g. "min-hull-clearance-m").
    pub name: String,
    /// The bound.
    pub bound: f64,
    /// What the run measured (null when it has no value, e.g. consensus never reached).
    pub measured: Option<f64>,
    /// Whether the bound held.
    pub pass: bool,
}

/// One vehicle's top speed.
#[derive(Debug, Clone, Serialize)]
pub struct VehicleSpeed {
    /// Vehicle id.
    pub vehicle: String,
    /// Largest speed over ground, m/s.
    pub max_speed_m_s: f64,
}

/// A contact rapier reported between two hulls.
#[derive(Debug, Clone, Serialize)]
pub struct ContactRecord {
    /// Simulated time, s.
    pub t: f64,
    /// One vehicle.
    pub a: String,
    /// The other vehicle, or the obstacle.
    pub b: String,
    /// Between two hulls or a hull and an obstacle.
    pub kind: ContactKind,
}

/// What a rapier contact was between.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ContactKind {
    /// Two vehicles' hulls.
    #[serde(rename = "vehicle-vehicle")]
    VehicleVehicle,
    /// A hull and an obstacle's collision sphere.
    #[serde(rename = "vehicle-obstacle")]
    VehicleObstacle,
}

/// Figures only the rigid plant has.
#[derive(Debug, Clone, Serialize)]
pub struct RigidSummary {
    /// Physics rate, Hz.
    pub physics_rate_hz: f64,
    /// Control (law) rate, Hz.
    pub control_rate_hz: f64,
    /// The speed limit applied to the law's command, m/s (null: none).
    pub speed_limit_m_s: Option<f64>,
    /// Fraction of vehicle control ticks whose command the speed limit clipped (law level).
    pub law_saturation_fraction: f64,
    /// Fraction of vehicle physics steps whose allocation hit a thruster limit (thruster level).
    pub thruster_saturation_fraction: f64,
    /// Thruster energy by ideal actuator-disc theory, J (a lower bound on shaft energy; null
    /// when a model gives no disc diameter).
    pub thruster_energy_j: Option<f64>,
    /// Per vehicle, the largest speed over ground.
    pub max_speed: Vec<VehicleSpeed>,
    /// Hull contacts rapier reported (each is also a violation).
    pub contacts: Vec<ContactRecord>,
    /// Per driven vehicle, its attitude over the run (every physics step).
    pub attitude: Vec<VehicleAttitude>,
    /// Per driven vehicle, how many physics steps each priority group of its allocation got less
    /// than its demand (roll-pitch, yaw, heave, horizontal translation).
    pub authority_lost: Vec<AuthorityLost>,
    /// Per torpedo, what of the law's commands it could not fly (absent without torpedoes).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub torpedoes: Vec<TorpedoSummary>,
}

/// What one torpedo could not fly of its commands over the run. The shares are of
/// ∫max(|c|, |v|) dt (c the command, v the velocity over ground): `unrealised_share` is
/// ∫|c − v| dt over it — 0 a command followed exactly, 1 a vehicle as far off as its own speed —
/// and the three causes split it (the rest is the loops' lag).
#[derive(Debug, Clone, Serialize)]
pub struct TorpedoSummary {
    /// Vehicle id.
    pub vehicle: String,
    /// ∫|c − v| dt / ∫max(|c|, |v|) dt.
    pub unrealised_share: f64,
    /// The part while the command was slower than its minimum speed (it loitered).
    pub below_min_speed_share: f64,
    /// The part while the turn asked was tighter than its turn radius or the rudders were at
    /// their limit (a command sideways or behind it is such a turn).
    pub turn_limited_share: f64,
    /// The part while the climb or dive asked was steeper than it flies or the planes were at
    /// their limit.
    pub climb_limited_share: f64,
    /// Seconds it loitered.
    pub loiter_s: f64,
    /// Seconds turn-limited.
    pub turn_limited_s: f64,
    /// Seconds climb-limited.
    pub climb_limited_s: f64,
    /// Physics steps in which a fin was past its stall.
    pub stalled_fin_steps: u64,
}

/// One vehicle's attitude over a run.
#[derive(Debug, Clone, Serialize)]
pub struct VehicleAttitude {
    /// Vehicle id.
    pub vehicle: String,
    /// Largest |roll|, degrees.
    pub max_roll_deg: f64,
    /// Largest |pitch|, degrees.
    pub max_pitch_deg: f64,
    /// RMS over the physics steps of the angle between the attitude and the autopilot's target
    /// (level, at the held or travel heading), degrees.
    pub rms_attitude_error_deg: f64,
}

/// Physics steps in which an allocation group got less than its demand, for one vehicle.
#[derive(Debug, Clone, Serialize)]
pub struct AuthorityLost {
    /// Vehicle id.
    pub vehicle: String,
    /// Roll and pitch.
    pub roll_pitch_steps: u64,
    /// Yaw.
    pub yaw_steps: u64,
    /// Heave.
    pub heave_steps: u64,
    /// Surge and sway.
    pub horizontal_steps: u64,
}
