//! The `shoal` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use shoal::scenario::PlantKind;
use shoal::{RunOptions, Scenario, Summary, Verdict};

/// Exit code of a run that passed.
const EXIT_PASS: u8 = 0;
/// Exit code of a violation or a failed assertion.
const EXIT_FAIL: u8 = 1;
/// Exit code of bad input (a scenario, model or argument that was rejected).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run interrupted by Ctrl-C (128 + SIGINT, as shells report it).
const EXIT_INTERRUPTED: u8 = 130;

#[derive(Parser)]
#[command(
    name = "shoal",
    version,
    about = "Co-simulator for AUV fleets running a consensus law with obstacle avoidance"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum PlantArg {
    /// Exact single-integrator kinematics (the paper's model).
    Ideal,
    /// Rigid bodies with hydrodynamics and thrusters under a PD autopilot.
    Rigid,
}

impl PlantArg {
    fn kind(self) -> PlantKind {
        match self {
            PlantArg::Ideal => PlantKind::Ideal,
            PlantArg::Rigid => PlantKind::Rigid,
        }
    }
}

/// External control over the shared-memory bridge.
#[derive(clap::Args, Default)]
struct BridgeArgs {
    /// Fly vehicles with an external controller: `external` (the scenario's `[bridge]
    /// external`, default every driven vehicle) or `external:auv1,auv2`.
    #[arg(long, value_name = "external[:IDS]")]
    controller: Option<String>,
    /// Each control tick waits for the command stamped with it (the default).
    #[arg(long, conflicts_with = "free")]
    lockstep: bool,
    /// Each control tick takes the newest command and records its age.
    #[arg(long)]
    free: bool,
    /// How long a lockstep tick waits for its command, ms (overrides the scenario).
    #[arg(long)]
    timeout_ms: Option<f64>,
    /// The run id (the iceoryx2 prefix of its services; default: a fresh one, printed).
    #[arg(long)]
    run_id: Option<String>,
}

