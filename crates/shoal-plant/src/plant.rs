//! The rapier world: one dynamic body per vehicle (fixed for an anchored one), obstacles as fixed
//! spheres, and the per-step coupling of hydrodynamics, thrusters and autopilot.

use std::sync::mpsc;

use rapier3d_f64::glamx::{DQuat, DVec3};
use rapier3d_f64::prelude::*;
use shoal_core::{HullShape, Obstacle, Quat, RigidModel, ThrusterSpec, TorpedoSpec, Vec3, VehicleState, YawMode};

use crate::autopilot::Reach;
use crate::current::Current;
use crate::guidance::{Guidance, Shortfall};
use crate::torpedo::{self, Actuators};
use crate::{Allocator, Autopilot, CurrentProfile, Environment, GaussMarkov, Hydro, Six, ThrusterBank};

fn dv(v: &Vec3) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

fn nv(v: DVec3) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

fn nq(q: &DQuat) -> Quat {
    // rapier keeps its rotations normalised.
    Quat::new_unchecked(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z))
}

fn dq(q: &Quat) -> DQuat {
    let c = q.quaternion();
    DQuat::from_xyzw(c.i, c.j, c.k, c.w)
}

/// A vehicle as the plant needs it.
#[derive(Debug, Clone)]
pub struct VehicleSetup {
    /// Hull shape (its collider).
    pub hull: HullShape,
    /// Mass, hydrodynamics, thrusters, autopilot; `None` only for an anchored vehicle.
    pub model: Option<RigidModel>,
    /// Rests on the sea floor: a fixed body.
    pub anchored: bool,
    /// Initial position, m.
    pub position: Vec3,
    /// Initial attitude.
    pub attitude: Quat,
    /// How the autopilot steers yaw.
    pub yaw_mode: YawMode,
}

/// Why the plant could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A vehicle that moves has no rigid-body model.
    #[error("vehicle index {0} has no rigid-body model (mass, hydrodynamics) and is not anchored")]
    NoModel(usize),
    /// A hull the collider builder rejected.
    #[error("vehicle index {0}: its hull shape cannot be made into a collider")]
    BadHull(usize),
}

/// What touched what, as rapier reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// Two vehicle hulls.
    Vehicles(usize, usize),
    /// A vehicle hull and an obstacle's collision sphere.
    Obstacle {
        /// Vehicle index.
        vehicle: usize,
        /// Obstacle index.
        obstacle: usize,
    },
}

/// Figures of one physics step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepStats {
    /// Vehicles whose allocation hit a thruster limit this step.
    pub saturated: usize,
    /// Ideal actuator-disc thruster energy spent this step, J (None if unknown).
    pub energy: Option<f64>,
    /// Contacts that started this step, with the penetration depth rapier reports then, m.
    pub contacts: Vec<(Contact, f64)>,
}

/// What vehicles of one model share (read-only in the step loop): one copy, however many
/// vehicles, so a large fleet's step stays in cache.
struct Shared {
    hydro: Hydro,
    allocator: Allocator,
    /// The speeds the vehicle can reach along its axes (the autopilot clips its command to them).
    reach: Reach,
    /// A torpedo's propeller, fins and guidance (then there are no thrusters).
    torpedo: Option<TorpedoSpec>,
}

impl Shared {
    /// Whether this is the shared data of `model` (whose autopilot gains live per vehicle).
    fn is_for(&self, model: &RigidModel) -> bool {
        self.hydro.model == model.hydro
            && self.allocator.specs() == model.thrusters.as_slice()
            && self.allocator.policy() == model.allocation
            && self.torpedo == model.torpedo
    }
}

struct Driven {
    shared: std::sync::Arc<Shared>,
    bank: ThrusterBank,
    autopilot: Autopilot,
    command: Vec<f64>,
    /// The share of each priority group's demand the allocator produced in the last step.
    authority: [f64; 4],
    /// A torpedo's guidance and servos (instead of autopilot, allocator and thrusters).
    torpedo: Option<TorpedoDrive>,
}

/// A torpedo's moving parts.
struct TorpedoDrive {
    guidance: Guidance,
    actuators: Actuators,
    /// Fins past their stall in the last step.
    stalled: usize,
    /// Fixed servo commands (rpm, fin angles) instead of the guidance's (manoeuvres).
    manual: Option<(f64, Vec<f64>)>,
    /// The propeller's thrust on the hull in the last step, N.
    thrust: f64,
}

