//! The renderer for real (lavapipe in CI): a golden image, the camera's projection against the
//! pixels, a video that ffprobe reads back, and the errors for a missing encoder or adapter.
//!
//! Without an adapter (or ffmpeg) these tests say so and return, unless SHOAL_REQUIRE_RENDER is
//! set (as `.ci/run` does): then a missing one is a failure.

use std::path::Path;
use std::process::Command;

use shoal::core::{HullShape, Quat, Vec3};
use shoal_render::{Camera, Frame, Look, ObstacleLook, RenderError, Renderer, Settings, Snapshot, VehicleLook};

use crate::util::{root, shoal, temp_dir, write};

fn required() -> bool {
    std::env::var_os("SHOAL_REQUIRE_RENDER").is_some()
}

/// The renderer, or None (with the reason printed) where this machine has no adapter.
fn renderer(look: Look, settings: Settings) -> Option<Renderer> {
    match Renderer::new(look, settings) {
        Ok(r) => Some(r),
        Err(RenderError::NoAdapter(e)) if !required() => {
            eprintln!("skipping: no graphics adapter here ({e}); install mesa-vulkan-drivers to run this test");
            None
        }
        Err(e) => panic!("the renderer failed: {e}"),
    }
}

fn have_ffmpeg() -> bool {
    let ok = |tool: &str| Command::new(tool).arg("-version").output().is_ok_and(|o| o.status.success());
    if ok("ffmpeg") && ok("ffprobe") {
        return true;
    }
    assert!(!required(), "SHOAL_REQUIRE_RENDER is set but ffmpeg/ffprobe are missing");
    eprintln!("skipping: ffmpeg/ffprobe are not installed (apt-get install ffmpeg)");
    false
}

/// An adapter and ffmpeg are both here (otherwise the reason is printed).
fn can_make_videos() -> bool {
    have_ffmpeg() && renderer(fixed_scene().0, Settings { width: 64, height: 64, ..Settings::default() }).is_some()
}

fn cuboid() -> HullShape {
    HullShape::Cuboid { half_extents: [0.2285, 0.2875, 0.127] }
}

/// A fixed scene: three hull shapes, two obstacles (one not yet appeared), trails from a turn.
fn fixed_scene() -> (Look, Settings, Vec<Snapshot>) {
    let vehicles = vec![
        VehicleLook { name: "rov".into(), hull: cuboid(), offset: Vec3::new(1.5, 0.0, 0.0), face_motion: false },
        VehicleLook {
            name: "torpedo".into(),
            hull: HullShape::Capsule { radius: 0.12, length: 1.2 },
            offset: Vec3::new(-1.5, 0.0, 0.0),
            face_motion: false,
        },
        VehicleLook {
            name: "ball".into(),
            hull: HullShape::Sphere { radius: 0.3 },
            offset: Vec3::zeros(),
            face_motion: false,
        },
    ];
    let obstacles = vec![
        ObstacleLook { centre: Vec3::new(2.0, 3.0, 0.0), collision_radius: 0.8, reaction_radius: 1.6, appear_at: 0.0 },
        ObstacleLook {
            centre: Vec3::new(-3.0, 4.0, 1.0),
            collision_radius: 0.5,
            reaction_radius: 1.0,
            appear_at: 99.0,
        },
    ];
    let start = vec![Vec3::new(-4.0, -2.0, 0.5), Vec3::new(4.0, -3.0, -0.5), Vec3::new(0.0, 6.0, 1.0)];
    let look =
        Look { title: "golden scene".into(), vehicles, obstacles, start: start.clone(), events: vec![], verdict: None };
    let settings = Settings {
        width: 640,
        height: 360,
        camera: Camera::Fixed { eye: Vec3::new(-2.0, -14.0, 7.0), target: Some(Vec3::new(0.0, 1.0, 0.0)) },
        fov_deg: 50.0,
        trail_s: 10.0,
        antialias: shoal_render::Antialias::Msaa4,
        speed: 1.0,
    };
    let snaps = (0..=20)
        .map(|k| {
            let t = k as f64 * 0.25;
            let s = t / 5.0;
            let positions: Vec<Vec3> = start
                .iter()
                .enumerate()
                .map(|(i, p)| p * (1.0 - 0.6 * s) + Vec3::new((t + i as f64).sin(), 0.5 * t, 0.0))
                .collect();
            let attitudes = (0..3).map(|i| Quat::from_euler_angles(0.0, 0.1 * i as f64, 0.4 * t + i as f64)).collect();
            Snapshot { t, positions, attitudes }
        })
        .collect();
    (look, settings, snaps)
}

