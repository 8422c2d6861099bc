//! The stateful judge of a run: fed the fleet's poses sample after sample, it keeps the
//! clearance minima, finds every entry into a collision zone (at a sample or, with continuous
//! checks, between two samples), zone crossings, and vehicle–vehicle separation breaches.
//!
//! Cost does not grow as vehicles × obstacles: candidate pairs come from a static grid of
//! obstacles and a grid of vehicles, kept as Verlet lists (all pairs within the watch distance
//! plus a skin) that are rebuilt only when some vehicle has moved half a skin since the last
//! build. Between rebuilds a pair missing from the list provably cannot matter, so the answers
//! are the same as checking every pair.

use shoal_core::{HullShape, Obstacle, Quat, Vec3, ViolationKind, Zone};

use crate::{Hull, close_pairs, hull_clearance, hull_separation, hull_sweep, point_sweep};

/// Hulls closer than this count as touching, m: rapier's default prediction distance, within
/// which it already applies contact impulses (its speculative contacts often stop two bodies
/// 1–2 mm apart: they collided in the plant's dynamics without the shapes overlapping).
pub const TOUCH_TOLERANCE_M: f64 = 2e-3;

/// Hysteresis of the judge's flags, m: a hull that touched (or a pair that came too close)
/// counts as having left only once it is this much clear again, so two bodies resting against
/// each other are one contact, not one per bounce.
pub const RELEASE_M: f64 = 0.01;

/// How the judge works.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JudgeConfig {
    /// The smallest allowed hull-to-hull distance, m; `None`: only touching is a violation.
    pub min_separation: Option<f64>,
    /// Whether to check the motion between consecutive observations (a straight line and a
    /// constant rotation, the motion of a fixed-step integrator over its step). Off where the
    /// integrator locates zone crossings on its own dense output.
    pub continuous: bool,
    /// Verlet-list skin, m: lists are rebuilt when a vehicle has moved half of it.
    pub skin: f64,
}

impl Default for JudgeConfig {
    fn default() -> Self {
        Self { min_separation: None, continuous: true, skin: 1.0 }
    }
}

/// What a finding is about besides the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Other {
    /// An obstacle, by index.
    Obstacle(usize),
    /// Another vehicle, by index.
    Vehicle(usize),
}

/// One violation.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// Time of first contact, s: from the continuous check when it ran, else the sample time.
    pub t: f64,
    /// The vehicle.
    pub vehicle: usize,
    /// The obstacle or the other vehicle.
    pub other: Other,
    /// What happened.
    pub kind: ViolationKind,
    /// How deep, m: penetration depth at the sample (point: r − ‖x − O‖; hull: minus the signed
    /// distance, later deepened by [`Judge::take_deeper`]), or at the closest approach of the
    /// motion for an entry between samples; separation: the minimum minus the distance.
    pub depth: f64,
    /// True when both samples were clear and only the continuous check saw the entry.
    pub between_samples: bool,
    /// Its number among every finding of the run, from 0 in the order found.
    pub serial: u64,
}

/// A crossing of a zone boundary by a reference point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crossing {
    /// Into the reaction zone from outside.
    EnterReaction,
    /// Out of the reaction zone to outside.
    LeaveReaction,
    /// Into the collision zone.
    EnterCollision,
    /// Out of the collision zone.
    LeaveCollision,
}

impl Crossing {
    /// The name used in summaries.
    pub fn as_str(&self) -> &'static str {
        match self {
            Crossing::EnterReaction => "enter-reaction",
            Crossing::LeaveReaction => "leave-reaction",
            Crossing::EnterCollision => "enter-collision",
            Crossing::LeaveCollision => "leave-collision",
        }
    }
}

/// A zone crossing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneCrossing {
    /// When, s.
    pub t: f64,
    /// The vehicle.
    pub vehicle: usize,
    /// The obstacle.
    pub obstacle: usize,
    /// Which boundary, which way.
    pub crossing: Crossing,
}

/// The smallest clearance of one obstacle: (value m, t s, vehicle).
pub type Closest = (f64, f64, usize);

/// Per-obstacle figures over the run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObstacleFigures {
    /// Smallest point clearance over vehicles and samples while present (and, for an entry
    /// between samples, the closest approach of the motion).
    pub min_point: Option<Closest>,
    /// Smallest hull clearance, likewise.
    pub min_hull: Option<Closest>,
    /// Entries of a reference point into the collision zone (at or between samples).
    pub point_entries: u32,
    /// Entries into the reaction zone.
    pub reaction_entries: u32,
}

/// Counters in the style of the Robotarium simulator's, over every observation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Observations (samples of the whole fleet).
    pub observations: u64,
    /// Vehicle-pair samples closer than the minimum separation (or touching, without one).
    pub too_close_samples: u64,
    /// Vehicle–obstacle samples with the point or the hull inside a collision zone.
    pub inside_collision_samples: u64,
    /// Entries into collision zones, point or hull, at or between samples.
    pub collision_entries: u64,
    /// Of those, entries that only the continuous check saw.
    pub between_samples_entries: u64,
    /// Entries into reaction zones.
    pub reaction_entries: u64,
    /// Verlet-list rebuilds (how often the broad phase ran).
    pub rebuilds: u64,
}

#[derive(Debug, Clone, Copy)]
struct ObstaclePair {
    i: u32,
    j: u32,
    zone: Zone,
    hull_inside: bool,
    /// The serial of this pair's open hull finding and its deepest penetration so far.
    open: Option<(u64, f64)>,
}

#[derive(Debug, Clone, Copy)]
struct VehiclePair {
    a: u32,
    b: u32,
    too_close: bool,
    touching: bool,
}

type Cell = (i64, i64, i64);

/// A static uniform grid of obstacles, each in the cells its watch ball (plus skin) overlaps;
/// obstacles too large for the grid are checked for every query.
#[derive(Debug, Clone)]
struct ObstacleGrid {
    cell: f64,
    cells: crate::CellMap<Cell, Vec<u32>>,
    large: Vec<u32>,
    count: u32,
}

