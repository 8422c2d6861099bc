//! The plants' sections: `[rigid]`, `[environment]` (water, gravity, current) and `[ideal]`.

use shoal_core::{Vec3, YawMode};

use super::Checker;
use crate::raw::{RawCurrentPoint, RawEnvironment, RawGaussMarkov, RawIdeal, RawIntegrator, RawRigid, RawYaw};
use crate::{EnvironmentSpec, GaussMarkov, Integrator, RigidConfig};

/// `[rigid]`: rates (physics a whole multiple of control), speed limit, yaw.
pub(super) fn rigid(c: &mut Checker<'_>, rr: RawRigid) -> RigidConfig {
    let physics_rate_hz = c.num("rigid.physics-rate-hz", rr.physics_rate_hz.unwrap_or(200.0));
    let control_rate_hz = c.num("rigid.control-rate-hz", rr.control_rate_hz.unwrap_or(10.0));
    if physics_rate_hz.is_finite() && control_rate_hz.is_finite() && control_rate_hz > 0.0 {
        let ratio = physics_rate_hz / control_rate_hz;
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-9 * ratio {
            c.fail(
                "rigid.control-rate-hz",
                format!("physics-rate-hz ({physics_rate_hz}) must be a whole multiple of control-rate-hz ({control_rate_hz})"),
            );
        }
    }
    let speed_limit = rr.speed_limit_m_s.map(|v| c.num("rigid.speed-limit-m-s", v));
    let yaw = match rr.yaw.unwrap_or(RawYaw::Hold) {
        RawYaw::Hold => YawMode::Hold,
        RawYaw::TowardTravel => YawMode::TowardTravel,
    };
    RigidConfig { physics_rate_hz, control_rate_hz, speed_limit, yaw }
}

/// `[environment]`: density, gravity, a uniform current or a depth profile, a Gauss–Markov part;
/// no current beyond 10 m/s.
pub(super) fn environment(c: &mut Checker<'_>, re: RawEnvironment) -> EnvironmentSpec {
    let mut environment = EnvironmentSpec {
        water_density: c.num("environment.water-density-kg-m3", re.water_density_kg_m3.unwrap_or(1025.0)),
        gravity: c.num("environment.gravity-m-s2", re.gravity_m_s2.unwrap_or(9.81)),
        current: c.point("environment.current-m-s", re.current_m_s.unwrap_or([0.0; 3])),
        current_profile: Vec::new(),
        current_gauss_markov: None,
    };
    if let Some(points) = &re.current_profile {
        environment.current_profile = current_profile(c, points, re.current_m_s.is_some());
    }
    environment.current_gauss_markov = re.current_gauss_markov.as_ref().map(|g| gauss_markov(c, g));
    for (key, v) in [("environment.current-m-s", environment.current)]
        .into_iter()
        .chain(environment.current_profile.iter().map(|p| ("environment.current-profile", p.1)))
    {
        if v.norm() > 10.0 {
            c.fail(key, format!("a current of {:.2} m/s is beyond any sea (must be <= 10 m/s)", v.norm()));
        }
    }
    environment
}

/// `[[environment.current-profile]]`: not with a uniform current, at least one point, depths
/// increasing.
fn current_profile(c: &mut Checker<'_>, points: &[RawCurrentPoint], uniform_too: bool) -> Vec<(f64, Vec3)> {
    if uniform_too {
        c.fail("environment.current-profile", "give either current-m-s or current-profile, not both");
    }
    if points.is_empty() {
        c.fail("environment.current-profile", "needs at least one point");
    }
    let mut profile = Vec::with_capacity(points.len());
    for (k, p) in points.iter().enumerate() {
        let d = p.depth_m;
        let key = format!("environment.current-profile[{k}].depth-m");
        if c.in_range(&key, &key, "", d) && k > 0 && d <= points[k - 1].depth_m {
            c.fail(
                format!("environment.current-profile[{k}].depth-m"),
                format!("depths must increase from point to point, got {} then {d}", points[k - 1].depth_m),
            );
        }
        let v = c.point(&format!("environment.current-profile[{k}].velocity-m-s"), p.velocity_m_s);
        profile.push((d, v));
    }
    profile
}

/// `[environment.current-gauss-markov]`: τ > 0, σ >= 0, a bound within 10 m/s (default 3σ).
fn gauss_markov(c: &mut Checker<'_>, g: &RawGaussMarkov) -> GaussMarkov {
    let k = "environment.current-gauss-markov";
    let time_constant = c.num(&format!("{k}.time-constant-s"), g.time_constant_s);
    let sigma = c.num(&format!("{k}.sigma-m-s"), g.sigma_m_s);
    let max_deviation = match g.max_deviation_m_s {
        Some(m) => c.num(&format!("{k}.max-deviation-m-s"), m),
        None => 3.0 * sigma,
    };
    GaussMarkov { time_constant, sigma, max_deviation }
}

/// `[ideal]`: the integrator and only the keys it takes.
pub(super) fn integrator(c: &mut Checker<'_>, ideal: RawIdeal, duration: f64) -> Integrator {
    match ideal.integrator.unwrap_or(RawIntegrator::Dopri5) {
        RawIntegrator::Dopri5 => dopri5(c, &ideal),
        fixed @ (RawIntegrator::Euler | RawIntegrator::Rk4) => {
            for (k, given) in [
                ("rtol", ideal.rtol.is_some()),
                ("atol", ideal.atol.is_some()),
                ("max-step-s", ideal.max_step_s.is_some()),
            ] {
                if given {
                    c.fail(format!("ideal.{k}"), "applies to dopri5 only; a fixed-step integrator uses step-s");
                }
            }
            let step = c.num("ideal.step-s", ideal.step_s.unwrap_or(0.01));
            if step.is_finite() && duration.is_finite() && step > duration {
                c.fail("ideal.step-s", format!("{step} s is longer than duration-s ({duration} s)"));
            }
            if fixed == RawIntegrator::Euler { Integrator::Euler { step } } else { Integrator::Rk4 { step } }
        }
    }
}

/// `[ideal]` with dopri5: tolerances f64 can honour, a positive largest step, no `step-s`.
fn dopri5(c: &mut Checker<'_>, ideal: &RawIdeal) -> Integrator {
    let rtol = c.num("ideal.rtol", ideal.rtol.unwrap_or(1e-10));
    let atol = c.num("ideal.atol", ideal.atol.unwrap_or(1e-10));
    let max_step = match ideal.max_step_s {
        Some(m) => c.num("ideal.max-step-s", m),
        None => f64::INFINITY,
    };
    if ideal.step_s.is_some() {
        c.fail("ideal.step-s", "applies to euler and rk4 only; dopri5 chooses its own steps (see max-step-s)");
    }
    Integrator::Dopri5 { rtol, atol, max_step }
}