fn read_png(path: &Path) -> Frame {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png data");
    assert_eq!(info.color_type, png::ColorType::Rgba, "{}", path.display());
    buf.truncate(info.buffer_size());
    Frame { index: 0, t: 0.0, width: info.width, height: info.height, rgba: buf }
}

#[test]
fn a_fixed_scene_matches_its_golden_image() {
    let (look, settings, snaps) = fixed_scene();
    let Some(mut r) = renderer(look, settings) else { return };
    let mut frames = Vec::new();
    for s in &snaps {
        frames.extend(r.draw(s).expect("draw"));
    }
    frames.extend(r.finish().expect("finish"));
    assert_eq!(frames.len(), snaps.len(), "one frame per snapshot");
    assert!(frames.iter().enumerate().all(|(k, f)| f.index == k as u64), "frames come back in order");
    let frame = frames.pop().expect("frame");
    let golden = root().join("tests/golden/fixed-scene.png");
    if std::env::var_os("SHOAL_UPDATE_GOLDEN").is_some() {
        shoal_render::video::write_png(&golden, &frame).expect("write golden");
    }
    let want = read_png(&golden);
    assert_eq!((want.width, want.height), (frame.width, frame.height));
    let (mut sum, mut max, mut off) = (0u64, 0u8, 0usize);
    for (a, b) in frame.rgba.chunks(4).zip(want.rgba.chunks(4)) {
        let e = (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
        sum += (0..3).map(|k| a[k].abs_diff(b[k]) as u64).sum::<u64>();
        max = max.max(e);
        off += usize::from(e > 24);
    }
    let pixels = (frame.width * frame.height) as usize;
    let mean = sum as f64 / (3 * pixels) as f64;
    eprintln!(
        "golden image: mean error {mean:.4}, max {max}, {off} pixels off by more than 24 (adapter {})",
        r.adapter()
    );
    // Tolerances allow another rasteriser's edge and MSAA rounding; a missing or moved object
    // (hundreds of pixels) fails them.
    assert!(mean <= 0.5, "mean error {mean:.3} of 255 (set SHOAL_UPDATE_GOLDEN=1 to accept a deliberate change)");
    assert!(off * 500 <= pixels, "{off} pixels differ by more than 24 of 255");
    assert!(max <= 160, "max error {max} of 255");
}

#[test]
fn an_obstacles_centre_lands_where_the_camera_math_says() {
    let centre = Vec3::new(6.0, 3.0, 1.5);
    let look = Look {
        title: String::new(),
        vehicles: vec![VehicleLook { name: "a".into(), hull: cuboid(), offset: Vec3::zeros(), face_motion: false }],
        obstacles: vec![ObstacleLook { centre, collision_radius: 0.6, reaction_radius: 0.62, appear_at: 0.0 }],
        start: vec![Vec3::new(-8.0, 0.0, -2.0)],
        events: vec![],
        verdict: None,
    };
    let settings = Settings {
        width: 800,
        height: 450,
        camera: Camera::Fixed { eye: Vec3::new(-3.0, -18.0, 6.0), target: Some(Vec3::zeros()) },
        trail_s: 0.0,
        ..Settings::default()
    };
    let Some(mut r) = renderer(look, settings) else { return };
    let snap = Snapshot { t: 0.0, positions: vec![Vec3::new(-8.0, 0.0, -2.0)], attitudes: vec![Quat::identity()] };
    let frame = r.capture(&snap).expect("frame");
    let view = r.view();
    let [px, py] = view.project(&centre).expect("in front of the camera");
    // Well off the middle, so that a flipped axis or a wrong aspect would miss it.
    assert!((px - 400.0).abs() > 100.0 && (py - 225.0).abs() > 20.0, "projected at {px}, {py}");
    // The collision sphere's red (the yellow vehicle and its legend swatch are not red enough).
    let red = |p: [u8; 4]| {
        let [r, g, b] = [p[0], p[1], p[2]].map(f64::from);
        r > 50.0 && r > 1.8 * g && r > 1.8 * b
    };
    assert!(
        red(frame.pixel(px as u32, py as u32)),
        "pixel {:?} at the projected centre",
        frame.pixel(px as u32, py as u32)
    );
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for y in 0..frame.height {
        for x in 0..frame.width {
            if red(frame.pixel(x, y)) {
                n += 1.0;
                sx += x as f64 + 0.5;
                sy += y as f64 + 0.5;
            }
        }
    }
    let (cx, cy) = (sx / n, sy / n);
    // The sphere's apparent radius in pixels, from the same camera.
    let d = (centre - view.pose.eye).norm();
    let r_px = 0.6 / d / (0.5 * view.fov_y).tan() * 0.5 * frame.height as f64;
    let area = std::f64::consts::PI * r_px * r_px;
    eprintln!(
        "centre projected at ({px:.2}, {py:.2}), red centroid ({cx:.2}, {cy:.2}); {n} red pixels, disc {area:.0}"
    );
    assert!((cx - px).abs() < 1.0 && (cy - py).abs() < 1.0, "centroid ({cx}, {cy}) vs ({px}, {py})");
    assert!((n - area).abs() < 0.15 * area, "{n} red pixels for a disc of {area:.0}");
}

/// A two-second ideal-plant run drawn at 10 fps on a 320×240 frame.
fn short_scenario(dir: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/paper-5-2.toml")).expect("read");
    let text = text
        .replace("duration-s = 80.0", "duration-s = 2.0")
        .replace("\n[output]", "\n[video]\nwidth = 320\nheight = 240\nfps = 10.0\ncamera = \"orbit\"\n\n[output]");
    assert!(text.contains("duration-s = 2.0") && text.contains("[video]"), "paper-5-2.toml changed shape");
    write(dir, "short.toml", &text)
}

fn ffprobe(path: &Path) -> String {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=codec_name,width,height,pix_fmt,nb_read_frames", "-of", "csv=p=0"])
        .arg(path)
        .output()
        .expect("ffprobe");
    assert!(out.status.success(), "ffprobe: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

#[test]
fn a_short_run_makes_a_video_ffprobe_reads_back_and_render_repeats_it() {
    if !can_make_videos() {
        return;
    }
    let dir = temp_dir("video");
    let scenario = short_scenario(&dir);
    let run = dir.join("run");
    let out =
        shoal().arg("run").arg(&scenario).arg("--out").arg(&run).args(["--video", "--frames"]).output().expect("run");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.code() == Some(0), "exit {:?}: {stdout}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("video      21 frames"), "{stdout}");
    // Frames at 0, 0.1, …, 2.0 s of simulated time: 21, whatever the integrator's steps.
    assert_eq!(ffprobe(&run.join("video.mp4")), "h264,320,240,yuv420p,21");
    let pngs = std::fs::read_dir(run.join("frames")).expect("frames").count();
    assert_eq!(pngs, 21);
    let last = read_png(&run.join("frames/frame_000020.png"));
    assert_eq!((last.width, last.height), (320, 240));

    // Again from the recording, at another size and rate, with a follow camera.
    let again = dir.join("again.mp4");
    let out = shoal()
        .arg("render")
        .arg(&run)
        .arg("--out")
        .arg(&again)
        .args(["--size", "256x144", "--fps", "5", "--camera", "follow:auv2", "--draft", "--quiet"])
        .output()
        .expect("render");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(ffprobe(&again), "h264,256,144,yuv420p,11");
}

#[test]
fn render_says_what_is_wrong_with_its_input_or_machine() {
    let dir = temp_dir("render-errors");
    // Not a run directory.
    let out = shoal().arg("render").arg(&dir).output().expect("render");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("summary.json"));
    // A run directory (ideal plant, no video asked).
    let scenario = short_scenario(&dir);
    let run = dir.join("run");
    let st = shoal().arg("run").arg(&scenario).arg("--out").arg(&run).arg("--quiet").status().expect("run");
    assert_eq!(st.code(), Some(0));
    for (args, says) in [
        (vec!["--size", "641x360"], "--size 641x360"),
        (vec!["--camera", "follow:nobody"], "no vehicle has the id \"nobody\""),
        (vec!["--fps", "0"], "--fps 0"),
    ] {
        let out = shoal().arg("render").arg(&run).args(&args).output().expect("render");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // No ffmpeg on PATH: a clear error before anything runs (the adapter may be missing too:
    // then that is the error).
    let out = shoal()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(dir.join("no-ffmpeg"))
        .arg("--video")
        .env("PATH", "/nonexistent")
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("ffmpeg was not found") || err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!dir.join("no-ffmpeg/summary.json").exists(), "nothing ran");
    // No adapter (the Vulkan loader pointed at no driver).
    let out = shoal()
        .arg("render")
        .arg(&run)
        .args(["--frames", "--no-mp4"])
        .env("VK_ICD_FILENAMES", "/nonexistent.json")
        .env("VK_DRIVER_FILES", "/nonexistent.json")
        .output()
        .expect("render");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no GPU or software graphics adapter") && err.contains("mesa-vulkan-drivers"), "{err}");
}

#[test]
fn ctrl_c_leaves_a_playable_video_of_the_time_simulated() {
    if !can_make_videos() {
        return;
    }
    let dir = temp_dir("video-interrupted");
    let text = std::fs::read_to_string(root().join("scenarios/fleet-5-bluerov2-hull-aware.toml")).expect("read");
    let text = text.replace("model = \"../models/", &format!("model = \"{}/models/", root().display()));
    let text = format!("{text}\n[video]\nwidth = 320\nheight = 180\nfps = 20.0\n");
    let scenario = write(&dir, "flagship.toml", &text);
    let run = dir.join("run");
    let child = shoal()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&run)
        .args(["--video", "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run");
    std::thread::sleep(std::time::Duration::from_secs(3));
    let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill");
    assert!(killed.success());
    let out = child.wait_with_output().expect("wait");
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(summary["verdict"], "interrupted");
    let t = summary["duration_s"].as_f64().expect("duration");
    assert!(t > 0.0 && t < 240.0, "stopped at {t} s");
    // One frame per 1/20 s of simulated time up to where the run stopped, in a file ffmpeg closed.
    let frames = (t * 20.0 + 1e-9).floor() as u64 + 1;
    assert_eq!(ffprobe(&run.join("video.mp4")), format!("h264,320,180,yuv420p,{frames}"));
}

#[test]
fn a_render_that_fails_keeps_the_previous_video() {
    if !can_make_videos() {
        return;
    }
    let dir = temp_dir("render-fails");
    let scenario = short_scenario(&dir);
    let run = dir.join("run");
    let st = shoal().arg("run").arg(&scenario).arg("--out").arg(&run).arg("--quiet").status().expect("run");
    assert_eq!(st.code(), Some(0));
    let st = shoal().arg("render").arg(&run).args(["--draft", "--quiet"]).status().expect("render");
    assert_eq!(st.code(), Some(0));
    let good = std::fs::read(run.join("video.mp4")).expect("video");
    // A row with a NaN position halfway: the render stops there with the row's number.
    let csv = std::fs::read_to_string(run.join("trajectory.csv")).expect("csv");
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let k = lines.len() / 2;
    let mut cells: Vec<String> = lines[k].split(',').map(String::from).collect();
    cells[2] = "NaN".into();
    lines[k] = cells.join(",");
    std::fs::write(run.join("trajectory.csv"), lines.join("\n") + "\n").expect("write");
    let out = shoal().arg("render").arg(&run).arg("--quiet").output().expect("render");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("row {}", k + 1)) && err.contains("x_m is not a finite number"), "{err}");
    assert!(std::fs::read(run.join("video.mp4")).expect("video") == good, "the good video was replaced");
    assert!(!run.join("video.mp4.part").exists(), "the unfinished file was left behind");
}