/// One vehicle's contribution to a step.
struct Forces {
    force: DVec3,
    torque: DVec3,
    saturated: bool,
    energy: Option<f64>,
}

impl Driven {
    /// Autopilot → allocation → thrust lag → Fossen acceleration → the world force and torque
    /// rapier must apply (or, with `wrench`, that body wrench instead of autopilot and thrusters).
    fn forces(
        &mut self,
        b: &RigidBody,
        command: &Vec3,
        wrench: Option<Six>,
        water_density: f64,
        current: &Vec3,
        dt: f64,
    ) -> Forces {
        let q = nq(b.rotation());
        let nu = Six::new(q.inverse_transform_vector(&nv(b.linvel())), q.inverse_transform_vector(&nv(b.angvel())));
        let sh = &*self.shared;
        let frame = sh.hydro.frame(&q, current);
        let (mut saturated, mut energy) = (false, Some(0.0));
        let tau = match (wrench, self.torpedo.as_mut(), sh.torpedo.as_ref()) {
            (Some(w), _, _) => {
                // The wrench replaces the thrusters: they idle, and report no thrust.
                self.bank.thrust.iter_mut().for_each(|f| *f = 0.0);
                self.authority = [1.0; 4];
                w
            }
            (None, Some(t), Some(spec)) => {
                match &t.manual {
                    Some((rpm, deltas)) => t.actuators.advance(spec, *rpm, deltas, dt),
                    None => {
                        let position = nv(b.translation());
                        let act = &t.actuators;
                        t.guidance.step(spec, &sh.hydro, &frame, &nu, &position, command, act, water_density, dt);
                        let (rpm, deltas) = t.guidance.commands();
                        t.actuators.advance(spec, rpm, deltas, dt);
                    }
                }
                let w = torpedo::wrench(spec, &t.actuators, &nu, &frame.current_body, water_density);
                t.stalled = w.stalled;
                t.thrust = w.thrust;
                saturated = t.actuators.rpm.abs() >= spec.propeller.max_rpm
                    || t.actuators.deltas.iter().zip(&spec.fins).any(|(d, f)| d.abs() >= f.max_angle);
                energy = None;
                w.wrench
            }
            _ => {
                let desired = self.autopilot.wrench_in(&sh.hydro, &frame, &nu, command, &sh.reach, &self.authority, dt);
                self.authority = sh.allocator.allocate_into(&desired, &mut self.command);
                saturated = self.authority.iter().any(|a| *a < 1.0);
                self.bank.advance(sh.allocator.specs(), &self.command, dt);
                energy = self.bank.power(sh.allocator.specs(), water_density).map(|p| p * dt);
                sh.allocator.wrench(&self.bank.thrust)
            }
        };
        let acc = sh.hydro.acceleration_in(&frame, &nu, &tau, dt);
        let model = &sh.hydro.model;
        // What rapier must integrate so that its v and ω follow Fossen's ν̇ exactly:
        // d(R v_b)/dt = R (v̇_b + ω_b × v_b) and d(R ω_b)/dt = R ω̇_b.
        let a_world = q.transform_vector(&(acc.lin + nu.ang.cross(&nu.lin)));
        let torque_world = q.transform_vector(&model.inertia.component_mul(&acc.ang));
        Forces { force: dv(&(model.mass * a_world)), torque: dv(&torque_world), saturated, energy }
    }
}

struct Vehicle {
    body: RigidBodyHandle,
    driven: Option<Driven>,
    command: Vec3,
    /// Whether its allocation hit a thruster limit in the last step.
    saturated: bool,
}

#[derive(Debug, Clone, Copy)]
enum Owner {
    Vehicle(usize),
    Obstacle(usize),
}

/// The rigid-body plant.
pub struct RigidPlant {
    /// Water density, kg/m³ (for the thrusters' power); the rest of the environment is in the
    /// vehicles' hydrodynamics and in `current`.
    water_density: f64,
    current: Current,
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
    vehicles: Vec<Vehicle>,
    obstacle_colliders: Vec<ColliderHandle>,
    owners: std::collections::HashMap<ColliderHandle, Owner>,
    events: ChannelEventCollector,
    collisions: mpsc::Receiver<CollisionEvent>,
    _forces: mpsc::Receiver<ContactForceEvent>,
    _tears: mpsc::Receiver<SoftBodyTearEvent>,
}

