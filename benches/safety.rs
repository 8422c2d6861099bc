//! ns per vehicle-step of the safety pass (shoal-safety's judge: clearance minima over the whole
//! fleet, zones, hulls, separation, and the continuous check of the motion since the last
//! sample) for N BlueROV2 Heavy hulls among N/10 obstacles, at the rigid plant's 200 Hz.
//!
//! `cargo bench --bench safety` — numbers go in BENCHMARKS.md, beside the physics step.

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use shoal::core::{Obstacle, ObstacleId, Quat, Vec3};
use shoal::safety::{Hull, Judge, JudgeConfig, hull_clearance, hull_sweep};

const DT: f64 = 1.0 / 200.0;

/// A lattice of N vehicles 10 m apart (as in the rigid-step bench).
fn lattice(n: usize) -> Vec<Vec3> {
    let side = (n as f64).cbrt().ceil() as usize;
    (0..n)
        .map(|i| Vec3::new((i % side) as f64, ((i / side) % side) as f64, (i / (side * side)) as f64) * 10.0)
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = shoal::scenario::load_model(&Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bluerov2-heavy.toml"))
        .expect("model");
    let mut group = c.benchmark_group("safety");
    group.sample_size(20);
    for n in [5usize, 100, 1000, 10_000] {
        let x0 = lattice(n);
        // One obstacle per ten vehicles, paper-sized (r = 1 m, R = 2.5 m), 1.8 m beside a
        // vehicle's track: each of them is passed through its reaction zone, none is touched.
        let obstacles: Vec<Obstacle> = (0..n.div_ceil(10))
            .map(|j| {
                let p = x0[j * 10] + Vec3::new(0.0, 1.8, 0.0);
                Obstacle::new(ObstacleId::new(format!("o{j}")), p, 1.0, 2.5)
            })
            .collect();
        let hulls = vec![model.hull.clone(); n];
        group.throughput(Throughput::Elements(n as u64));
        for (name, continuous) in [("discrete", false), ("discrete+continuous", true)] {
            let cfg = JudgeConfig { min_separation: Some(0.5), continuous, ..JudgeConfig::default() };
            let mut judge = Judge::new(&obstacles, &hulls, cfg);
            let mut x = x0.clone();
            let q = vec![Quat::identity(); n];
            let mut k = 0u64;
            group.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter(|| {
                    // Every vehicle surges ±4 m along x at up to 0.6 m/s (ω = 0.15 rad/s).
                    let t = k as f64 * DT;
                    let dx = Vec3::new(4.0 * (0.15 * t).sin(), 0.0, 0.0);
                    for (xi, x0i) in x.iter_mut().zip(&x0) {
                        *xi = x0i + dx;
                    }
                    k += 1;
                    black_box(judge.observe(t, &x, &q))
                })
            });
            assert!(judge.findings().is_empty(), "the benchmark fleet must stay clear: {:?}", judge.findings());
            let c = judge.counters();
            assert!(c.reaction_entries > 0 || c.observations < 2_000, "the obstacles are passed: {c:?}");
            eprintln!("{name} n = {n}: {c:?}");
        }
    }
    group.finish();
    // What one near pair costs when it must be asked of parry: the hull's clearance at a pose,
    // and the cast of its motion over one step, grazing the sphere (the judge's worst case).
    let hull = Hull::new(&model.hull).expect("hull");
    let rock = Obstacle::new(ObstacleId::new("rock"), Vec3::new(0.0, 1.2, 0.0), 1.0, 2.5);
    let q = Quat::identity();
    let mut group = c.benchmark_group("safety-pair");
    let (x0, x1) = (Vec3::new(-0.003, 0.0, 0.0), Vec3::new(0.003, 0.0, 0.0));
    group.bench_function("hull-clearance", |b| b.iter(|| hull_clearance(&hull, black_box(&x0), &q, &rock)));
    group.bench_function("hull-cast-one-step", |b| b.iter(|| hull_sweep(&hull, black_box(&x0), &q, &x1, &q, &rock)));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