/// How a video is drawn (each overrides the scenario's `[video]`).
#[derive(clap::Args, Default, Clone)]
struct VideoArgs {
    /// Camera: orbit, follow (the first vehicle) or follow:ID.
    #[arg(long, value_name = "orbit|follow[:ID]")]
    camera: Option<String>,
    /// Frame size, e.g. 1920x1080 (default 1280x720).
    #[arg(long, value_name = "WIDTHxHEIGHT")]
    size: Option<String>,
    /// Frames per second of simulated time (default 30).
    #[arg(long)]
    fps: Option<f64>,
    /// Draft quality: no anti-aliasing and the fastest encoder (about 2.7× faster on lavapipe).
    #[arg(long)]
    draft: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario and write its run directory (summary.json, trajectory.csv).
    Run {
        /// Scenario file (default: the built-in flagship, five BlueROV2 Heavy in the paper's 5.2).
        scenario: Option<PathBuf>,
        /// Plant that moves the vehicles (overrides the scenario).
        #[arg(long, value_enum)]
        plant: Option<PlantArg>,
        /// Run directory (default: runs/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Seed of the random streams (overrides the scenario).
        #[arg(long)]
        seed: Option<u64>,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
        #[command(flatten)]
        bridge: BridgeArgs,
        /// Render the run as it goes into RUN_DIR/video.mp4 (H.264; needs ffmpeg and a GPU or
        /// lavapipe).
        #[arg(long)]
        video: bool,
        /// Render the run as it goes into PNG files, RUN_DIR/frames/frame_000000.png, ….
        #[arg(long)]
        frames: bool,
        #[command(flatten)]
        look: VideoArgs,
    },
    /// Render a recorded run directory into a video (RUN_DIR/video.mp4) and/or PNG frames.
    Render {
        /// The run directory (summary.json, trajectory.csv).
        run_dir: PathBuf,
        /// The MP4 file (default RUN_DIR/video.mp4).
        #[arg(long, short)]
        out: Option<PathBuf>,
        /// Also write PNG frames into RUN_DIR/frames.
        #[arg(long)]
        frames: bool,
        /// No MP4 (with --frames: PNG frames only; needs no ffmpeg).
        #[arg(long, requires = "frames")]
        no_mp4: bool,
        #[command(flatten)]
        look: VideoArgs,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run scenarios headless and report pass/fail (exit 0 pass, 1 a violation, 2 bad input).
    Check {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Also write a JUnit XML report here.
        #[arg(long)]
        junit: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run a scenario over a grid of parameter values × seeds, in parallel; one CSV row per run.
    Sweep {
        /// Scenario file.
        scenario: PathBuf,
        /// A grid axis: a key of the scenario file and its values (repeat for more axes; the
        /// last varies fastest), e.g. `--param comms.period-s=0.5,2,8`.
        #[arg(long = "param", value_name = "KEY=V1,V2,…", required = true)]
        params: Vec<String>,
        /// A fixed override for every run, e.g. `--set comms.model='"acoustic"'`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Seeds per grid point (seed0, seed0 + 1, …).
        #[arg(long, default_value_t = 1)]
        seeds: u64,
        /// The first seed.
        #[arg(long, default_value_t = 0)]
        seed0: u64,
        /// CSV file (default: runs/<scenario name>-sweep.csv).
        #[arg(long, short)]
        out: Option<PathBuf>,
        /// Parallel runs (default: the cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Also draw the time to consensus and the smallest hull clearance against the (single,
        /// numeric) axis into this SVG file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// No progress bar and no table.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Draw the figures of a run directory (or a `shoal compare` directory, overlaid) as SVG.
    Plot {
        /// The run directory (summary.json, trajectory.csv) or compare directory.
        run_dir: PathBuf,
        /// Where the figures go (default: RUN_DIR/figures).
        #[arg(long, short)]
        out: Option<PathBuf>,
    },
    /// Run a scenario on both plants from the same initial state and compare (compare.json).
    Compare {
        /// Scenario file (default: the built-in flagship).
        scenario: Option<PathBuf>,
        /// Run directory (default: runs/<scenario name>-compare): ideal/, rigid/, compare.json.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Seed of the random streams (overrides the scenario).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Check scenario files without running them (exit 0 valid, 2 invalid).
    Validate {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
    /// Print the JSON Schema of the scenario format (or of the vehicle-model format).
    Schema {
        /// The model-file schema instead.
        #[arg(long)]
        model: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupt.clone();
        // A second Ctrl-C ends the process at once; the last summary checkpoint remains.
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                std::process::exit(EXIT_INTERRUPTED as i32);
            }
        });
    }
    let code = match cli.command {
        Command::Run { scenario, plant, out, seed, quiet, bridge, video, frames, look } => {
            let video = VideoAsk { mp4: video, frames, look };
            cmd_run(scenario, plant, out, seed, quiet, bridge, video, interrupt)
        }
        Command::Render { run_dir, out, frames, no_mp4, look, quiet } => {
            cmd_render(&run_dir, out, frames, no_mp4, &look, quiet, interrupt)
        }
        Command::Check { scenarios, junit, quiet } => cmd_check(&scenarios, junit.as_deref(), quiet, interrupt),
        Command::Validate { scenarios } => Ok(cmd_validate(&scenarios)),
        Command::Compare { scenario, out, seed } => cmd_compare(scenario, out, seed),
        Command::Plot { run_dir, out } => {
            let out = out.unwrap_or_else(|| run_dir.join("figures"));
            match shoal::plot::plot(&run_dir, &out) {
                Ok(files) => {
                    println!("{} figures in {}", files.len(), out.display());
                    Ok(EXIT_PASS)
                }
                Err(e) => {
                    eprintln!("{e}");
                    Ok(EXIT_BAD_INPUT)
                }
            }
        }
        Command::Sweep { scenario, params, sets, seeds, seed0, out, jobs, plot, quiet } => {
            cmd_sweep(&scenario, &params, &sets, (seeds, seed0), (out, plot), jobs, quiet, interrupt)
        }
        Command::Schema { model } => {
            print!(
                "{}",
                if model { shoal::scenario::model_schema_json() } else { shoal::scenario::scenario_schema_json() }
            );
            Ok(EXIT_PASS)
        }
    };
    match code {
        Ok(c) => ExitCode::from(c),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

fn load(path: Option<&Path>) -> Result<Scenario, shoal::ScenarioError> {
    match path {
        // Absolute, so that the run directory's summary names a file that `shoal plot` and
        // `shoal render` find from anywhere.
        Some(p) => Scenario::from_file(&std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())),
        None => shoal::builtin_scenario(),
    }
}

/// Shows a progress bar on stderr once a run has taken more than a second of wall time.
struct Progress {
    started: Instant,
    duration: f64,
    bar: Option<ProgressBar>,
    enabled: bool,
    waited: bool,
}

impl Progress {
    fn new(duration: f64, enabled: bool) -> Self {
        Self { started: Instant::now(), duration, bar: None, enabled, waited: false }
    }

    fn update(&mut self, t: f64) {
        if !self.enabled {
            return;
        }
        // Called every step: only the first second reads the clock, and the bar is redrawn only
        // when its permille changes.
        if self.bar.is_none() && !self.waited && self.started.elapsed() > Duration::from_secs(1) {
            self.waited = true;
            let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
            if let Ok(style) = ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {msg}") {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            let pos = (t / self.duration * 1000.0).clamp(0.0, 1000.0) as u64;
            if pos != bar.position() {
                bar.set_position(pos);
                bar.set_message(format!("t = {t:.2} / {:.0} s", self.duration));
            }
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// What `shoal run` is asked to render.
struct VideoAsk {
    mp4: bool,
    frames: bool,
    look: VideoArgs,
}

#[cfg(feature = "render")]
fn overrides(a: &VideoArgs) -> shoal::video::Overrides {
    shoal::video::Overrides { camera: a.camera.clone(), size: a.size.clone(), fps: a.fps, draft: a.draft }
}

#[cfg(feature = "render")]
fn print_video(stats: &shoal_render::video::VideoStats, mp4: Option<&Path>, frames: Option<&Path>) {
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
}

#[cfg(not(feature = "render"))]
fn cmd_render(
    _: &Path,
    _: Option<PathBuf>,
    _: bool,
    _: bool,
    _: &VideoArgs,
    _: bool,
    _: Arc<AtomicBool>,
) -> anyhow::Result<u8> {
    eprintln!("render: this shoal was built without the \"render\" feature");
    Ok(EXIT_BAD_INPUT)
}

#[cfg(feature = "render")]
fn cmd_render(
    dir: &Path,
    out: Option<PathBuf>,
    frames: bool,
    no_mp4: bool,
    look: &VideoArgs,
    quiet: bool,
    interrupt: Arc<AtomicBool>,
) -> anyhow::Result<u8> {
    let (s, summary) = match shoal::scenario_of_run(dir) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{e}");
            return Ok(EXIT_BAD_INPUT);
        }
    };
    let (settings, fps, quality) = match shoal::video::settings(&s, &overrides(look)) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{e}");
            return Ok(EXIT_BAD_INPUT);
        }
    };
    let mp4 = (!no_mp4).then(|| out.unwrap_or_else(|| dir.join("video.mp4")));
    let frames_dir = frames.then(|| dir.join("frames"));
    let output = shoal_render::video::Output { mp4: mp4.clone(), frames_dir: frames_dir.clone(), fps, quality };
    let duration = summary["duration_s"].as_f64().unwrap_or(s.duration);
    let mut progress = Progress::new(duration, !quiet);
    let mut cb = |t: f64| progress.update(t);
    let r = shoal::video::render_run(dir, &s, settings, output, &mut cb, &interrupt);
    progress.finish();
    match r {
        Ok(stats) => {
            if !quiet {
                print_video(&stats, mp4.as_deref(), frames_dir.as_deref());
            }
            Ok(if interrupt.load(Ordering::Relaxed) { EXIT_INTERRUPTED } else { EXIT_PASS })
        }
        Err(e) => {
            eprintln!("{e}");
            Ok(EXIT_BAD_INPUT)
        }
    }
}

fn cmd_run(
    scenario: Option<PathBuf>,
    plant: Option<PlantArg>,
    out: Option<PathBuf>,
    seed: Option<u64>,
    quiet: bool,
    bridge: BridgeArgs,
    video: VideoAsk,
    interrupt: Arc<AtomicBool>,
) -> anyhow::Result<u8> {
    let loaded = load(scenario.as_deref()).and_then(|s| match plant {
        Some(p) => s.with_plant(p.kind()),
        None => Ok(s),
    });
    #[cfg_attr(not(feature = "bridge"), allow(unused_mut))]
    let mut s = match loaded {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return Ok(EXIT_BAD_INPUT);
        }
    };
    #[cfg(feature = "bridge")]
    let mut server = match external_server(&mut s, &bridge, interrupt.clone()) {
        Ok(server) => server,
        Err(e) => {
            eprintln!("{e}");
            return Ok(EXIT_BAD_INPUT);
        }
    };
    #[cfg(not(feature = "bridge"))]
    if bridge.controller.is_some() {
        eprintln!("--controller: this shoal was built without the \"bridge\" feature");
        return Ok(EXIT_BAD_INPUT);
    }
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&s.name));
    let wants_video = video.mp4 || video.frames;
    #[cfg(not(feature = "render"))]
    if wants_video {
        let _ = &video.look;
        eprintln!("--video/--frames: this shoal was built without the \"render\" feature");
        return Ok(EXIT_BAD_INPUT);
    }
    #[cfg(feature = "render")]
    let (mp4, frames_dir) = (video.mp4.then(|| out.join("video.mp4")), video.frames.then(|| out.join("frames")));
    #[cfg(feature = "render")]
    let mut live = if wants_video {
        let started = shoal::video::settings(&s, &overrides(&video.look)).and_then(|(settings, fps, quality)| {
            let output = shoal_render::video::Output { mp4: mp4.clone(), frames_dir: frames_dir.clone(), fps, quality };
            shoal::video::VideoFeed::start(&s, settings, output).map_err(|e| e.to_string())
        });
        match started {
            Ok(v) => Some(v),
            Err(e) => {
                eprintln!("{e}");
                return Ok(EXIT_BAD_INPUT);
            }
        }
    } else {
        None
    };
    #[cfg(feature = "render")]
    let mut observe = |t: f64, x: &[shoal::core::Vec3], q: &[shoal::core::Quat]| {
        if let Some(v) = live.as_mut() {
            v.observe(t, x, q);
        }
    };
    let mut progress = Progress::new(s.duration, !quiet);
    let mut cb = |t: f64| progress.update(t);
    let summary = shoal::run(
        &s,
        RunOptions {
            out_dir: Some(out.clone()),
            seed,
            interrupt: Some(interrupt),
            progress: Some(&mut cb),
            #[cfg(feature = "bridge")]
            external: server.as_mut().map(|s| s as &mut dyn shoal::sim::external::External),
            #[cfg(not(feature = "bridge"))]
            external: None,
            #[cfg(feature = "render")]
            observer: if wants_video { Some(&mut observe) } else { None },
            #[cfg(not(feature = "render"))]
            observer: None,
        },
    )
    .with_context(|| format!("running {}", s.source.display()))?;
    progress.finish();
    #[cfg(feature = "render")]
    let video_failed = match live.take().map(|v| v.finish()) {
        Some(Ok(stats)) => {
            if !quiet {
                print_video(&stats, mp4.as_deref(), frames_dir.as_deref());
            }
            false
        }
        Some(Err(e)) => {
            eprintln!("the run finished (its summary is in {}), but its video failed: {e}", out.display());
            true
        }
        None => false,
    };
    #[cfg(not(feature = "render"))]
    let video_failed = false;
    #[cfg(feature = "bridge")]
    if let Some(server) = server.take() {
        let id = shoal::sim::external::External::run_id(&server);
        drop(server);
        shoal_bridge::remove_run_counter(&id);
    }
    if !quiet {
        print_summary(&summary, &out);
    }
    if video_failed && summary.verdict == Verdict::Pass {
        // The run passed but what was asked of it (the video) was not made.
        return Ok(EXIT_BAD_INPUT);
    }
    Ok(exit_for(summary.verdict))
}

