//! µs per co-simulation step of the rigid plant, nothing touching (hydrodynamics + thruster allocation and lag +
//! autopilot + one rapier step, and the law at 10 Hz amortised over the 20 physics steps of a
//! control period) for N BlueROV2 Heavy, beside the bare rapier step of the same bodies; and the
//! same step for N REMUS 100 torpedoes (guidance, propeller, fins, cross-flow instead of the
//! autopilot and thrusters).
//!
//! `cargo bench --bench rigid_step` — numbers go in BENCHMARKS.md.

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rapier3d_f64::glamx::DVec3;
use rapier3d_f64::prelude::*;
use shoal::core::{Quat, Vec3, YawMode};
use shoal::law::{ConsensusLaw, Graph, LawParams, ObstacleField};
use shoal::plant::{Environment, RigidPlant, VehicleSetup};

const DT: f64 = 1.0 / 200.0;
const STEPS_PER_TICK: usize = 20;
/// Steps between fresh fleets (100 s at 200 Hz).
const RESTART_STEPS: usize = 20_000;

fn grid(n: usize) -> Vec<Vec3> {
    let side = (n as f64).cbrt().ceil() as usize;
    (0..n)
        .map(|i| Vec3::new((i % side) as f64, ((i / side) % side) as f64, (i / (side * side)) as f64) * 10.0)
        .collect()
}

/// The same bodies in a bare rapier world: same mass properties, collider, parameters; no forces.
struct Bare {
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

impl Bare {
    fn new(positions: &[Vec3], params: IntegrationParameters) -> Self {
        let mut w = Self {
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
        };
        for p in positions {
            let body = RigidBodyBuilder::dynamic()
                .translation(DVec3::new(p.x, p.y, p.z))
                .additional_mass_properties(MassProperties::new(DVec3::ZERO, 13.5, DVec3::new(0.26, 0.23, 0.37)))
                .gyroscopic_forces_enabled(false)
                .can_sleep(false)
                .linvel(DVec3::new(0.1, 0.0, 0.0))
                .build();
            let h = w.bodies.insert(body);
            let co = ColliderBuilder::cuboid(0.2285, 0.2875, 0.127).density(0.0).build();
            w.colliders.insert_with_parent(co, h, &mut w.bodies);
        }
        w
    }

    fn step(&mut self) {
        self.pipeline.step(
            DVec3::ZERO,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}

/// One co-simulation step of N vehicles of `model` at `positions`: formation offsets = the grid
/// itself, plus a common `cruise`, clipped to `limit`: the fleet moves and the law runs, but no
/// two hulls ever meet, so the step measures what it says — nothing touching (without offsets the
/// ring gathers the vehicles into a pile within seconds).
fn co_sim(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    model: &shoal::scenario::VehicleModel,
    positions: &[Vec3],
    cruise: Vec3,
    limit: f64,
) {
    let n = positions.len();
    let setups: Vec<VehicleSetup> = positions
        .iter()
        .map(|p| VehicleSetup {
            hull: model.hull.clone(),
            model: model.rigid.clone(),
            anchored: false,
            position: *p,
            attitude: Quat::identity(),
            yaw_mode: YawMode::Hold,
        })
        .collect();
    let mut plant = RigidPlant::new(&setups, &[], Environment::default(), DT).expect("plant");
    let law = ConsensusLaw::new(
        LawParams { w_p: 0.8, w_c: 4.0 },
        Graph::ring(n.max(3)).expect("ring"),
        Some(positions.to_vec()),
    );
    let field = ObstacleField::default();
    let mut x = positions.to_vec();
    let mut u = vec![Vec3::zeros(); n];
    let mut k = 0usize;
    // SHOAL_BENCH_RESTART_STEPS overrides the restart period (to watch a formation drift).
    let restart = std::env::var("SHOAL_BENCH_RESTART_STEPS").ok().and_then(|v| v.parse().ok()).unwrap_or(RESTART_STEPS);
    group.bench_function(BenchmarkId::new(name, n), |b| {
        b.iter(|| {
            if k.is_multiple_of(STEPS_PER_TICK) {
                for (i, xi) in x.iter_mut().enumerate() {
                    *xi = plant.state(i).position;
                }
                law.fleet_command(&x, &field, &mut u).expect("no obstacles");
                for ui in u.iter_mut() {
                    *ui += cruise;
                    if ui.norm() > limit {
                        *ui *= limit / ui.norm();
                    }
                }
            }
            k += 1;
            // A fresh fleet every 100 s of simulated time: criterion flies millions of steps, and
            // a torpedo formation under the law drifts into contact within minutes (EXPERIMENTS.md
            // §9); the rebuild costs < 1 % of the steps it starts.
            if k.is_multiple_of(restart) {
                plant = RigidPlant::new(&setups, &[], Environment::default(), DT).expect("plant");
            }
            let stats = plant.step(&u);
            assert!(stats.contacts.is_empty(), "the benchmark fleet must not touch: {:?} at step {k}", stats.contacts);
            black_box(stats);
        })
    });
}

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bluerov2 = shoal::scenario::load_model(&root.join("models/bluerov2-heavy.toml")).expect("model");
    let remus = shoal::scenario::load_model(&root.join("models/remus100.toml")).expect("model");
    let mut group = c.benchmark_group("rigid_step");
    group.sample_size(20);
    for n in [5usize, 100, 1000, 10_000] {
        let positions = grid(n);
        group.throughput(Throughput::Elements(n as u64));
        co_sim(&mut group, "co-sim", &bluerov2, &positions, Vec3::new(0.3, 0.0, 0.0), 0.6);
        if n <= 1000 {
            co_sim(&mut group, "torpedo-co-sim", &remus, &positions, Vec3::new(1.5, 0.0, 0.0), 1.5);
        }
        // Bare rapier, the parameters the plant uses (1 substep, no CCD).
        let fast =
            IntegrationParameters { dt: DT, num_solver_iterations: 1, max_ccd_substeps: 0, ..Default::default() };
        let mut bare = Bare::new(&positions, fast);
        group.bench_function(BenchmarkId::new("bare-rapier", n), |b| b.iter(|| bare.step()));
        // Bare rapier with its default solver settings (4 substeps, CCD on), for the record.
        let mut bare_default = Bare::new(&positions, IntegrationParameters { dt: DT, ..Default::default() });
        group.bench_function(BenchmarkId::new("bare-rapier-default-params", n), |b| b.iter(|| bare_default.step()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
