//! How positions and commands travel: `[comms]` and `[bridge]`.

use super::Checker;
use crate::raw::{RawBridge, RawBridgeMode, RawComms, RawCommsModel, RawFaultPolicy, RawVehicle};
use crate::{AcousticSpec, BridgeMode, BridgeSpec, CommsSpec, FaultPolicy, LossModel};

/// `[comms]`: ideal links take no other key; acoustic ones need a period.
pub(super) fn comms(c: &mut Checker<'_>, raw: Option<&RawComms>) -> CommsSpec {
    let Some(rc) = raw else { return CommsSpec::Ideal };
    if rc.model.unwrap_or(RawCommsModel::Ideal) == RawCommsModel::Ideal {
        acoustic_keys_on_ideal(c, rc);
        return CommsSpec::Ideal;
    }
    let Some(period) = rc.period_s else {
        c.fail("comms.period-s", "acoustic links need a broadcast period (the paper's sea trial: 8 s)");
        return CommsSpec::Ideal;
    };
    let period = c.num("comms.period-s", period);
    let loss = loss_model(c, rc);
    CommsSpec::Acoustic(AcousticSpec {
        period,
        latency: c.num("comms.latency-s", rc.latency_s.unwrap_or(0.0)),
        sound_speed: c.num("comms.sound-speed-m-s", rc.sound_speed_m_s.unwrap_or(1500.0)),
        range: rc.range_m.map_or(f64::INFINITY, |r| c.num("comms.range-m", r)),
        loss,
        noise_sigma: c.num("comms.noise-sigma-m", rc.noise_sigma_m.unwrap_or(0.0)),
        noise_per_m: c.num("comms.noise-per-m", rc.noise_per_m.unwrap_or(0.0)),
        nav_sigma: c.num("comms.nav-sigma-m", rc.nav_sigma_m.unwrap_or(0.0)),
    })
}

/// Every key of `[comms]` given with ideal links (they are for acoustic links only).
fn acoustic_keys_on_ideal(c: &mut Checker<'_>, rc: &RawComms) {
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
}

/// `comms.loss` or `[comms.burst]` (not both): probabilities.
fn loss_model(c: &mut Checker<'_>, rc: &RawComms) -> LossModel {
    match (&rc.loss, &rc.burst) {
        (Some(_), Some(_)) => {
            c.fail("comms.burst", "give either loss (independent) or burst (Gilbert–Elliott), not both");
            LossModel::Bernoulli(0.0)
        }
        (_, Some(b)) => LossModel::GilbertElliott {
            p_good_to_bad: c.num("comms.burst.p-good-to-bad", b.p_good_to_bad),
            p_bad_to_good: c.num("comms.burst.p-bad-to-good", b.p_bad_to_good),
            loss_good: c.num("comms.burst.loss-good", b.loss_good.unwrap_or(0.0)),
            loss_bad: c.num("comms.burst.loss-bad", b.loss_bad.unwrap_or(1.0)),
        },
        (p, None) => LossModel::Bernoulli(c.num("comms.loss", p.unwrap_or(0.0))),
    }
}

/// `[bridge]`: external ids among the vehicles, timeouts within an hour, positive bounds.
pub(super) fn bridge(c: &mut Checker<'_>, rb: RawBridge, vehicles: &[RawVehicle]) -> BridgeSpec {
    let external = match &rb.external {
        None => vehicles_driven_by_default(vehicles),
        Some(ids) => {
            let mut ext = vec![false; vehicles.len()];
            for (k, id) in ids.iter().enumerate() {
                match vehicles.iter().position(|v| &v.id == id) {
                    Some(i) => ext[i] = true,
                    None => c.fail(format!("bridge.external[{k}]"), format!("no vehicle has the id \"{id}\"")),
                }
            }
            ext
        }
    };
    BridgeSpec {
        external,
        mode: match rb.mode.unwrap_or(RawBridgeMode::Lockstep) {
            RawBridgeMode::Lockstep => BridgeMode::Lockstep,
            RawBridgeMode::Free => BridgeMode::Free,
        },
        timeout: c.num("bridge.timeout-ms", rb.timeout_ms.unwrap_or(1000.0)) / 1000.0,
        connect_timeout: c.num("bridge.connect-timeout-ms", rb.connect_timeout_ms.unwrap_or(10_000.0)) / 1000.0,
        on_fault: match rb.on_fault.unwrap_or(RawFaultPolicy::Hold) {
            RawFaultPolicy::Hold => FaultPolicy::Hold,
            RawFaultPolicy::Fallback => FaultPolicy::Fallback,
            RawFaultPolicy::Abort => FaultPolicy::Abort,
        },
        max_velocity: c.num("bridge.max-velocity-m-s", rb.max_velocity_m_s.unwrap_or(100.0)),
        max_wrench: c.num("bridge.max-wrench", rb.max_wrench.unwrap_or(1000.0)),
        require_controller: rb.require_controller.unwrap_or(true),
    }
}

/// Every vehicle is external by default (the caller picks ids on the command line or in
/// `[bridge] external`); anchored stations are never flown, so they are left out later.
fn vehicles_driven_by_default(vehicles: &[RawVehicle]) -> Vec<bool> {
    vec![true; vehicles.len()]
}
