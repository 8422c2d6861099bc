//! Frames to files: a render thread draws (keeping a ring of read-backs in flight) and an encoder
//! thread writes PNG files and/or feeds raw RGBA frames to an `ffmpeg` child process that encodes
//! H.264 (yuv420p) into an MP4. The simulation (or the recording's reader) is the third party:
//! all three run at once.

use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::Instant;

use crate::{Frame, Look, RenderError, Renderer, Settings, Snapshot};

/// How much effort goes into each frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Quality {
    /// 4× MSAA, and x264 "veryfast" at CRF 20.
    #[default]
    High,
    /// One sample per pixel, and x264 "ultrafast" at CRF 23: about 2.7× the frame rate on
    /// lavapipe (BENCHMARKS.md).
    Draft,
}

impl Quality {
    /// The anti-aliasing it draws with.
    pub fn antialias(self) -> crate::Antialias {
        match self {
            Quality::High => crate::Antialias::Msaa4,
            Quality::Draft => crate::Antialias::Off,
        }
    }

    /// x264's speed preset and constant rate factor (lower is better; 18–23 is the usual range).
    pub fn x264(self) -> (&'static str, u32) {
        match self {
            Quality::High => ("veryfast", 20),
            Quality::Draft => ("ultrafast", 23),
        }
    }
}

/// Where the frames go.
#[derive(Debug, Clone, Default)]
pub struct Output {
    /// An MP4 file (H.264, yuv420p), encoded by `ffmpeg`.
    pub mp4: Option<PathBuf>,
    /// A directory for `frame_000000.png`, ….
    pub frames_dir: Option<PathBuf>,
    /// Frames per second of the video.
    pub fps: f64,
    /// The encoder's effort.
    pub quality: Quality,
}

/// What a finished video wrote.
#[derive(Debug, Clone)]
pub struct VideoStats {
    /// Frames written.
    pub frames: u64,
    /// The adapter that drew them.
    pub adapter: String,
    /// The anti-aliasing used.
    pub antialias: crate::Antialias,
    /// Wall time from start to finish, s.
    pub wall_s: f64,
    /// ffmpeg was stopped by a signal of its own (a scheduler signals every process of a job,
    /// not only shoal) and closed the MP4 with the frames it had: the file was kept, shorter.
    pub encoder_signalled: bool,
}

/// A video being made.
pub struct Video {
    /// Set by `finish`: the encoder may complete the file (unless the renderer failed). A video
    /// dropped without `finish` is abandoned and its unfinished file removed.
    keep: Arc<AtomicBool>,
    tx: Option<SyncSender<Msg>>,
    render: Option<JoinHandle<Result<(), RenderError>>>,
    write: Option<JoinHandle<Result<(u64, bool), RenderError>>>,
    adapter: String,
    antialias: crate::Antialias,
    started: Instant,
}

/// Writes one frame as an RGBA PNG (fast compression).
pub fn write_png(path: &Path, frame: &Frame) -> Result<(), RenderError> {
    let io = |source| RenderError::Io { path: path.to_path_buf(), source };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = png::Encoder::new(BufWriter::new(file), frame.width, frame.height);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut w = enc.write_header().map_err(|e| io(std::io::Error::other(e)))?;
    w.write_image_data(&frame.rgba).map_err(|e| io(std::io::Error::other(e)))?;
    w.finish().map_err(|e| io(std::io::Error::other(e)))
}

/// An `ffmpeg` encoding raw RGBA frames from its stdin.
/// It writes `<path>.part` and renames it to `path` only once the file is complete, so a video
/// that fails (or is abandoned) never replaces a good one.
struct Ffmpeg {
    child: Child,
    stdin: Option<ChildStdin>,
    stderr: Option<JoinHandle<String>>,
    path: PathBuf,
    part: PathBuf,
    /// ffmpeg closed a complete file itself, after a signal: `finish` keeps it, `abandon`
    /// removes it, as for a file closed at the end of the frames.
    closed: bool,
}

/// ffmpeg's exit code after it handled SIGINT, SIGTERM or SIGHUP (it then writes the file's
/// index and closes it).
const FFMPEG_SIGNALLED: i32 = 255;

