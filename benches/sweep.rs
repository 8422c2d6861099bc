//! What a sweep of many short runs pays per run: the whole `shoal` process of one run of paper
//! 5.2 (start, validation, the run, its files), and a local `shoal sweep` of 1 000 such runs on
//! the machine's cores (runs per second). The cluster path's overhead is measured against a
//! real Slurm by `benches/slurm_overhead.sh`.
//!
//! `cargo bench --bench sweep` — numbers go in BENCHMARKS.md.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn scenario() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-5-2.toml")
}

fn shoal(args: &[&str]) {
    let status = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("shoal runs");
    assert!(status.success(), "shoal {args:?}: {status}");
}

fn bench_process(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("shoal-bench-process-{}", std::process::id()));
    let (scenario, out) = (scenario(), dir.join("run"));
    let (scenario, out) = (scenario.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    let mut group = c.benchmark_group("process");
    group.sample_size(20);
    group.bench_function("run_paper_5_2_quiet", |b| b.iter(|| shoal(&["run", scenario, "--quiet", "--out", out])));
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

fn bench_local_sweep(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("shoal-bench-sweep-{}", std::process::id()));
    let (scenario, out) = (scenario(), dir.join("sweep.csv"));
    let (scenario, out) = (scenario.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    // 20 values of w_p × 50 seeds = 1 000 runs.
    let values: Vec<String> = (0..20).map(|k| format!("{:.2}", 0.4 + 0.05 * k as f64)).collect();
    let param = format!("law.w-p={}", values.join(","));
    let mut group = c.benchmark_group("sweep_local");
    group.sample_size(10).measurement_time(Duration::from_secs(30)).throughput(Throughput::Elements(1000));
    group.bench_function("paper_5_2_1000_runs", |b| {
        b.iter(|| shoal(&["sweep", scenario, "--param", &param, "--seeds", "50", "--quiet", "--out", out]))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_process, bench_local_sweep);
criterion_main!(benches);