/// The bridge's server for `--controller`, with the scenario's `[bridge]` settings overridden
/// by the flags; `None` without `--controller`.
#[cfg(feature = "bridge")]
fn external_server(
    s: &mut Scenario,
    a: &BridgeArgs,
    interrupt: Arc<AtomicBool>,
) -> Result<Option<shoal_bridge::Server>, String> {
    let Some(spec) = &a.controller else {
        if a.lockstep || a.free || a.timeout_ms.is_some() || a.run_id.is_some() {
            return Err("--lockstep, --free, --timeout-ms and --run-id need --controller external".into());
        }
        return Ok(None);
    };
    let ids = match spec.split_once(':') {
        None if spec == "external" => None,
        Some(("external", ids)) => Some(ids.split(',').map(str::trim).filter(|i| !i.is_empty()).collect::<Vec<_>>()),
        _ => return Err(format!("--controller {spec}: expected \"external\" or \"external:ID,ID,…\"")),
    };
    if let Some(ids) = ids {
        let mut flags = vec![false; s.vehicles.len()];
        for id in ids {
            let i = s
                .vehicles
                .iter()
                .position(|v| v.id.as_str() == id)
                .ok_or_else(|| format!("--controller: no vehicle has the id \"{id}\" in {}", s.source.display()))?;
            flags[i] = true;
        }
        s.bridge.external = flags;
    }
    if a.free {
        s.bridge.mode = shoal::scenario::BridgeMode::Free;
    }
    if a.lockstep {
        s.bridge.mode = shoal::scenario::BridgeMode::Lockstep;
    }
    if let Some(ms) = a.timeout_ms {
        if !(ms > 0.0 && ms.is_finite()) {
            return Err(format!("--timeout-ms {ms}: must be a positive number of milliseconds"));
        }
        s.bridge.timeout = ms / 1000.0;
    }
    if s.plant != PlantKind::Rigid {
        return Err("--controller: external controllers fly the rigid plant".into());
    }
    let run_id = a.run_id.clone().unwrap_or_else(shoal_bridge::fresh_run_id);
    let server =
        shoal_bridge::Server::new(&run_id, s).map_err(|e| format!("--controller: {e}"))?.with_interrupt(interrupt);
    eprintln!("run id {run_id}: waiting for a controller (e.g. shoal-rust-controller --run-id {run_id})");
    Ok(Some(server))
}

