//! Videos of runs (feature `render`): a scenario's look and camera for shoal-render, frames live
//! from a running simulation or from a run directory's `trajectory.csv` ([`render_run`]), both
//! through a [`VideoFeed`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use shoal_core::{Quat, Vec3};
use shoal_render::video::{Output, Quality, Video, VideoStats};
use shoal_render::{Camera, Event, FrameClock, Look, ObstacleLook, RenderError, Settings, VehicleLook};
use shoal_scenario::{CameraSpec, PlantKind, Scenario};
use shoal_sim::{TrajectoryError, TrajectoryReader, TrajectoryRow};

pub use shoal_render;

/// What the renderer draws of a scenario.
pub fn look(s: &Scenario) -> Look {
    let plant = match s.plant {
        PlantKind::Ideal => "ideal",
        PlantKind::Rigid => "rigid",
    };
    Look {
        title: format!("{} ({plant} plant)", s.name),
        vehicles: s
            .vehicles
            .iter()
            .map(|v| VehicleLook {
                name: v.id.to_string(),
                hull: v.model.hull.clone(),
                offset: v.offset,
                // The ideal plant moves points: its attitudes are only the initial headings.
                face_motion: s.plant == PlantKind::Ideal,
            })
            .collect(),
        obstacles: s
            .obstacles
            .iter()
            .map(|o| ObstacleLook {
                centre: o.centre,
                collision_radius: o.collision_radius,
                reaction_radius: o.diagnostic_radius,
                appear_at: o.appear_at,
            })
            .collect(),
        start: s.initial_positions(),
        events: Vec::new(),
        verdict: None,
    }
}

/// A violation at `t` of vehicle `who` with `other` (an obstacle's or a vehicle's id, or
/// empty) as the video shows it.
pub fn event(s: &Scenario, t: f64, who: &str, other: &str, kind: &str) -> Event {
    let vehicle = |id: &str| s.vehicles.iter().position(|v| v.id.as_str() == id);
    let vehicles: Vec<usize> = [vehicle(who), vehicle(other)].into_iter().flatten().collect();
    let obstacle = s.obstacles.iter().position(|o| o.id.as_str() == other);
    let label = if other.is_empty() { format!("{who} ({kind})") } else { format!("{who} x {other} ({kind})") };
    Event { t, vehicles, obstacle, label }
}

/// A recorded run's violations as the video's events, and its verdict, from its summary.json
/// (none when it cannot be read: the video is still drawn, without them).
pub fn recorded_events(summary: &serde_json::Value, s: &Scenario) -> (Vec<Event>, Option<String>) {
    let mut events: Vec<Event> =
        crate::recorded_violations(summary).iter().map(|v| event(s, v.t, &v.vehicle, &v.other, &v.kind)).collect();
    events.sort_by(|a, b| a.t.total_cmp(&b.t));
    let verdict = summary["verdict"].as_str().map(str::to_string);
    (events, verdict)
}

