//! Videos (feature `render`): live during `shoal run --video/--frames`, and `shoal render` of a
//! recorded run. Without the feature, asking for either is bad input.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use shoal::Scenario;

use super::args::{RenderArgs, VideoArgs};

/// The live video of a run, if one was asked.
pub struct Live {
    #[cfg(feature = "render")]
    feed: Option<shoal::video::VideoFeed>,
    mp4: Option<PathBuf>,
    frames_dir: Option<PathBuf>,
    /// Violations already handed to the video.
    seen: usize,
}

#[cfg(feature = "render")]
fn overrides(a: &VideoArgs) -> shoal::video::Overrides {
    shoal::video::Overrides {
        camera: a.camera.clone(),
        size: a.size.clone(),
        fps: a.fps,
        draft: a.draft,
        speed: a.speed,
    }
}

#[cfg(feature = "render")]
fn print_stats(stats: &shoal_render::video::VideoStats, mp4: Option<&Path>, frames: Option<&Path>) {
    let mut wrote = Vec::new();
    wrote.extend(mp4.map(|p| p.display().to_string()));
    wrote.extend(frames.map(|p| format!("{}/frame_*.png", p.display())));
    println!(
        "video      {} frames in {:.1} s wall ({:.1} fps) on {}, {}: {}",
        stats.frames,
        stats.wall_s,
        stats.frames as f64 / stats.wall_s.max(1e-9),
        stats.adapter,
        stats.antialias.as_str(),
        wrote.join(", ")
    );
    if stats.encoder_signalled {
        println!("video      ffmpeg was stopped by a signal and closed the MP4 with the frames it had");
    }
}

impl Live {
    /// Starts the video the flags ask for into the run directory `out` (none asked: nothing
    /// runs); a bad option, a missing adapter or ffmpeg is an error before the run starts.
    pub fn start(s: &Scenario, out: &Path, mp4: bool, frames: bool, look: &VideoArgs) -> anyhow::Result<Self> {
        let (mp4, frames_dir) = (mp4.then(|| out.join("video.mp4")), frames.then(|| out.join("frames")));
        if mp4.is_none() && frames_dir.is_none() {
            return Ok(Self {
                #[cfg(feature = "render")]
                feed: None,
                mp4,
                frames_dir,
                seen: 0,
            });
        }
        #[cfg(feature = "render")]
        {
            let (settings, fps, quality) = shoal::video::settings(s, &overrides(look))?;
            let output = shoal_render::video::Output { mp4: mp4.clone(), frames_dir: frames_dir.clone(), fps, quality };
            let feed = shoal::video::VideoFeed::start(s, settings, output)?;
            Ok(Self { feed: Some(feed), mp4, frames_dir, seen: 0 })
        }
        #[cfg(not(feature = "render"))]
        {
            let _ = (s, look);
            anyhow::bail!("--video/--frames: this shoal was built without the \"render\" feature")
        }
    }

    /// Whether a video is being made.
    pub fn wanted(&self) -> bool {
        self.mp4.is_some() || self.frames_dir.is_some()
    }

    /// The fleet at one step: its new violations (flashed from their time), then its poses.
    pub fn observe(&mut self, s: &Scenario, o: &shoal::sim::Observation<'_>) {
        #[cfg(feature = "render")]
        if let Some(v) = self.feed.as_mut() {
            for x in o.violations.get(self.seen..).unwrap_or_default() {
                v.event(shoal::video::event(s, x.t, &x.vehicle, &x.other, x.kind.as_str()));
            }
            self.seen = o.violations.len();
            v.observe(o.t, o.x, o.q);
        }
        #[cfg(not(feature = "render"))]
        let _ = (s, o);
    }

    /// Waits for the last frames; says what was written unless `quiet`; the error if the video
    /// failed.
    pub fn finish(self, quiet: bool) -> anyhow::Result<()> {
        #[cfg(feature = "render")]
        if let Some(feed) = self.feed {
            let stats = feed.finish()?;
            if !quiet {
                print_stats(&stats, self.mp4.as_deref(), self.frames_dir.as_deref());
            }
        }
        #[cfg(not(feature = "render"))]
        let _ = quiet;
        Ok(())
    }
}

/// `shoal render RUN_DIR`.
#[cfg(feature = "render")]
pub fn render(a: RenderArgs, interrupt: Arc<AtomicBool>) -> anyhow::Result<u8> {
    use std::sync::atomic::Ordering;

    use super::{EXIT_INTERRUPTED, EXIT_PASS, bad_input};

    let dir = &a.run_dir;
    let (s, summary) = match shoal::scenario_of_run(dir) {
        Ok(x) => x,
        Err(e) => return Ok(bad_input(e)),
    };
    let (settings, fps, quality) = match shoal::video::settings(&s, &overrides(&a.look)) {
        Ok(x) => x,
        Err(e) => return Ok(bad_input(e)),
    };
    let mp4 = (!a.no_mp4).then(|| a.out.clone().unwrap_or_else(|| dir.join("video.mp4")));
    let frames_dir = a.frames.then(|| dir.join("frames"));
    let output = shoal_render::video::Output { mp4: mp4.clone(), frames_dir: frames_dir.clone(), fps, quality };
    let duration = summary["duration_s"].as_f64().unwrap_or(s.duration);
    let mut progress = super::progress::Progress::named("render", duration, !a.quiet);
    let mut cb = |t: f64| progress.update(t);
    let r = shoal::video::render_run(dir, &s, settings, output, &mut cb, &interrupt);
    progress.finish();
    match r {
        Ok(stats) => {
            if !a.quiet {
                print_stats(&stats, mp4.as_deref(), frames_dir.as_deref());
            }
            Ok(if interrupt.load(Ordering::Relaxed) { EXIT_INTERRUPTED } else { EXIT_PASS })
        }
        Err(e) => Ok(bad_input(e)),
    }
}

/// `shoal render RUN_DIR` without the feature.
#[cfg(not(feature = "render"))]
pub fn render(_: RenderArgs, _: Arc<AtomicBool>) -> anyhow::Result<u8> {
    Ok(super::bad_input("render: this shoal was built without the \"render\" feature"))
}
