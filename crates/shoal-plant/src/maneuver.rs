//! Standard manoeuvres of one vehicle alone in still water (`shoal maneuver`), with the terms of
//! the IMO Standards for Ship Manoeuvrability (MSC.137(76)) where they apply: a turning circle's
//! advance, transfer, tactical and steady diameters and steady speed; a zig-zag's overshoot
//! angles; a speed run's steady speed and rise times; a step response's rise, overshoot and
//! settling. Turning circle and zig-zag fly a torpedo's servos directly (rudder and rpm held, the
//! planes at zero); speed and step suit every driven vehicle (a fully actuated one through its
//! autopilot).

use serde::Serialize;
use shoal_core::{FinRole, HullShape, Quat, RigidModel, Vec3, YawMode};

use crate::{Environment, RigidPlant, VehicleSetup};

/// Physics step of a manoeuvre, s (the scenarios' 200 Hz).
const DT: f64 = 1.0 / 200.0;
/// Straight run before the execute, s: long enough for a torpedo to reach its steady speed.
const APPROACH_S: f64 = 60.0;
/// Longest manoeuvre after the execute, s.
const MAX_S: f64 = 900.0;
/// Samples kept per second (the figure and maneuver.csv).
const SAMPLE_HZ: f64 = 10.0;

/// Which manoeuvre, with its settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Maneuver {
    /// Rudder held at `rudder_deg` (positive: to starboard) at `rpm` from a straight run at `rpm`.
    TurningCircle {
        /// Rudder angle, degrees.
        rudder_deg: f64,
        /// Propeller speed, rpm.
        rpm: f64,
    },
    /// The `rudder_deg` / `heading_deg` zig-zag at `rpm`: the rudder reversed each time the
    /// heading has changed by `heading_deg` from the original course.
    Zigzag {
        /// Rudder angle, degrees.
        rudder_deg: f64,
        /// Heading change that reverses the rudder, degrees.
        heading_deg: f64,
        /// Propeller speed, rpm.
        rpm: f64,
    },
    /// From rest: a torpedo at `rpm`, a fully actuated vehicle commanded `speed_m_s` ahead.
    Speed {
        /// Propeller speed (torpedo), rpm.
        rpm: f64,
        /// Commanded speed (fully actuated), m/s.
        speed_m_s: f64,
    },
    /// A step of the command: a torpedo cruising at `speed_m_s` told to turn by `step_deg`; a
    /// fully actuated vehicle at rest told to go `speed_m_s` ahead.
    Step {
        /// Cruise or step speed, m/s.
        speed_m_s: f64,
        /// Course step (torpedo), degrees.
        step_deg: f64,
    },
}

impl Maneuver {
    /// Its name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Maneuver::TurningCircle { .. } => "turning-circle",
            Maneuver::Zigzag { .. } => "zigzag",
            Maneuver::Speed { .. } => "speed",
            Maneuver::Step { .. } => "step",
        }
    }
}

/// One sample of a manoeuvre (t = 0 at the execute).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ManeuverSample {
    /// Time since the execute, s.
    pub t_s: f64,
    /// Position, m (x along the original course, y to port).
    pub x_m: f64,
    /// Position to port, m.
    pub y_m: f64,
    /// Height, m.
    pub z_m: f64,
    /// Heading change from the original course, degrees, positive to starboard.
    pub heading_change_deg: f64,
    /// Speed over ground, m/s.
    pub speed_m_s: f64,
    /// Rudder angle, degrees (0 without rudders).
    pub rudder_deg: f64,
    /// Propeller speed, rpm (0 without a propeller).
    pub rpm: f64,
}

