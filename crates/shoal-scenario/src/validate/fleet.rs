//! The fleet and its surroundings: `[law]`, `[[vehicles]]` (with their model files) and
//! `[[obstacles]]`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use shoal_core::{Obstacle, ObstacleId, Quat, Vec3, VehicleId};
use shoal_law::LawParams;
use shoal_safety::{Hull, close_pairs, hull_clearance, hull_separation};

use super::model::{SHIPPED_MODELS, SHIPPED_ORIGIN, model_from_str};
use super::{Checker, load_model};
use crate::raw::{RawInflate, RawLaw, RawObstacle, RawVehicle};
use crate::{VehicleModel, VehicleSpec};

/// `[law]` weights: w-p and w-c finite and > 0 (`inflate` is checked by [`law_inflation`], once
/// the hulls and obstacles are known).
pub(super) fn law(c: &mut Checker<'_>, raw: &RawLaw) -> LawParams {
    LawParams { w_p: c.num("law.w-p", raw.w_p), w_c: c.num("law.w-c", raw.w_c) }
}

/// `law.inflate`: with "hull", every obstacle keeps a reaction zone once its collision radius
/// grows by the fleet's largest hull bounding radius. Returns that growth, m.
pub(super) fn law_inflation(
    c: &mut Checker<'_>,
    inflate: Option<RawInflate>,
    vehicles: &[VehicleSpec],
    obstacles: &[Obstacle],
) -> f64 {
    match inflate.unwrap_or(RawInflate::None) {
        RawInflate::None => 0.0,
        RawInflate::Hull => {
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
    }
}

/// `[[vehicles]]`: at least two, unique non-blank ids, finite positions, offsets and headings,
/// model files (relative to the scenario file) that exist and are valid. Returns the index of
/// each id (the last vehicle of a repeated id) and the vehicles.
pub(super) fn vehicles<'r>(
    c: &mut Checker<'_>,
    raw: &'r [RawVehicle],
    origin: &Path,
) -> (HashMap<&'r str, usize>, Vec<VehicleSpec>) {
    if raw.len() < 2 {
        c.fail("vehicles", format!("a fleet needs at least 2 vehicles, got {}", raw.len()));
    }
    let base = origin.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut ids: HashMap<&str, usize> = HashMap::new();
    let mut vehicles = Vec::with_capacity(raw.len());
    let mut models: HashMap<PathBuf, Option<VehicleModel>> = HashMap::new();
    for (i, v) in raw.iter().enumerate() {
        let key = format!("vehicles[{i}]");
        if v.id.trim().is_empty() {
            c.fail(format!("{key}.id"), "must not be empty");
        } else if let Some(first) = ids.insert(v.id.as_str(), i) {
            c.fail(format!("{key}.id"), format!("duplicate vehicle id \"{}\" (first used by vehicles[{first}])", v.id));
        }
        let position = c.point(&format!("{key}.position-m"), v.position_m);
        let offset = c.point(&format!("{key}.offset-m"), v.offset_m.unwrap_or([0.0; 3]));
        let heading_deg = c.num(&format!("{key}.heading-deg"), v.heading_deg.unwrap_or(0.0));
        let model = match &v.model {
            None => VehicleModel::point(),
            Some(rel) => vehicle_model(c, &key, model_path(&base, rel), &mut models),
        };
        vehicles.push(VehicleSpec {
            id: VehicleId::new(v.id.clone()),
            position,
            offset,
            heading: heading_deg.to_radians(),
            model,
        });
    }
    (ids, vehicles)
}

/// Where `vehicles[i].model = rel` points: the file relative to the scenario; or, for a bare
/// name (no folder, no extension) that is no file there, `<name>.toml` beside the scenario or
/// in a `models/` folder beside it or one level up, else the shipped model of that name (built
/// in, under [`SHIPPED_ORIGIN`], with its text).
fn model_path(base: &Path, rel: &str) -> (PathBuf, Option<&'static str>) {
    let direct = base.join(rel);
    let bare = !rel.contains(['/', '\\']) && Path::new(rel).extension().is_none();
    if direct.exists() || !bare || rel.is_empty() {
        return (direct, None);
    }
    let file = format!("{rel}.toml");
    let near = [base.join(&file), base.join("models").join(&file), base.join("..").join("models").join(&file)];
    if let Some(p) = near.into_iter().find(|p| p.is_file()) {
        return (p, None);
    }
    match SHIPPED_MODELS.iter().find(|(name, _)| *name == rel) {
        Some((_, text)) => (Path::new(SHIPPED_ORIGIN).join(file), Some(*text)),
        None => (direct, None),
    }
}

/// `vehicles[i].model`: the model file at `path`, read once however many vehicles use it (a
/// point where it is missing or invalid). An invalid model's problems are reported once, under
/// its own file, with one line here naming the first vehicle that uses it.
fn vehicle_model(
    c: &mut Checker<'_>,
    key: &str,
    (path, shipped): (PathBuf, Option<&str>),
    models: &mut HashMap<PathBuf, Option<VehicleModel>>,
) -> VehicleModel {
    if let Some(m) = models.get(&path) {
        return m.clone().unwrap_or_else(VehicleModel::point);
    }
    let model = if shipped.is_none() && !path.exists() {
        let hint = SHIPPED_MODELS.iter().map(|(n, _)| format!("\"{n}\"")).collect::<Vec<_>>().join(", ");
        c.fail(
            format!("{key}.model"),
            format!("model file not found: {} (shipped models, by name: {hint})", path.display()),
        );
        None
    } else {
        match shipped.map_or_else(|| load_model(&path), |text| model_from_str(text, &path)) {
            Ok(m) => Some(m),
            Err(e) => {
                let n = e.problems.len();
                let problems = if n == 1 { "1 problem".to_string() } else { format!("{n} problems") };
                c.fail(
                    format!("{key}.model"),
                    format!("{} is not a valid model ({problems}, below; every vehicle using it)", path.display()),
                );
                c.problems.extend(e.problems);
                None
            }
        }
    };
    models.insert(path, model.clone());
    model.unwrap_or_else(VehicleModel::point)
}