fn collider_for(hull: &HullShape) -> Option<ColliderBuilder> {
    Some(match *hull {
        HullShape::Point => return None,
        HullShape::Sphere { radius } => ColliderBuilder::ball(radius),
        HullShape::Capsule { radius, length } => ColliderBuilder::capsule_x(0.5 * length, radius),
        HullShape::Cuboid { half_extents: [a, b, c] } => ColliderBuilder::cuboid(a, b, c),
        HullShape::ConvexHull { ref points } => {
            let pts: Vec<DVec3> = points.iter().map(|p| DVec3::new(p[0], p[1], p[2])).collect();
            return ColliderBuilder::convex_hull(&pts);
        }
    })
}

impl RigidPlant {
    /// A plant of `vehicles` among `obstacles` (each obstacle's collision sphere is a fixed
    /// collider, enabled from its appear time on), stepping by `dt` seconds.
    pub fn new(
        vehicles: &[VehicleSetup],
        obstacles: &[Obstacle],
        env: Environment,
        dt: f64,
    ) -> Result<Self, PlantError> {
        // One substep: plain symplectic Euler per physics step, the scheme the hydrodynamic
        // forces are computed for; nothing moves fast enough to need CCD.
        let params = IntegrationParameters { dt, num_solver_iterations: 1, max_ccd_substeps: 0, ..Default::default() };
        let (ctx, crx) = mpsc::channel();
        let (ftx, frx) = mpsc::channel();
        let (ttx, trx) = mpsc::channel();
        let mut plant = Self {
            water_density: env.water_density,
            current: Current::uniform(env.current),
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
            vehicles: Vec::with_capacity(vehicles.len()),
            obstacle_colliders: Vec::new(),
            owners: std::collections::HashMap::new(),
            events: ChannelEventCollector::new(ctx, ftx, ttx),
            collisions: crx,
            _forces: frx,
            _tears: trx,
        };
        let mut shared_models: Vec<std::sync::Arc<Shared>> = Vec::new();
        for (i, v) in vehicles.iter().enumerate() {
            let pose = Pose::from_parts(dv(&v.position), dq(&v.attitude));
            let (body, driven) = if v.anchored {
                (RigidBodyBuilder::fixed().pose(pose).build(), None)
            } else {
                let model = v.model.as_ref().ok_or(PlantError::NoModel(i))?;
                let h = &model.hydro;
                let mp = MassProperties::new(DVec3::ZERO, h.mass, dv(&h.inertia));
                let body = RigidBodyBuilder::dynamic()
                    .pose(pose)
                    .additional_mass_properties(mp)
                    // Coriolis terms (rigid and added mass) are in our force model instead.
                    .gyroscopic_forces_enabled(false)
                    .can_sleep(false)
                    .build();
                let shared = match shared_models.iter().find(|s| s.is_for(model)) {
                    Some(s) => s.clone(),
                    None => {
                        let hydro = Hydro::new(h.clone(), &env);
                        let allocator = Allocator::new(&model.thrusters, None, model.allocation);
                        let reach = Reach::of(&hydro, &allocator);
                        let torpedo = model.torpedo.clone();
                        let s = std::sync::Arc::new(Shared { hydro, allocator, reach, torpedo });
                        shared_models.push(s.clone());
                        s
                    }
                };
                let driven = Driven {
                    shared,
                    bank: ThrusterBank::new(model.thrusters.len()),
                    autopilot: Autopilot::new(model.autopilot.clone(), v.yaw_mode, &v.attitude),
                    command: Vec::with_capacity(model.thrusters.len()),
                    authority: [1.0; 4],
                    torpedo: model.torpedo.as_ref().map(|spec| TorpedoDrive {
                        guidance: Guidance::new(spec),
                        actuators: Actuators::new(spec),
                        stalled: 0,
                        manual: None,
                        thrust: 0.0,
                    }),
                };
                (body, Some(driven))
            };
            let handle = plant.bodies.insert(body);
            let collider = collider_for(&v.hull);
            if matches!(v.hull, HullShape::ConvexHull { .. }) && collider.is_none() {
                return Err(PlantError::BadHull(i));
            }
            if let Some(cb) = collider {
                let co = cb
                    .density(0.0)
                    .active_events(ActiveEvents::COLLISION_EVENTS)
                    .friction(0.3)
                    .restitution(0.1)
                    .build();
                let ch = plant.colliders.insert_with_parent(co, handle, &mut plant.bodies);
                plant.owners.insert(ch, Owner::Vehicle(i));
            }
            plant.vehicles.push(Vehicle { body: handle, driven, command: Vec3::zeros(), saturated: false });
        }
        for (j, o) in obstacles.iter().enumerate() {
            let body = plant.bodies.insert(RigidBodyBuilder::fixed().translation(dv(&o.centre)));
            let co = ColliderBuilder::ball(o.collision_radius).enabled(o.is_present(0.0)).build();
            let ch = plant.colliders.insert_with_parent(co, body, &mut plant.bodies);
            plant.owners.insert(ch, Owner::Obstacle(j));
            plant.obstacle_colliders.push(ch);
        }
        Ok(plant)
    }

