//! The command line's flags (clap): one struct per command, and the flag groups they share.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use shoal::scenario::PlantKind;

#[derive(Parser)]
#[command(
    name = "shoal",
    version,
    about = "Co-simulator for AUV fleets running a consensus law with obstacle avoidance"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run one scenario and write its run directory (summary.json, trajectory.csv).
    Run(RunArgs),
    /// Render a recorded run directory into a video (RUN_DIR/video.mp4) and/or PNG frames.
    Render(RenderArgs),
    /// Run scenarios headless and report pass/fail (exit 0 pass, 1 a violation, 2 bad input).
    Check(CheckArgs),
    /// Run a scenario over a grid of parameter values × seeds, in parallel; one CSV row per run.
    Sweep(SweepArgs),
    /// Run one task of a sweep planned with `shoal sweep … --slurm DIR` (what each array task
    /// runs; the index from --index or the scheduler's environment).
    SweepTask(SweepTaskArgs),
    /// Merge a planned sweep's finished tasks into the CSV a local sweep writes; list the
    /// missing ones and the sbatch line that reruns only those.
    SweepCollect(SweepCollectArgs),
    /// Draw the figures of a run directory (or a `shoal compare` directory, overlaid) as SVG, PNG
    /// and/or PDF, and report.html: the verdict, the summary and the key figures on one page.
    Plot(PlotArgs),
    /// Run a scenario on both plants from the same initial state and compare (compare.json).
    Compare(CompareArgs),
    /// Check scenario files without running them (exit 0 valid, 2 invalid).
    Validate(ValidateArgs),
    /// Check and characterise a vehicle model file: actuated axes, thrust limits per axis,
    /// buoyancy, restoring, terminal speeds, simulated step responses (exit 2 if invalid).
    Model(ModelArgs),
    /// Fly a standard manoeuvre with one vehicle model in still water (IMO MSC.137(76) terms):
    /// maneuver.json, maneuver.csv, a figure and a table (exit 2 if it does not apply).
    Maneuver(ManeuverArgs),
    /// Print the JSON Schema of the scenario format (or of the vehicle-model format).
    Schema(SchemaArgs),
}

/// A standard manoeuvre.
#[derive(Clone, Copy, ValueEnum)]
pub enum ManeuverKindArg {
    /// Rudder held from a straight run: advance, transfer, tactical and steady diameter, speed.
    TurningCircle,
    /// Rudder reversed at each heading change: the overshoot angles.
    Zigzag,
    /// From rest to steady speed: rise times against the closed form.
    Speed,
    /// A step of the command: a torpedo's course, a fully actuated vehicle's surge speed.
    Step,
}