#[test]
fn a_violation_flashes_its_vehicle_and_its_obstacle_when_it_happens() {
    // One box at the origin and a sphere beside it, seen from the front; a violation at 1 s.
    let centre = Vec3::new(3.0, 0.0, 0.0);
    let look = Look {
        title: String::new(),
        vehicles: vec![VehicleLook {
            name: "a".into(),
            hull: HullShape::Sphere { radius: 0.8 },
            offset: Vec3::zeros(),
            face_motion: false,
        }],
        obstacles: vec![ObstacleLook { centre, collision_radius: 1.0, reaction_radius: 1.02, appear_at: 0.0 }],
        start: vec![Vec3::zeros()],
        events: vec![shoal_render::Event {
            t: 1.0,
            vehicles: vec![0],
            obstacle: Some(0),
            label: "a x rock (hull)".into(),
        }],
        verdict: Some("fail".into()),
    };
    let settings = Settings {
        width: 480,
        height: 270,
        camera: Camera::Fixed { eye: Vec3::new(1.5, -12.0, 0.0), target: Some(Vec3::new(1.5, 0.0, 0.0)) },
        trail_s: 0.0,
        ..Settings::default()
    };
    // The same event handed over while the run goes (a live video) flashes the same way.
    let mut live = look.clone();
    let event = live.events.pop().expect("the event");
    let Some(mut r) = renderer(look, settings) else { return };
    let Some(mut later) = renderer(live, settings) else { return };
    later.add_event(event);
    let lit_live = {
        let snap = Snapshot { t: 1.05, positions: vec![Vec3::zeros()], attitudes: vec![Quat::identity()] };
        let frame = later.capture(&snap).expect("frame");
        let [x, y] = later.view().project(&Vec3::zeros()).expect("in front");
        frame.pixel(x as u32, y as u32)
    };
    let mut at = |t: f64| {
        let snap = Snapshot { t, positions: vec![Vec3::zeros()], attitudes: vec![Quat::identity()] };
        let frame = r.capture(&snap).expect("frame");
        let view = r.view();
        let px = |p: &Vec3| {
            let [x, y] = view.project(p).expect("in front");
            frame.pixel(x as u32, y as u32)
        };
        (px(&Vec3::zeros()), px(&centre))
    };
    // Shaded: white lit reads ~185 grey, yellow ~(177, 161, 61); the palette's blue and the
    // obstacles' red are neither.
    let white = |p: [u8; 4]| p[0] > 150 && p[1] > 150 && p[2] > 150;
    let yellow = |p: [u8; 4]| p[0] > 140 && p[1] > 120 && p[2] < 100;
    let (before, lit, dark, after) = (at(0.5), at(1.05), at(1.2), at(3.5));
    eprintln!("vehicle and obstacle pixels: before {before:?}, lit {lit:?}, blinked off {dark:?}, after {after:?}");
    // Before it and two seconds after it, the palette's colours; at it, white and yellow; the
    // flash blinks (off 1/6 s in).
    assert!(!white(before.0) && !yellow(before.1), "before: {before:?}");
    assert!(white(lit.0) && yellow(lit.1), "at the violation: {lit:?}");
    assert!(white(lit_live), "an event added while the run goes: {lit_live:?}");
    assert!(!white(dark.0) && !yellow(dark.1), "blinked off: {dark:?}");
    assert!(!white(after.0) && !yellow(after.1), "after: {after:?}");
}

