//! Vehicle-model files: name, `[hull]` (with its mesh), anchoring, `[rigid-body]`,
//! `[[thrusters]]` and `[autopilot]` (a torpedo's tables in `torpedo.rs`).

use std::num::ParseFloatError;
use std::path::Path;

use shoal_core::{AllocationPolicy, AutopilotGains, HullShape, HydroModel, RigidModel, ThrusterSpec, Vec3};

use super::{Checker, parse_toml};
use crate::raw::{RawAllocation, RawAutopilot, RawHull, RawKind, RawModel, RawRigidBody, RawThruster};
use crate::{ScenarioError, VehicleModel};

/// Why a Wavefront OBJ file gave no vertices.
#[derive(Debug, thiserror::Error)]
enum ObjError {
    /// The file could not be read.
    #[error("cannot read the mesh: {0}")]
    Read(#[source] crate::read::ReadError),
    /// A coordinate of a `v` line is not a number.
    #[error("line {line}: {source}")]
    Number {
        /// 1-based line.
        line: usize,
        /// The parser's complaint.
        #[source]
        source: ParseFloatError,
    },
    /// A `v` line without three finite coordinates.
    #[error("line {line}: a vertex needs three finite coordinates")]
    Vertex {
        /// 1-based line.
        line: usize,
    },
}

/// Why a set of points has no convex hull with a volume.
#[derive(Debug, thiserror::Error)]
enum NoVolume {
    /// Fewer than four points.
    #[error("a convex hull needs at least 4 vertices, found {0}")]
    TooFew(usize),
    /// All in one plane (or on one line, or at one point).
    #[error("the vertices are coplanar: their convex hull has no volume")]
    Coplanar,
}

/// The vehicle models shipped in `models/`, built in (name, text): `model = "bluerov2-heavy"`
/// finds one by name wherever the scenario is.
pub const SHIPPED_MODELS: [(&str, &str); 4] = [
    ("bluerov2-heavy", include_str!("../../../../models/bluerov2-heavy.toml")),
    ("remus100", include_str!("../../../../models/remus100.toml")),
    ("sphere-0.3m", include_str!("../../../../models/sphere-0.3m.toml")),
    ("station", include_str!("../../../../models/station.toml")),
];

/// Where a built-in model says it came from.
pub const SHIPPED_ORIGIN: &str = "<built-in>/models";

/// Reads and validates a vehicle model file.
pub fn load_model(path: &Path) -> Result<VehicleModel, ScenarioError> {
    let text = crate::read::read_text(path, crate::read::MAX_TEXT_BYTES)
        .map_err(|e| ScenarioError::one(path, "", format!("cannot read the model file: {e}")))?;
    model_from_str(&text, path)
}

/// Validates model text; `path` names it in messages and anchors a relative mesh path.
pub fn model_from_str(text: &str, path: &Path) -> Result<VehicleModel, ScenarioError> {
    let raw: RawModel = parse_toml(text, path)?;
    let mut c = Checker::new(path, super::Bounds::model());
    if raw.name.trim().is_empty() {
        c.fail("name", "must not be empty");
    }
    let hull = hull(&mut c, &raw.hull, path);
    let rigid = rigid_model(&mut c, &raw);
    if raw.anchored == Some(true) && !raw.thrusters.is_empty() {
        c.fail("anchored", "an anchored vehicle never moves, so it cannot have thrusters");
    }
    c.finish(VehicleModel {
        name: raw.name,
        hull,
        rigid,
        anchored: raw.anchored.unwrap_or(false),
        source: Some(path.to_path_buf()),
    })
}

/// `[hull]`: positive sizes; a mesh (relative to the model file) whose vertices span a volume.
fn hull(c: &mut Checker<'_>, raw: &RawHull, path: &Path) -> HullShape {
    match raw {
        RawHull::Point {} => HullShape::Point,
        RawHull::Sphere { radius_m } => HullShape::Sphere { radius: c.num("hull.radius-m", *radius_m) },
        RawHull::Capsule { radius_m, length_m } => {
            let radius = c.num("hull.radius-m", *radius_m);
            HullShape::Capsule { radius, length: c.num("hull.length-m", *length_m) }
        }
        RawHull::Cuboid { half_extents_m } => {
            for (k, v) in half_extents_m.iter().enumerate() {
                c.num(&format!("hull.half-extents-m[{k}]"), *v);
            }
            HullShape::Cuboid { half_extents: *half_extents_m }
        }
        RawHull::ConvexHull { mesh } => {
            let file = path.parent().map(Path::to_path_buf).unwrap_or_default().join(mesh);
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
    }
}

/// The vertices of a Wavefront OBJ file (`v x y z` lines; everything else is ignored).
fn read_obj_vertices(path: &Path) -> Result<Vec<[f64; 3]>, ObjError> {
    let text = crate::read::read_text(path, crate::read::MAX_MESH_BYTES).map_err(ObjError::Read)?;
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
            .map_err(|source| ObjError::Number { line: n + 1, source })?;
        match coords[..] {
            [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => points.push([x, y, z]),
            _ => return Err(ObjError::Vertex { line: n + 1 }),
        }
    }
    Ok(points)
}

/// Whether the points span three dimensions (so that their convex hull has a volume).
fn spans_3d(points: &[[f64; 3]]) -> Result<(), NoVolume> {
    let v: Vec<Vec3> = points.iter().map(|p| Vec3::from(*p)).collect();
    let far = |from: &dyn Fn(&Vec3) -> f64| v.iter().copied().max_by(|a, b| from(a).total_cmp(&from(b)));
    let (Some(a), true) = (v.first().copied(), v.len() >= 4) else {
        return Err(NoVolume::TooFew(v.len()));
    };
    let b = far(&|p| (p - a).norm()).unwrap_or(a);
    let ab = (b - a).normalize();
    let c = far(&|p| ((p - a) - ab * ab.dot(&(p - a))).norm()).unwrap_or(a);
    let n = ab.cross(&(c - a));
    let d = far(&|p| (p - a).dot(&n).abs()).unwrap_or(a);
    let scale = (b - a).norm().max(1e-12);
    if (b - a).norm() < 1e-9 || n.norm() < 1e-9 * scale || (d - a).dot(&n).abs() < 1e-9 * scale * n.norm() {
        return Err(NoVolume::Coplanar);
    }
    Ok(())
}

/// `[rigid-body]`, `[[thrusters]]` and `[autopilot]` (thrusters need a rigid body); `None`
/// without a rigid body.
fn rigid_model(c: &mut Checker<'_>, raw: &RawModel) -> Option<RigidModel> {
    let Some(rb) = &raw.rigid_body else {
        if raw.kind == Some(RawKind::Torpedo) {
            c.fail("rigid-body", "a torpedo needs a [rigid-body] table (mass, inertia, hydrodynamics)");
        }
        if !raw.thrusters.is_empty() {
            c.fail("thrusters", "thrusters need a [rigid-body] table (mass, inertia, hydrodynamics)");
        }
        return None;
    };
    let hydro = rigid_body(c, rb);
    let thrusters: Vec<ThrusterSpec> = raw.thrusters.iter().enumerate().map(|(i, t)| thruster(c, i, t)).collect();
    let raw_autopilot = raw.autopilot.clone().unwrap_or_default();
    let allocation = match raw_autopilot.allocation {
        Some(RawAllocation::Priority) | None => AllocationPolicy::Priority,
        Some(RawAllocation::DirectionKeeping) => AllocationPolicy::DirectionKeeping,
    };
    let autopilot = autopilot(c, raw_autopilot);
    let torpedo = if raw.kind == Some(RawKind::Torpedo) {
        super::torpedo::torpedo(c, raw)
    } else {
        super::torpedo::refuse_torpedo_parts(c, raw);
        attitude_held(c, &hydro, &thrusters);
        None
    };
    Some(RigidModel { hydro, thrusters, autopilot, allocation, torpedo })
}

/// `[rigid-body]`: positive mass, inertia and volume; a finite centre of buoyancy; coefficients
/// >= 0.
fn rigid_body(c: &mut Checker<'_>, rb: &RawRigidBody) -> HydroModel {
    let mass = c.num("rigid-body.mass-kg", rb.mass_kg);
    for (k, v) in rb.inertia_kg_m2.iter().enumerate() {
        c.num(&format!("rigid-body.inertia-kg-m2[{k}]"), *v);
    }
    let volume = c.num("rigid-body.displaced-volume-m3", rb.displaced_volume_m3);
    let cb = c.point("rigid-body.centre-of-buoyancy-m", rb.centre_of_buoyancy_m);
    for (name, arr) in [
        ("added-mass", &rb.added_mass),
        ("linear-damping", &rb.linear_damping),
        ("quadratic-damping", &rb.quadratic_damping),
    ] {
        for (k, v) in arr.iter().enumerate() {
            c.num(&format!("rigid-body.{name}[{k}]"), *v);
        }
    }
    HydroModel {
        mass,
        inertia: Vec3::from(rb.inertia_kg_m2),
        added_mass: rb.added_mass,
        linear_damping: rb.linear_damping,
        quadratic_damping: rb.quadratic_damping,
        displaced_volume: volume,
        centre_of_buoyancy: cb,
    }
}

/// `thrusters[i]`: a finite position, a non-zero direction (normalised), positive thrusts.
fn thruster(c: &mut Checker<'_>, i: usize, t: &RawThruster) -> ThrusterSpec {
    let key = format!("thrusters[{i}]");
    let position = c.point(&format!("{key}.position-m"), t.position_m);
    let d = c.point(&format!("{key}.direction"), t.direction);
    if d.norm() < 1e-9 {
        c.fail(format!("{key}.direction"), "must be a non-zero vector");
    }
    let max_forward = c.num(&format!("{key}.max-forward-n"), t.max_forward_n);
    let max_reverse = c.num(&format!("{key}.max-reverse-n"), t.max_reverse_n);
    let time_constant = c.num(&format!("{key}.time-constant-s"), t.time_constant_s.unwrap_or(0.1));
    let direction = if d.norm() > 0.0 { d.normalize() } else { d };
    let disc_diameter = t.disc_diameter_m.map(|d| c.num(&format!("{key}.disc-diameter-m"), d));
    let name = t.name.clone();
    ThrusterSpec { name, position, direction, max_forward, max_reverse, time_constant, disc_diameter }
}

/// A vehicle with thrusters must hold its roll and pitch: by its thrusters, or (where they
/// produce no such moment, as on a six-thruster BlueROV2 in pitch) by its restoring moment — the
/// centre of buoyancy above the CG. Nothing holding an axis is an error naming it.
fn attitude_held(c: &mut Checker<'_>, hydro: &HydroModel, thrusters: &[ThrusterSpec]) {
    if thrusters.is_empty() {
        return;
    }
    let actuated = shoal_core::actuated_axes(thrusters);
    for (k, axis) in [(3, "roll"), (4, "pitch")] {
        // Any positive water density and gravity: only whether something restores the axis counts.
        if !actuated[k] && hydro.restoring_frequency(k, 1025.0, 9.81).is_none() {
            c.fail(
                "thrusters",
                format!(
                    "the thrusters cannot produce a {axis} moment and nothing restores {axis} (the centre of buoyancy \
                     is not above the CG): the vehicle cannot hold its {axis}"
                ),
            );
        }
    }
}

/// `[autopilot]`: positive P gains and settling time, D gains and overshoot >= 0 (shoal's
/// defaults where left out).
fn autopilot(c: &mut Checker<'_>, a: RawAutopilot) -> AutopilotGains {
    let def = AutopilotGains::default();
    AutopilotGains {
        velocity_p: c.num("autopilot.velocity-p", a.velocity_p.unwrap_or(def.velocity_p)),
        velocity_d: c.num("autopilot.velocity-d", a.velocity_d.unwrap_or(def.velocity_d)),
        attitude_p: c.num("autopilot.attitude-p", a.attitude_p.unwrap_or(def.attitude_p)),
        attitude_d: c.num("autopilot.attitude-d", a.attitude_d.unwrap_or(def.attitude_d)),
        velocity_i: c.num("autopilot.velocity-i", a.velocity_i.unwrap_or(def.velocity_i)),
        attitude_i: c.num("autopilot.attitude-i", a.attitude_i.unwrap_or(def.attitude_i)),
        integral_limit_lin: c
            .num("autopilot.integral-limit-m-s2", a.integral_limit_m_s2.unwrap_or(def.integral_limit_lin)),
        integral_limit_ang: c
            .num("autopilot.integral-limit-rad-s2", a.integral_limit_rad_s2.unwrap_or(def.integral_limit_ang)),
        promised_settling_s: c
            .num("autopilot.promised-settling-s", a.promised_settling_s.unwrap_or(def.promised_settling_s)),
        promised_overshoot: c
            .num("autopilot.promised-overshoot", a.promised_overshoot.unwrap_or(def.promised_overshoot)),
    }
}
