//! Raw → validated conversion: every check of the scenario and model formats lives here.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use shoal_core::{
    AutopilotGains, HullShape, HydroModel, Obstacle, ObstacleId, RigidModel, ThrusterSpec, Vec3, VehicleId, YawMode,
};
use shoal_law::{Graph, GraphError, LawParams};

use crate::raw::{self, RawGraph, RawHull, RawIntegrator};
use crate::{
    AcousticSpec, Assertions, BridgeMode, BridgeSpec, CameraSpec, CommsSpec, ConsensusSpec, EnvironmentSpec,
    FaultPolicy, GaussMarkov, Integrator, LossModel, PlantKind, Problem, RigidConfig, Scenario, ScenarioError,
    VehicleModel, VehicleSpec, VideoSpec,
};

/// Longest duration accepted, s (a year of simulated time): catches unit mistakes.
const MAX_DURATION_S: f64 = 3.2e7;
/// Largest coordinate magnitude accepted, m.
const MAX_COORD_M: f64 = 1.0e7;

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.len(), |p| before.len() - p - 1) + 1;
    (line, col)
}

fn toml_problem(err: &toml::de::Error, path: &str, text: &str, origin: &Path) -> Problem {
    let message = err.message().trim().to_string();
    let mut key = if path == "." { String::new() } else { path.to_string() };
    // Name the key itself when the message is about one: the path may end at the table that
    // holds it (a missing key, or an unknown key of a tagged table) or already at the key.
    for prefix in ["unknown field `", "missing field `"] {
        if let Some(field) = message.strip_prefix(prefix).and_then(|rest| rest.split('`').next()) {
            let already = key == field || key.ends_with(&format!(".{field}"));
            if !already {
                key = if key.is_empty() { field.to_string() } else { format!("{key}.{field}") };
            }
        }
    }
    Problem { file: origin.to_path_buf(), key, line_col: err.span().map(|s| line_col(text, s.start)), reason: message }
}

/// Parses TOML into a raw type, reporting the key path and position of the first error.
pub(crate) fn parse_toml<T: DeserializeOwned>(text: &str, origin: &Path) -> Result<T, ScenarioError> {
    let de = toml::Deserializer::parse(text)
        .map_err(|e| ScenarioError { problems: vec![toml_problem(&e, "", text, origin)] })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        ScenarioError { problems: vec![toml_problem(e.inner(), &path, text, origin)] }
    })
}

/// Collects problems with the key paths they concern.
struct Checker<'a> {
    file: &'a Path,
    problems: Vec<Problem>,
}

impl Checker<'_> {
    fn fail(&mut self, key: impl Into<String>, reason: impl Into<String>) {
        self.problems.push(Problem {
            file: self.file.to_path_buf(),
            key: key.into(),
            line_col: None,
            reason: reason.into(),
        });
    }

    fn finite(&mut self, key: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.fail(key, format!("must be a finite number, got {v}"));
            false
        }
    }

    /// Finite and > 0 (and ≤ max when given).
    fn positive(&mut self, key: &str, v: f64, max: Option<f64>) -> f64 {
        if self.finite(key, v) {
            if v <= 0.0 {
                self.fail(key, format!("must be > 0, got {v}"));
            } else if let Some(m) = max.filter(|&m| v > m) {
                self.fail(key, format!("must be <= {m}, got {v}"));
            }
        }
        v
    }

    fn point(&mut self, key: &str, p: [f64; 3]) -> Vec3 {
        if p.iter().any(|c| !c.is_finite()) {
            self.fail(key, format!("every coordinate must be finite, got {p:?}"));
        } else if p.iter().any(|c| c.abs() > MAX_COORD_M) {
            self.fail(key, format!("coordinates must be within ±{MAX_COORD_M} m, got {p:?}"));
        }
        Vec3::from(p)
    }
}

/// The vertices of a Wavefront OBJ file (`v x y z` lines; everything else is ignored).
fn read_obj_vertices(path: &Path) -> Result<Vec<[f64; 3]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read the mesh: {e}"))?;
    let mut points = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        if it.next() != Some("v") {
            continue;
        }
        let coords: Vec<f64> = it
            .take(3)
            .map(|v| v.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("line {}: {e}", n + 1))?;
        match coords[..] {
            [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => points.push([x, y, z]),
            _ => return Err(format!("line {}: a vertex needs three finite coordinates", n + 1)),
        }
    }
    Ok(points)
}

