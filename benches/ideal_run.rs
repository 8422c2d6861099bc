//! Wall time of the ideal run of paper 5.2 to 80 s (dopri5, rtol = atol = 1e-10), to set
//! against `benches/scipy_paper_5_2.py` (SciPy solve_ivp RK45 at the same tolerances).
//!
//! `cargo bench --bench ideal_run` — numbers go in BENCHMARKS.md.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use shoal::RunOptions;

fn bench_ideal_run(c: &mut Criterion) {
    let s = shoal::paper_5_2().expect("paper scenario 5.2");
    assert_eq!(s.duration, 80.0);
    let mut group = c.benchmark_group("ideal_run");
    group.bench_function("paper_5_2_dopri5_80s", |b| {
        b.iter(|| {
            let r = shoal::run(black_box(&s), RunOptions::default()).expect("run");
            assert_eq!(r.verdict, shoal::Verdict::Pass);
            black_box(r)
        })
    });
    group.finish();
}

criterion_group!(benches, bench_ideal_run);
criterion_main!(benches);