#[derive(clap::Args)]
pub struct ManeuverArgs {
    /// The vehicle model file (or a shipped model's name, e.g. remus100).
    pub model: String,
    /// Which manoeuvre.
    #[arg(long)]
    pub kind: ManeuverKindArg,
    /// Rudder angle, degrees, positive to starboard (turning circle, zig-zag).
    #[arg(long, default_value_t = 15.0, allow_negative_numbers = true)]
    pub rudder_deg: f64,
    /// Heading change that reverses the rudder, degrees (zig-zag).
    #[arg(long, default_value_t = 10.0)]
    pub heading_deg: f64,
    /// Propeller speed, rpm (torpedo; default its largest).
    #[arg(long)]
    pub rpm: Option<f64>,
    /// Speed, m/s: a torpedo's cruise before its course step (default 1.5), a fully actuated
    /// vehicle's surge command (speed and step; default 0.5).
    #[arg(long)]
    pub speed_m_s: Option<f64>,
    /// Course step, degrees (step, torpedo).
    #[arg(long, default_value_t = 30.0)]
    pub step_deg: f64,
    /// Output directory (default runs/maneuver-<model>-<kind>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print maneuver.json's terms on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Water density, kg/m³.
    #[arg(long, default_value_t = 1025.0)]
    pub water_density: f64,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum PlantArg {
    /// Exact single-integrator kinematics (the paper's model).
    Ideal,
    /// Rigid bodies with hydrodynamics: thrusters under a PID autopilot, or a torpedo's
    /// propeller and fins under its guidance.
    Rigid,
}

impl PlantArg {
    pub fn kind(self) -> PlantKind {
        match self {
            PlantArg::Ideal => PlantKind::Ideal,
            PlantArg::Rigid => PlantKind::Rigid,
        }
    }
}

/// External control over the shared-memory bridge.
#[derive(clap::Args, Default)]
pub struct BridgeArgs {
    /// Fly vehicles with an external controller: `external` (the scenario's `[bridge]
    /// external`, default every driven vehicle) or `external:auv1,auv2`.
    #[arg(long, value_name = "external[:IDS]")]
    pub controller: Option<String>,
    /// Each control tick waits for the command stamped with it (the default).
    #[arg(long, conflicts_with = "free")]
    pub lockstep: bool,
    /// Each control tick takes the newest command and records its age.
    #[arg(long)]
    pub free: bool,
    /// How long a lockstep tick waits for its command, ms (overrides the scenario).
    #[arg(long)]
    pub timeout_ms: Option<f64>,
    /// The run id (the iceoryx2 prefix of its services; default: a fresh one, printed).
    #[arg(long)]
    pub run_id: Option<String>,
}

/// How a video is drawn (each overrides the scenario's `[video]`).
#[derive(clap::Args, Default, Clone)]
pub struct VideoArgs {
    /// Camera: orbit, follow (the first vehicle) or follow:ID.
    #[arg(long, value_name = "orbit|follow[:ID]")]
    pub camera: Option<String>,
    /// Frame size, e.g. 1920x1080 (default 1280x720).
    #[arg(long, value_name = "WIDTHxHEIGHT")]
    pub size: Option<String>,
    /// Frames per second of video (default 30).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Draft quality: no anti-aliasing and the fastest encoder (about 2.7× faster on lavapipe).
    #[arg(long)]
    pub draft: bool,
    /// Simulated seconds per second of video: 10 makes a 90 s run a 9 s time-lapse (frames
    /// still fall on simulated time; trails keep their length on screen). Default 1.
    #[arg(long, value_name = "N")]
    pub speed: Option<f64>,
}

#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (default: the built-in flagship, five BlueROV2 Heavy in the paper's 5.2 with
    /// the hull-aware barrier).
    pub scenario: Option<PathBuf>,
    /// Plant that moves the vehicles (overrides the scenario).
    #[arg(long, value_enum)]
    pub plant: Option<PlantArg>,
    /// Run directory (default: runs/<scenario name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the random streams (overrides the scenario).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub bridge: BridgeArgs,
    /// Render the run as it goes into RUN_DIR/video.mp4 (H.264; needs ffmpeg and a GPU or
    /// lavapipe).
    #[arg(long)]
    pub video: bool,
    /// Render the run as it goes into PNG files, RUN_DIR/frames/frame_000000.png, ….
    #[arg(long)]
    pub frames: bool,
    #[command(flatten)]
    pub look: VideoArgs,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// The run directory (summary.json, trajectory.csv).
    pub run_dir: PathBuf,
    /// The MP4 file (default RUN_DIR/video.mp4).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Also write PNG frames into RUN_DIR/frames.
    #[arg(long)]
    pub frames: bool,
    /// No MP4 (with --frames: PNG frames only; needs no ffmpeg).
    #[arg(long, requires = "frames")]
    pub no_mp4: bool,
    #[command(flatten)]
    pub look: VideoArgs,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct CheckArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Also write a JUnit XML report here.
    #[arg(long)]
    pub junit: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scenario file.
    pub scenario: PathBuf,
    /// A grid axis: a key of the scenario file and its values (repeat for more axes; the
    /// last varies fastest), e.g. `--param comms.period-s=0.5,2,8`.
    #[arg(long = "param", value_name = "KEY=V1,V2,…", required = true)]
    pub params: Vec<String>,
    /// A fixed override for every run, e.g. `--set comms.model='"acoustic"'`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Seeds per grid point (seed0, seed0 + 1, …); at least 1.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: u64,
    /// The first seed.
    #[arg(long, default_value_t = 0)]
    pub seed0: u64,
    /// CSV file (default: runs/<scenario name>-sweep.csv).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Parallel runs (default: the cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Also draw the time to consensus, the smallest hull clearance and the closest hull pair
    /// against the (single, numeric) axis into this file: SVG or PNG, by its extension.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// No progress bar and no table.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub cluster: ClusterArgs,
}