/// What a manoeuvre measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ManeuverTerms {
    /// IMO turning-circle terms.
    TurningCircle {
        /// Speed at the execute, m/s.
        approach_speed_m_s: f64,
        /// Distance along the original course at 90° of heading change, m.
        advance_m: f64,
        /// Distance across the original course at 90°, m.
        transfer_m: f64,
        /// Distance across the original course at 180°, m.
        tactical_diameter_m: f64,
        /// Diameter of the steady circle (the last full turn), m.
        steady_diameter_m: f64,
        /// Speed on the steady circle, m/s.
        steady_speed_m_s: f64,
        /// Yaw rate on the steady circle, degrees/s.
        steady_yaw_rate_deg_s: f64,
        /// Height lost (−) or gained over the manoeuvre with the planes at zero, m.
        height_change_m: f64,
        /// Time to 90° and to 180° of heading change, s.
        time_to_90_s: f64,
        /// Time to 180°, s.
        time_to_180_s: f64,
    },
    /// IMO zig-zag terms.
    Zigzag {
        /// Speed at the execute, m/s.
        approach_speed_m_s: f64,
        /// Heading overshoot after the first rudder reversal, degrees.
        first_overshoot_deg: f64,
        /// After the second, degrees.
        second_overshoot_deg: f64,
        /// Time from the execute to the first reversal (the initial turning time), s.
        initial_turning_s: f64,
        /// Time from the execute to the heading's return to the original course after the
        /// second reversal, s (the period of the first cycle).
        first_cycle_s: f64,
    },
    /// A speed run from rest.
    Speed {
        /// Speed at the end, m/s.
        steady_speed_m_s: f64,
        /// The steady speed of the propeller/drag balance in closed form (torpedo), m/s.
        closed_form_speed_m_s: Option<f64>,
        /// Time to 63 % of the steady speed, s.
        t63_s: f64,
        /// Time to 90 %, s.
        t90_s: f64,
        /// Largest speed over the steady one, fraction.
        overshoot: f64,
    },
    /// A step response.
    Step {
        /// What stepped: "course" (torpedo) or "surge" (fully actuated).
        quantity: String,
        /// The step's size (degrees or m/s).
        size: f64,
        /// 10–90 % rise time, s.
        rise_s: Option<f64>,
        /// Largest excursion past the step, fraction of the step.
        overshoot: f64,
        /// Time after which it stays within 2 % of the step, s.
        settling_s: Option<f64>,
    },
}

/// A manoeuvre's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ManeuverReport {
    /// What was flown.
    pub maneuver: Maneuver,
    /// What it measured.
    pub terms: ManeuverTerms,
    /// The samples, from the execute.
    pub samples: Vec<ManeuverSample>,
}

/// Why a manoeuvre cannot be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManeuverError {
    /// Turning circles and zig-zags hold a rudder: a vehicle without one has no such manoeuvre.
    #[error("a {0} holds a rudder: this vehicle has no fins (it is fully actuated); try --kind speed or step")]
    NeedsRudder(&'static str),
    /// The manoeuvre never reached what its terms need.
    #[error("the {what} did not complete in {seconds} s: {why}")]
    Incomplete {
        /// The manoeuvre.
        what: &'static str,
        /// How long it flew.
        seconds: f64,
        /// What it never reached.
        why: String,
    },
    /// The plant refused the vehicle.
    #[error("the plant cannot be built: {0}")]
    Plant(String),
}

/// One vehicle flying a manoeuvre: the plant, and the original course.
struct Flight {
    plant: RigidPlant,
    rudders: Vec<bool>,
    samples: Vec<ManeuverSample>,
    t: f64,
    next_sample: f64,
    unwrapped: f64,
    last_yaw: f64,
    /// Where the execute was: samples are relative to it.
    origin: Vec3,
}

impl Flight {
    fn new(model: &RigidModel, hull: &HullShape, env: &Environment) -> Result<Self, ManeuverError> {
        let setup = VehicleSetup {
            hull: hull.clone(),
            model: Some(model.clone()),
            anchored: false,
            position: Vec3::zeros(),
            attitude: Quat::identity(),
            yaw_mode: YawMode::Hold,
        };
        let plant = RigidPlant::new(std::slice::from_ref(&setup), &[], *env, DT)
            .map_err(|e| ManeuverError::Plant(e.to_string()))?;
        let rudders =
            model.torpedo.as_ref().map_or(Vec::new(), |t| t.fins.iter().map(|f| f.role == FinRole::Rudder).collect());
        Ok(Self {
            plant,
            rudders,
            samples: Vec::new(),
            t: 0.0,
            next_sample: 0.0,
            unwrapped: 0.0,
            last_yaw: 0.0,
            origin: Vec3::zeros(),
        })
    }