/// Whether the points span three dimensions (so that their convex hull has a volume).
fn spans_3d(points: &[[f64; 3]]) -> Result<(), String> {
    let v: Vec<Vec3> = points.iter().map(|p| Vec3::from(*p)).collect();
    let far = |from: &dyn Fn(&Vec3) -> f64| v.iter().copied().max_by(|a, b| from(a).total_cmp(&from(b)));
    let (Some(a), true) = (v.first().copied(), v.len() >= 4) else {
        return Err(format!("a convex hull needs at least 4 vertices, found {}", v.len()));
    };
    let b = far(&|p| (p - a).norm()).unwrap_or(a);
    let ab = (b - a).normalize();
    let c = far(&|p| ((p - a) - ab * ab.dot(&(p - a))).norm()).unwrap_or(a);
    let n = ab.cross(&(c - a));
    let d = far(&|p| (p - a).dot(&n).abs()).unwrap_or(a);
    let scale = (b - a).norm().max(1e-12);
    if (b - a).norm() < 1e-9 || n.norm() < 1e-9 * scale || (d - a).dot(&n).abs() < 1e-9 * scale * n.norm() {
        return Err("the vertices are coplanar: their convex hull has no volume".into());
    }
    Ok(())
}

/// Reads and validates a vehicle model file.
pub fn load_model(path: &Path) -> Result<VehicleModel, ScenarioError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::one(path, "", format!("cannot read the model file: {e}")))?;
    let raw: raw::RawModel = parse_toml(&text, path)?;
    let mut c = Checker { file: path, problems: Vec::new() };
    if raw.name.trim().is_empty() {
        c.fail("name", "must not be empty");
    }
    let hull = match raw.hull.clone() {
        RawHull::Point {} => HullShape::Point,
        RawHull::Sphere { radius_m } => HullShape::Sphere { radius: c.positive("hull.radius-m", radius_m, None) },
        RawHull::Capsule { radius_m, length_m } => {
            let radius = c.positive("hull.radius-m", radius_m, None);
            if c.finite("hull.length-m", length_m) && length_m < 0.0 {
                c.fail("hull.length-m", format!("must be >= 0, got {length_m}"));
            }
            HullShape::Capsule { radius, length: length_m }
        }
        RawHull::Cuboid { half_extents_m } => {
            for (k, v) in half_extents_m.iter().enumerate() {
                c.positive(&format!("hull.half-extents-m[{k}]"), *v, None);
            }
            HullShape::Cuboid { half_extents: half_extents_m }
        }
        RawHull::ConvexHull { mesh } => {
            let file = path.parent().map(Path::to_path_buf).unwrap_or_default().join(&mesh);
            match read_obj_vertices(&file) {
                Ok(points) => {
                    if let Err(why) = spans_3d(&points) {
                        c.fail("hull.mesh", format!("{}: {why}", file.display()));
                    }
                    HullShape::ConvexHull { points: points.into() }
                }
                Err(why) => {
                    c.fail("hull.mesh", format!("{}: {why}", file.display()));
                    HullShape::Point
                }
            }
        }
    };
    let rigid = rigid_model(&mut c, &raw);
    if raw.anchored == Some(true) && !raw.thrusters.is_empty() {
        c.fail("anchored", "an anchored vehicle never moves, so it cannot have thrusters");
    }
    if c.problems.is_empty() {
        Ok(VehicleModel {
            name: raw.name,
            hull,
            rigid,
            anchored: raw.anchored.unwrap_or(false),
            source: Some(path.to_path_buf()),
        })
    } else {
        Err(ScenarioError { problems: c.problems })
    }
}

/// Every vehicle is external by default (the caller picks ids on the command line or in
/// `[bridge] external`); anchored stations are never flown, so they are left out later.
fn vehicles_driven_by_default(raw: &raw::RawScenario) -> Vec<bool> {
    vec![true; raw.vehicles.len()]
}

fn probability(c: &mut Checker<'_>, key: &str, v: f64) -> f64 {
    if c.finite(key, v) && !(0.0..=1.0).contains(&v) {
        c.fail(key, format!("must be a probability in [0, 1], got {v}"));
    }
    v
}