fn exit_for(v: Verdict) -> u8 {
    match v {
        Verdict::Pass => EXIT_PASS,
        Verdict::Fail => EXIT_FAIL,
        Verdict::Interrupted => EXIT_INTERRUPTED,
    }
}

fn fmt_opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.6} {unit}"))
}

fn print_summary(s: &Summary, out: &Path) {
    println!("scenario   {} ({} plant, {})", s.scenario, s.plant, s.integrator);
    println!("verdict    {}  — {}", s.verdict.as_str(), s.stop_reason);
    println!("simulated  {:.3} s in {} steps, {:.3} s wall", s.duration_s, s.steps, s.wall_s);
    let p = s.consensus.point;
    println!(
        "consensus  ({:.4}, {:.4}, {:.4}) m, spread {:.3e} m, time to consensus {}",
        p[0],
        p[1],
        p[2],
        s.consensus.spread_m,
        fmt_opt(s.consensus.time_to_consensus_s, "s")
    );
    for o in &s.obstacles {
        println!(
            "obstacle   {:<12} min point clearance {} (t = {}, {}), penetrations {}",
            o.id,
            fmt_opt(o.min_point_clearance_m, "m"),
            fmt_opt(o.min_point_clearance_t_s, "s"),
            o.min_point_clearance_vehicle.as_deref().unwrap_or("-"),
            o.penetrations
        );
    }
    for v in &s.violations {
        println!("VIOLATION  t = {:.6} s: {} in {} ({}), depth {:.6} m", v.t, v.vehicle, v.obstacle, v.kind, v.depth_m);
    }
    if let Some(c) = &s.certificate {
        println!(
            "certificate J = {:.6} (J1 {:.6}, J2 {:.6}, J3 {:.6}), V0 = {:.6}, V_end = {}, gap {}; h_min = {:.6e} at t = {:.4} s ({}), h >= 0 {}",
            c.j,
            c.j1,
            c.j2,
            c.j3,
            c.v0,
            c.v_end.map_or("undefined".into(), |v| format!("{v:.3e}")),
            c.gap_rel.map_or("undefined".into(), |v| format!("{v:.2e}")),
            c.h_min,
            c.h_min_t,
            c.h_min_vehicle,
            if c.h_nonnegative { "held" } else { "VIOLATED" }
        );
    }
    if let Some(r) = &s.rigid {
        println!(
            "rigid      {} Hz physics / {} Hz control; speed limit {}; law-level clipping {:.1} % of ticks, thruster saturation {:.2} % of steps; thruster energy {}",
            r.physics_rate_hz,
            r.control_rate_hz,
            r.speed_limit_m_s.map_or("none".into(), |v| format!("{v} m/s")),
            100.0 * r.law_saturation_fraction,
            100.0 * r.thruster_saturation_fraction,
            r.thruster_energy_j.map_or("unknown".into(), |e| format!("{e:.0} J (ideal actuator disc)"))
        );
        let speeds: Vec<String> = r.max_speed.iter().map(|v| format!("{} {:.2}", v.vehicle, v.max_speed_m_s)).collect();
        println!("max speed  {} m/s; {} hull contacts", speeds.join(", "), r.contacts.len());
    }
    for a in &s.assertions {
        println!(
            "assert     {:<26} {} (measured {}, bound {})",
            a.name,
            if a.pass { "ok" } else { "FAILED" },
            a.measured.map_or("-".to_string(), |m| format!("{m:.6}")),
            a.bound
        );
    }
    for w in &s.warnings {
        println!("WARNING    {w}");
    }
    println!("run dir    {}", out.display());
}