/// Why a video cannot be made: a bad option, the renderer, or a recording that cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// `--camera follow:ID` names no vehicle.
    #[error("--camera {arg}: no vehicle has the id \"{id}\"")]
    UnknownCameraVehicle {
        /// The option's value.
        arg: String,
        /// The id.
        id: String,
    },
    /// `--camera` is none of the cameras.
    #[error("--camera {0}: expected orbit, follow or follow:ID (a fixed camera is set in the scenario's [video])")]
    Camera(String),
    /// `--size` is not `WIDTHxHEIGHT`.
    #[error("--size {0}: expected WIDTHxHEIGHT in pixels (e.g. 1280x720)")]
    SizeShape(String),
    /// `--size` is out of the renderer's bounds.
    #[error("--size {arg}: {problem}")]
    Size {
        /// The option's value.
        arg: String,
        /// Which bound.
        problem: String,
    },
    /// `--fps` out of (0, 1000].
    #[error("--fps {0}: must be within (0, 1000]")]
    Fps(f64),
    /// `--speed` out of [0.01, 10 000].
    #[error("--speed {0}: must be within 0.01–10000 (simulated seconds per second of video)")]
    Speed(f64),
    /// The renderer or the encoder failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// trajectory.csv cannot be read.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// A recorded time is missing vehicles.
    #[error("{}: t = {t} s has {count} of the {n} vehicles", path.display())]
    Incomplete {
        /// trajectory.csv.
        path: PathBuf,
        /// The time.
        t: f64,
        /// Vehicles present.
        count: usize,
        /// Vehicles of the scenario.
        n: usize,
    },
    /// The last recorded time is missing vehicles.
    #[error("{}: the last time has {count} of the {n} vehicles", path.display())]
    LastIncomplete {
        /// trajectory.csv.
        path: PathBuf,
        /// Vehicles present.
        count: usize,
        /// Vehicles of the scenario.
        n: usize,
    },
    /// Rows out of time order.
    #[error("{}: row {row}: time goes back from {from} s to {to} s", path.display())]
    TimeGoesBack {
        /// trajectory.csv.
        path: PathBuf,
        /// The row's line.
        row: usize,
        /// The time before.
        from: f64,
        /// The row's time.
        to: f64,
    },
    /// A row's vehicle is not in the scenario.
    #[error("{}: row {row}: vehicle \"{id}\" is not in the scenario {}", path.display(), scenario.display())]
    UnknownVehicle {
        /// trajectory.csv.
        path: PathBuf,
        /// The row's line.
        row: usize,
        /// The id.
        id: String,
        /// The scenario file.
        scenario: PathBuf,
    },
    /// A vehicle twice at one time.
    #[error("{}: row {row}: vehicle {id} twice at t = {t} s", path.display())]
    Twice {
        /// trajectory.csv.
        path: PathBuf,
        /// The row's line.
        row: usize,
        /// The id.
        id: String,
        /// The time.
        t: f64,
    },
    /// An attitude of zero length.
    #[error("{}: row {row}: the attitude quaternion is zero", path.display())]
    ZeroQuaternion {
        /// trajectory.csv.
        path: PathBuf,
        /// The row's line.
        row: usize,
    },
    /// No rows at all.
    #[error("{}: no rows", .0.display())]
    NoRows(PathBuf),
}

/// Command-line overrides of the scenario's `[video]`.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `orbit`, `follow` (the first vehicle) or `follow:ID`.
    pub camera: Option<String>,
    /// `WIDTHxHEIGHT`.
    pub size: Option<String>,
    /// Frames per second.
    pub fps: Option<f64>,
    /// Draft quality.
    pub draft: bool,
    /// Simulated seconds per second of video (a time-lapse above 1).
    pub speed: Option<f64>,
}