/// A sweep planned for a cluster instead of run here.
#[derive(clap::Args, Default)]
pub struct ClusterArgs {
    /// Plan the sweep into this (new or empty) directory for a Slurm job array and submit it,
    /// instead of running it here: the plan (scenario and models copied), the sbatch script.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "jobs", "plot"])]
    pub slurm: Option<PathBuf>,
    /// Tasks in the array (default: one per core-sized chunk of runs, at most 1000).
    #[arg(long, requires = "slurm", value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub tasks: Option<u64>,
    /// Cores per task (sbatch --cpus-per-task; a task runs that many runs at once).
    #[arg(long, requires = "slurm", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub cpus_per_task: u64,
    /// At most K tasks at once (sbatch --array=…%K).
    #[arg(long, requires = "slurm", value_name = "K")]
    pub array_limit: Option<usize>,
    /// Slurm partition (default: the cluster's).
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// Time limit per task, HH:MM:SS (default: the partition's).
    #[arg(long, requires = "slurm", value_name = "HH:MM:SS")]
    pub time: Option<String>,
    /// Write the plan and the script, but do not call sbatch.
    #[arg(long, requires = "slurm")]
    pub no_submit: bool,
}

#[derive(clap::Args)]
pub struct SweepTaskArgs {
    /// The plan's directory (`shoal sweep … --slurm DIR`).
    pub dir: PathBuf,
    /// The task (default: $SLURM_ARRAY_TASK_ID, $JOB_COMPLETION_INDEX or
    /// $AWS_BATCH_JOB_ARRAY_INDEX).
    #[arg(long)]
    pub index: Option<usize>,
    /// Parallel runs (default: $SLURM_CPUS_PER_TASK, else the cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct SweepCollectArgs {
    /// The plan's directory.
    pub dir: PathBuf,
    /// The merged CSV (default: DIR/results.csv).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Also draw the sweep figure (one numeric axis): SVG or PNG, by its extension.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Submit the missing and incomplete tasks again (sbatch --array=LIST).
    #[arg(long)]
    pub resubmit: bool,
    /// No table.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct PlotArgs {
    /// The run directory (summary.json, trajectory.csv) or compare directory.
    pub run_dir: PathBuf,
    /// Where the figures and report.html go (default: RUN_DIR/figures).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// The formats, comma-separated: svg, png, pdf (each figure in each).
    #[arg(long, default_value = "svg,png", value_parser = formats)]
    pub format: Formats,
    /// Every figure's size, WIDTHxHEIGHT in CSS pixels (1/96 in); default each figure's own.
    #[arg(long, value_name = "WxH", value_parser = shoal::plot::parse_size)]
    pub size: Option<(u32, u32)>,
    /// The PNGs' resolution, dots per inch (96: one pixel per CSS pixel; 192 doubles them).
    #[arg(long, default_value_t = 96.0, value_parser = dpi)]
    pub dpi: f32,
}

/// The figure formats of `--format`.
#[derive(Debug, Clone)]
pub struct Formats(pub Vec<shoal::plot::Format>);

fn formats(s: &str) -> Result<Formats, String> {
    shoal::plot::parse_formats(s).map(Formats)
}

/// `--dpi`: 24 to 1200.
fn dpi(s: &str) -> Result<f32, String> {
    let v: f32 = s.trim().parse().map_err(|_| format!("{s:?} is not a number"))?;
    if (24.0..=1200.0).contains(&v) { Ok(v) } else { Err(format!("{v} is outside 24–1200 dpi")) }
}

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Scenario file (default: the built-in flagship).
    pub scenario: Option<PathBuf>,
    /// Run directory (default: runs/<scenario name>-compare): ideal/, rigid/, compare.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the random streams (overrides the scenario).
    #[arg(long)]
    pub seed: Option<u64>,
}

#[derive(clap::Args)]
pub struct ModelArgs {
    /// The model file.
    pub file: PathBuf,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Water density, kg/m³.
    #[arg(long, default_value_t = 1025.0)]
    pub water_density: f64,
}

#[derive(clap::Args)]
pub struct ValidateArgs {
    /// Scenario files (or vehicle model files).
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
}

#[derive(clap::Args)]
pub struct SchemaArgs {
    /// The model-file schema instead.
    #[arg(long)]
    pub model: bool,
}