/// `shoal render` of the failing flagship into a file of this test's own.
fn render_flagship(out: &Path, args: &[&str]) -> Command {
    let (run, _) = crate::util::failing_flagship();
    let mut cmd = shoal();
    cmd.arg("render").arg(run).arg("--out").arg(out).args(["--size", "320x180", "--draft"]).args(args);
    cmd
}

#[test]
fn a_time_lapse_has_speed_times_fewer_frames_and_says_its_progress_in_plain_lines() {
    if !can_make_videos() {
        return;
    }
    let (_, summary) = crate::util::failing_flagship();
    let dir = temp_dir("video-speed");
    let mp4 = dir.join("lapse.mp4");
    // stderr is a pipe here, as under CI and Slurm: plain lines, no bar.
    let out = render_flagship(&mp4, &["--speed", "8", "--fps", "10"]).output().expect("render");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let t = summary["duration_s"].as_f64().expect("duration");
    // A frame every 0.8 s of simulated time.
    let frames = (t / 0.8 + 1e-9).floor() as u64 + 1;
    assert_eq!(ffprobe(&mp4), format!("h264,320,180,yuv420p,{frames}"));
    // A render that takes more than a second says how far it is, in plain lines.
    let out = render_flagship(&dir.join("slow.mp4"), &["--speed", "1", "--fps", "20"]).output().expect("render");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("render: t = ")).collect();
    assert!(!lines.is_empty(), "no progress lines: {err}");
    assert!(lines.iter().all(|l| l.contains("elapsed") && (l.contains("left") || l.contains("unknown"))), "{err}");
    assert!(!err.contains('\r') && !err.contains('\u{1b}'), "a bar's control characters: {err:?}");
}