struct CheckRow {
    file: PathBuf,
    name: String,
    outcome: Result<Summary, String>,
}

fn cmd_check(paths: &[PathBuf], junit: Option<&Path>, quiet: bool, interrupt: Arc<AtomicBool>) -> anyhow::Result<u8> {
    // Scenarios run in parallel, up to the cores; the table and the report keep the given order.
    let check_one = |p: &PathBuf| match Scenario::from_file(p) {
        Err(e) => CheckRow { file: p.clone(), name: p.display().to_string(), outcome: Err(e.to_string()) },
        Ok(s) => {
            let r = shoal::run(&s, RunOptions { interrupt: Some(interrupt.clone()), ..Default::default() });
            CheckRow { file: p.clone(), name: s.name.clone(), outcome: r.map_err(|e| e.to_string()) }
        }
    };
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let rows: Vec<CheckRow> = shoal::sweep::parallel_map(paths.len(), workers, |k| check_one(&paths[k]));
    let mut code = EXIT_PASS;
    if !quiet {
        println!("{:<28} {:<12} {:>16}  first violation", "scenario", "verdict", "worst clearance");
    }
    for r in &rows {
        match &r.outcome {
            Err(e) => {
                eprintln!("{e}");
                code = EXIT_BAD_INPUT;
                if !quiet {
                    println!("{:<28} {:<12} {:>16}  -", r.name, "bad-input", "-");
                }
            }
            Ok(s) => {
                if code != EXIT_BAD_INPUT {
                    code = code.max(exit_for(s.verdict).min(EXIT_FAIL));
                }
                if !quiet {
                    let worst =
                        s.obstacles.iter().filter_map(|o| o.min_point_clearance_m).fold(f64::INFINITY, f64::min);
                    let first = s
                        .violations
                        .first()
                        .map(|v| {
                            let gap = if v.between_samples { ", between samples" } else { "" };
                            format!("t = {:.4} s {} in {} ({}{gap})", v.t, v.vehicle, v.obstacle, v.kind)
                        })
                        .or_else(|| s.assertions.iter().find(|a| !a.pass).map(|a| format!("assert {} failed", a.name)))
                        .unwrap_or_else(|| "-".to_string());
                    let worst = if worst.is_finite() { format!("{worst:.4} m") } else { "-".into() };
                    println!("{:<28} {:<12} {:>16}  {}", s.scenario, s.verdict.as_str(), worst, first);
                }
            }
        }
    }
    if let Some(path) = junit {
        std::fs::write(path, junit_xml(&rows)).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(code)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn junit_xml(rows: &[CheckRow]) -> String {
    let failures = rows.iter().filter(|r| matches!(&r.outcome, Ok(s) if s.verdict != Verdict::Pass)).count();
    let errors = rows.iter().filter(|r| r.outcome.is_err()).count();
    let mut x = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n<testsuite name=\"shoal check\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\">\n",
        rows.len()
    );
    for r in rows {
        let time = r.outcome.as_ref().map_or(0.0, |s| s.wall_s);
        x += &format!(
            "  <testcase classname=\"shoal\" name=\"{}\" file=\"{}\" time=\"{time:.6}\">\n",
            xml_escape(&r.name),
            xml_escape(&r.file.display().to_string())
        );
        match &r.outcome {
            Err(e) => x += &format!("    <error message=\"bad input\">{}</error>\n", xml_escape(e)),
            Ok(s) => {
                for v in &s.violations {
                    x += &format!(
                        "    <failure message=\"{}\" type=\"{}\">{}</failure>\n",
                        xml_escape(&format!("{} in {} at t = {:.4} s ({})", v.vehicle, v.obstacle, v.t, v.kind)),
                        xml_escape(&v.kind),
                        xml_escape(&v.description())
                    );
                }
                for a in s.assertions.iter().filter(|a| !a.pass) {
                    x += &format!(
                        "    <failure message=\"{}\" type=\"assertion\">{}: measured {}, bound {}</failure>\n",
                        xml_escape(&format!("assert {} failed", a.name)),
                        xml_escape(&a.name),
                        a.measured.map_or("nothing".to_string(), |m| m.to_string()),
                        a.bound
                    );
                }
                if s.verdict == Verdict::Interrupted {
                    x += &format!(
                        "    <failure message=\"interrupted\" type=\"interrupted\">{}</failure>\n",
                        xml_escape(&s.stop_reason)
                    );
                }
            }
        }
        x += "  </testcase>\n";
    }
    x += "</testsuite>\n</testsuites>\n";
    x
}

#[allow(clippy::too_many_arguments)]
fn cmd_sweep(
    scenario: &Path,
    params: &[String],
    sets: &[String],
    (seeds, seed0): (u64, u64),
    (out, plot): (Option<PathBuf>, Option<PathBuf>),
    jobs: Option<usize>,
    quiet: bool,
    interrupt: Arc<AtomicBool>,
) -> anyhow::Result<u8> {
    use shoal::sweep::{Axis, Sweep};
    let setup = || -> Result<Sweep, shoal::sweep::SweepError> {
        let mut sw = Sweep::new(scenario)?;
        sw.axes = params.iter().map(|p| p.parse::<Axis>()).collect::<Result<_, _>>()?;
        for s in sets {
            let a: Axis = s.parse()?;
            if a.values.len() != 1 {
                return Err(shoal::sweep::SweepError::Argument {
                    arg: s.clone(),
                    reason: "--set takes one value".into(),
                });
            }
            sw.fixed.push((a.key, a.values[0].clone()));
        }
        (sw.seeds, sw.seed0) = (seeds.max(1), seed0);
        if plot.is_some() && sw.axes.len() != 1 {
            return Err(shoal::sweep::SweepError::Argument {
                arg: "--plot".into(),
                reason: format!("a plot needs exactly one --param axis, got {}", sw.axes.len()),
            });
        }
        sw.check()?;
        Ok(sw)
    };
    let sw = match setup() {
        Ok(sw) => sw,
        Err(e) => {
            eprintln!("{e}");
            return Ok(EXIT_BAD_INPUT);
        }
    };
    let name = sw.points().first().and_then(|p| sw.scenario(p).ok()).map(|s| s.name).unwrap_or_default();
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{name}-sweep.csv")));
    let n = sw.points().len() * sw.seeds as usize;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} runs  {elapsed} elapsed, ~{eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let workers = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let rows = sw.run(workers, Some(interrupt.clone()), &|| bar.inc(1));
    bar.finish_and_clear();
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = out.with_extension("csv.tmp");
    let file = std::fs::File::create(&tmp).with_context(|| format!("writing {}", tmp.display()))?;
    shoal::sweep::write_csv(file, &sw.axes, &rows).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &out).with_context(|| format!("writing {}", out.display()))?;
    if let Some(p) = &plot {
        let fixed: Vec<String> = sw.fixed.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let title = format!(
            "{name}: {} seeds per point{}{}",
            sw.seeds,
            if fixed.is_empty() { "" } else { "; " },
            fixed.join(", ")
        );
        shoal::sweep::plot_svg(p, &sw.axes[0], &rows, &title)
            .map_err(|e| anyhow::anyhow!("plotting {}: {e}", p.display()))?;
    }
    if !quiet {
        let keys: Vec<&str> = sw.axes.iter().map(|a| a.key.as_str()).collect();
        println!("{:<40} {:>6} {:>20} {:>22}", keys.join(", "), "pass", "median consensus (s)", "median min hull (m)");
        for (values, runs, passes, ttc, hull) in shoal::sweep::by_point(&rows) {
            let v: Vec<String> = values.iter().map(|v| v.to_string()).collect();
            let f = |x: Option<f64>| x.map_or("—".to_string(), |x| format!("{x:.3}"));
            println!("{:<40} {:>6} {:>20} {:>22}", v.join(", "), format!("{passes}/{runs}"), f(ttc), f(hull));
        }
        println!("written {} ({} runs)", out.display(), rows.len());
    }
    let errors = rows.iter().filter(|r| r.outcome.is_err()).count();
    if errors > 0 {
        eprintln!("{errors} of {} runs could not run (see the error column)", rows.len());
    }
    Ok(if interrupt.load(Ordering::SeqCst) {
        EXIT_INTERRUPTED
    } else if errors > 0 {
        EXIT_FAIL
    } else {
        EXIT_PASS
    })
}