fn comms_spec(c: &mut Checker<'_>, raw: Option<&raw::RawComms>) -> CommsSpec {
    let Some(rc) = raw else { return CommsSpec::Ideal };
    if rc.model.unwrap_or(raw::RawCommsModel::Ideal) == raw::RawCommsModel::Ideal {
        let set = [
            ("period-s", rc.period_s.is_some()),
            ("latency-s", rc.latency_s.is_some()),
            ("sound-speed-m-s", rc.sound_speed_m_s.is_some()),
            ("range-m", rc.range_m.is_some()),
            ("loss", rc.loss.is_some()),
            ("burst", rc.burst.is_some()),
            ("noise-sigma-m", rc.noise_sigma_m.is_some()),
            ("noise-per-m", rc.noise_per_m.is_some()),
            ("nav-sigma-m", rc.nav_sigma_m.is_some()),
        ];
        for (key, _) in set.iter().filter(|s| s.1) {
            c.fail(format!("comms.{key}"), "only for model = \"acoustic\" (ideal links have no such property)");
        }
        return CommsSpec::Ideal;
    }
    let Some(period) = rc.period_s else {
        c.fail("comms.period-s", "acoustic links need a broadcast period (the paper's sea trial: 8 s)");
        return CommsSpec::Ideal;
    };
    let period = c.positive("comms.period-s", period, Some(3600.0));
    let loss = match (&rc.loss, &rc.burst) {
        (Some(_), Some(_)) => {
            c.fail("comms.burst", "give either loss (independent) or burst (Gilbert–Elliott), not both");
            LossModel::Bernoulli(0.0)
        }
        (_, Some(b)) => LossModel::GilbertElliott {
            p_good_to_bad: probability(c, "comms.burst.p-good-to-bad", b.p_good_to_bad),
            p_bad_to_good: probability(c, "comms.burst.p-bad-to-good", b.p_bad_to_good),
            loss_good: probability(c, "comms.burst.loss-good", b.loss_good.unwrap_or(0.0)),
            loss_bad: probability(c, "comms.burst.loss-bad", b.loss_bad.unwrap_or(1.0)),
        },
        (p, None) => LossModel::Bernoulli(probability(c, "comms.loss", p.unwrap_or(0.0))),
    };
    CommsSpec::Acoustic(AcousticSpec {
        period,
        latency: non_negative(c, "comms.latency-s", rc.latency_s.unwrap_or(0.0)),
        sound_speed: c.positive("comms.sound-speed-m-s", rc.sound_speed_m_s.unwrap_or(1500.0), Some(10_000.0)),
        range: rc.range_m.map_or(f64::INFINITY, |r| c.positive("comms.range-m", r, None)),
        loss,
        noise_sigma: non_negative(c, "comms.noise-sigma-m", rc.noise_sigma_m.unwrap_or(0.0)),
        noise_per_m: non_negative(c, "comms.noise-per-m", rc.noise_per_m.unwrap_or(0.0)),
        nav_sigma: non_negative(c, "comms.nav-sigma-m", rc.nav_sigma_m.unwrap_or(0.0)),
    })
}

fn non_negative(c: &mut Checker<'_>, key: &str, v: f64) -> f64 {
    if c.finite(key, v) && v < 0.0 {
        c.fail(key, format!("must be >= 0, got {v}"));
    }
    v
}

fn rigid_model(c: &mut Checker<'_>, raw: &raw::RawModel) -> Option<RigidModel> {
    let Some(rb) = &raw.rigid_body else {
        if !raw.thrusters.is_empty() {
            c.fail("thrusters", "thrusters need a [rigid-body] table (mass, inertia, hydrodynamics)");
        }
        return None;
    };
    let mass = c.positive("rigid-body.mass-kg", rb.mass_kg, None);
    for (k, v) in rb.inertia_kg_m2.iter().enumerate() {
        c.positive(&format!("rigid-body.inertia-kg-m2[{k}]"), *v, None);
    }
    let volume = c.positive("rigid-body.displaced-volume-m3", rb.displaced_volume_m3, None);
    let cb = c.point("rigid-body.centre-of-buoyancy-m", rb.centre_of_buoyancy_m);
    for (name, arr) in [
        ("added-mass", &rb.added_mass),
        ("linear-damping", &rb.linear_damping),
        ("quadratic-damping", &rb.quadratic_damping),
    ] {
        for (k, v) in arr.iter().enumerate() {
            non_negative(c, &format!("rigid-body.{name}[{k}]"), *v);
        }
    }
    let mut thrusters = Vec::with_capacity(raw.thrusters.len());
    for (i, t) in raw.thrusters.iter().enumerate() {
        let key = format!("thrusters[{i}]");
        let position = c.point(&format!("{key}.position-m"), t.position_m);
        let d = c.point(&format!("{key}.direction"), t.direction);
        if d.norm() < 1e-9 {
            c.fail(format!("{key}.direction"), "must be a non-zero vector");
        }
        let max_forward = c.positive(&format!("{key}.max-forward-n"), t.max_forward_n, None);
        let max_reverse = c.positive(&format!("{key}.max-reverse-n"), t.max_reverse_n, None);
        let time_constant = non_negative(c, &format!("{key}.time-constant-s"), t.time_constant_s.unwrap_or(0.1));
        let direction = if d.norm() > 0.0 { d.normalize() } else { d };
        let disc_diameter = t.disc_diameter_m.map(|d| c.positive(&format!("{key}.disc-diameter-m"), d, None));
        thrusters.push(ThrusterSpec { position, direction, max_forward, max_reverse, time_constant, disc_diameter });
    }
    let a = raw.autopilot.clone().unwrap_or_default();
    let def = AutopilotGains::default();
    let autopilot = AutopilotGains {
        velocity_p: c.positive("autopilot.velocity-p", a.velocity_p.unwrap_or(def.velocity_p), None),
        velocity_d: non_negative(c, "autopilot.velocity-d", a.velocity_d.unwrap_or(def.velocity_d)),
        attitude_p: c.positive("autopilot.attitude-p", a.attitude_p.unwrap_or(def.attitude_p), None),
        attitude_d: non_negative(c, "autopilot.attitude-d", a.attitude_d.unwrap_or(def.attitude_d)),
        promised_settling_s: c.positive(
            "autopilot.promised-settling-s",
            a.promised_settling_s.unwrap_or(def.promised_settling_s),
            None,
        ),
        promised_overshoot: non_negative(
            c,
            "autopilot.promised-overshoot",
            a.promised_overshoot.unwrap_or(def.promised_overshoot),
        ),
    };
    Some(RigidModel {
        hydro: HydroModel {
            mass,
            inertia: Vec3::from(rb.inertia_kg_m2),
            added_mass: rb.added_mass,
            linear_damping: rb.linear_damping,
            quadratic_damping: rb.quadratic_damping,
            displaced_volume: volume,
            centre_of_buoyancy: cb,
        },
        thrusters,
        autopilot,
    })
}