    /// Servo commands: `rudder` on the rudders, zero on the planes.
    fn hold(&mut self, rpm: f64, rudder: f64) {
        let deltas = self.rudders.iter().map(|r| if *r { rudder } else { 0.0 }).collect();
        self.plant.hold_actuators(0, Some((rpm, deltas)));
    }

    /// One step toward `command` (the guidance's or the autopilot's, unless servos are held);
    /// the heading change unwrapped; a sample when one is due (after the execute, `record`).
    fn step(&mut self, command: Vec3, record: bool) {
        self.plant.step(&[command]);
        self.t += DT;
        let s = self.plant.state(0);
        let forward = s.attitude.transform_vector(&Vec3::x());
        let yaw = forward.y.atan2(forward.x);
        let mut d = yaw - self.last_yaw;
        d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
        self.unwrapped += d;
        self.last_yaw = yaw;
        if record && self.t >= self.next_sample - 1e-9 {
            self.sample();
        }
    }

    /// A sample now (heading change positive to starboard), and the next one due.
    fn sample(&mut self) {
        let s = self.plant.state(0);
        let act = self.plant.torpedo_actuators(0);
        let rudder =
            act.map(|a| a.deltas.iter().zip(&self.rudders).find(|(_, r)| **r).map_or(0.0, |(d, _)| *d)).unwrap_or(0.0);
        let p = s.position - self.origin;
        self.samples.push(ManeuverSample {
            t_s: self.t,
            x_m: p.x,
            y_m: p.y,
            z_m: p.z,
            heading_change_deg: -self.heading_change().to_degrees(),
            speed_m_s: s.velocity.norm(),
            rudder_deg: rudder.to_degrees(),
            rpm: act.map_or(0.0, |a| a.rpm),
        });
        self.next_sample = self.t + 1.0 / SAMPLE_HZ;
    }

    /// Heading change since the execute, rad, positive to port (yaw's sense).
    fn heading_change(&self) -> f64 {
        self.unwrapped
    }

    /// The execute: the clock, the heading reference and the origin start here.
    fn execute(&mut self) {
        self.t = 0.0;
        self.unwrapped = 0.0;
        self.origin = self.plant.state(0).position;
        self.samples.clear();
        self.sample();
    }
}

/// Flies `maneuver` with vehicle `model` (hull `hull`) in `env`'s still water.
pub fn fly(
    maneuver: Maneuver,
    model: &RigidModel,
    hull: &HullShape,
    env: &Environment,
) -> Result<ManeuverReport, ManeuverError> {
    let mut f = Flight::new(model, hull, env)?;
    let torpedo = model.torpedo.is_some();
    let terms = match maneuver {
        Maneuver::TurningCircle { rudder_deg, rpm } => {
            if !torpedo {
                return Err(ManeuverError::NeedsRudder("turning circle"));
            }
            approach(&mut f, rpm);
            turning_circle(&mut f, rudder_deg.to_radians(), rpm)?
        }
        Maneuver::Zigzag { rudder_deg, heading_deg, rpm } => {
            if !torpedo {
                return Err(ManeuverError::NeedsRudder("zig-zag"));
            }
            approach(&mut f, rpm);
            zigzag(&mut f, rudder_deg.to_radians(), heading_deg.to_radians(), rpm)?
        }
        Maneuver::Speed { rpm, speed_m_s } => speed_run(&mut f, model, env, torpedo, rpm, speed_m_s),
        Maneuver::Step { speed_m_s, step_deg } => step(&mut f, torpedo, speed_m_s, step_deg),
    };
    Ok(ManeuverReport { maneuver, terms, samples: f.samples })
}

/// A straight run at `rpm`, fins at zero, then the execute.
fn approach(f: &mut Flight, rpm: f64) {
    f.hold(rpm, 0.0);
    for _ in 0..(APPROACH_S / DT) as usize {
        f.step(Vec3::zeros(), false);
    }
    f.execute();
}