fn cmd_compare(scenario: Option<PathBuf>, out: Option<PathBuf>, seed: Option<u64>) -> anyhow::Result<u8> {
    let s = match load(scenario.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return Ok(EXIT_BAD_INPUT);
        }
    };
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-compare", s.name)));
    let c = match shoal::sim::compare(&s, &out, seed) {
        Ok(c) => c,
        Err(shoal::sim::CompareError::Scenario(e)) => {
            eprintln!("{e}");
            return Ok(EXIT_BAD_INPUT);
        }
        Err(e) => return Err(e.into()),
    };
    let opt = |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.3} {unit}"));
    println!("scenario            {}  ({} common samples)", c.scenario, c.samples);
    println!(
        "deviation rigid−ideal: max {:.3} m ({} at t = {:.1} s), RMS {:.3} m; consensus point shift {:.3} m",
        c.max_deviation_m, c.max_deviation_at.0, c.max_deviation_at.1, c.rms_deviation_m, c.consensus_shift_m
    );
    println!("{:<22} {:>14} {:>14}", "", "ideal", "rigid");
    let row = |name: &str, a: String, b: String| println!("{name:<22} {a:>14} {b:>14}");
    row("verdict", c.ideal.verdict.clone(), c.rigid.verdict.clone());
    let p = |f: &shoal::sim::PlantFigures| {
        format!("({:.2}, {:.2}, {:.2})", f.consensus_point[0], f.consensus_point[1], f.consensus_point[2])
    };
    row("consensus point (m)", p(&c.ideal), p(&c.rigid));
    row("time to consensus", opt(c.ideal.time_to_consensus_s, "s"), opt(c.rigid.time_to_consensus_s, "s"));
    row("min point clearance", opt(c.ideal.min_point_clearance_m, "m"), opt(c.rigid.min_point_clearance_m, "m"));
    row("min hull clearance", opt(c.ideal.min_hull_clearance_m, "m"), opt(c.rigid.min_hull_clearance_m, "m"));
    row(
        "saturation",
        format!("{:.2} %", 100.0 * c.ideal.saturation_fraction),
        format!("{:.2} %", 100.0 * c.rigid.saturation_fraction),
    );
    row("thruster energy", opt(c.ideal.thruster_energy_j, "J"), opt(c.rigid.thruster_energy_j, "J"));
    println!("written             {}", out.join("compare.json").display());
    Ok(EXIT_PASS)
}

fn cmd_validate(paths: &[PathBuf]) -> u8 {
    let mut code = EXIT_PASS;
    for p in paths {
        match Scenario::from_file(p) {
            Ok(s) => println!(
                "{}: ok ({} vehicles, {} edges, {} obstacles)",
                p.display(),
                s.vehicles.len(),
                s.graph.edge_count(),
                s.obstacles.len()
            ),
            Err(e) => {
                eprintln!("{e}");
                code = EXIT_BAD_INPUT;
            }
        }
    }
    code
}
