//! The public types: what a scene holds ([`Look`]), how it is drawn ([`Settings`]), the fleet at
//! one time ([`Snapshot`]), a read-back [`Frame`], and why drawing failed ([`RenderError`]).

use shoal_core::{HullShape, Quat, Vec3};

use crate::camera::Camera;
use crate::text::FontError;

/// Why a frame could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU and no software adapter.
    #[error(
        "no GPU or software graphics adapter ({0}); on Debian/Ubuntu install the software Vulkan driver: apt-get install mesa-vulkan-drivers"
    )]
    NoAdapter(#[source] wgpu::RequestAdapterError),
    /// The device or a frame failed (a message of our own).
    #[error("the graphics device failed: {0}")]
    Device(String),
    /// A wgpu call failed (its error is the source).
    #[error("the graphics device failed: {0}")]
    Gpu(#[from] GpuError),
    /// The legend's font could not be read.
    #[error(transparent)]
    Font(#[from] FontError),
    /// The settings cannot be rendered.
    #[error("{0}")]
    Settings(String),
    /// `ffmpeg` is missing or failed (a message of our own, with what ffmpeg said).
    #[error("{0}")]
    Encoder(String),
    /// `ffmpeg` is not on PATH.
    #[error(
        "ffmpeg was not found on PATH ({0}); it encodes the MP4 (Debian/Ubuntu: apt-get install ffmpeg), or ask for PNG frames only"
    )]
    NoFfmpeg(#[source] std::io::Error),
    /// A process or thread could not be started.
    #[error("cannot start {what}: {source}")]
    Start {
        /// What: "ffmpeg", "the encoder thread", "the render thread".
        what: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Writing a frame or the video failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// What wgpu said when the graphics device failed.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// The adapter refused the device.
    #[error(transparent)]
    RequestDevice(#[from] wgpu::RequestDeviceError),
    /// Waiting for a submission failed.
    #[error(transparent)]
    Poll(#[from] wgpu::PollError),
    /// A read-back buffer could not be mapped.
    #[error("read-back: {0}")]
    ReadBack(#[source] wgpu::BufferAsyncError),
    /// A mapped read-back buffer could not be viewed.
    #[error(transparent)]
    MappedRange(#[from] wgpu::MapRangeError),
    /// An error wgpu reported on its own (validation, memory), returned by the next frame.
    #[error(transparent)]
    Uncaptured(#[from] wgpu::Error),
}

/// A vehicle as drawn.
#[derive(Debug, Clone)]
pub struct VehicleLook {
    /// Its id (the legend).
    pub name: String,
    /// Its hull, body frame (x forward).
    pub hull: HullShape,
    /// Its formation offset δ_i, m: its target is the fleet's consensus point plus this.
    pub offset: Vec3,
    /// Draw it facing where it goes, not in its attitude (a plant without attitudes, such as the
    /// ideal one; point vehicles always face their motion).
    pub face_motion: bool,
}

/// An obstacle as drawn.
#[derive(Debug, Clone, Copy)]
pub struct ObstacleLook {
    /// Centre, m.
    pub centre: Vec3,
    /// Collision-zone radius r, m (a solid sphere).
    pub collision_radius: f64,
    /// Reaction-zone radius R, m (a translucent shell).
    pub reaction_radius: f64,
    /// Simulated time it appears, s.
    pub appear_at: f64,
}

/// What a scene holds, fixed for a run.
#[derive(Debug, Clone)]
pub struct Look {
    /// The legend's first line (e.g. the scenario's name and plant).
    pub title: String,
    /// Vehicles in scenario order.
    pub vehicles: Vec<VehicleLook>,
    /// Obstacles.
    pub obstacles: Vec<ObstacleLook>,
    /// Where the vehicles start, m (frames the first view and places the seabed).
    pub start: Vec<Vec3>,
    /// What happened in the run (its violations), in time order: each is flashed on its
    /// vehicles and obstacle from its time and counted in the overlay.
    pub events: Vec<Event>,
    /// The run's verdict, when it is known before the video is drawn (a recorded run).
    pub verdict: Option<String>,
}

/// A violation as the video shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Simulated time, s.
    pub t: f64,
    /// The vehicles involved (indices in the look).
    pub vehicles: Vec<usize>,
    /// The obstacle involved (index in the look), if any.
    pub obstacle: Option<usize>,
    /// What the overlay says, e.g. "auv1 x obstacle-3 (hull)".
    pub label: String,
}

/// How frames are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// The camera.
    pub camera: Camera,
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    /// Trail length, s of simulated time (0: no trails).
    pub trail_s: f64,
    /// How edges are smoothed.
    pub antialias: Antialias,
    /// Simulated seconds per second of video (1: real time; 10: a time-lapse), for the overlay
    /// and the length of a flash. The frames' times are the frame clock's.
    pub speed: f64,
}

/// How edges are smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Antialias {
    /// Four samples per pixel (none where the adapter cannot). On lavapipe it makes a frame
    /// about 3.4× slower than `Off` (BENCHMARKS.md).
    Msaa4,
    /// One sample per pixel.
    Off,
}

impl Antialias {
    /// Its name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Antialias::Msaa4 => "4x MSAA",
            Antialias::Off => "no anti-aliasing",
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            camera: Camera::Orbit { period_s: 120.0 },
            fov_deg: 50.0,
            trail_s: 30.0,
            antialias: Antialias::Msaa4,
            speed: 1.0,
        }
    }
}

/// The fleet at one simulated time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time, s.
    pub t: f64,
    /// Reference-point positions, m, in scenario order.
    pub positions: Vec<Vec3>,
    /// Attitudes, body to world.
    pub attitudes: Vec<Quat>,
}

/// One read-back frame: RGBA, 8 bits per channel, sRGB, rows top to bottom, no padding.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Frame number, from 0, in drawing order.
    pub index: u64,
    /// Simulated time shown, s.
    pub t: f64,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The pixels.
    pub rgba: Vec<u8>,
}

impl Frame {
    /// The RGBA value at pixel (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let k = 4 * (y as usize * self.width as usize + x as usize);
        [self.rgba[k], self.rgba[k + 1], self.rgba[k + 2], self.rgba[k + 3]]
    }
}

/// Why `look` cannot be drawn with `s`, if it cannot.
pub(crate) fn check_settings(look: &Look, s: &Settings) -> Result<(), RenderError> {
    if s.width < 16 || s.height < 16 || s.width > 8192 || s.height > 8192 {
        return Err(RenderError::Settings(format!("a {}×{} frame: each side must be 16..=8192 px", s.width, s.height)));
    }
    if !(s.fov_deg > 0.0 && s.fov_deg < 170.0) {
        return Err(RenderError::Settings(format!("field of view {} degrees: must be within (0, 170)", s.fov_deg)));
    }
    if !(s.trail_s >= 0.0 && s.trail_s.is_finite()) {
        return Err(RenderError::Settings(format!("trail {} s: must be >= 0", s.trail_s)));
    }
    if look.start.len() != look.vehicles.len() {
        return Err(RenderError::Settings("one start position per vehicle".into()));
    }
    match s.camera {
        Camera::Follow { vehicle } if vehicle >= look.vehicles.len() => {
            Err(RenderError::Settings(format!("the follow camera's vehicle {vehicle} does not exist")))
        }
        Camera::Orbit { period_s } if !(period_s > 0.0 && period_s.is_finite()) => {
            Err(RenderError::Settings(format!("orbit period {period_s} s: must be > 0")))
        }
        _ => Ok(()),
    }
}