/// `[[obstacles]]`: unique non-blank ids, r < R, a start time >= 0; diagnostic zones pairwise
/// disjoint (A2); no vehicle starting inside a collision zone present at t = 0.
pub(super) fn obstacles(c: &mut Checker<'_>, raw: &[RawObstacle], vehicles: &[VehicleSpec]) -> Vec<Obstacle> {
    let mut obstacles = Vec::with_capacity(raw.len());
    let mut ids: HashMap<&str, usize> = HashMap::new();
    for (j, o) in raw.iter().enumerate() {
        obstacles.push(obstacle(c, j, o, &mut ids));
    }
    disjoint_zones(c, &obstacles);
    clear_starts(c, vehicles, &obstacles);
    obstacles
}

/// `obstacles[j]`, its id recorded in `ids`.
fn obstacle<'r>(c: &mut Checker<'_>, j: usize, o: &'r RawObstacle, ids: &mut HashMap<&'r str, usize>) -> Obstacle {
    let key = format!("obstacles[{j}]");
    if o.id.trim().is_empty() {
        c.fail(format!("{key}.id"), "must not be empty");
    } else if let Some(first) = ids.insert(o.id.as_str(), j) {
        c.fail(format!("{key}.id"), format!("duplicate obstacle id \"{}\" (first used by obstacles[{first}])", o.id));
    }
    let centre = c.point(&format!("{key}.centre-m"), o.centre_m);
    let r = c.num(&format!("{key}.collision-radius-m"), o.collision_radius_m);
    let big_r = c.num(&format!("{key}.diagnostic-radius-m"), o.diagnostic_radius_m);
    if r.is_finite() && big_r.is_finite() && big_r <= r {
        c.fail(
            format!("{key}.diagnostic-radius-m"),
            format!("must be greater than collision-radius-m (r = {r} m, R = {big_r} m): the reaction zone r < d <= R would be empty"),
        );
    }
    let appear_at = c.num(&format!("{key}.appear-at-s"), o.appear_at_s.unwrap_or(0.0));
    let mut ob = Obstacle::new(ObstacleId::new(o.id.clone()), centre, r, big_r);
    ob.appear_at = appear_at;
    ob
}

/// Assumption A2: diagnostic zones pairwise disjoint.
fn disjoint_zones(c: &mut Checker<'_>, obstacles: &[Obstacle]) {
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
}

/// No vehicle may start inside a collision zone of an obstacle present at t = 0.
fn clear_starts(c: &mut Checker<'_>, vehicles: &[VehicleSpec], obstacles: &[Obstacle]) {
    let touch = shoal_safety::TOUCH_TOLERANCE_M;
    let hulls: Vec<Option<Hull>> = vehicles.iter().map(|v| Hull::new(&v.model.hull)).collect();
    let q: Vec<Quat> = vehicles.iter().map(|v| Quat::from_euler_angles(0.0, 0.0, v.heading)).collect();
    for (i, v) in vehicles.iter().enumerate() {
        for (j, o) in obstacles.iter().enumerate().filter(|(_, o)| o.is_present(0.0)) {
            let d = (v.position - o.centre).norm();
            if d <= o.collision_radius {
                c.fail(
                    format!("vehicles[{i}].position-m"),
                    format!(
                        "vehicle \"{}\" starts inside the collision zone of obstacle \"{}\" (obstacles[{j}]): distance {d:.6} m <= r = {} m",
                        v.id, o.id, o.collision_radius
                    ),
                );
                continue;
            }
            let Some(h) = &hulls[i] else { continue };
            if d - h.bounding_radius() > o.collision_radius + touch {
                continue;
            }
            let clearance = hull_clearance(h, &v.position, &q[i], o);
            if clearance <= touch {
                c.fail(
                    format!("vehicles[{i}].position-m"),
                    format!(
                        "the hull of vehicle \"{}\" starts touching the collision zone of obstacle \"{}\" (obstacles[{j}]): hull clearance {clearance:.6} m (a touch is within {touch} m), so the run would fail at t = 0",
                        v.id, o.id
                    ),
                );
            }
        }
    }
    // Hulls touching each other at the start (a broad phase first: fleets reach 10 000).
    let points: Vec<Vec3> = vehicles.iter().map(|v| v.position).collect();
    let reach = 2.0 * hulls.iter().flatten().map(Hull::bounding_radius).fold(0.0, f64::max) + touch;
    for (i, k) in close_pairs(&points, reach) {
        let (Some(a), Some(b)) = (&hulls[i], &hulls[k]) else { continue };
        let d = hull_separation(a, &points[i], &q[i], b, &points[k], &q[k]);
        if d <= touch {
            c.fail(
                format!("vehicles[{k}].position-m"),
                format!(
                    "the hulls of vehicles \"{}\" and \"{}\" (vehicles[{i}]) start touching: {d:.6} m apart (a touch is within {touch} m), so the run would fail at t = 0",
                    vehicles[k].id, vehicles[i].id
                ),
            );
        }
    }
}