pub(crate) fn scenario(raw: raw::RawScenario, origin: &Path) -> Result<Scenario, ScenarioError> {
    let mut c = Checker { file: origin, problems: Vec::new() };
    if raw.name.trim().is_empty() {
        c.fail("name", "must not be empty");
    }
    let duration = c.positive("duration-s", raw.duration_s, Some(MAX_DURATION_S));

    let plant = match raw.plant.unwrap_or(raw::RawPlantKind::Rigid) {
        raw::RawPlantKind::Ideal => PlantKind::Ideal,
        raw::RawPlantKind::Rigid => PlantKind::Rigid,
    };
    let rr = raw.rigid.clone().unwrap_or_default();
    let physics_rate_hz = c.positive("rigid.physics-rate-hz", rr.physics_rate_hz.unwrap_or(200.0), Some(1.0e5));
    let control_rate_hz = c.positive("rigid.control-rate-hz", rr.control_rate_hz.unwrap_or(10.0), None);
    if physics_rate_hz.is_finite() && control_rate_hz.is_finite() && control_rate_hz > 0.0 {
        let ratio = physics_rate_hz / control_rate_hz;
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-9 * ratio {
            c.fail(
                "rigid.control-rate-hz",
                format!("physics-rate-hz ({physics_rate_hz}) must be a whole multiple of control-rate-hz ({control_rate_hz})"),
            );
        }
    }
    let speed_limit = rr.speed_limit_m_s.map(|v| c.positive("rigid.speed-limit-m-s", v, None));
    let yaw = match rr.yaw.unwrap_or(raw::RawYaw::Hold) {
        raw::RawYaw::Hold => YawMode::Hold,
        raw::RawYaw::TowardTravel => YawMode::TowardTravel,
    };
    let re = raw.environment.clone().unwrap_or_default();
    let environment = EnvironmentSpec {
        water_density: c.positive(
            "environment.water-density-kg-m3",
            re.water_density_kg_m3.unwrap_or(1025.0),
            Some(2000.0),
        ),
        gravity: c.positive("environment.gravity-m-s2", re.gravity_m_s2.unwrap_or(9.81), Some(100.0)),
        current: c.point("environment.current-m-s", re.current_m_s.unwrap_or([0.0; 3])),
        current_profile: Vec::new(),
        current_gauss_markov: None,
    };
    let mut environment = environment;
    if let Some(points) = &re.current_profile {
        if re.current_m_s.is_some() {
            c.fail("environment.current-profile", "give either current-m-s or current-profile, not both");
        }
        if points.is_empty() {
            c.fail("environment.current-profile", "needs at least one point");
        }
        for (k, p) in points.iter().enumerate() {
            let d = p.depth_m;
            if c.finite(&format!("environment.current-profile[{k}].depth-m"), d) && k > 0 && d <= points[k - 1].depth_m
            {
                c.fail(
                    format!("environment.current-profile[{k}].depth-m"),
                    format!("depths must increase from point to point, got {} then {d}", points[k - 1].depth_m),
                );
            }
            let v = c.point(&format!("environment.current-profile[{k}].velocity-m-s"), p.velocity_m_s);
            environment.current_profile.push((d, v));
        }
    }
    if let Some(g) = &re.current_gauss_markov {
        let k = "environment.current-gauss-markov";
        let time_constant = c.positive(&format!("{k}.time-constant-s"), g.time_constant_s, None);
        let sigma = non_negative(&mut c, &format!("{k}.sigma-m-s"), g.sigma_m_s);
        let max_deviation = match g.max_deviation_m_s {
            Some(m) => c.positive(&format!("{k}.max-deviation-m-s"), m, Some(10.0)),
            None => 3.0 * sigma,
        };
        environment.current_gauss_markov = Some(GaussMarkov { time_constant, sigma, max_deviation });
    }
    for (key, v) in [("environment.current-m-s", environment.current)]
        .into_iter()
        .chain(environment.current_profile.iter().map(|p| ("environment.current-profile", p.1)))
    {
        if v.norm() > 10.0 {
            c.fail(key, format!("a current of {:.2} m/s is beyond any sea (must be <= 10 m/s)", v.norm()));
        }
    }
    let comms = comms_spec(&mut c, raw.comms.as_ref());
    let rb = raw.bridge.clone().unwrap_or_default();
    let external = match &rb.external {
        None => vehicles_driven_by_default(&raw),
        Some(ids) => {
            let mut ext = vec![false; raw.vehicles.len()];
            for (k, id) in ids.iter().enumerate() {
                match raw.vehicles.iter().position(|v| &v.id == id) {
                    Some(i) => ext[i] = true,
                    None => c.fail(format!("bridge.external[{k}]"), format!("no vehicle has the id \"{id}\"")),
                }
            }
            ext
        }
    };
    let bridge = BridgeSpec {
        external,
        mode: match rb.mode.unwrap_or(raw::RawBridgeMode::Lockstep) {
            raw::RawBridgeMode::Lockstep => BridgeMode::Lockstep,
            raw::RawBridgeMode::Free => BridgeMode::Free,
        },
        timeout: c.positive("bridge.timeout-ms", rb.timeout_ms.unwrap_or(1000.0), Some(3.6e6)) / 1000.0,
        connect_timeout: c.positive(
            "bridge.connect-timeout-ms",
            rb.connect_timeout_ms.unwrap_or(10_000.0),
            Some(3.6e6),
        ) / 1000.0,
        on_fault: match rb.on_fault.unwrap_or(raw::RawFaultPolicy::Hold) {
            raw::RawFaultPolicy::Hold => FaultPolicy::Hold,
            raw::RawFaultPolicy::Fallback => FaultPolicy::Fallback,
            raw::RawFaultPolicy::Abort => FaultPolicy::Abort,
        },
        max_velocity: c.positive("bridge.max-velocity-m-s", rb.max_velocity_m_s.unwrap_or(100.0), None),
        max_wrench: c.positive("bridge.max-wrench", rb.max_wrench.unwrap_or(1000.0), None),
    };
    let rigid = RigidConfig { physics_rate_hz, control_rate_hz, speed_limit, yaw };
    let video = video_spec(&mut c, &raw);
    let ideal = raw.ideal.unwrap_or_default();
    let step = ideal.step_s.unwrap_or(0.01);
    let integrator = match ideal.integrator.unwrap_or(RawIntegrator::Dopri5) {
        RawIntegrator::Dopri5 => {
            let rtol = c.positive("ideal.rtol", ideal.rtol.unwrap_or(1e-10), Some(0.1));
            let atol = c.positive("ideal.atol", ideal.atol.unwrap_or(1e-10), None);
            let max_step = match ideal.max_step_s {
                Some(m) => c.positive("ideal.max-step-s", m, None),
                None => f64::INFINITY,
            };
            if ideal.step_s.is_some() {
                c.fail("ideal.step-s", "applies to euler and rk4 only; dopri5 chooses its own steps (see max-step-s)");
            }
            if rtol < 1e-14 && rtol > 0.0 {
                c.fail("ideal.rtol", format!("{rtol} is below what f64 arithmetic can honour (>= 1e-14)"));
            }
            Integrator::Dopri5 { rtol, atol, max_step }
        }
        fixed @ (RawIntegrator::Euler | RawIntegrator::Rk4) => {
            for k in ["rtol", "atol", "max-step-s"] {
                let given = match k {
                    "rtol" => ideal.rtol.is_some(),
                    "atol" => ideal.atol.is_some(),
                    _ => ideal.max_step_s.is_some(),
                };
                if given {
                    c.fail(format!("ideal.{k}"), "applies to dopri5 only; a fixed-step integrator uses step-s");
                }
            }
            let step = c.positive("ideal.step-s", step, None);
            if step.is_finite() && duration.is_finite() && step > duration {
                c.fail("ideal.step-s", format!("{step} s is longer than duration-s ({duration} s)"));
            }
            if fixed == RawIntegrator::Euler { Integrator::Euler { step } } else { Integrator::Rk4 { step } }
        }
    };

    let law =
        LawParams { w_p: c.positive("law.w-p", raw.law.w_p, None), w_c: c.positive("law.w-c", raw.law.w_c, None) };

    // Vehicles.
    if raw.vehicles.len() < 2 {
        c.fail("vehicles", format!("a fleet needs at least 2 vehicles, got {}", raw.vehicles.len()));
    }
    let base = origin.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut ids: HashMap<&str, usize> = HashMap::new();
    let mut vehicles = Vec::with_capacity(raw.vehicles.len());
    let mut models: HashMap<PathBuf, VehicleModel> = HashMap::new();
    for (i, v) in raw.vehicles.iter().enumerate() {
        let key = format!("vehicles[{i}]");
        if v.id.trim().is_empty() {
            c.fail(format!("{key}.id"), "must not be empty");
        } else if let Some(first) = ids.insert(v.id.as_str(), i) {
            c.fail(format!("{key}.id"), format!("duplicate vehicle id \"{}\" (first used by vehicles[{first}])", v.id));
        }
        let position = c.point(&format!("{key}.position-m"), v.position_m);
        let offset = c.point(&format!("{key}.offset-m"), v.offset_m.unwrap_or([0.0; 3]));
        let heading_deg = v.heading_deg.unwrap_or(0.0);
        c.finite(&format!("{key}.heading-deg"), heading_deg);
        let model = match &v.model {
            None => VehicleModel::point(),
            Some(rel) => {
                let path = base.join(rel);
                if let Some(m) = models.get(&path) {
                    m.clone()
                } else if !path.is_file() {
                    c.fail(format!("{key}.model"), format!("model file not found: {}", path.display()));
                    VehicleModel::point()
                } else {
                    match load_model(&path) {
                        Ok(m) => {
                            models.insert(path, m.clone());
                            m
                        }
                        Err(e) => {
                            c.problems.extend(e.problems);
                            VehicleModel::point()
                        }
                    }
                }
            }
        };
        vehicles.push(VehicleSpec {
            id: VehicleId::new(v.id.clone()),
            position,
            offset,
            heading: heading_deg.to_radians(),
            model,
        });
    }

    // Obstacles.
    let mut obstacles = Vec::with_capacity(raw.obstacles.len());
    let mut obstacle_ids: HashMap<&str, usize> = HashMap::new();
    for (j, o) in raw.obstacles.iter().enumerate() {
        let key = format!("obstacles[{j}]");
        if o.id.trim().is_empty() {
            c.fail(format!("{key}.id"), "must not be empty");
        } else if let Some(first) = obstacle_ids.insert(o.id.as_str(), j) {
            c.fail(
                format!("{key}.id"),
                format!("duplicate obstacle id \"{}\" (first used by obstacles[{first}])", o.id),
            );
        }
        let centre = c.point(&format!("{key}.centre-m"), o.centre_m);
        let r = c.positive(&format!("{key}.collision-radius-m"), o.collision_radius_m, None);
        let big_r = c.positive(&format!("{key}.diagnostic-radius-m"), o.diagnostic_radius_m, None);
        if r.is_finite() && big_r.is_finite() && big_r <= r {
            c.fail(
                format!("{key}.diagnostic-radius-m"),
                format!("must be greater than collision-radius-m (r = {r} m, R = {big_r} m): the reaction zone r < d <= R would be empty"),
            );
        }
        let appear_at = o.appear_at_s.unwrap_or(0.0);
        if c.finite(&format!("{key}.appear-at-s"), appear_at) && appear_at < 0.0 {
            c.fail(format!("{key}.appear-at-s"), format!("must be >= 0, got {appear_at}"));
        }
        let mut ob = Obstacle::new(ObstacleId::new(o.id.clone()), centre, r, big_r);
        ob.appear_at = appear_at;
        obstacles.push(ob);
    }
    // Assumption A2: diagnostic zones pairwise disjoint.
    for k in 0..obstacles.len() {
        for j in 0..k {
            let (a, b) = (&obstacles[j], &obstacles[k]);
            let d = (a.centre - b.centre).norm();
            if d <= a.diagnostic_radius + b.diagnostic_radius {
                c.fail(
                    format!("obstacles[{k}]"),
                    format!(
                        "diagnostic zone of \"{}\" overlaps that of \"{}\" (obstacles[{j}]): centres {d:.6} m apart, radii {} + {} m; assumption A2 needs disjoint zones",
                        b.id, a.id, b.diagnostic_radius, a.diagnostic_radius
                    ),
                );
            }
        }
    }
    // No vehicle may start inside a collision zone of an obstacle present at t = 0.
    for (i, v) in vehicles.iter().enumerate() {
        for (j, o) in obstacles.iter().enumerate() {
            if o.is_present(0.0) && (v.position - o.centre).norm() <= o.collision_radius {
                c.fail(
                    format!("vehicles[{i}].position-m"),
                    format!(
                        "vehicle \"{}\" starts inside the collision zone of obstacle \"{}\" (obstacles[{j}]): distance {:.6} m <= r = {} m",
                        v.id,
                        o.id,
                        (v.position - o.centre).norm(),
                        o.collision_radius
                    ),
                );
            }
        }
    }

    // Graph.
    let n = vehicles.len();
    let index_of = |id: &str| ids.get(id).copied();
    let (graph, topology) = match &raw.graph {
        RawGraph::Ring {} => (Graph::ring(n), "ring".to_string()),
        RawGraph::Line {} => (Graph::line(n), "line".to_string()),
        RawGraph::Complete {} => (Graph::complete(n), "complete".to_string()),
        RawGraph::Star { hub } => match index_of(hub) {
            Some(h) => (Graph::star(n, h), format!("star (hub {hub})")),
            None => {
                c.fail("graph.hub", format!("names unknown vehicle \"{hub}\""));
                (Err(GraphError::Topology(String::new())), String::new())
            }
        },
        RawGraph::KNearest { k } => {
            let positions: Vec<Vec3> = vehicles.iter().map(|v| v.position).collect();
            let g = if positions.iter().all(|p| p.iter().all(|c| c.is_finite())) {
                Graph::k_nearest(&positions, *k)
            } else {
                Err(GraphError::Topology(String::new()))
            };
            (g, format!("k-nearest (k = {k})"))
        }
        RawGraph::Edges { edges, weights } => {
            let mut list = Vec::with_capacity(edges.len());
            let mut ok = true;
            if let Some(w) = weights.as_ref().filter(|w| w.len() != edges.len()) {
                c.fail("graph.weights", format!("has {} entries for {} edges", w.len(), edges.len()));
                ok = false;
            }
            for (k, [a, b]) in edges.iter().enumerate() {
                let w = weights.as_ref().and_then(|w| w.get(k)).copied().unwrap_or(1.0);
                match (index_of(a), index_of(b)) {
                    (Some(ia), Some(ib)) => list.push((ia, ib, w)),
                    (ia, ib) => {
                        ok = false;
                        for (name, found) in [(a, ia), (b, ib)] {
                            if found.is_none() {
                                c.fail(format!("graph.edges[{k}]"), format!("names unknown vehicle \"{name}\""));
                            }
                        }
                    }
                }
            }
            let g = if ok { Graph::from_edges(n, &list) } else { Err(GraphError::Topology(String::new())) };
            (g, "edges".to_string())
        }
    };
    let name_of = |i: usize| vehicles.get(i).map_or("?".to_string(), |v| v.id.to_string());
    let graph = match graph {
        Ok(g) => {
            if !g.is_connected() && n >= 2 {
                let labels = g.components();
                let mut groups: Vec<Vec<String>> = Vec::new();
                for (i, &l) in labels.iter().enumerate() {
                    if groups.len() <= l {
                        groups.resize(l + 1, Vec::new());
                    }
                    groups[l].push(name_of(i));
                }
                let parts: Vec<String> = groups.iter().map(|g| format!("{{{}}}", g.join(", "))).collect();
                c.fail(
                    "graph",
                    format!(
                        "the graph is not connected ({} components: {}); the law needs a connected graph",
                        groups.len(),
                        parts.join(" ")
                    ),
                );
            }
            Some(g)
        }
        Err(GraphError::Topology(msg)) if msg.is_empty() => None,
        Err(GraphError::Topology(msg)) => {
            c.fail("graph", msg);
            None
        }
        Err(GraphError::SelfLoop { edge, index }) => {
            c.fail(format!("graph.edges[{edge}]"), format!("links vehicle \"{}\" to itself", name_of(index)));
            None
        }
        Err(GraphError::Duplicate { edge, a, b }) => {
            c.fail(
                format!("graph.edges[{edge}]"),
                format!("repeats the edge between \"{}\" and \"{}\"", name_of(a), name_of(b)),
            );
            None
        }
        Err(GraphError::BadWeight { edge, weight }) => {
            c.fail(format!("graph.weights[{edge}]"), format!("must be finite and > 0, got {weight}"));
            None
        }
        Err(e @ GraphError::UnknownVehicle { .. }) => {
            c.fail("graph", e.to_string());
            None
        }
    };

    let law_inflation = match raw.law.inflate.unwrap_or(raw::RawInflate::None) {
        raw::RawInflate::None => 0.0,
        raw::RawInflate::Hull => {
            let b = vehicles.iter().map(|v| v.model.hull.bounding_radius()).fold(0.0, f64::max);
            for (j, o) in obstacles.iter().enumerate() {
                if o.collision_radius + b >= o.diagnostic_radius {
                    c.fail(
                        "law.inflate",
                        format!(
                            "inflating obstacles[{j}] (\"{}\") by the hull bounding radius {b:.3} m gives r = {:.3} m >= R = {} m: no reaction zone would be left",
                            o.id,
                            o.collision_radius + b,
                            o.diagnostic_radius
                        ),
                    );
                }
            }
            b
        }
    };
    let ra = raw.assertions.clone().unwrap_or_default();
    let finite_opt = |c: &mut Checker<'_>, key: &str, v: Option<f64>| {
        if let Some(x) = v {
            c.finite(key, x);
        }
        v
    };
    let assertions = Assertions {
        min_hull_clearance: finite_opt(&mut c, "assert.min-hull-clearance-m", ra.min_hull_clearance_m),
        min_point_clearance: finite_opt(&mut c, "assert.min-point-clearance-m", ra.min_point_clearance_m),
        max_time_to_consensus: ra
            .max_time_to_consensus_s
            .map(|v| c.positive("assert.max-time-to-consensus-s", v, None)),
        max_final_spread: ra.max_final_spread_m.map(|v| c.positive("assert.max-final-spread-m", v, None)),
        max_saturation_fraction: ra.max_saturation_fraction.inspect(|&v| {
            if c.finite("assert.max-saturation-fraction", v) && !(0.0..=1.0).contains(&v) {
                c.fail("assert.max-saturation-fraction", format!("must be within 0..1, got {v}"));
            }
        }),
        no_contacts: ra.no_contacts.unwrap_or(false),
        no_separation_violations: ra.no_separation_violations.unwrap_or(false),
    };
    let min_separation = raw.safety.as_ref().and_then(|s| s.min_separation_m).inspect(|&v| {
        if c.finite("safety.min-separation-m", v) && v < 0.0 {
            c.fail("safety.min-separation-m", format!("must be >= 0, got {v}"));
        }
    });
    if assertions.no_separation_violations && min_separation.is_none() {
        c.fail(
            "assert.no-separation-violations",
            "needs [safety] min-separation-m: there is no minimum separation to violate",
        );
    }
    let cons = raw.consensus.unwrap_or_default();
    let consensus = ConsensusSpec {
        tolerance: c.positive("consensus.tolerance-m", cons.tolerance_m.unwrap_or(0.01), None),
        stop: cons.stop.unwrap_or(false),
        hold: {
            let h = cons.hold_s.unwrap_or(1.0);
            if c.finite("consensus.hold-s", h) && h < 0.0 {
                c.fail("consensus.hold-s", format!("must be >= 0, got {h}"));
            }
            h
        },
    };
    let output_rate_hz =
        c.positive("output.rate-hz", raw.output.as_ref().and_then(|o| o.rate_hz).unwrap_or(10.0), Some(1.0e6));
    let output_mcap = raw.output.as_ref().and_then(|o| o.mcap).unwrap_or(false);

    match graph {
        Some(graph) if c.problems.is_empty() => Ok(Scenario {
            name: raw.name,
            description: raw.description.unwrap_or_default(),
            source: origin.to_path_buf(),
            duration,
            seed: raw.seed.unwrap_or(0),
            plant,
            integrator,
            rigid,
            environment,
            comms,
            bridge,
            law,
            law_inflation,
            graph,
            topology,
            vehicles,
            obstacles,
            consensus,
            output_rate_hz,
            output_mcap,
            assertions,
            min_separation,
            video,
        }),
        _ => {
            if c.problems.is_empty() {
                c.fail("graph", "could not be built");
            }
            Err(ScenarioError { problems: c.problems })
        }
    }
}