    /// Enables obstacle `j`'s collider (at its appear time).
    pub fn show_obstacle(&mut self, j: usize) {
        if let Some(c) = self.colliders.get_mut(self.obstacle_colliders[j]) {
            c.set_enabled(true);
        }
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    /// Whether there are no vehicles.
    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// Vehicle `i`'s state (position of the CG, attitude, world velocity, current command).
    pub fn state(&self, i: usize) -> VehicleState {
        let v = &self.vehicles[i];
        let b = &self.bodies[v.body];
        VehicleState {
            position: nv(b.translation()),
            attitude: nq(b.rotation()),
            velocity: nv(b.linvel()),
            command: v.command,
        }
    }

    /// Whether vehicle `i`'s allocation hit a thruster limit in the last step.
    pub fn saturated(&self, i: usize) -> bool {
        self.vehicles[i].saturated
    }

    /// Vehicle `i`'s current thrust per thruster, N.
    pub fn thrust(&self, i: usize) -> &[f64] {
        self.vehicles[i].driven.as_ref().map_or(&[], |d| &d.bank.thrust)
    }

    /// Vehicle `i`'s thrust command per thruster in the last step (the allocator's output, within
    /// the limits), N.
    pub fn thrust_command(&self, i: usize) -> &[f64] {
        self.vehicles[i].driven.as_ref().map_or(&[], |d| &d.command)
    }

    /// Vehicle `i`'s attitude target (level at its autopilot's heading, or a torpedo's
    /// guidance's pitch and course; None without either).
    pub fn attitude_target(&self, i: usize) -> Option<Quat> {
        self.vehicles[i].driven.as_ref().map(|d| match &d.torpedo {
            Some(t) => t.guidance.target(),
            None => d.autopilot.target(),
        })
    }

    /// The share of each priority group's demand ([`crate::PRIORITY_GROUPS`]) vehicle `i`'s
    /// allocator produced in the last step (all 1 without thrusters or under a wrench command).
    pub fn authority(&self, i: usize) -> [f64; 4] {
        self.vehicles[i].driven.as_ref().map_or([1.0; 4], |d| d.authority)
    }

    /// Vehicle `i`'s torpedo servos (propeller rpm and fin angles), if it is a torpedo.
    pub fn torpedo_actuators(&self, i: usize) -> Option<&Actuators> {
        self.vehicles[i].driven.as_ref().and_then(|d| d.torpedo.as_ref()).map(|t| &t.actuators)
    }

    /// What torpedo `i` could not follow of its commands so far (None for other vehicles).
    pub fn shortfall(&self, i: usize) -> Option<Shortfall> {
        self.vehicles[i].driven.as_ref().and_then(|d| d.torpedo.as_ref()).map(|t| t.guidance.shortfall)
    }

    /// Torpedo `i`'s loiter centre while it loiters (its command slower than its minimum speed).
    pub fn loiter_centre(&self, i: usize) -> Option<Vec3> {
        self.vehicles[i].driven.as_ref().and_then(|d| d.torpedo.as_ref()).and_then(|t| t.guidance.loiter_centre())
    }

    /// Flies torpedo `i` on fixed servo commands — `rpm` and one angle per fin (rad), clamped to
    /// their limits — instead of its guidance (`None`: the guidance again). Manoeuvres use it.
    /// Returns false if vehicle `i` is not a torpedo.
    pub fn hold_actuators(&mut self, i: usize, commands: Option<(f64, Vec<f64>)>) -> bool {
        match self.vehicles[i].driven.as_mut().and_then(|d| d.torpedo.as_mut()) {
            Some(t) => {
                t.manual = commands;
                true
            }
            None => false,
        }
    }

    /// Torpedo `i`'s propeller thrust on the hull in the last step, N (None for other vehicles).
    pub fn propeller_thrust(&self, i: usize) -> Option<f64> {
        self.vehicles[i].driven.as_ref().and_then(|d| d.torpedo.as_ref()).map(|t| t.thrust)
    }

    /// How many of torpedo `i`'s fins were past their stall in the last step (0 for others).
    pub fn stalled_fins(&self, i: usize) -> usize {
        self.vehicles[i].driven.as_ref().and_then(|d| d.torpedo.as_ref()).map_or(0, |t| t.stalled)
    }

    /// Vehicle `i`'s thrusters.
    pub fn thrusters(&self, i: usize) -> &[ThrusterSpec] {
        self.vehicles[i].driven.as_ref().map_or(&[], |d| d.shared.allocator.specs())
    }

    /// Sets the uniform part of the current for the next steps, m/s.
    pub fn set_current(&mut self, current: Vec3) {
        self.current.set_uniform(current);
    }

    /// Adds a depth profile to the uniform current (or removes it).
    pub fn set_current_profile(&mut self, profile: Option<CurrentProfile>) {
        self.current.set_profile(profile);
    }

    /// Adds a Gauss–Markov wander to the uniform current (or removes it), advanced at the start
    /// of every physics step.
    pub fn set_current_wander(&mut self, wander: Option<GaussMarkov>) {
        self.current.set_wander(wander);
    }

    /// One physics step with the autopilots tracking `commands` (world frame, m/s).
    pub fn step(&mut self, commands: &[Vec3]) -> StepStats {
        self.step_with(commands, None)
    }

    /// One physics step; `wrenches` (body frame, per vehicle) bypasses the autopilot and the
    /// allocator and applies the given wrench directly (tests, external low-level control).
    pub fn step_with(&mut self, commands: &[Vec3], wrenches: Option<&[Six]>) -> StepStats {
        self.step_mixed(commands, |i| wrenches.map(|w| w[i]))
    }

    /// One physics step where `wrench(i)`, when `Some`, replaces vehicle i's autopilot and
    /// allocator with that body wrench (an external low-level controller), the others tracking
    /// `commands`.
    pub fn step_mixed(&mut self, commands: &[Vec3], wrench: impl Fn(usize) -> Option<Six>) -> StepStats {
        let dt = self.params.dt;
        let water_density = self.water_density;
        self.current.advance();
        let mut stats = StepStats { energy: Some(0.0), ..Default::default() };
        // Serial on purpose: spreading the force models over both cores with rayon measured no
        // faster at 10^3–10^4 vehicles (BENCHMARKS.md) — the step is bound by memory and rapier.
        // A vehicle's forces depend on its own body only, so each is applied as it is computed.
        for (i, v) in self.vehicles.iter_mut().enumerate() {
            v.command = commands.get(i).copied().unwrap_or_else(Vec3::zeros);
            let Some(d) = v.driven.as_mut() else { continue };
            let b = &self.bodies[v.body];
            let current = self.current.at(&nv(b.translation()));
            let out = d.forces(b, &v.command, wrench(i), water_density, &current, dt);
            stats.saturated += usize::from(out.saturated);
            v.saturated = out.saturated;
            stats.energy = stats.energy.zip(out.energy).map(|(e, p)| e + p);
            let b = &mut self.bodies[v.body];
            b.reset_forces(false);
            b.reset_torques(false);
            b.add_force(out.force, false);
            b.add_torque(out.torque, false);
        }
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
            &self.events,
        );
        while let Ok(ev) = self.collisions.try_recv() {
            if !ev.started() {
                continue;
            }
            let (a, b) = (self.owners.get(&ev.collider1()).copied(), self.owners.get(&ev.collider2()).copied());
            let contact = match (a, b) {
                (Some(Owner::Vehicle(x)), Some(Owner::Vehicle(y))) => Some(Contact::Vehicles(x.min(y), x.max(y))),
                (Some(Owner::Vehicle(v)), Some(Owner::Obstacle(o)))
                | (Some(Owner::Obstacle(o)), Some(Owner::Vehicle(v))) => {
                    Some(Contact::Obstacle { vehicle: v, obstacle: o })
                }
                _ => None,
            };
            // Penetration at the step the contact began, from rapier's contact manifolds.
            let depth = self
                .narrow_phase
                .contact_pair(ev.collider1(), ev.collider2())
                .map(|pair| pair.manifolds().iter().flat_map(|m| m.points.iter()).map(|p| -p.dist).fold(0.0, f64::max))
                .unwrap_or(0.0);
            stats.contacts.extend(contact.map(|c| (c, depth)));
        }
        stats.contacts.sort_by_key(|(c, _)| match *c {
            Contact::Vehicles(a, b) => (0, a, b),
            Contact::Obstacle { vehicle, obstacle } => (1, vehicle, obstacle),
        });
        stats
    }
}