#[test]
fn sigterm_to_shoal_and_its_encoder_still_closes_a_playable_video() {
    if !can_make_videos() {
        return;
    }
    let dir = temp_dir("video-sigterm");
    let mp4 = dir.join("cut.mp4");
    let child = render_flagship(&mp4, &["--fps", "30", "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("render");
    std::thread::sleep(std::time::Duration::from_secs(3));
    // As a scheduler does at a time limit: SIGTERM to every process of the job, the encoder too.
    let pid = child.id().to_string();
    let ffmpeg = Command::new("pgrep").args(["-P", &pid, "-x", "ffmpeg"]).output().expect("pgrep");
    let ffmpeg = String::from_utf8_lossy(&ffmpeg.stdout).trim().to_string();
    assert!(!ffmpeg.is_empty(), "no ffmpeg under shoal {pid}");
    let killed = Command::new("kill").args(["-TERM", &ffmpeg, &pid]).status().expect("kill");
    assert!(killed.success());
    let out = child.wait_with_output().expect("wait");
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let probe = ffprobe(&mp4);
    let frames: u64 = probe.rsplit(',').next().and_then(|n| n.parse().ok()).expect("a frame count");
    assert!(probe.starts_with("h264,320,180,yuv420p,") && frames > 0, "{probe}");
    assert!(!dir.join("cut.mp4.part").exists(), "the unfinished file was left behind");
}
