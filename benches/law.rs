//! Law evaluation cost per vehicle, 10^2 … 10^6 vehicles, k-nearest graph (k = 6), 4 obstacles.
//!
//! `cargo bench --bench law` — numbers go in BENCHMARKS.md.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use shoal::core::{Obstacle, ObstacleId, Vec3};
use shoal::law::{ConsensusLaw, Graph, LawParams, ObstacleField, PARALLEL_MIN_VEHICLES};

/// SplitMix64: a fixed, seeded stream for the bench's positions (no RNG dependency needed).
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Spreads the low 21 bits of `v` three apart (for a 63-bit Morton key).
fn spread_bits(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// n vehicles uniformly in a cube at about 10 m spacing, numbered in Morton (Z-curve) order —
/// the order a fleet generator or a one-off renumbering gives — so that graph neighbours sit
/// near each other in memory. `shuffled` keeps the random numbering instead.
fn fleet(n: usize, shuffled: bool) -> (Vec<Vec3>, f64) {
    let side = 10.0 * (n as f64).cbrt();
    let mut s = 42;
    let mut x: Vec<Vec3> =
        (0..n).map(|_| Vec3::new(splitmix(&mut s), splitmix(&mut s), splitmix(&mut s)) * side).collect();
    if !shuffled {
        let q = |v: f64| ((v / side) * 2_097_151.0) as u64;
        x.sort_by_key(|p| spread_bits(q(p.x)) | spread_bits(q(p.y)) << 1 | spread_bits(q(p.z)) << 2);
    }
    (x, side)
}

fn bench_law(c: &mut Criterion) {
    let mut group = c.benchmark_group("law_fleet_command");
    group.sample_size(20);
    let cases = (2..=6u32).map(|e| (10usize.pow(e), false)).chain([(1_000_000, true)]);
    for (n, shuffled) in cases {
        let (x, side) = fleet(n, shuffled);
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
        let name = if shuffled { "vehicles-random-numbering" } else { "vehicles" };
        group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
            b.iter(|| {
                law.fleet_command(black_box(&x), &field, &mut u).expect("outside zones");
                black_box(&u);
            })
        });
        if n >= PARALLEL_MIN_VEHICLES {
            let name = if shuffled { "vehicles-random-numbering-2-threads" } else { "vehicles-2-threads" };
            group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    law.fleet_command_parallel(black_box(&x), &field, &mut u, 2).expect("outside zones");
                    black_box(&u);
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_law);
criterion_main!(benches);
