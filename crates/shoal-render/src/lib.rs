//! Headless rendering of shoal runs with wgpu: a seabed grid tinted by its depth, each obstacle's
//! collision zone as a solid sphere inside its reaction zone's translucent shell, each vehicle's
//! hull in its attitude with its own colour and a white heading mark, fading trails, formation
//! targets, depth drop lines and a time/vehicle legend. It sees snapshots only (poses and
//! shapes), never a physics engine, so it renders a run live or from its recording.
//!
//! [`Renderer`] draws frames and reads them back (a ring of staging buffers keeps the GPU a frame
//! ahead of the read-back); [`video`] runs it on its own thread beside an encoder thread (PNG
//! files, or H.264 through an `ffmpeg` child process) and [`FrameClock`] picks the frames on
//! simulated time. Each primitive (seabed, meshes, lines, shells, legend) is its own renderer
//! on a shared context.

pub mod camera;
mod clock;
mod context;
mod globals;
mod mesh;
mod palette;
mod primitive;
mod readback;
mod renderer;
mod scene;
mod target;
mod text;
mod types;
pub mod video;

pub use camera::{Camera, Pose, View};
pub use clock::FrameClock;
pub use palette::{OBSTACLE_COLOUR, vehicle_colour};
pub use renderer::Renderer;
pub use text::FontError;
pub use types::{Antialias, Event, Frame, GpuError, Look, ObstacleLook, RenderError, Settings, Snapshot, VehicleLook};
