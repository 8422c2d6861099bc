//! Law evaluation cost per vehicle, 10^2 … 10^6 vehicles, k-nearest graph (k = 6), 4 obstacles.
//!
//! `cargo bench --bench law` — numbers go in BENCHMARKS.md.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use shoal::core::{Obstacle, ObstacleId, Vec3};
use shoal::law::{ConsensusLaw, Graph, LawParams, ObstacleField};

/// SplitMix64: a fixed, seeded stream for the bench's positions (no RNG dependency needed).
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// n vehicles uniformly in a cube at about 10 m spacing, numbered in spatial (grid-cell) order —
/// the order a fleet generator or a one-off reordering gives — so neighbours sit near in memory.
fn fleet(n: usize) -> (Vec<Vec3>, f64) {
    let side = 10.0 * (n as f64).cbrt();
    let mut s = 42;
    let mut x: Vec<Vec3> = (0..n)
        .map(|_| Vec3::new(splitmix(&mut s), splitmix(&mut s), splitmix(&mut s)) * side)
        .collect();
    let cells = ((n as f64).cbrt() / 2.0).ceil().max(1.0);
    let key = |p: &Vec3| {
        let c = |v: f64| ((v / side * cells) as u64).min(cells as u64 - 1);
        (c(p.z) * cells as u64 + c(p.y)) * cells as u64 + c(p.x)
    };
    x.sort_by_key(key);
    (x, side)
}

fn bench_law(c: &mut Criterion) {
    let mut group = c.benchmark_group("law_fleet_command");
    group.sample_size(20);
    for exp in 2..=6u32 {
        let n = 10usize.pow(exp);
        let (x, side) = fleet(n);
        let graph = Graph::k_nearest(&x, 6).expect("graph");
        let obstacles: Vec<Obstacle> = (0..4)
            .map(|j| {
                let c = Vec3::repeat(side * (0.2 + 0.2 * j as f64));
                Obstacle::new(ObstacleId::new(format!("o{j}")), c, 2.0, 6.0)
            })
            .collect();
        let field = ObstacleField::all(&obstacles);
        // Keep vehicles out of the collision zones so every evaluation succeeds.
        let x: Vec<Vec3> = x
            .into_iter()
            .map(|p| {
                let mut p = p;
                for o in &obstacles {
                    if (p - o.centre).norm() <= 2.5 {
                        p = o.centre + Vec3::new(3.0, 0.0, 0.0);
                    }
                }
                p
            })
            .collect();
        let law = ConsensusLaw::new(LawParams { w_p: 0.8, w_c: 4.0 }, graph, None);
        let mut u = vec![Vec3::zeros(); n];
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::new("vehicles", n), &n, |b, _| {
            b.iter(|| {
                law.fleet_command(black_box(&x), &field, &mut u)
                    .expect("outside zones");
                black_box(&u);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_law);
criterion_main!(benches);
