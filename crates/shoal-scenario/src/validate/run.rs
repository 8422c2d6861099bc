//! What a run draws, asserts and writes: `[video]`, `[assert]`, `[safety]`, `[consensus]` and
//! `[output]`.

use shoal_core::Vec3;

use super::Checker;
use crate::raw::{RawAssert, RawCamera, RawConsensus, RawOutput, RawQuality, RawSafety, RawVehicle, RawVideo};
use crate::{Assertions, CameraSpec, ConsensusSpec, VideoSpec};

/// `[video]`: a frame H.264 can encode, a field of view below 170°, and only the keys the camera
/// takes.
pub(super) fn video(c: &mut Checker<'_>, raw: Option<RawVideo>, vehicles: &[RawVehicle]) -> VideoSpec {
    let d = VideoSpec::default();
    let Some(rv) = raw else { return d };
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
    let fps = c.num("video.fps", rv.fps.unwrap_or(d.fps));
    let fov_deg = c.num("video.fov-deg", rv.fov_deg.unwrap_or(d.fov_deg));
    let trail_s = c.num("video.trail-s", rv.trail_s.unwrap_or(d.trail_s));
    let camera = camera(c, &rv, vehicles);
    let draft = rv.quality == Some(RawQuality::Draft);
    VideoSpec { width, height, fps, camera, fov_deg, trail_s, draft }
}

/// `video.camera` and the keys of its kind: follow, eye and target, orbit-period-s.
fn camera(c: &mut Checker<'_>, rv: &RawVideo, vehicles: &[RawVehicle]) -> CameraSpec {
    let kind = rv.camera.unwrap_or(RawCamera::Orbit);
    if kind != RawCamera::Follow && rv.follow.is_some() {
        c.fail("video.follow", "only a \"follow\" camera follows a vehicle");
    }
    if kind != RawCamera::Fixed && (rv.eye.is_some() || rv.target.is_some()) {
        c.fail(
            if rv.eye.is_some() { "video.eye" } else { "video.target" },
            "only a \"fixed\" camera takes eye and target",
        );
    }
    if kind != RawCamera::Orbit && rv.orbit_period_s.is_some() {
        c.fail("video.orbit-period-s", "only an \"orbit\" camera has a period");
    }
    match kind {
        RawCamera::Orbit => {
            CameraSpec::Orbit { period: c.num("video.orbit-period-s", rv.orbit_period_s.unwrap_or(120.0)) }
        }
        RawCamera::Follow => {
            let vehicle = match &rv.follow {
                None => 0,
                Some(id) => vehicles.iter().position(|v| &v.id == id).unwrap_or_else(|| {
                    c.fail("video.follow", format!("no vehicle has the id \"{id}\""));
                    0
                }),
            };
            CameraSpec::Follow { vehicle }
        }
        RawCamera::Fixed => match rv.eye {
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
    }
}

/// `[assert]`: finite clearances, positive time and spread bounds, a saturation fraction in 0..1.
pub(super) fn assertions(c: &mut Checker<'_>, ra: RawAssert) -> Assertions {
    Assertions {
        min_hull_clearance: ra.min_hull_clearance_m.map(|v| c.num("assert.min-hull-clearance-m", v)),
        min_point_clearance: ra.min_point_clearance_m.map(|v| c.num("assert.min-point-clearance-m", v)),
        max_time_to_consensus: ra.max_time_to_consensus_s.map(|v| c.num("assert.max-time-to-consensus-s", v)),
        max_final_spread: ra.max_final_spread_m.map(|v| c.num("assert.max-final-spread-m", v)),
        max_saturation_fraction: ra.max_saturation_fraction.map(|v| c.num("assert.max-saturation-fraction", v)),
        no_contacts: ra.no_contacts.unwrap_or(false),
        no_vehicle_contacts: ra.no_vehicle_contacts.unwrap_or(false),
        no_separation_violations: ra.no_separation_violations.unwrap_or(false),
    }
}

/// `[safety]`: a minimum separation >= 0, which `assert.no-separation-violations` needs.
pub(super) fn safety(c: &mut Checker<'_>, raw: Option<&RawSafety>, assertions: &Assertions) -> Option<f64> {
    let min_separation = raw.and_then(|s| s.min_separation_m).inspect(|&v| {
        c.num("safety.min-separation-m", v);
    });
    if assertions.no_separation_violations && min_separation.is_none() {
        c.fail(
            "assert.no-separation-violations",
            "needs [safety] min-separation-m: there is no minimum separation to violate",
        );
    }
    min_separation
}

/// `[consensus]`: a positive tolerance, a hold time >= 0.
pub(super) fn consensus(c: &mut Checker<'_>, cons: RawConsensus) -> ConsensusSpec {
    ConsensusSpec {
        tolerance: c.num("consensus.tolerance-m", cons.tolerance_m.unwrap_or(0.01)),
        stop: cons.stop.unwrap_or(false),
        hold: c.num("consensus.hold-s", cons.hold_s.unwrap_or(1.0)),
    }
}

/// `[output]`: the trajectory rate (at most 1 MHz) and whether to write MCAP.
pub(super) fn output(c: &mut Checker<'_>, raw: Option<&RawOutput>) -> (f64, bool, bool) {
    let rate_hz = c.num("output.rate-hz", raw.and_then(|o| o.rate_hz).unwrap_or(10.0));
    (rate_hz, raw.and_then(|o| o.mcap).unwrap_or(false), raw.and_then(|o| o.thrusters).unwrap_or(false))
}
