//! A torpedo model's `[propeller]`, `[[fins]]`, `[cross-flow]` and `[guidance]` (`kind =
//! "torpedo"`): what it needs (a rudder and a plane, no thrusters), its numbers within range,
//! lift axes across the body, a speed band that is one.

use shoal_core::{CrossFlowSpec, FinRole, FinSpec, GuidanceSpec, PropellerSpec, TorpedoSpec, Vec3};

use super::Checker;
use crate::raw::{RawFin, RawFinRole, RawGuidance, RawModel, RawPropeller};

/// The torpedo parts of `raw` (`kind = "torpedo"`), or `None` with the problems said.
pub(super) fn torpedo(c: &mut Checker<'_>, raw: &RawModel) -> Option<TorpedoSpec> {
    if !raw.thrusters.is_empty() {
        c.fail("thrusters", "a torpedo is driven by its propeller and fins, not thrusters: remove [[thrusters]]");
    }
    let propeller = match &raw.propeller {
        Some(p) => Some(propeller(c, p)),
        None => {
            c.fail("propeller", "a torpedo needs a [propeller] table");
            None
        }
    };
    let fins: Vec<FinSpec> = raw.fins.iter().enumerate().map(|(i, f)| fin(c, i, f)).collect();
    if !fins.iter().any(|f| f.role == FinRole::Rudder) {
        c.fail("fins", "a torpedo needs at least one fin with role = \"rudder\" to steer its heading");
    }
    if !fins.iter().any(|f| f.role != FinRole::Rudder) {
        c.fail("fins", "a torpedo needs at least one stern or bow plane to hold its pitch");
    }
    let cross_flow = match &raw.cross_flow {
        Some(x) => Some(CrossFlowSpec {
            length: c.num("cross-flow.length-m", x.length_m),
            diameter: c.num("cross-flow.diameter-m", x.diameter_m),
            drag_coefficient: c.num("cross-flow.drag-coefficient", x.drag_coefficient),
        }),
        None => {
            c.fail("cross-flow", "a torpedo needs a [cross-flow] table (hull length, diameter, drag coefficient)");
            None
        }
    };
    let guidance = match &raw.guidance {
        Some(g) => Some(guidance(c, g)),
        None => {
            c.fail("guidance", "a torpedo needs a [guidance] table (min-speed-m-s, max-speed-m-s, loiter-radius-m)");
            None
        }
    };
    Some(TorpedoSpec { propeller: propeller?, fins, cross_flow: cross_flow?, guidance: guidance? })
}

/// The parts only a torpedo has, refused on a thruster-driven model.
pub(super) fn refuse_torpedo_parts(c: &mut Checker<'_>, raw: &RawModel) {
    let parts = [
        ("propeller", raw.propeller.is_some()),
        ("fins", !raw.fins.is_empty()),
        ("cross-flow", raw.cross_flow.is_some()),
        ("guidance", raw.guidance.is_some()),
    ];
    for (key, present) in parts {
        if present {
            c.fail(key, "only a torpedo has this table: set kind = \"torpedo\" (and remove [[thrusters]])");
        }
    }
}

fn propeller(c: &mut Checker<'_>, p: &RawPropeller) -> PropellerSpec {
    PropellerSpec {
        diameter: c.num("propeller.diameter-m", p.diameter_m),
        kt0: c.num("propeller.kt0", p.kt0),
        kt_slope: c.num("propeller.kt-slope", p.kt_slope),
        kq0: c.num("propeller.kq0", p.kq0),
        kq_slope: c.num("propeller.kq-slope", p.kq_slope),
        wake_fraction: c.num("propeller.wake-fraction", p.wake_fraction),
        thrust_deduction: c.num("propeller.thrust-deduction", p.thrust_deduction),
        max_rpm: c.num("propeller.max-rpm", p.max_rpm),
        max_reverse_rpm: c.num("propeller.max-reverse-rpm", p.max_reverse_rpm.unwrap_or(0.0)),
        max_rate_rpm_s: c.num("propeller.max-rate-rpm-s", p.max_rate_rpm_s),
        time_constant: c.num("propeller.time-constant-s", p.time_constant_s),
    }
}