fn turning_circle(f: &mut Flight, rudder: f64, rpm: f64) -> Result<ManeuverTerms, ManeuverError> {
    let approach_speed = f.plant.state(0).velocity.norm();
    f.hold(rpm, rudder);
    let sense = if rudder >= 0.0 { -1.0 } else { 1.0 };
    while f.t < MAX_S && sense * f.heading_change() < 2.0 * std::f64::consts::TAU {
        f.step(Vec3::zeros(), true);
    }
    let turned = sense * f.heading_change();
    if turned < 2.0 * std::f64::consts::TAU {
        return Err(ManeuverError::Incomplete {
            what: "turning circle",
            seconds: MAX_S,
            why: format!("the heading changed {:.0}° of the 720° it needs", turned.to_degrees()),
        });
    }
    let s = &f.samples;
    let at = |deg: f64| crossing(s, deg);
    let (t90, x90, y90) = at(90.0).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let (t180, _, y180) = at(180.0).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    // The steady circle: the last full turn (360°–720°).
    let last: Vec<&ManeuverSample> = s.iter().filter(|p| p.heading_change_deg.abs() >= 360.0).collect();
    let span = |g: &dyn Fn(&ManeuverSample) -> f64| {
        last.iter().map(|p| g(p)).fold(f64::MIN, f64::max) - last.iter().map(|p| g(p)).fold(f64::MAX, f64::min)
    };
    let steady_diameter = 0.5 * (span(&|p| p.x_m) + span(&|p| p.y_m));
    let steady_speed = last.iter().map(|p| p.speed_m_s).sum::<f64>() / last.len().max(1) as f64;
    let duration = last.last().map_or(0.0, |p| p.t_s) - last.first().map_or(0.0, |p| p.t_s);
    Ok(ManeuverTerms::TurningCircle {
        approach_speed_m_s: approach_speed,
        advance_m: x90,
        transfer_m: y90.abs(),
        tactical_diameter_m: y180.abs(),
        steady_diameter_m: steady_diameter,
        steady_speed_m_s: steady_speed,
        steady_yaw_rate_deg_s: 360.0 / duration.max(1e-9),
        height_change_m: s.last().map_or(0.0, |p| p.z_m),
        time_to_90_s: t90,
        time_to_180_s: t180,
    })
}

/// Where the heading change first reaches `deg` (by magnitude): time and position, interpolated.
fn crossing(s: &[ManeuverSample], deg: f64) -> Option<(f64, f64, f64)> {
    s.windows(2).find(|w| w[0].heading_change_deg.abs() < deg && w[1].heading_change_deg.abs() >= deg).map(|w| {
        let (a, b) = (w[0].heading_change_deg.abs(), w[1].heading_change_deg.abs());
        let k = (deg - a) / (b - a).max(1e-12);
        let lerp = |p: f64, q: f64| p + k * (q - p);
        (lerp(w[0].t_s, w[1].t_s), lerp(w[0].x_m, w[1].x_m), lerp(w[0].y_m, w[1].y_m))
    })
}

fn zigzag(f: &mut Flight, rudder: f64, heading: f64, rpm: f64) -> Result<ManeuverTerms, ManeuverError> {
    let approach_speed = f.plant.state(0).velocity.norm();
    // Positive rudder turns to starboard: the heading change to starboard is −yaw.
    let starboard = |f: &Flight| -f.heading_change();
    let mut side = rudder.signum();
    f.hold(rpm, rudder);
    let (mut reversals, mut extreme, mut overshoots, mut first_reversal, mut cycle) =
        (0, 0.0f64, Vec::new(), None, None);
    while f.t < MAX_S && (overshoots.len() < 2 || cycle.is_none()) {
        f.step(Vec3::zeros(), true);
        let h = starboard(f);
        if side * h >= heading && reversals == overshoots.len() {
            side = -side;
            reversals += 1;
            first_reversal.get_or_insert(f.t);
            f.hold(rpm, side * rudder);
            extreme = h;
        } else if reversals > overshoots.len() {
            extreme = if side < 0.0 { extreme.max(h) } else { extreme.min(h) };
            // The heading turned back: the overshoot is over.
            if (side < 0.0 && h < extreme - 1e-6) || (side > 0.0 && h > extreme + 1e-6) {
                overshoots.push(extreme.abs() - heading);
            }
        }
        if reversals >= 2 && cycle.is_none() && overshoots.len() >= 2 && h >= 0.0 {
            cycle = Some(f.t);
        }
    }
    if overshoots.len() < 2 {
        return Err(ManeuverError::Incomplete {
            what: "zig-zag",
            seconds: MAX_S,
            why: format!("{} of 2 rudder reversals with their overshoots", overshoots.len()),
        });
    }
    Ok(ManeuverTerms::Zigzag {
        approach_speed_m_s: approach_speed,
        first_overshoot_deg: overshoots[0].to_degrees(),
        second_overshoot_deg: overshoots[1].to_degrees(),
        initial_turning_s: first_reversal.unwrap_or(f64::NAN),
        first_cycle_s: cycle.unwrap_or(f64::NAN),
    })
}