/// The renderer's settings, the frame rate and the quality: the scenario's `[video]`, then the
/// overrides. An override that makes no sense is an error naming the option.
pub fn settings(s: &Scenario, o: &Overrides) -> Result<(Settings, f64, Quality), VideoError> {
    let v = &s.video;
    let mut camera = match v.camera {
        CameraSpec::Orbit { period } => Camera::Orbit { period_s: period },
        CameraSpec::Follow { vehicle } => Camera::Follow { vehicle },
        CameraSpec::Fixed { eye, target } => Camera::Fixed { eye, target },
    };
    if let Some(c) = &o.camera {
        camera = match c.split_once(':') {
            None if c == "orbit" => Camera::Orbit {
                period_s: match v.camera {
                    CameraSpec::Orbit { period } => period,
                    _ => 120.0,
                },
            },
            None if c == "follow" => Camera::Follow { vehicle: 0 },
            Some(("follow", id)) => match s.vehicles.iter().position(|v| v.id.as_str() == id) {
                Some(vehicle) => Camera::Follow { vehicle },
                None => return Err(VideoError::UnknownCameraVehicle { arg: c.clone(), id: id.to_string() }),
            },
            _ => return Err(VideoError::Camera(c.clone())),
        };
    }
    let (mut width, mut height) = (v.width, v.height);
    if let Some(sz) = &o.size {
        let parsed =
            sz.split_once(['x', 'X']).and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)));
        let Some((w, h)) = parsed else {
            return Err(VideoError::SizeShape(sz.clone()));
        };
        let problem = shoal_scenario::frame_side_problem(w)
            .map(|p| format!("the width {p}"))
            .or_else(|| shoal_scenario::frame_side_problem(h).map(|p| format!("the height {p}")))
            .or_else(|| shoal_scenario::frame_area_problem(w, h));
        if let Some(p) = problem {
            return Err(VideoError::Size { arg: sz.clone(), problem: p });
        }
        (width, height) = (w, h);
    }
    let fps = o.fps.unwrap_or(v.fps);
    if !(fps > 0.0 && fps <= 1000.0) {
        return Err(VideoError::Fps(fps));
    }
    let speed = o.speed.unwrap_or(1.0);
    if !(0.01..=1e4).contains(&speed) {
        return Err(VideoError::Speed(speed));
    }
    let quality = if v.draft || o.draft { Quality::Draft } else { Quality::High };
    let settings = Settings {
        width,
        height,
        camera,
        fov_deg: v.fov_deg,
        // Trails are simulated time: a time-lapse keeps them as long on screen.
        trail_s: v.trail_s * speed,
        antialias: quality.antialias(),
        speed,
    };
    Ok((settings, fps, quality))
}

/// A video fed with poses in time order: every step of a running simulation, or the rows of a
/// recording.
pub struct VideoFeed {
    clock: FrameClock,
    video: Video,
    /// The renderer or the encoder stopped: no more frames are sent, and `finish` says why.
    stopped: bool,
}

impl VideoFeed {
    /// Opens the adapter and the outputs (errors here mean nothing started).
    pub fn start(s: &Scenario, settings: Settings, out: Output) -> Result<Self, RenderError> {
        Self::start_with(look(s), settings, out)
    }

    /// The same for a look of its own (a recorded run's, with its events).
    pub fn start_with(look: Look, settings: Settings, out: Output) -> Result<Self, RenderError> {
        let clock = FrameClock::with_speed(out.fps, settings.speed);
        Ok(Self { clock, video: Video::start(look, settings, out)?, stopped: false })
    }

    /// The adapter drawing the frames.
    pub fn adapter(&self) -> &str {
        self.video.adapter()
    }

    /// The poses at simulated time `t` (samples must come in time order).
    pub fn observe(&mut self, t: f64, x: &[Vec3], q: &[Quat]) {
        if self.stopped {
            return;
        }
        let (video, stopped) = (&mut self.video, &mut self.stopped);
        self.clock.push(t, x, q, |snap| {
            if !*stopped && !video.push(snap) {
                *stopped = true;
            }
        });
    }

    /// A violation found at `t` while the run goes (vehicles and obstacle as indices in the
    /// scenario): flashed from the frame at its time.
    pub fn event(&mut self, e: Event) {
        if !self.stopped && !self.video.event(e) {
            self.stopped = true;
        }
    }

    /// Whether the renderer or the encoder has stopped (`finish` says why).
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// Waits for the last frames and closes the file.
    pub fn finish(self) -> Result<VideoStats, RenderError> {
        self.video.finish()
    }
}

/// Gathers a recording's rows into the fleet's poses at each recorded time, checking that every
/// time has every vehicle once, in time order.
struct Replay<'s> {
    path: PathBuf,
    s: &'s Scenario,
    index: HashMap<&'s str, usize>,
    x: Vec<Vec3>,
    q: Vec<Quat>,
    seen: Vec<bool>,
    count: usize,
    t: f64,
}

impl<'s> Replay<'s> {
    fn new(path: &Path, s: &'s Scenario) -> Self {
        let n = s.vehicles.len();
        Self {
            path: path.to_path_buf(),
            s,
            index: s.vehicles.iter().enumerate().map(|(i, v)| (v.id.as_str(), i)).collect(),
            x: vec![Vec3::zeros(); n],
            q: vec![Quat::identity(); n],
            seen: vec![false; n],
            count: 0,
            t: f64::NAN,
        }
    }