fn video_spec(c: &mut Checker<'_>, raw: &raw::RawScenario) -> VideoSpec {
    let d = VideoSpec::default();
    let Some(rv) = raw.video.clone() else { return d };
    let mut side = |key: &str, v: Option<u32>, default: u32| {
        let v = v.unwrap_or(default);
        if let Some(why) = crate::frame_side_problem(v) {
            c.fail(key, why);
        }
        v
    };
    let width = side("video.width", rv.width, d.width);
    let height = side("video.height", rv.height, d.height);
    if let Some(why) = crate::frame_area_problem(width, height) {
        c.fail("video.height", why);
    }
    let fps = c.positive("video.fps", rv.fps.unwrap_or(d.fps), Some(1000.0));
    let fov_deg = c.positive("video.fov-deg", rv.fov_deg.unwrap_or(d.fov_deg), None);
    if fov_deg >= 170.0 {
        c.fail("video.fov-deg", format!("must be < 170 degrees, got {fov_deg}"));
    }
    let trail_s = rv.trail_s.unwrap_or(d.trail_s);
    if c.finite("video.trail-s", trail_s) && trail_s < 0.0 {
        c.fail("video.trail-s", format!("must be >= 0, got {trail_s}"));
    }
    let kind = rv.camera.unwrap_or(raw::RawCamera::Orbit);
    if kind != raw::RawCamera::Follow && rv.follow.is_some() {
        c.fail("video.follow", "only a \"follow\" camera follows a vehicle");
    }
    if kind != raw::RawCamera::Fixed && (rv.eye.is_some() || rv.target.is_some()) {
        c.fail(
            if rv.eye.is_some() { "video.eye" } else { "video.target" },
            "only a \"fixed\" camera takes eye and target",
        );
    }
    if kind != raw::RawCamera::Orbit && rv.orbit_period_s.is_some() {
        c.fail("video.orbit-period-s", "only an \"orbit\" camera has a period");
    }
    let camera = match kind {
        raw::RawCamera::Orbit => {
            CameraSpec::Orbit { period: c.positive("video.orbit-period-s", rv.orbit_period_s.unwrap_or(120.0), None) }
        }
        raw::RawCamera::Follow => {
            let vehicle = match &rv.follow {
                None => 0,
                Some(id) => raw.vehicles.iter().position(|v| &v.id == id).unwrap_or_else(|| {
                    c.fail("video.follow", format!("no vehicle has the id \"{id}\""));
                    0
                }),
            };
            CameraSpec::Follow { vehicle }
        }
        raw::RawCamera::Fixed => match rv.eye {
            None => {
                c.fail("video.eye", "a \"fixed\" camera needs eye = [x, y, z]");
                CameraSpec::Fixed { eye: Vec3::zeros(), target: None }
            }
            Some(e) => {
                let eye = c.point("video.eye", e);
                let target = rv.target.map(|t| c.point("video.target", t));
                if target.is_some_and(|t| (t - eye).norm() < 1e-6) {
                    c.fail("video.target", "must differ from video.eye");
                }
                CameraSpec::Fixed { eye, target }
            }
        },
    };
    let draft = rv.quality == Some(raw::RawQuality::Draft);
    VideoSpec { width, height, fps, camera, fov_deg, trail_s, draft }
}