fn speed_run(
    f: &mut Flight,
    model: &RigidModel,
    env: &Environment,
    torpedo: bool,
    rpm: f64,
    speed: f64,
) -> ManeuverTerms {
    let command = Vec3::new(speed, 0.0, 0.0);
    if torpedo {
        f.hold(rpm, 0.0);
    }
    f.execute();
    let seconds = if torpedo { 120.0 } else { 30.0 };
    while f.t < seconds {
        f.step(command, true);
    }
    let s = &f.samples;
    let steady = s.last().map_or(0.0, |p| p.speed_m_s);
    let first = |frac: f64| s.iter().find(|p| p.speed_m_s >= frac * steady).map_or(f64::NAN, |p| p.t_s);
    let peak = s.iter().map(|p| p.speed_m_s).fold(0.0, f64::max);
    let h = &model.hydro;
    let closed_form = model.torpedo.as_ref().map(|t| {
        crate::torpedo::steady_speed(&t.propeller, h.linear_damping[0], h.quadratic_damping[0], rpm, env.water_density)
    });
    ManeuverTerms::Speed {
        steady_speed_m_s: steady,
        closed_form_speed_m_s: closed_form,
        t63_s: first(0.63),
        t90_s: first(0.9),
        overshoot: (peak / steady.max(1e-12) - 1.0).max(0.0),
    }
}

fn step(f: &mut Flight, torpedo: bool, speed: f64, step_deg: f64) -> ManeuverTerms {
    let (quantity, size, value): (&str, f64, fn(&ManeuverSample) -> f64) = if torpedo {
        // Cruise on the guidance, then the course steps by step_deg to starboard.
        for _ in 0..(APPROACH_S / DT) as usize {
            f.step(Vec3::new(speed, 0.0, 0.0), false);
        }
        f.execute();
        let c = -step_deg.to_radians();
        let command = speed * Vec3::new(c.cos(), c.sin(), 0.0);
        while f.t < 60.0 {
            f.step(command, true);
        }
        ("course", step_deg, |p| p.heading_change_deg)
    } else {
        f.execute();
        while f.t < 20.0 {
            f.step(Vec3::new(speed, 0.0, 0.0), true);
        }
        ("surge", speed, |p| p.speed_m_s)
    };
    let s = &f.samples;
    // Measured along the step's sign, so a step down reads as one up.
    let sign = size.signum();
    let first = |frac: f64| s.iter().find(|p| sign * value(p) >= frac * size.abs()).map(|p| p.t_s);
    let rise = first(0.1).zip(first(0.9)).map(|(a, b)| b - a);
    let peak = sign * s.iter().map(|p| sign * value(p)).fold(f64::MIN, f64::max);
    let settling = s.iter().rposition(|p| (value(p) - size).abs() > 0.02 * size.abs()).and_then(|k| {
        let next = s.get(k + 1)?;
        Some(next.t_s)
    });
    ManeuverTerms::Step {
        quantity: quantity.to_string(),
        size,
        rise_s: rise,
        overshoot: (sign * (peak - size) / size.abs().max(1e-12)).max(0.0),
        settling_s: if s.iter().all(|p| (value(p) - size).abs() <= 0.02 * size.abs()) { Some(0.0) } else { settling },
    }
}