    /// The row's pose in place; true when its time is complete.
    fn take(&mut self, r: TrajectoryRow) -> Result<bool, VideoError> {
        let (path, row, n) = (&self.path, r.line, self.x.len());
        let finite = |column: &'static str, v: f64| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(TrajectoryError::NotANumber { path: path.clone(), row, column, finite: true })
            }
        };
        let t = finite("t_s", r.t)?;
        if t != self.t {
            if self.count != 0 && self.count != n {
                return Err(VideoError::Incomplete { path: path.clone(), t: self.t, count: self.count, n });
            }
            if t < self.t {
                return Err(VideoError::TimeGoesBack { path: path.clone(), row, from: self.t, to: t });
            }
            (self.t, self.count) = (t, 0);
            self.seen.iter_mut().for_each(|s| *s = false);
        }
        let Some(&i) = self.index.get(r.vehicle.as_str()) else {
            let scenario = self.s.source.clone();
            return Err(VideoError::UnknownVehicle { path: path.clone(), row, id: r.vehicle, scenario });
        };
        if self.seen[i] {
            return Err(VideoError::Twice { path: path.clone(), row, id: r.vehicle, t });
        }
        self.seen[i] = true;
        let p = r.position;
        self.x[i] = Vec3::new(finite("x_m", p.x)?, finite("y_m", p.y)?, finite("z_m", p.z)?);
        let [w, qx, qy, qz] = r.attitude;
        let raw = nalgebra::Quaternion::new(finite("qw", w)?, finite("qx", qx)?, finite("qy", qy)?, finite("qz", qz)?);
        if raw.norm() < 1e-6 {
            return Err(VideoError::ZeroQuaternion { path: path.clone(), row });
        }
        self.q[i] = Quat::new_normalize(raw);
        self.count += 1;
        Ok(self.count == n)
    }

    /// The end of the recording: its last time must be complete, and there must be one.
    fn end(&self) -> Result<(), VideoError> {
        let n = self.x.len();
        if self.count != 0 && self.count != n {
            return Err(VideoError::LastIncomplete { path: self.path.clone(), count: self.count, n });
        }
        if self.t.is_nan() {
            return Err(VideoError::NoRows(self.path.clone()));
        }
        Ok(())
    }
}

/// Renders a run directory's `trajectory.csv` (its rows interpolated to the video's frame times)
/// for scenario `s`; `progress` gets the simulated time reached, and a raised `interrupt` ends
/// the video early (what was drawn is kept).
pub fn render_run(
    dir: &Path,
    s: &Scenario,
    settings: Settings,
    out: Output,
    progress: &mut dyn FnMut(f64),
    interrupt: &std::sync::atomic::AtomicBool,
) -> Result<VideoStats, VideoError> {
    let path = dir.join("trajectory.csv");
    let rows = TrajectoryReader::open(&path)?;
    if rows.torn_tail() {
        eprintln!(
            "warning: {}: its last line is incomplete (the run was killed while writing it); it is left out",
            path.display()
        );
    }
    let mut look = look(s);
    if let Ok(text) = std::fs::read_to_string(dir.join("summary.json"))
        && let Ok(summary) = serde_json::from_str::<serde_json::Value>(&text)
    {
        (look.events, look.verdict) = recorded_events(&summary, s);
    }
    let mut video = VideoFeed::start_with(look, settings, out)?;
    let mut replay = Replay::new(&path, s);
    for row in rows {
        if replay.take(row?)? {
            video.observe(replay.t, &replay.x, &replay.q);
            progress(replay.t);
            if video.stopped() || interrupt.load(std::sync::atomic::Ordering::Relaxed) {
                // Ctrl-C: the frames so far still make a complete video.
                break;
            }
        }
    }
    replay.end()?;
    Ok(video.finish()?)
}
