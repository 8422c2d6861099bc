//! Frames per second at 1280×720 on this machine's adapter (lavapipe on a machine
//! without a GPU): render only, render + read-back, and render + read-back + H.264 encode (the
//! whole `shoal render` pipeline: render thread, encoder thread, ffmpeg), for the five-vehicle
//! flagship (with the whole overlay: verdict, violations flashing, labels, legend, scale bar) and
//! a 1000-vehicle scene with 100 obstacles. Each iteration is one frame, so
//! criterion's throughput line reads directly in frames per second.
//!
//! `cargo bench --bench render` (high quality); `SHOAL_DRAFT=1 cargo bench --bench render` (draft).

use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use shoal::core::{HullShape, Quat, Vec3};
use shoal_render::video::{Output, Quality, Video};
use shoal_render::{Look, ObstacleLook, Renderer, Settings, Snapshot, VehicleLook};

/// The scene at frame `k` (30 fps): each vehicle drifts towards the middle on a small circle.
fn snapshot(look: &Look, k: u64) -> Snapshot {
    let t = k as f64 / 30.0;
    let n = look.vehicles.len();
    let centre = look.start.iter().sum::<Vec3>() / n as f64;
    let s = (t / 60.0).min(1.0);
    let positions = look
        .start
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let a = 0.5 * t + i as f64;
            p + (centre - p) * 0.7 * s + Vec3::new(a.cos(), a.sin(), 0.2 * a.sin())
        })
        .collect();
    let attitudes = (0..n).map(|i| Quat::from_euler_angles(0.0, 0.0, 0.5 * t + i as f64 + 1.57)).collect();
    Snapshot { t, positions, attitudes }
}

/// The built-in flagship with the overlay busy: a verdict, and a violation every 4 s (half the
/// frames flash a vehicle and an obstacle).
fn flagship() -> Look {
    let mut look = shoal::video::look(&shoal::builtin_scenario().expect("built-in scenario"));
    look.verdict = Some("fail".into());
    look.events = (0..200)
        .map(|k| shoal_render::Event {
            t: 4.0 * k as f64,
            vehicles: vec![k % look.vehicles.len()],
            obstacle: Some(k % look.obstacles.len()),
            label: format!("auv{} x obstacle-{} (hull)", k % 5 + 1, k % 3 + 1),
        })
        .collect();
    look
}

/// 1000 BlueROV2 on a 10 × 10 × 10 lattice 4 m apart, among 100 obstacles.
fn thousand() -> Look {
    let hull = HullShape::Cuboid { half_extents: [0.2285, 0.2875, 0.127] };
    let mut vehicles = Vec::new();
    let mut start = Vec::new();
    for i in 0..1000 {
        vehicles.push(VehicleLook {
            name: format!("auv{i}"),
            hull: hull.clone(),
            offset: Vec3::zeros(),
            face_motion: false,
        });
        start.push(Vec3::new((i % 10) as f64 * 4.0, ((i / 10) % 10) as f64 * 4.0, (i / 100) as f64 * 4.0));
    }
    let obstacles = (0..100)
        .map(|j| {
            let c = Vec3::new(
                (j % 10) as f64 * 4.0 + 2.0,
                ((j / 10) % 10) as f64 * 4.0 + 2.0,
                ((j * 7) % 10) as f64 * 4.0 + 2.0,
            );
            ObstacleLook { centre: c, collision_radius: 0.5, reaction_radius: 1.0, appear_at: 0.0 }
        })
        .collect();
    Look { title: "1000 vehicles".into(), vehicles, obstacles, start, events: vec![], verdict: None }
}

/// High quality (4× MSAA, x264 veryfast), or draft with SHOAL_DRAFT=1 (one sample per pixel,
/// x264 ultrafast).
fn quality() -> Quality {
    if std::env::var_os("SHOAL_DRAFT").is_some() { Quality::Draft } else { Quality::High }
}

/// 1280×720, 30 s trails.
fn settings() -> Settings {
    Settings { antialias: quality().antialias(), ..Settings::default() }
}

/// A renderer with 30 s of trails behind every vehicle; returns the next frame number.
fn warmed(look: &Look) -> (Renderer, u64) {
    let mut r = Renderer::new(look.clone(), settings()).expect("an adapter (install mesa-vulkan-drivers)");
    let warm = 900;
    for k in 0..warm {
        r.skip(&snapshot(look, k)).expect("skip");
    }
    (r, warm)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("render_720p");
    g.sample_size(10).warm_up_time(Duration::from_secs(2)).measurement_time(Duration::from_secs(15));
    g.throughput(Throughput::Elements(1));
    for (name, look) in [("flagship_5", flagship()), ("fleet_1000", thousand())] {
        let (mut r, mut k) = warmed(&look);
        eprintln!("{name}: adapter {}, {}", r.adapter(), r.antialias().as_str());
        g.bench_function(format!("render_only/{name}"), |b| {
            b.iter_custom(|iters| {
                let snaps: Vec<Snapshot> = (0..iters).map(|i| snapshot(&look, k + i)).collect();
                k += iters;
                let start = Instant::now();
                for s in &snaps {
                    r.draw_only(s).expect("draw");
                }
                start.elapsed()
            })
        });
        g.bench_function(format!("render_readback/{name}"), |b| {
            b.iter_custom(|iters| {
                let snaps: Vec<Snapshot> = (0..iters).map(|i| snapshot(&look, k + i)).collect();
                k += iters;
                let start = Instant::now();
                let mut n = 0;
                for s in &snaps {
                    n += r.draw(s).expect("draw").map_or(0, |f| f.rgba.len().min(1));
                }
                n += r.finish().expect("finish").len();
                assert_eq!(n as u64, iters);
                start.elapsed()
            })
        });
        drop(r);
        let mp4 = std::env::temp_dir().join(format!("shoal-bench-{}-{name}.mp4", std::process::id()));
        g.bench_function(format!("render_readback_encode/{name}"), |b| {
            b.iter_custom(|iters| {
                let out = Output { mp4: Some(mp4.clone()), frames_dir: None, fps: 30.0, quality: quality() };
                let (r, k) = warmed(&look);
                let mut v = Video::with_renderer(r, out).expect("video");
                let snaps: Vec<Snapshot> = (0..iters).map(|i| snapshot(&look, k + i)).collect();
                let start = Instant::now();
                for s in snaps {
                    assert!(v.push(s));
                }
                let stats = v.finish().expect("video");
                assert_eq!(stats.frames, iters);
                start.elapsed()
            })
        });
        let _ = std::fs::remove_file(&mp4);
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