/// Whether the MP4 at `path` is complete: its `ftyp` box first and its index (`moov`) the box
/// right after it, where `+faststart` moves it once the file is closed.
fn mp4_complete(path: &Path) -> bool {
    let Ok(mut f) = std::fs::File::open(path) else { return false };
    let mut head = [0u8; 8];
    if f.read_exact(&mut head).is_err() || &head[4..] != b"ftyp" {
        return false;
    }
    let size = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
    let mut next = [0u8; 8];
    size >= 8
        && std::io::Seek::seek(&mut f, std::io::SeekFrom::Start(u64::from(size))).is_ok()
        && f.read_exact(&mut next).is_ok()
        && &next[4..] == b"moov"
}

/// ffmpeg could not be started: not there, or another reason.
fn ffmpeg_error(e: std::io::Error) -> RenderError {
    if e.kind() == std::io::ErrorKind::NotFound {
        RenderError::NoFfmpeg(e)
    } else {
        RenderError::Start { what: "ffmpeg", source: e }
    }
}

/// Whether this ffmpeg has the H.264 encoder (a build without libx264 would fail only at the
/// first frame, after the simulation has started).
fn check_encoder() -> Result<(), RenderError> {
    let out = Command::new("ffmpeg")
        .args(["-hide_banner", "-encoders"])
        .stdin(Stdio::null())
        .output()
        .map_err(ffmpeg_error)?;
    if String::from_utf8_lossy(&out.stdout).lines().any(|l| l.split_whitespace().nth(1) == Some("libx264")) {
        Ok(())
    } else {
        Err(RenderError::Encoder("this ffmpeg has no libx264 encoder (Debian's ffmpeg package has it)".into()))
    }
}

impl Ffmpeg {
    fn spawn(path: &Path, width: u32, height: u32, fps: f64, quality: Quality) -> Result<Self, RenderError> {
        check_encoder()?;
        let mut part = path.as_os_str().to_owned();
        part.push(".part");
        let part = PathBuf::from(part);
        // Writable? (ffmpeg would say so only at the first frame.)
        std::fs::File::create(&part).map_err(|source| RenderError::Io { path: part.clone(), source })?;
        let (preset, crf) = quality.x264();
        let mut cmd = Command::new("ffmpeg");
        cmd.args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba"])
            .args(["-video_size", &format!("{width}x{height}"), "-framerate", &format!("{fps}")])
            .args(["-i", "pipe:0", "-an", "-c:v", "libx264", "-preset", preset, "-crf", &crf.to_string()])
            // sRGB frames, tagged and converted as BT.709 (what players assume for HD).
            .args(["-vf", "scale=out_color_matrix=bt709:out_range=tv", "-pix_fmt", "yuv420p"])
            .args(["-colorspace", "bt709", "-color_primaries", "bt709", "-color_trc", "bt709"])
            .args(["-movflags", "+faststart", "-f", "mp4"])
            .arg(&part)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        // Its own process group: Ctrl-C stops the run, which then closes the video properly,
        // instead of killing the encoder mid-file.
        #[cfg(unix)]
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        let mut child = cmd.spawn().map_err(ffmpeg_error)?;
        let stdin = child.stdin.take();
        let stderr = child.stderr.take().map(|mut s| {
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = s.read_to_string(&mut text);
                text
            })
        });
        Ok(Self { child, stdin, stderr, path: path.to_path_buf(), part, closed: false })
    }

    /// Hands ffmpeg a frame. Ok(false): ffmpeg had been stopped by a signal and closed a
    /// complete file, which `finish` keeps; no more frames go to it.
    fn write(&mut self, frame: &Frame) -> Result<bool, RenderError> {
        let r = match self.stdin.as_mut() {
            Some(s) => s.write_all(&frame.rgba),
            None => Ok(()),
        };
        let Err(e) = r else { return Ok(true) };
        self.stdin = None;
        let status = self.child.wait().ok();
        if status.and_then(|s| s.code()) == Some(FFMPEG_SIGNALLED) && mp4_complete(&self.part) {
            self.closed = true;
            return Ok(false);
        }
        Err(self.failure(&format!("ffmpeg stopped taking frames ({e})")))
    }

    /// The encoder's own words, after it has exited.
    fn failure(&mut self, what: &str) -> RenderError {
        self.stdin = None;
        let status = self.child.wait().ok();
        let said = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        RenderError::Encoder(format!(
            "{what} while writing {}{}: {}",
            self.path.display(),
            status.map(|s| format!(" ({s})")).unwrap_or_default(),
            said.trim()
        ))
    }

    fn finish(mut self) -> Result<(), RenderError> {
        if self.closed {
            return std::fs::rename(&self.part, &self.path)
                .map_err(|source| RenderError::Io { path: self.path.clone(), source });
        }
        self.stdin = None;
        match self.child.wait() {
            // Closed at the end of the frames, or (stopped by a signal as the frames ended) by
            // itself with a complete file.
            Ok(s) if s.success() || (s.code() == Some(FFMPEG_SIGNALLED) && mp4_complete(&self.part)) => {
                std::fs::rename(&self.part, &self.path)
                    .map_err(|source| RenderError::Io { path: self.path.clone(), source })
            }
            _ => {
                let e = self.failure("ffmpeg failed");
                let _ = std::fs::remove_file(&self.part);
                Err(e)
            }
        }
    }

    /// Stops the encoder and removes its unfinished file.
    fn abandon(mut self) {
        if self.closed {
            let _ = std::fs::remove_file(&self.part);
            return;
        }
        self.stdin = None;
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.part);
    }
}