fn fin(c: &mut Checker<'_>, i: usize, f: &RawFin) -> FinSpec {
    let key = format!("fins[{i}]");
    let position = c.point(&format!("{key}.position-m"), f.position_m);
    let axis = c.point(&format!("{key}.lift-axis"), f.lift_axis);
    let lift_axis = match axis.try_normalize(1e-9) {
        Some(n) if n.x.abs() < 1e-6 => n,
        Some(_) => {
            c.fail(format!("{key}.lift-axis"), "must be perpendicular to the body's x axis (the fin's chord)");
            Vec3::y()
        }
        None => {
            c.fail(format!("{key}.lift-axis"), "must be a non-zero vector");
            Vec3::y()
        }
    };
    let stall = c.num(&format!("{key}.stall-deg"), f.stall_deg);
    let role = match f.role {
        RawFinRole::Rudder => FinRole::Rudder,
        RawFinRole::SternPlane => FinRole::SternPlane,
        RawFinRole::BowPlane => FinRole::BowPlane,
    };
    // A fin that cannot turn the body about its loop's axis steers nothing.
    let axis_index = if role == FinRole::Rudder { 2 } else { 1 };
    if position.cross(&lift_axis)[axis_index].abs() < 1e-6 {
        let about = if role == FinRole::Rudder { "yaw" } else { "pitch" };
        c.fail(
            format!("{key}.position-m"),
            format!("a {} here makes no {about} moment: put it ahead of or behind the CG", role.as_str()),
        );
    }
    FinSpec {
        name: f.name.clone(),
        role,
        position,
        lift_axis,
        area: c.num(&format!("{key}.area-m2"), f.area_m2),
        lift_slope: c.num(&format!("{key}.lift-slope-per-rad"), f.lift_slope_per_rad),
        stall_angle: stall.to_radians(),
        drag_zero: c.num(&format!("{key}.drag-zero"), f.drag_zero.unwrap_or(0.0)),
        induced_drag: c.num(&format!("{key}.induced-drag"), f.induced_drag),
        max_angle: c.num(&format!("{key}.max-deg"), f.max_deg).to_radians(),
        max_rate: c.num(&format!("{key}.max-rate-deg-s"), f.max_rate_deg_s).to_radians(),
        time_constant: c.num(&format!("{key}.time-constant-s"), f.time_constant_s),
    }
}

fn guidance(c: &mut Checker<'_>, g: &RawGuidance) -> GuidanceSpec {
    let min_speed = c.num("guidance.min-speed-m-s", g.min_speed_m_s);
    let max_speed = c.num("guidance.max-speed-m-s", g.max_speed_m_s);
    if min_speed >= max_speed {
        c.fail("guidance.min-speed-m-s", format!("must be below max-speed-m-s ({max_speed} m/s)"));
    }
    let loiter_radius = c.num("guidance.loiter-radius-m", g.loiter_radius_m);
    let turn_radius = c.num("guidance.turn-radius-m", g.turn_radius_m);
    if turn_radius > loiter_radius {
        c.fail(
            "guidance.loiter-radius-m",
            format!("must be at least turn-radius-m ({turn_radius} m): the loiter circle is flown with the rudders"),
        );
    }
    let deg = |c: &mut Checker<'_>, key: &str, v: Option<f64>, def: f64| c.num(key, v.unwrap_or(def)).to_radians();
    GuidanceSpec {
        min_speed,
        max_speed,
        loiter_radius,
        turn_radius,
        max_flight_path: deg(c, "guidance.max-flight-path-deg", g.max_flight_path_deg, 30.0),
        max_pitch: deg(c, "guidance.max-pitch-deg", g.max_pitch_deg, 30.0),
        heading_p: c.num("guidance.heading-p", g.heading_p.unwrap_or(0.5)),
        yaw_rate_p: c.num("guidance.yaw-rate-p", g.yaw_rate_p.unwrap_or(2.0)),
        yaw_rate_i: c.num("guidance.yaw-rate-i", g.yaw_rate_i.unwrap_or(0.5)),
        pitch_p: c.num("guidance.pitch-p", g.pitch_p.unwrap_or(4.0)),
        pitch_d: c.num("guidance.pitch-d", g.pitch_d.unwrap_or(4.0)),
        pitch_i: c.num("guidance.pitch-i", g.pitch_i.unwrap_or(0.2)),
        speed_p_rpm: c.num("guidance.speed-p-rpm", g.speed_p_rpm.unwrap_or(300.0)),
        speed_i_rpm: c.num("guidance.speed-i-rpm", g.speed_i_rpm.unwrap_or(10.0)),
    }
}
