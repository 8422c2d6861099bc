//! Videos of runs (feature `render`): a scenario's look and camera for shoal-render, frames live
//! from a running simulation or from a run directory's `trajectory.csv` ([`render_run`]), both
//! through a [`VideoFeed`].

use std::collections::HashMap;
use std::path::Path;

use shoal_core::{Quat, Vec3};
use shoal_render::video::{Output, Quality, Video, VideoStats};
use shoal_render::{Camera, FrameClock, Look, ObstacleLook, RenderError, Settings, VehicleLook};
use shoal_scenario::{CameraSpec, PlantKind, Scenario};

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
    }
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
}

/// The renderer's settings, the frame rate and the quality: the scenario's `[video]`, then the
/// overrides. An override that makes no sense is an error naming the option.
pub fn settings(s: &Scenario, o: &Overrides) -> Result<(Settings, f64, Quality), String> {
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
                None => return Err(format!("--camera {c}: no vehicle has the id \"{id}\"")),
            },
            _ => {
                return Err(format!(
                    "--camera {c}: expected orbit, follow or follow:ID (a fixed camera is set in the scenario's [video])"
                ));
            }
        };
    }
    let (mut width, mut height) = (v.width, v.height);
    if let Some(sz) = &o.size {
        let parsed =
            sz.split_once(['x', 'X']).and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)));
        let Some((w, h)) = parsed else {
            return Err(format!("--size {sz}: expected WIDTHxHEIGHT in pixels (e.g. 1280x720)"));
        };
        let problem = shoal_scenario::frame_side_problem(w)
            .map(|p| format!("the width {p}"))
            .or_else(|| shoal_scenario::frame_side_problem(h).map(|p| format!("the height {p}")))
            .or_else(|| shoal_scenario::frame_area_problem(w, h));
        if let Some(p) = problem {
            return Err(format!("--size {sz}: {p}"));
        }
        (width, height) = (w, h);
    }
    let fps = o.fps.unwrap_or(v.fps);
    if !(fps > 0.0 && fps <= 1000.0) {
        return Err(format!("--fps {fps}: must be within (0, 1000]"));
    }
    let quality = if v.draft || o.draft { Quality::Draft } else { Quality::High };
    let settings =
        Settings { width, height, camera, fov_deg: v.fov_deg, trail_s: v.trail_s, antialias: quality.antialias() };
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
        let clock = FrameClock::new(out.fps);
        Ok(Self { clock, video: Video::start(look(s), settings, out)?, stopped: false })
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

    /// Whether the renderer or the encoder has stopped (`finish` says why).
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// Waits for the last frames and closes the file.
    pub fn finish(self) -> Result<VideoStats, RenderError> {
        self.video.finish()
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
) -> Result<VideoStats, String> {
    let path = dir.join("trajectory.csv");
    let mut reader = csv::Reader::from_path(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let header = reader.headers().map_err(|e| format!("{}: {e}", path.display()))?.clone();
    let want = ["t_s", "vehicle", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"];
    let col: Vec<usize> = want
        .iter()
        .map(|w| header.iter().position(|h| h == *w).ok_or_else(|| format!("{}: no column {w}", path.display())))
        .collect::<Result<_, _>>()?;
    let index: HashMap<&str, usize> = s.vehicles.iter().enumerate().map(|(i, v)| (v.id.as_str(), i)).collect();
    let n = s.vehicles.len();
    let mut video = VideoFeed::start(s, settings, out).map_err(|e| e.to_string())?;
    let (mut x, mut q) = (vec![Vec3::zeros(); n], vec![Quat::identity(); n]);
    let mut seen = vec![false; n];
    let mut count = 0usize;
    let mut t_cur = f64::NAN;
    for (k, rec) in reader.records().enumerate() {
        let row = k + 2;
        let rec = rec.map_err(|e| format!("{}: row {row}: {e}", path.display()))?;
        let num = |c: usize| -> Result<f64, String> {
            rec.get(col[c])
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{}: row {row}: {} is not a finite number", path.display(), want[c]))
        };
        let t = num(0)?;
        if t != t_cur {
            if count != 0 && count != n {
                return Err(format!("{}: t = {t_cur} s has {count} of the {n} vehicles", path.display()));
            }
            if t < t_cur {
                return Err(format!("{}: row {row}: time goes back from {t_cur} s to {t} s", path.display()));
            }
            t_cur = t;
            count = 0;
            seen.iter_mut().for_each(|s| *s = false);
        }
        let id = rec.get(col[1]).unwrap_or("");
        let i = *index.get(id).ok_or_else(|| {
            format!("{}: row {row}: vehicle \"{id}\" is not in the scenario {}", path.display(), s.source.display())
        })?;
        if seen[i] {
            return Err(format!("{}: row {row}: vehicle {id} twice at t = {t} s", path.display()));
        }
        seen[i] = true;
        x[i] = Vec3::new(num(2)?, num(3)?, num(4)?);
        let raw = nalgebra::Quaternion::new(num(5)?, num(6)?, num(7)?, num(8)?);
        if raw.norm() < 1e-6 {
            return Err(format!("{}: row {row}: the attitude quaternion is zero", path.display()));
        }
        q[i] = Quat::new_normalize(raw);
        count += 1;
        if count == n {
            video.observe(t, &x, &q);
            progress(t);
            if video.stopped() || interrupt.load(std::sync::atomic::Ordering::Relaxed) {
                // Ctrl-C: the frames so far still make a complete video.
                break;
            }
        }
    }
    if count != 0 && count != n {
        return Err(format!("{}: the last time has {count} of the {n} vehicles", path.display()));
    }
    if t_cur.is_nan() {
        return Err(format!("{}: no rows", path.display()));
    }
    video.finish().map_err(|e| e.to_string())
}