/// `keep`: set by `Video::finish`; `failed`: set by the render thread before it stops sending.
fn writer(
    rx: Receiver<Frame>,
    out: Output,
    mut ffmpeg: Option<Ffmpeg>,
    keep: Arc<AtomicBool>,
    failed: Arc<AtomicBool>,
) -> Result<(u64, bool), RenderError> {
    let mut n = 0;
    let mut signalled = false;
    let written = || -> Result<(), RenderError> {
        for frame in rx {
            if let Some(dir) = &out.frames_dir {
                write_png(&dir.join(format!("frame_{:06}.png", frame.index)), &frame)?;
            }
            if signalled {
                // ffmpeg closed the file after a signal: the frames it took are the video, and
                // the rest are drained until the video ends (finished or abandoned).
                continue;
            }
            if let Some(f) = ffmpeg.as_mut()
                && !f.write(&frame)?
            {
                signalled = true;
                continue;
            }
            n += 1;
        }
        Ok(())
    };
    let r = written();
    match ffmpeg {
        Some(f) if r.is_ok() && keep.load(Ordering::SeqCst) && !failed.load(Ordering::SeqCst) => f.finish()?,
        Some(f) => f.abandon(),
        None => {}
    }
    r.map(|_| (n, signalled))
}

/// What the render thread is handed, in order: frames' snapshots, and events as they happen.
enum Msg {
    Snap(Snapshot),
    Event(crate::Event),
}

fn render(rx: Receiver<Msg>, mut r: Renderer, tx: &SyncSender<Frame>) -> Result<(), RenderError> {
    for msg in rx {
        let snap = match msg {
            Msg::Snap(s) => s,
            Msg::Event(e) => {
                r.add_event(e);
                continue;
            }
        };
        if let Some(frame) = r.draw(&snap)?
            && tx.send(frame).is_err()
        {
            // The writer failed; its error is the one to report.
            return Ok(());
        }
    }
    for frame in r.finish()? {
        if tx.send(frame).is_err() {
            return Ok(());
        }
    }
    Ok(())
}

impl Video {
    /// Opens the adapter and the outputs (an error here means nothing was started) and starts the
    /// render and encoder threads.
    pub fn start(look: Look, settings: Settings, out: Output) -> Result<Self, RenderError> {
        Self::with_renderer(Renderer::new(look, settings)?, out)
    }