impl ObstacleGrid {
    fn new(obstacles: &[Obstacle], reach: impl Fn(usize) -> f64) -> Self {
        let mut radii: Vec<f64> = (0..obstacles.len()).map(&reach).collect();
        radii.sort_by(f64::total_cmp);
        let cell = radii.get(radii.len() / 2).map_or(1.0, |r| (2.0 * r).max(1.0));
        let mut grid =
            Self { cell, cells: crate::CellMap::default(), large: Vec::new(), count: obstacles.len() as u32 };
        for (j, o) in obstacles.iter().enumerate() {
            let r = reach(j);
            let (lo, hi) = (grid.key(&(o.centre.add_scalar(-r))), grid.key(&(o.centre.add_scalar(r))));
            if (hi.0 - lo.0).max(hi.1 - lo.1).max(hi.2 - lo.2) > 8 {
                grid.large.push(j as u32);
                continue;
            }
            for cx in lo.0..=hi.0 {
                for cy in lo.1..=hi.1 {
                    for cz in lo.2..=hi.2 {
                        grid.cells.entry((cx, cy, cz)).or_default().push(j as u32);
                    }
                }
            }
        }
        grid
    }

    fn key(&self, p: &Vec3) -> Cell {
        ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64, (p.z / self.cell).floor() as i64)
    }

    /// Obstacles whose cells the ball (`p`, `r`) overlaps, sorted, without repeats.
    fn candidates(&self, p: &Vec3, r: f64, out: &mut Vec<u32>) {
        out.clear();
        let (lo, hi) = (self.key(&p.add_scalar(-r)), self.key(&p.add_scalar(r)));
        // A query wider than the grid itself (a long step, a diverging scheme): every obstacle.
        let span = |a: i64, b: i64| (b.saturating_sub(a) as u64).saturating_add(1);
        let cells = span(lo.0, hi.0).saturating_mul(span(lo.1, hi.1)).saturating_mul(span(lo.2, hi.2));
        if !(p.iter().all(|c| c.is_finite()) && r.is_finite()) || cells > self.cells.len() as u64 + 8 {
            out.extend(0..self.count);
            return;
        }
        out.extend_from_slice(&self.large);
        for cx in lo.0..=hi.0 {
            for cy in lo.1..=hi.1 {
                for cz in lo.2..=hi.2 {
                    if let Some(js) = self.cells.get(&(cx, cy, cz)) {
                        out.extend_from_slice(js);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// The vehicles that can be nearest to one obstacle: all within 2·S of the nearest when built,
/// valid until the fleet has travelled S (then no other vehicle can have become the nearest).
#[derive(Debug, Clone, Default)]
struct FarList {
    built_at: Option<f64>,
    members: Vec<u32>,
}

/// How far the fleet may travel before a [`FarList`] is rebuilt, in skins.
const FAR_SKINS: f64 = 4.0;

/// The previous observation, for the continuous check.
#[derive(Debug, Clone)]
struct Previous {
    t: f64,
    x: Vec<Vec3>,
    q: Vec<Quat>,
}

/// The judge. Feed it every sample of the run with [`Judge::observe`].
#[derive(Debug, Clone)]
pub struct Judge {
    cfg: JudgeConfig,
    obstacles: Vec<Obstacle>,
    hulls: Vec<Option<Hull>>,
    radius: Vec<f64>,
    max_radius: f64,
    grid: ObstacleGrid,
    anchor: Vec<Vec3>,
    obstacle_pairs: Vec<ObstaclePair>,
    vehicle_pairs: Vec<VehiclePair>,
    far: Vec<FarList>,
    /// Σ over observations of the largest displacement of any vehicle, m.
    travel: f64,
    prev: Option<Previous>,
    figures: Vec<ObstacleFigures>,
    closest_pair: Option<(f64, f64, usize, usize)>,
    counters: Counters,
    findings: Vec<Finding>,
    /// Findings pushed so far over the run (the next finding's serial).
    emitted: u64,
    /// (serial, depth): open hull entries that went deeper since they were reported.
    deeper: Vec<(u64, f64)>,
    crossings: Vec<ZoneCrossing>,
    scratch: Vec<u32>,
    /// The candidates for the fleet's closest pair of hulls (see [`PairCache`]).
    pair_cache: PairCache,
}

/// The pairs of vehicles that could become the fleet's closest pair before the cache is rebuilt
/// (every skin of fleet travel), each with its hull distance when last computed and the
/// relative pose then. A pair is asked of parry again only when its motion since could have
/// brought it below the closest distance so far: the distance can have fallen by at most the
/// change of the relative position plus the farthest any point of each hull moved by its
/// rotation (the chord at its bounding radius).
#[derive(Debug, Clone, Default)]
struct PairCache {
    built_at: Option<f64>,
    pairs: Vec<CachedPair>,
}

#[derive(Debug, Clone)]
struct CachedPair {
    a: u32,
    b: u32,
    /// Hull distance at the last computation, m (−∞ before the first).
    d: f64,
    /// x_a − x_b then.
    rel: Vec3,
    qa: Quat,
    qb: Quat,
}

/// How much the fleet's closest pair may be overestimated, m: a pair is recomputed once it
/// could be more than this below the closest distance so far (the figure is exact to it).
pub const CLOSEST_PAIR_TOLERANCE_M: f64 = 1e-4;

/// How far a rotation from `q0` to `q1` moves a point `r` from the centre, at most: the chord
/// 2 r sin(θ/2), with sin²(θ/2) = 1 − (q0·q1)² (no trigonometry).
fn chord(q0: &Quat, q1: &Quat, r: f64) -> f64 {
    if r == 0.0 || q0 == q1 {
        return 0.0;
    }
    let dot = q0.coords.dot(&q1.coords);
    2.0 * r * (1.0 - dot * dot).max(0.0).sqrt()
}

/// Lowers a running minimum.
fn lower(m: &mut Option<Closest>, candidate: Closest) {
    if m.is_none_or(|m| candidate.0 < m.0) {
        *m = Some(candidate);
    }
}

/// Appends a finding; `emitted` counts every finding ever pushed (a finding's serial).
fn push(findings: &mut Vec<Finding>, counters: &mut Counters, emitted: &mut u64, mut f: Finding) {
    f.serial = *emitted;
    *emitted += 1;
    if matches!(f.kind, ViolationKind::Point | ViolationKind::Hull) {
        counters.collision_entries += 1;
        counters.between_samples_entries += u64::from(f.between_samples);
    }
    findings.push(f);
}

/// Closest point of the segment `x0`–`x1` to `c`: (fraction along it, distance).
fn segment_closest(x0: &Vec3, x1: &Vec3, c: &Vec3) -> (f64, f64) {
    let d = x1 - x0;
    let a = d.norm_squared();
    let s = if a > 0.0 { (-(x0 - c).dot(&d) / a).clamp(0.0, 1.0) } else { 0.0 };
    (s, (x0 + s * d - c).norm())
}

impl Judge {
    /// A judge of vehicles with `hulls` (by index) among `obstacles`.
    pub fn new(obstacles: &[Obstacle], hulls: &[HullShape], cfg: JudgeConfig) -> Self {
        let radius: Vec<f64> = hulls.iter().map(|h| h.bounding_radius()).collect();
        let max_radius = radius.iter().copied().fold(0.0, f64::max);
        let skin = if cfg.skin > 0.0 && cfg.skin.is_finite() { cfg.skin } else { 1.0 };
        let cfg = JudgeConfig { skin, ..cfg };
        let watch = |j: usize| 2.0 * obstacles[j].diagnostic_radius + max_radius + skin;
        Self {
            grid: ObstacleGrid::new(obstacles, watch),
            obstacles: obstacles.to_vec(),
            hulls: hulls.iter().map(Hull::new).collect(),
            radius,
            max_radius,
            anchor: Vec::new(),
            obstacle_pairs: Vec::new(),
            vehicle_pairs: Vec::new(),
            far: vec![FarList::default(); obstacles.len()],
            travel: 0.0,
            prev: None,
            figures: vec![ObstacleFigures::default(); obstacles.len()],
            closest_pair: None,
            counters: Counters::default(),
            findings: Vec::new(),
            emitted: 0,
            deeper: Vec::new(),
            crossings: Vec::new(),
            scratch: Vec::new(),
            pair_cache: PairCache::default(),
            cfg,
        }
    }

    /// The watch distance of vehicle `i` from obstacle `j`'s centre, m: twice the diagnostic
    /// radius plus the hull's bounding radius. Pairs within it are judged at every sample (zones,
    /// hulls, the motion between samples); farther, the obstacle neither acts on the vehicle nor
    /// can be touched by it, and only the clearance minima follow it.
    pub fn watch_distance(&self, i: usize, j: usize) -> f64 {
        2.0 * self.obstacles[j].diagnostic_radius + self.radius[i]
    }

    /// The minimum hull-to-hull distance the judge asks for, m (0 when only touching counts).
    fn separation_threshold(&self) -> f64 {
        self.cfg.min_separation.unwrap_or(TOUCH_TOLERANCE_M)
    }

    fn rebuild(&mut self, x: &[Vec3]) {
        self.counters.rebuilds += 1;
        let skin = self.cfg.skin;
        let moved = |i: usize| self.prev.as_ref().map_or(0.0, |p| (x[i] - p.x[i]).norm());
        // Obstacle pairs: within watch + skin + this observation's motion (so the whole motion
        // since the last sample is covered too). States carry over for pairs kept.
        let old = std::mem::take(&mut self.obstacle_pairs);
        let mut kept = old.iter().peekable();
        let mut pairs = Vec::with_capacity(old.len());
        let mut scratch = std::mem::take(&mut self.scratch);
        for (i, xi) in x.iter().enumerate() {
            let reach = skin + moved(i);
            self.grid.candidates(xi, reach, &mut scratch);
            for &j in &scratch {
                let o = &self.obstacles[j as usize];
                if (xi - o.centre).norm() > self.watch_distance(i, j as usize) + reach {
                    continue;
                }
                let mut p = ObstaclePair { i: i as u32, j, zone: Zone::Safe, hull_inside: false, open: None };
                while let Some(k) = kept.next_if(|k| (k.i, k.j) <= (p.i, p.j)) {
                    if (k.i, k.j) == (p.i, p.j) {
                        (p.zone, p.hull_inside, p.open) = (k.zone, k.hull_inside, k.open);
                    }
                }
                pairs.push(p);
            }
        }
        self.scratch = scratch;
        self.obstacle_pairs = pairs;
        // Vehicle pairs: within both bounding radii + the threshold + skin.
        let reach = 2.0 * self.max_radius + self.separation_threshold() + skin;
        let old = std::mem::take(&mut self.vehicle_pairs);
        let mut kept = old.iter().peekable();
        self.vehicle_pairs = close_pairs(x, reach)
            .into_iter()
            .map(|(a, b)| {
                let mut p = VehiclePair { a: a as u32, b: b as u32, too_close: false, touching: false };
                while let Some(k) = kept.next_if(|k| (k.a, k.b) <= (p.a, p.b)) {
                    if (k.a, k.b) == (p.a, p.b) {
                        (p.too_close, p.touching) = (k.too_close, k.touching);
                    }
                }
                p
            })
            .collect();
        self.anchor.clear();
        self.anchor.extend_from_slice(x);
    }

    fn needs_rebuild(&self, x: &[Vec3]) -> bool {
        let half = 0.5 * self.cfg.skin;
        self.anchor.len() != x.len()
            || x.iter().zip(&self.anchor).any(|(a, b)| (a - b).norm_squared() > half * half)
            // A step longer than half a skin: the motion since the last sample must be covered.
            || self.prev.as_ref().is_some_and(|p| p.x.iter().zip(x).any(|(a, b)| (a - b).norm_squared() > half * half))
    }

    /// Rebuilds the lists at `x`; pairs dropped are farther than watch + skin now, so outside
    /// every zone: their leaving is recorded at `t`.
    fn refresh(&mut self, t: f64, x: &[Vec3]) {
        let before = self.obstacle_pairs.clone();
        self.rebuild(x);
        let mut dropped = Vec::new();
        let mut now = self.obstacle_pairs.iter().peekable();
        for p in before.iter().filter(|p| p.zone != Zone::Safe) {
            while now.next_if(|k| (k.i, k.j) < (p.i, p.j)).is_some() {}
            if now.peek().is_none_or(|k| (k.i, k.j) != (p.i, p.j)) {
                dropped.push(*p);
            }
        }
        for p in dropped {
            self.leave(t, p.i as usize, p.j as usize, p.zone);
        }
    }

    /// Judges the fleet at poses (`x`, `q`) at time `t` (after the previous observation). Returns
    /// whether some reference point is inside a collision zone.
    pub fn observe(&mut self, t: f64, x: &[Vec3], q: &[Quat]) -> bool {
        self.counters.observations += 1;
        let (f0, c0) = (self.findings.len(), self.crossings.len());
        if let Some(p) = &self.prev {
            self.travel += p.x.iter().zip(x).map(|(a, b)| (a - b).norm_squared()).fold(0.0, f64::max).sqrt();
        }
        self.far_minima(t, x, q);
        if self.needs_rebuild(x) {
            self.refresh(t, x);
        }
        let prev = if self.cfg.continuous { self.prev.take() } else { None };
        let mut pairs = std::mem::take(&mut self.obstacle_pairs);
        let mut inside_any = false;
        for p in &mut pairs {
            inside_any |= self.judge_obstacle_pair(t, x, q, prev.as_ref(), p);
        }
        self.obstacle_pairs = pairs;
        let mut vpairs = std::mem::take(&mut self.vehicle_pairs);
        for p in &mut vpairs {
            self.judge_vehicle_pair(t, x, q, p);
        }
        self.vehicle_pairs = vpairs;
        self.closest_pair_far(t, x, q);
        self.prev = Some(match prev {
            Some(mut p) => {
                p.t = t;
                p.x.copy_from_slice(x);
                p.q.copy_from_slice(q);
                p
            }
            None => Previous { t, x: x.to_vec(), q: q.to_vec() },
        });
        // Entries dated within the motion come before the sample's own events (stable: pair
        // order among equal times).
        self.findings[f0..].sort_by(|a, b| a.t.total_cmp(&b.t));
        self.crossings[c0..].sort_by(|a, b| a.t.total_cmp(&b.t));
        inside_any
    }

    /// Updates the clearance minima (and hull entries) at an intermediate sample `t`, without
    /// zone crossings or the continuous check: for integrators that locate crossings themselves
    /// and sample the dense output in between.
    pub fn sample(&mut self, t: f64, x: &[Vec3], q: &[Quat]) {
        if self.needs_rebuild(x) {
            self.refresh(t, x);
        }
        let mut pairs = std::mem::take(&mut self.obstacle_pairs);
        for p in &mut pairs {
            let (i, j) = (p.i as usize, p.j as usize);
            if self.obstacles[j].is_present(t) {
                let c = self.obstacles[j].point_clearance(&x[i]);
                lower(&mut self.figures[j].min_point, (c, t, i));
                self.judge_hull(t, i, j, c, &x[i], &q[i], None, false, p);
            }
        }
        self.obstacle_pairs = pairs;
    }

    /// Clearance minima of every obstacle over the whole fleet, exact, at a cost of a few
    /// vehicles per obstacle per sample (see [`FarList`]).
    fn far_minima(&mut self, t: f64, x: &[Vec3], q: &[Quat]) {
        let span = FAR_SKINS * self.cfg.skin;
        for j in 0..self.obstacles.len() {
            let o = &self.obstacles[j];
            if !o.is_present(t) {
                continue;
            }
            let far = &mut self.far[j];
            if far.built_at.is_none_or(|b| self.travel - b > span) {
                let nearest = x.iter().map(|xi| (xi - o.centre).norm_squared()).fold(f64::INFINITY, f64::min).sqrt();
                // Wide enough that a bigger hull behind the nearest point is not left out.
                let lim = (nearest + 2.0 * span + 2.0 * self.max_radius).powi(2);
                far.members.clear();
                far.members.extend((0..x.len() as u32).filter(|&i| (x[i as usize] - o.centre).norm_squared() <= lim));
                far.built_at = Some(self.travel);
            }
            let fig = &mut self.figures[j];
            for &i in &far.members {
                let i = i as usize;
                let c = o.point_clearance(&x[i]);
                lower(&mut fig.min_point, (c, t, i));
                if fig.min_hull.is_none_or(|m| c - self.radius[i] < m.0) {
                    let hc = self.hulls[i].as_ref().map_or(c, |h| hull_clearance(h, &x[i], &q[i], o));
                    lower(&mut fig.min_hull, (hc, t, i));
                }
            }
        }
    }

    fn leave(&mut self, t: f64, i: usize, j: usize, zone: Zone) {
        let crossing = match zone {
            Zone::Safe => return,
            Zone::Reaction => Crossing::LeaveReaction,
            Zone::Collision => Crossing::LeaveCollision,
        };
        self.crossings.push(ZoneCrossing { t, vehicle: i, obstacle: j, crossing });
    }

    /// Hull clearance of pair `p` at the sample (computed only when it can matter), its minimum,
    /// and hull entries.
    #[allow(clippy::too_many_arguments)]
    fn judge_hull(
        &mut self,
        t: f64,
        i: usize,
        j: usize,
        c: f64,
        x: &Vec3,
        q: &Quat,
        prev: Option<&Previous>,
        quiet: bool,
        p: &mut ObstaclePair,
    ) {
        // The hull is at least (point clearance − bounding radius) away: ask parry only when that
        // bound could be a touch or beat the minimum so far.
        let bound = c - self.radius[i];
        let min_so_far = self.figures[j].min_hull.map(|m| m.0);
        if !(bound <= TOUCH_TOLERANCE_M || p.hull_inside || min_so_far.is_none_or(|m| bound < m)) {
            return;
        }
        let o = &self.obstacles[j];
        let Some(hull) = &self.hulls[i] else {
            // A point hull: its clearance is the point's (its entries are point entries).
            lower(&mut self.figures[j].min_hull, (c, t, i));
            return;
        };
        let hc = hull_clearance(hull, x, q, o);
        lower(&mut self.figures[j].min_hull, (hc, t, i));
        let inside = hc <= if p.hull_inside { TOUCH_TOLERANCE_M + RELEASE_M } else { TOUCH_TOLERANCE_M };
        if inside && c > 0.0 {
            self.counters.inside_collision_samples += 1;
        }
        if inside && !p.hull_inside && c > 0.0 && !quiet {
            // Entered at this sample: the continuous check dates the first touch.
            let when = prev.and_then(|pv| {
                hull_sweep(hull, &pv.x[i], &pv.q[i], x, q, o).map(|s| pv.t + s.clamp(0.0, 1.0) * (t - pv.t))
            });
            let f = Finding {
                t: when.unwrap_or(t),
                vehicle: i,
                other: Other::Obstacle(j),
                kind: ViolationKind::Hull,
                depth: (-hc).max(0.0),
                between_samples: false,
                serial: 0,
            };
            p.open = Some((self.emitted, f.depth));
            push(&mut self.findings, &mut self.counters, &mut self.emitted, f);
        } else if let Some((serial, deepest)) = p.open.filter(|_| inside)
            && -hc > deepest
        {
            // Still inside and deeper: the entry's depth is its deepest penetration.
            p.open = Some((serial, -hc));
            self.deeper.push((serial, -hc));
        }
        if !inside {
            p.open = None;
        }
        p.hull_inside = inside;
    }

    fn judge_obstacle_pair(
        &mut self,
        t: f64,
        x: &[Vec3],
        q: &[Quat],
        prev: Option<&Previous>,
        p: &mut ObstaclePair,
    ) -> bool {
        let (i, j) = (p.i as usize, p.j as usize);
        if !self.obstacles[j].is_present(t) {
            self.leave(t, i, j, p.zone);
            (p.zone, p.hull_inside, p.open) = (Zone::Safe, false, None);
            return false;
        }
        // The continuous check applies to a motion during which the obstacle was present.
        let prev = prev.filter(|pv| self.obstacles[j].is_present(pv.t));
        let xi = x[i];
        let o = &self.obstacles[j];
        let (centre, r) = (o.centre, o.collision_radius);
        let c = o.point_clearance(&xi);
        let z = o.zone_of(&xi);
        lower(&mut self.figures[j].min_point, (c, t, i));
        let mut swept_point = false;
        if let Some(pv) = prev.filter(|_| p.zone != Zone::Collision && z != Zone::Collision) {
            let x0 = pv.x[i];
            if let Some(s) = point_sweep(&x0, &xi, o) {
                // In and out between the two samples.
                swept_point = true;
                let dt = t - pv.t;
                let (s_closest, closest) = segment_closest(&x0, &xi, &centre);
                let (d, f) = (xi - x0, x0 - centre);
                let (a, b, cc) = (d.norm_squared(), 2.0 * f.dot(&d), f.norm_squared() - r * r);
                let s_out = (-b + (b * b - 4.0 * a * cc).max(0.0).sqrt()) / (2.0 * a);
                let fig = &mut self.figures[j];
                if p.zone == Zone::Safe {
                    fig.reaction_entries += 1;
                    self.counters.reaction_entries += 1;
                }
                fig.point_entries += 1;
                lower(&mut fig.min_point, (closest - r, pv.t + s_closest * dt, i));
                lower(&mut fig.min_hull, (closest - r, pv.t + s_closest * dt, i));
                let (t_in, t_out) = (pv.t + s * dt, pv.t + s_out.min(1.0) * dt);
                let crossing = |t, crossing| ZoneCrossing { t, vehicle: i, obstacle: j, crossing };
                if p.zone == Zone::Safe {
                    self.crossings.push(crossing(t_in, Crossing::EnterReaction));
                }
                self.crossings.push(crossing(t_in, Crossing::EnterCollision));
                self.crossings.push(crossing(t_out, Crossing::LeaveCollision));
                if z == Zone::Safe {
                    self.crossings.push(crossing(t_out, Crossing::LeaveReaction));
                }
                // The sample's own zone is where the motion ended: no second crossing below.
                p.zone = z;
                let f = Finding {
                    t: t_in,
                    vehicle: i,
                    other: Other::Obstacle(j),
                    kind: ViolationKind::Point,
                    depth: r - closest,
                    between_samples: true,
                    serial: 0,
                };
                push(&mut self.findings, &mut self.counters, &mut self.emitted, f);
            }
        }
        // The hull between samples: a touch that both samples miss.
        if let (Some(pv), Some(hull)) = (prev, &self.hulls[i])
            && !swept_point
            && !p.hull_inside
            && c > 0.0
            && segment_closest(&pv.x[i], &xi, &centre).1 <= r + self.radius[i]
            && hull_clearance(hull, &xi, &q[i], o) > TOUCH_TOLERANCE_M
            && let Some(s) = hull_sweep(hull, &pv.x[i], &pv.q[i], &xi, &q[i], o).filter(|s| *s < 1.0)
        {
            let dt = t - pv.t;
            let (sc, _) = segment_closest(&pv.x[i], &xi, &centre);
            let xm = pv.x[i] + sc * (xi - pv.x[i]);
            let qm = pv.q[i].slerp(&q[i], sc);
            let hc_mid = hull_clearance(hull, &xm, &qm, o);
            lower(&mut self.figures[j].min_hull, (hc_mid.min(0.0), pv.t + sc * dt, i));
            let f = Finding {
                t: pv.t + s * dt,
                vehicle: i,
                other: Other::Obstacle(j),
                kind: ViolationKind::Hull,
                depth: (-hc_mid).max(0.0),
                between_samples: true,
                serial: 0,
            };
            push(&mut self.findings, &mut self.counters, &mut self.emitted, f);
        }
        // With a point entry in the motion the hull's entry is that same event: its state is
        // still kept current, without a second finding.
        self.judge_hull(t, i, j, c, &xi, &q[i], if swept_point { None } else { prev }, swept_point, p);
        // Point zones at the sample.
        let before = p.zone;
        if z != before {
            let crossing = |t, crossing| ZoneCrossing { t, vehicle: i, obstacle: j, crossing };
            match (before, z) {
                (Zone::Safe, Zone::Reaction) => {
                    self.figures[j].reaction_entries += 1;
                    self.counters.reaction_entries += 1;
                    self.crossings.push(crossing(t, Crossing::EnterReaction));
                }
                (Zone::Reaction, Zone::Safe) => self.crossings.push(crossing(t, Crossing::LeaveReaction)),
                (_, Zone::Collision) => {
                    if before == Zone::Safe {
                        self.figures[j].reaction_entries += 1;
                        self.counters.reaction_entries += 1;
                    }
                    self.figures[j].point_entries += 1;
                    // The continuous check dates the entry within the motion.
                    let o = &self.obstacles[j];
                    let when = prev.and_then(|pv| point_sweep(&pv.x[i], &xi, o).map(|s| pv.t + s * (t - pv.t)));
                    let t_in = when.unwrap_or(t);
                    if before == Zone::Safe {
                        self.crossings.push(crossing(t_in, Crossing::EnterReaction));
                    }
                    self.crossings.push(crossing(t_in, Crossing::EnterCollision));
                    let f = Finding {
                        t: t_in,
                        vehicle: i,
                        other: Other::Obstacle(j),
                        kind: ViolationKind::Point,
                        depth: -c,
                        between_samples: false,
                        serial: 0,
                    };
                    push(&mut self.findings, &mut self.counters, &mut self.emitted, f);
                }
                (Zone::Collision, _) => {
                    self.crossings.push(crossing(t, Crossing::LeaveCollision));
                    if z == Zone::Safe {
                        self.crossings.push(crossing(t, Crossing::LeaveReaction));
                    }
                }
                _ => {}
            }
            p.zone = z;
        }
        let inside = z == Zone::Collision;
        self.counters.inside_collision_samples += u64::from(inside);
        inside
    }

    /// The run's closest pair of hulls over the whole fleet, however far apart the vehicles
    /// stay, to [`CLOSEST_PAIR_TOLERANCE_M`]: the cached candidates ([`PairCache`]), each asked
    /// of parry only when it may have come closer than the closest so far.
    fn closest_pair_far(&mut self, t: f64, x: &[Vec3], q: &[Quat]) {
        if x.len() < 2 {
            return;
        }
        let span = self.cfg.skin;
        if self.pair_cache.built_at.is_none_or(|b| self.travel - b > span) {
            self.rebuild_pair_cache(x, q, span);
        }
        let mut best = self.closest_pair.map_or(f64::INFINITY, |c| c.0);
        let mut cache = std::mem::take(&mut self.pair_cache);
        for p in &mut cache.pairs {
            let (a, b) = (p.a as usize, p.b as usize);
            // How far it may have closed in and still not beat the closest so far.
            let margin = p.d - best + CLOSEST_PAIR_TOLERANCE_M;
            let shift = ((x[a] - x[b]) - p.rel).norm_squared();
            if margin >= 0.0 && shift <= margin * margin {
                let turned = chord(&p.qa, &q[a], self.radius[a]) + chord(&p.qb, &q[b], self.radius[b]);
                if shift.sqrt() + turned <= margin {
                    continue;
                }
            }
            p.d = self.pair_distance(a, b, x, q);
            (p.rel, p.qa, p.qb) = (x[a] - x[b], q[a], q[b]);
            if p.d < best {
                best = p.d;
                self.closest_pair = Some((p.d, t, a, b));
            }
        }
        self.pair_cache = cache;
    }

    /// Hull distance of vehicles `a` and `b` (point distance less the radii for points).
    fn pair_distance(&self, a: usize, b: usize, x: &[Vec3], q: &[Quat]) -> f64 {
        match (&self.hulls[a], &self.hulls[b]) {
            (Some(ha), Some(hb)) => hull_separation(ha, &x[a], &q[a], hb, &x[b], &q[b]),
            _ => (x[a] - x[b]).norm() - self.radius[a] - self.radius[b],
        }
    }

    /// The candidates: every pair whose reference points are within the closest hull distance
    /// known (found first if none is) plus both bounding radii plus twice `span` (each vehicle
    /// moves at most `span` before the next rebuild), from a grid — so no pair left out can come
    /// closer than the closest so far before then.
    fn rebuild_pair_cache(&mut self, x: &[Vec3], q: &[Quat], span: f64) {
        let mut best = self.closest_pair.map_or(f64::INFINITY, |c| c.0);
        if !best.is_finite() {
            // Some pair's distance bounds the closest: the nearest points within a reach that
            // doubles until it holds a pair.
            let mut reach = 2.0 * self.max_radius + span;
            let pairs = loop {
                let pairs = close_pairs(x, reach);
                if !pairs.is_empty() || !reach.is_finite() {
                    break pairs;
                }
                reach *= 2.0;
            };
            best = pairs.iter().map(|&(a, b)| self.pair_distance(a, b, x, q)).fold(f64::INFINITY, f64::min);
        }
        let reach = best + 2.0 * self.max_radius + 2.0 * span;
        self.pair_cache.pairs = close_pairs(x, reach)
            .into_iter()
            .map(|(a, b)| CachedPair {
                a: a as u32,
                b: b as u32,
                // Not computed yet: asked of parry at the first look.
                d: f64::NEG_INFINITY,
                rel: x[a] - x[b],
                qa: q[a],
                qb: q[b],
            })
            .collect();
        self.pair_cache.built_at = Some(self.travel);
    }

    fn judge_vehicle_pair(&mut self, t: f64, x: &[Vec3], q: &[Quat], p: &mut VehiclePair) {
        let (a, b) = (p.a as usize, p.b as usize);
        let threshold = self.separation_threshold();
        let apart = (x[a] - x[b]).norm();
        // Asked of parry: pairs whose reference points are within two bounding radii of the
        // largest hull plus the threshold (so the closest pair is known), and pairs flagged.
        if apart > 2.0 * self.max_radius + threshold && !p.too_close && !p.touching {
            return;
        }
        let d = self.pair_distance(a, b, x, q);
        if self.closest_pair.is_none_or(|c| d < c.0) {
            self.closest_pair = Some((d, t, a, b));
        }
        let too_close = d < if p.too_close { threshold + RELEASE_M } else { threshold };
        if let Some(min) = self.cfg.min_separation
            && too_close
            && !p.too_close
        {
            let f = Finding {
                t,
                vehicle: a,
                other: Other::Vehicle(b),
                kind: ViolationKind::Separation,
                depth: min - d,
                between_samples: false,
                serial: 0,
            };
            push(&mut self.findings, &mut self.counters, &mut self.emitted, f);
        }
        // Points (the paper's vehicles) have no extent to touch with: gathering at one point is
        // the law's goal, not a collision.
        let touch = if p.touching { TOUCH_TOLERANCE_M + RELEASE_M } else { TOUCH_TOLERANCE_M };
        let touching = d <= touch && self.hulls[a].is_some() && self.hulls[b].is_some();
        if touching && !p.touching {
            let f = Finding {
                t,
                vehicle: a,
                other: Other::Vehicle(b),
                kind: ViolationKind::Contact,
                depth: (-d).max(0.0),
                between_samples: false,
                serial: 0,
            };
            push(&mut self.findings, &mut self.counters, &mut self.emitted, f);
        }
        let counted = if self.cfg.min_separation.is_some() { too_close } else { touching };
        self.counters.too_close_samples += u64::from(counted);
        (p.too_close, p.touching) = (too_close, touching);
    }

    /// Violations found so far, in the order found.
    pub fn findings(&self) -> &[Finding] {
        &self.findings
    }

    /// Takes the violations found so far.
    pub fn take_findings(&mut self) -> Vec<Finding> {
        std::mem::take(&mut self.findings)
    }

    /// Takes the depth updates since the last call: (serial of a hull finding — its index among
    /// every finding of the run, in order — and its new, deeper penetration, m). A hull entry's
    /// depth is the deepest penetration while it lasts.
    pub fn take_deeper(&mut self) -> Vec<(u64, f64)> {
        std::mem::take(&mut self.deeper)
    }

    /// Takes the zone crossings found so far.
    pub fn take_crossings(&mut self) -> Vec<ZoneCrossing> {
        std::mem::take(&mut self.crossings)
    }

    /// Per-obstacle figures.
    pub fn figures(&self) -> &[ObstacleFigures] {
        &self.figures
    }

    /// The smallest hull-to-hull distance among pairs near enough to be asked: (m, t, a, b).
    pub fn closest_pair(&self) -> Option<(f64, f64, usize, usize)> {
        self.closest_pair
    }

    /// The counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_core::ObstacleId;

    /// A small deterministic generator (xorshift64*), so the test needs no RNG crate.
    struct Gen(u64);
    impl Gen {
        fn unit(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
    }

    /// Vehicles wandering among obstacles, some steps long, some obstacles appearing late.
    type Frames = Vec<Vec<(Vec3, Quat)>>;

    fn world(seed: u64) -> (Vec<Obstacle>, Vec<HullShape>, Frames) {
        let mut g = Gen(seed);
        let obstacles: Vec<Obstacle> = (0..40)
            .map(|j| {
                let r = g.range(0.1, 1.0);
                let mut o = Obstacle::new(
                    ObstacleId::new(format!("o{j}")),
                    Vec3::new(g.range(0.0, 40.0), g.range(0.0, 40.0), g.range(0.0, 6.0)),
                    r,
                    r + g.range(0.1, 2.0),
                );
                o.appear_at = if j % 7 == 0 { g.range(0.0, 3.0) } else { 0.0 };
                o
            })
            .collect();
        let hulls: Vec<HullShape> = (0..60)
            .map(|i| match i % 3 {
                0 => HullShape::Point,
                1 => HullShape::Sphere { radius: 0.3 },
                _ => HullShape::Capsule { radius: 0.15, length: 0.9 },
            })
            .collect();
        let mut x: Vec<Vec3> =
            (0..60).map(|_| Vec3::new(g.range(0.0, 40.0), g.range(0.0, 40.0), g.range(0.0, 6.0))).collect();
        let mut yaw: Vec<f64> = (0..60).map(|_| g.range(-3.0, 3.0)).collect();
        let v: Vec<Vec3> =
            (0..60).map(|_| Vec3::new(g.range(-2.0, 2.0), g.range(-2.0, 2.0), g.range(-0.3, 0.3))).collect();
        let mut frames = Vec::new();
        for k in 0..400 {
            // Every 50th step is 40 times longer: a jump of up to ~3 m.
            let dt = if k % 50 == 49 { 2.0 } else { 0.05 };
            for i in 0..60 {
                x[i] += v[i] * dt;
                yaw[i] += 0.4 * dt;
            }
            frames.push(x.iter().zip(&yaw).map(|(p, y)| (*p, Quat::from_euler_angles(0.0, 0.0, *y))).collect());
        }
        (obstacles, hulls, frames)
    }

    fn judged(skin: f64, seed: u64) -> (Vec<Finding>, Vec<ZoneCrossing>, Vec<ObstacleFigures>, Counters) {
        let (obstacles, hulls, frames) = world(seed);
        let mut judge =
            Judge::new(&obstacles, &hulls, JudgeConfig { min_separation: Some(0.2), continuous: true, skin });
        for (k, f) in frames.iter().enumerate() {
            let (x, q): (Vec<Vec3>, Vec<Quat>) = f.iter().copied().unzip();
            judge.observe(k as f64 * 0.05, &x, &q);
        }
        (judge.take_findings(), judge.take_crossings(), judge.figures().to_vec(), judge.counters())
    }

    #[test]
    fn the_closest_pair_is_the_brute_force_minimum_over_every_observation() {
        for seed in [1, 2, 3, 4] {
            let (obstacles, hulls, frames) = world(seed);
            // Spread out (×4): most of the time no two hulls are near, the far cache's case.
            let frames: Frames = frames.iter().map(|f| f.iter().map(|(p, q)| (p * 4.0, *q)).collect()).collect();
            let mut judge =
                Judge::new(&obstacles, &hulls, JudgeConfig { min_separation: None, continuous: true, skin: 1.0 });
            let shapes: Vec<Option<Hull>> = hulls.iter().map(Hull::new).collect();
            let mut brute = (f64::INFINITY, 0.0, 0, 0);
            for (k, f) in frames.iter().enumerate() {
                let t = k as f64 * 0.05;
                let (x, q): (Vec<Vec3>, Vec<Quat>) = f.iter().copied().unzip();
                judge.observe(t, &x, &q);
                for a in 0..x.len() {
                    for b in a + 1..x.len() {
                        let d = match (&shapes[a], &shapes[b]) {
                            (Some(ha), Some(hb)) => hull_separation(ha, &x[a], &q[a], hb, &x[b], &q[b]),
                            _ => (x[a] - x[b]).norm() - hulls[a].bounding_radius() - hulls[b].bounding_radius(),
                        };
                        if d < brute.0 {
                            brute = (d, t, a, b);
                        }
                    }
                }
            }
            let (d, t, a, b) = judge.closest_pair().expect("a closest pair");
            assert!(
                d >= brute.0 - 1e-12 && d <= brute.0 + CLOSEST_PAIR_TOLERANCE_M,
                "seed {seed}: judge {d} at {t} s ({a}, {b}), every pair {} at {} s ({}, {})",
                brute.0,
                brute.1,
                brute.2,
                brute.3
            );
        }
    }

    #[test]
    fn the_broad_phase_finds_exactly_what_checking_every_pair_finds() {
        for seed in [1, 2, 3] {
            // A skin larger than the world puts every pair in every list: the brute-force answer.
            let (f_all, c_all, fig_all, n_all) = judged(1e4, seed);
            let (f, c, fig, n) = judged(1.0, seed);
            assert!(f_all.len() > 5 && c_all.len() > 20, "seed {seed}: the world exercises the judge");
            assert!(f_all.iter().any(|f| f.between_samples), "seed {seed}: some entries only the sweep sees");
            assert!(f_all.iter().any(|f| f.kind == ViolationKind::Separation), "seed {seed}");
            assert_eq!(f, f_all, "seed {seed}: findings");
            assert_eq!(c, c_all, "seed {seed}: crossings");
            assert_eq!(fig, fig_all, "seed {seed}: figures");
            assert!(n.rebuilds > n_all.rebuilds, "seed {seed}: the small skin rebuilds its lists");
            assert_eq!(
                Counters { rebuilds: 0, ..n },
                Counters { rebuilds: 0, ..n_all },
                "seed {seed}: counters other than rebuilds"
            );
        }
    }

    /// Regression: an explicit scheme that diverges moved a vehicle ~1e100 m in a step, and the
    /// broad phase walked every grid cell of that motion (a run of 80 s took minutes).
    #[test]
    fn a_diverging_vehicle_does_not_stall_the_broad_phase() {
        let o = Obstacle::new(ObstacleId::new("o"), Vec3::zeros(), 0.5, 1.0);
        let mut judge =
            Judge::new(std::slice::from_ref(&o), &[HullShape::Sphere { radius: 0.2 }], JudgeConfig::default());
        let q = [Quat::identity()];
        for (k, x) in [3.0, -1e12, 1e100, f64::MAX, f64::INFINITY, f64::NAN, 3.0].into_iter().enumerate() {
            judge.observe(k as f64, &[Vec3::new(x, 0.0, 0.0)], &q);
        }
        assert!(judge.findings().iter().any(|f| f.between_samples), "the jump through the zone is still seen");
    }

    #[test]
    fn a_sample_inside_and_an_entry_between_samples_are_told_apart() {
        let o = Obstacle::new(ObstacleId::new("o"), Vec3::zeros(), 0.5, 1.0);
        let mut judge = Judge::new(std::slice::from_ref(&o), &[HullShape::Point], JudgeConfig::default());
        let q = [Quat::identity()];
        // Straight through in one step: caught between the samples at 2.5 of 6 m.
        judge.observe(0.0, &[Vec3::new(-3.0, 0.0, 0.0)], &q);
        assert!(!judge.observe(1.0, &[Vec3::new(3.0, 0.0, 0.0)], &q));
        // Then into the zone and staying: caught at the sample, dated by the motion.
        assert!(judge.observe(2.0, &[Vec3::new(0.0, 0.0, 0.0)], &q));
        let f = judge.take_findings();
        assert_eq!(f.len(), 2, "{f:?}");
        assert!(f[0].between_samples && (f[0].t - 2.5 / 6.0).abs() < 1e-12 && (f[0].depth - 0.5).abs() < 1e-12);
        assert!(!f[1].between_samples && (f[1].t - (1.0 + 2.5 / 3.0)).abs() < 1e-12, "{:?}", f[1]);
        let c: Vec<_> = judge.take_crossings().iter().map(|c| c.crossing).collect();
        use Crossing::*;
        // Through both zones and out between the samples; then in again, from outside.
        assert_eq!(c, [EnterReaction, EnterCollision, LeaveCollision, LeaveReaction, EnterReaction, EnterCollision]);
        assert_eq!(judge.figures()[0].reaction_entries, 2, "each entry into the reaction zone counted once");
        assert_eq!(judge.figures()[0].point_entries, 2);
        assert_eq!(judge.counters().between_samples_entries, 1);
    }
}