    /// As [`Video::start`], with a renderer already made (and perhaps advanced with
    /// [`Renderer::skip`]).
    pub fn with_renderer(renderer: Renderer, out: Output) -> Result<Self, RenderError> {
        let settings = *renderer.settings();
        if out.mp4.is_none() && out.frames_dir.is_none() {
            return Err(RenderError::Settings("a video needs an MP4 file or a frames directory".into()));
        }
        if out.mp4.is_some() && (settings.width % 2 == 1 || settings.height % 2 == 1) {
            return Err(RenderError::Settings(format!(
                "a {}×{} frame: H.264 in yuv420p needs an even width and height",
                settings.width, settings.height
            )));
        }
        if !(out.fps > 0.0 && out.fps.is_finite()) {
            return Err(RenderError::Settings(format!("{} frames per second: must be > 0", out.fps)));
        }
        if let Some(dir) = &out.frames_dir {
            let io = |source| RenderError::Io { path: dir.clone(), source };
            std::fs::create_dir_all(dir).map_err(io)?;
            // A shorter video must not leave a longer one's last frames behind.
            for e in std::fs::read_dir(dir).map_err(io)?.flatten() {
                let name = e.file_name();
                let name = name.to_string_lossy();
                if name.starts_with("frame_") && name.ends_with(".png") {
                    std::fs::remove_file(e.path()).map_err(|source| RenderError::Io { path: e.path(), source })?;
                }
            }
        }
        let ffmpeg = match &out.mp4 {
            Some(p) => {
                if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(d).map_err(|source| RenderError::Io { path: d.to_path_buf(), source })?;
                }
                Some(Ffmpeg::spawn(p, settings.width, settings.height, out.fps, out.quality)?)
            }
            None => None,
        };
        let adapter = renderer.adapter().to_string();
        let antialias = renderer.antialias();
        let (snap_tx, snap_rx) = sync_channel::<Msg>(4);
        let (frame_tx, frame_rx) = sync_channel::<Frame>(4);
        let keep = Arc::new(AtomicBool::new(false));
        let failed = Arc::new(AtomicBool::new(false));
        let (finalise, veto) = (keep.clone(), failed.clone());
        let write = std::thread::Builder::new()
            .name("shoal-encode".into())
            .spawn(move || writer(frame_rx, out, ffmpeg, finalise, failed))
            .map_err(|source| RenderError::Start { what: "the encoder thread", source })?;
        let render = std::thread::Builder::new()
            .name("shoal-render".into())
            .spawn(move || {
                let r = render(snap_rx, renderer, &frame_tx);
                if r.is_err() {
                    // Before the writer sees the end of the frames: no file from a failed render.
                    veto.store(true, Ordering::SeqCst);
                }
                drop(frame_tx);
                r
            })
            .map_err(|source| RenderError::Start { what: "the render thread", source })?;
        Ok(Self {
            keep,
            tx: Some(snap_tx),
            render: Some(render),
            write: Some(write),
            adapter,
            antialias,
            started: Instant::now(),
        })
    }

    /// The adapter drawing the frames.
    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    /// Hands a frame's snapshot to the renderer (waits while it is four frames behind). False
    /// means the video has failed and took nothing: the reason comes from [`Video::finish`].
    pub fn push(&mut self, snap: Snapshot) -> bool {
        self.tx.as_ref().is_some_and(|tx| tx.send(Msg::Snap(snap)).is_ok())
    }

    /// Something that happened (a violation found while the run goes): flashed and counted
    /// from the next frame at or after its time. False as for [`Video::push`].
    pub fn event(&mut self, e: crate::Event) -> bool {
        self.tx.as_ref().is_some_and(|tx| tx.send(Msg::Event(e)).is_ok())
    }

    /// Waits for every frame to be written and the encoder to close the file.
    pub fn finish(mut self) -> Result<VideoStats, RenderError> {
        self.keep.store(true, Ordering::SeqCst);
        let (rendered, written) = self.join();
        // The renderer's error first: a writer that lost its frames says less.
        rendered?;
        let (frames, encoder_signalled) = written?;
        Ok(VideoStats {
            frames,
            encoder_signalled,
            adapter: self.adapter.clone(),
            antialias: self.antialias,
            wall_s: self.started.elapsed().as_secs_f64(),
        })
    }

    /// Ends the frames and waits for both threads (once; later calls find nothing to join).
    fn join(&mut self) -> (Result<(), RenderError>, Result<(u64, bool), RenderError>) {
        self.tx = None;
        let rendered = match self.render.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(RenderError::Device("the render thread panicked".into())),
            None => Ok(()),
        };
        let written = match self.write.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(RenderError::Encoder("the encoder thread panicked".into())),
            None => Ok((0, false)),
        };
        (rendered, written)
    }
}

impl Drop for Video {
    /// A video not finished (an error elsewhere, say) is abandoned: the threads are stopped and
    /// the unfinished MP4 removed; a previous good file at the same path stays.
    fn drop(&mut self) {
        let _ = self.join();
    }
}
