//! The consensus law with inverse-optimal obstacle avoidance (Eq. 24) and its cost terms.

use shoal_core::Vec3;
use thiserror::Error;

use crate::{Graph, ObstacleField};

/// Fleets smaller than this are not worth splitting over threads.
pub const PARALLEL_MIN_VEHICLES: usize = 50_000;

/// The law cannot be evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum LawError {
    /// A vehicle is inside a collision zone, where m(x) is undefined (Eq. 27).
    #[error(
        "vehicle index {vehicle} is inside the collision zone of obstacle index {obstacle} (distance {distance} m <= r = {radius} m)"
    )]
    InsideCollisionZone {
        /// Vehicle index (usize::MAX when not known).
        vehicle: usize,
        /// Obstacle index (usize::MAX when not known).
        obstacle: usize,
        /// Distance from the obstacle centre, m.
        distance: f64,
        /// Collision radius r, m.
        radius: f64,
    },
}

/// The law's weights: w_p on consensus error, w_c on control effort (both > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawParams {
    /// w_p.
    pub w_p: f64,
    /// w_c.
    pub w_c: f64,
}

impl LawParams {
    /// Gain on the Laplacian term, w_p / w_c.
    pub fn consensus_gain(&self) -> f64 {
        self.w_p / self.w_c
    }

    /// Gain on the barrier gradient, 1 / (2 w_c²).
    pub fn avoidance_gain(&self) -> f64 {
        0.5 / (self.w_c * self.w_c)
    }
}

/// The per-vehicle law from local information only:
/// u_i = −(w_p/w_c) Σ_j a_ij (y_i − y_j) − ∇m(x_i)/(2 w_c²), with y = x − δ.
///
/// `neighbours` yields `(a_ij, y_j)` — the neighbours' offset-corrected positions as received.
///
/// ```
/// use shoal_core::Vec3;
/// use shoal_law::{local_command, LawParams, ObstacleField};
/// let p = LawParams { w_p: 0.8, w_c: 4.0 };
/// let u = local_command(&p, 0, &Vec3::zeros(), &Vec3::zeros(),
///     [(1.0, Vec3::new(1.0, 0.0, 0.0))], &ObstacleField::default()).unwrap();
/// assert!((u - Vec3::new(0.2, 0.0, 0.0)).norm() < 1e-15);
/// ```
#[inline]
pub fn local_command(
    params: &LawParams,
    vehicle: usize,
    x_i: &Vec3,
    y_i: &Vec3,
    neighbours: impl IntoIterator<Item = (f64, Vec3)>,
    field: &ObstacleField,
) -> Result<Vec3, LawError> {
    let mut ly = Vec3::zeros();
    for (w, y_j) in neighbours {
        ly += w * (y_i - y_j);
    }
    let (_, grad) = field.potential(vehicle, x_i)?;
    Ok(-params.consensus_gain() * ly - params.avoidance_gain() * grad)
}

/// The fleet law over a graph with optional formation offsets δ_i.
///
/// ```
/// use shoal_core::Vec3;
/// use shoal_law::{ConsensusLaw, Graph, LawParams, ObstacleField};
/// let law = ConsensusLaw::new(LawParams { w_p: 0.8, w_c: 4.0 }, Graph::ring(3).unwrap(), None);
/// let x = [Vec3::zeros(), Vec3::x(), Vec3::y()];
/// let mut u = [Vec3::zeros(); 3];
/// law.fleet_command(&x, &ObstacleField::default(), &mut u).unwrap();
/// // Without obstacles Σ u_i = 0: the centroid is conserved.
/// assert!(u.iter().sum::<Vec3>().norm() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct ConsensusLaw {
    params: LawParams,
    graph: Graph,
    offsets: Option<Vec<Vec3>>,
}

/// The terms of the optimality certificate at one state (DESIGN.md §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostTerms {
    /// V(X) = w_p w_c Yᵀ(L⊗I)Y + g(X) (Eq. 41).
    pub v: f64,
    /// g(X) = Σ m(x_i).
    pub g: f64,
    /// h(X) = (w_p/w_c) g'ᵀ(L⊗I)Y + |g'|²/(4 w_c²) (Eq. 42; Eq. 25's minus sign is a typo).
    pub h: f64,
    /// Vehicle with the smallest contribution to h, and that contribution.
    pub h_min_vehicle: (usize, f64),
    /// Consensus cost rate X̂ᵀR₂X̂ = w_p² |(L⊗I)Y|² (integrand of J2).
    pub consensus_rate: f64,
    /// Control effort rate UᵀR₁U = w_c² |U|² (integrand of J1).
    pub effort_rate: f64,
}

impl ConsensusLaw {
    /// A law on `graph`; `offsets` (one per vehicle) gives consensus on x_i − δ_i.
    ///
    /// # Panics
    /// If `offsets` has a different length than the graph (a programming error: the scenario
    /// loader guarantees it).
    pub fn new(params: LawParams, graph: Graph, offsets: Option<Vec<Vec3>>) -> Self {
        if let Some(o) = &offsets {
            assert_eq!(o.len(), graph.len(), "one formation offset per vehicle");
        }
        let offsets = offsets.filter(|o| o.iter().any(|d| *d != Vec3::zeros()));
        Self { params, graph, offsets }
    }

    /// The weights.
    pub fn params(&self) -> &LawParams {
        &self.params
    }

    /// The graph.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Formation offset δ_i.
    pub fn offset(&self, i: usize) -> Vec3 {
        self.offsets.as_ref().map_or(Vec3::zeros(), |o| o[i])
    }

    /// y = x − δ for every vehicle.
    pub fn offset_positions(&self, x: &[Vec3]) -> Vec<Vec3> {
        match &self.offsets {
            None => x.to_vec(),
            Some(o) => x.iter().zip(o).map(|(x, d)| x - d).collect(),
        }
    }

    /// Vehicle `i`'s command from the positions in `x` (its own and its neighbours').
    pub fn command_for(&self, i: usize, x: &[Vec3], field: &ObstacleField) -> Result<Vec3, LawError> {
        let d = |j: usize| self.offset(j);
        let neighbours = self.graph.neighbours(i).map(|(j, w)| (w, x[j] - d(j)));
        local_command(&self.params, i, &x[i], &(x[i] - d(i)), neighbours, field)
    }

    /// U = −(w_p/w_c)(L⊗I)Y − g'(X)/(2 w_c²) for the whole fleet (Eq. 24), written to `out`.
    /// On a collision-zone error `out` is partly written and must not be used; the error names
    /// the lowest-numbered vehicle inside a zone.
    pub fn fleet_command(&self, x: &[Vec3], field: &ObstacleField, out: &mut [Vec3]) -> Result<(), LawError> {
        assert_eq!(x.len(), self.graph.len());
        assert_eq!(out.len(), x.len());
        self.command_range(0, x, field, out)
    }

    /// [`Self::fleet_command`] split over `threads` scoped threads (0 = all cores), for fleets
    /// large enough that the split pays (below [`PARALLEL_MIN_VEHICLES`] it runs on one thread).
    /// The result is bit-identical to the serial form: each vehicle's sum runs in the same order.
    pub fn fleet_command_parallel(
        &self,
        x: &[Vec3],
        field: &ObstacleField,
        out: &mut [Vec3],
        threads: usize,
    ) -> Result<(), LawError> {
        assert_eq!(x.len(), self.graph.len());
        assert_eq!(out.len(), x.len());
        let threads = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
        if threads <= 1 || x.len() < PARALLEL_MIN_VEHICLES {
            return self.command_range(0, x, field, out);
        }
        let chunk = x.len().div_ceil(threads);
        let results: Vec<Result<(), LawError>> = std::thread::scope(|scope| {
            let handles: Vec<_> = out
                .chunks_mut(chunk)
                .enumerate()
                .map(|(k, part)| scope.spawn(move || self.command_range(k * chunk, x, field, part)))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))).collect()
        });
        results.into_iter().collect()
    }

    /// Commands of vehicles `first..first + out.len()`.
    fn command_range(&self, first: usize, x: &[Vec3], field: &ObstacleField, out: &mut [Vec3]) -> Result<(), LawError> {
        let kp = self.params.consensus_gain();
        let ka = self.params.avoidance_gain();
        let (offsets, nbr, weights) = self.graph.csr();
        match (&self.offsets, weights) {
            (None, None) => {
                for (k, o) in out.iter_mut().enumerate() {
                    let i = first + k;
                    let xi = x[i];
                    let (a, b) = (offsets[i], offsets[i + 1]);
                    let mut s = Vec3::zeros();
                    for &j in &nbr[a..b] {
                        s += x[j as usize];
                    }
                    let ly = (b - a) as f64 * xi - s;
                    let (_, grad) = field.potential(i, &xi)?;
                    *o = -kp * ly - ka * grad;
                }
            }
            _ => {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = self.command_for(first + k, x, field)?;
                }
            }
        }
        Ok(())
    }

    /// The certificate terms V, g, h and the running-cost integrands at state `x`.
    pub fn cost_terms(&self, x: &[Vec3], field: &ObstacleField) -> Result<CostTerms, LawError> {
        self.evaluate(x, field, None)
    }

    /// The certificate terms at `x` and, when `u_out` is given, the command U written into it —
    /// one pass, no allocation (what the ideal plant's right-hand side calls).
    pub fn evaluate(
        &self,
        x: &[Vec3],
        field: &ObstacleField,
        mut u_out: Option<&mut [Vec3]>,
    ) -> Result<CostTerms, LawError> {
        assert_eq!(x.len(), self.graph.len());
        let kp = self.params.consensus_gain();
        let ka = self.params.avoidance_gain();
        let (w_p, w_c) = (self.params.w_p, self.params.w_c);
        let mut t = CostTerms {
            v: 0.0,
            g: 0.0,
            h: 0.0,
            h_min_vehicle: (0, f64::INFINITY),
            consensus_rate: 0.0,
            effort_rate: 0.0,
        };
        let mut quad = 0.0;
        for i in 0..x.len() {
            let y_i = x[i] - self.offset(i);
            let mut ly = Vec3::zeros();
            for (j, w) in self.graph.neighbours(i) {
                ly += w * (y_i - (x[j] - self.offset(j)));
            }
            let (m, grad) = field.potential(i, &x[i])?;
            quad += y_i.dot(&ly);
            t.g += m;
            let hi = kp * grad.dot(&ly) + grad.norm_squared() / (4.0 * w_c * w_c);
            t.h += hi;
            if hi < t.h_min_vehicle.1 {
                t.h_min_vehicle = (i, hi);
            }
            let u = -kp * ly - ka * grad;
            t.consensus_rate += w_p * w_p * ly.norm_squared();
            t.effort_rate += w_c * w_c * u.norm_squared();
            if let Some(out) = u_out.as_deref_mut() {
                out[i] = u;
            }
        }
        // Σ_i y_i·(LY)_i = Yᵀ(L⊗I)Y: shift-invariant, so V uses X and not X̂ (Eq. 41).
        t.v = w_p * w_c * quad + t.g;
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::barrier_one;
    use proptest::prelude::*;
    use shoal_core::{Obstacle, ObstacleId};

    fn vec3() -> impl Strategy<Value = Vec3> {
        (-30.0..30.0f64, -30.0..30.0f64, -30.0..30.0f64).prop_map(|(a, b, c)| Vec3::new(a, b, c))
    }

    fn fleet(n: usize) -> impl Strategy<Value = Vec<Vec3>> {
        proptest::collection::vec(vec3(), n)
    }

    fn params() -> impl Strategy<Value = LawParams> {
        (0.05..5.0f64, 0.5..10.0f64).prop_map(|(w_p, w_c)| LawParams { w_p, w_c })
    }

    proptest! {
        #[test]
        fn gradient_matches_central_difference(
            centre in vec3(), r in 0.2..3.0f64, gap in 0.2..3.0f64,
            dir in vec3(), frac in 0.02..0.98f64,
        ) {
            prop_assume!(dir.norm() > 1e-3);
            let o = Obstacle::new(ObstacleId::new("o"), centre, r, r + gap);
            let d = r + frac * gap;
            let x = centre + dir.normalize() * d;
            let (_, grad) = barrier_one(&o, &x).unwrap();
            let h = 1e-6 * gap.min(d - r);
            for k in 0..3 {
                let mut e = Vec3::zeros();
                e[k] = h;
                let (mp, _) = barrier_one(&o, &(x + e)).unwrap();
                let (mm, _) = barrier_one(&o, &(x - e)).unwrap();
                let fd = (mp - mm) / (2.0 * h);
                let tol = 1e-5 * (1.0 + grad.norm());
                prop_assert!((fd - grad[k]).abs() <= tol, "axis {k}: fd {fd} vs analytic {}", grad[k]);
            }
        }

        #[test]
        fn without_obstacles_the_law_is_the_laplacian_and_conserves_the_sum(
            x in fleet(7), p in params(), extra in proptest::collection::vec((0usize..7, 0usize..7), 0..8),
        ) {
            let mut edges: Vec<(usize, usize, f64)> = (0..6).map(|i| (i, i + 1, 1.0)).collect();
            for (a, b) in extra {
                let (a, b) = (a.min(b), a.max(b));
                if a != b && !edges.iter().any(|e| e.0 == a && e.1 == b) {
                    edges.push((a, b, 1.0));
                }
            }
            let g = Graph::from_edges(7, &edges).unwrap();
            let l = g.laplacian_dense();
            let law = ConsensusLaw::new(p, g, None);
            let mut u = vec![Vec3::zeros(); 7];
            law.fleet_command(&x, &ObstacleField::default(), &mut u).unwrap();
            let sum: Vec3 = u.iter().sum();
            prop_assert!(sum.norm() < 1e-10 * (1.0 + x.iter().map(|v| v.norm()).sum::<f64>()));
            for i in 0..7 {
                let mut expected = Vec3::zeros();
                for j in 0..7 {
                    expected -= p.consensus_gain() * l[(i, j)] * x[j];
                }
                prop_assert!((u[i] - expected).norm() < 1e-10 * (1.0 + expected.norm()));
            }
        }

        #[test]
        fn per_vehicle_and_fleet_forms_agree(
            x in fleet(6), p in params(), offs in fleet(6), weights in proptest::collection::vec(0.1..3.0f64, 6),
            oc in vec3(), r in 0.5..5.0f64,
        ) {
            let edges: Vec<(usize, usize, f64)> = (0..6).map(|i| (i, (i + 1) % 6, weights[i])).collect();
            let law_w = ConsensusLaw::new(p, Graph::from_edges(6, &edges).unwrap(), Some(offs.clone()));
            let law_u = ConsensusLaw::new(p, Graph::ring(6).unwrap(), None);
            // One obstacle big enough that some vehicles are usually in its reaction zone.
            let obstacles = [Obstacle::new(ObstacleId::new("o"), oc, r, r + 25.0)];
            prop_assume!(x.iter().all(|xi| (xi - oc).norm() > r * 1.01));
            let field = ObstacleField::all(&obstacles);
            for law in [&law_w, &law_u] {
                let mut u = vec![Vec3::zeros(); 6];
                law.fleet_command(&x, &field, &mut u).unwrap();
                for i in 0..6 {
                    // Build the local form by hand from the neighbours' positions.
                    let neighbours: Vec<(f64, Vec3)> =
                        law.graph().neighbours(i).map(|(j, w)| (w, x[j] - law.offset(j))).collect();
                    let ui = local_command(&p, i, &x[i], &(x[i] - law.offset(i)), neighbours, &field).unwrap();
                    prop_assert!((ui - u[i]).norm() <= 1e-12 * (1.0 + ui.norm()));
                }
            }
        }

        #[test]
        fn h_matches_its_definition_and_vdot_is_minus_running_cost(x in fleet(5), p in params(), oc in vec3()) {
            let obstacles = [Obstacle::new(ObstacleId::new("o"), oc, 1.0, 20.0)];
            prop_assume!(x.iter().all(|xi| (xi - oc).norm() > 1.05));
            let field = ObstacleField::all(&obstacles);
            let law = ConsensusLaw::new(p, Graph::ring(5).unwrap(), None);
            let t = law.cost_terms(&x, &field).unwrap();
            let mut u = vec![Vec3::zeros(); 5];
            law.fleet_command(&x, &field, &mut u).unwrap();
            // dV/dt along U by a central difference must equal −(X̂ᵀR₂X̂ + h + UᵀR₁U) (HJB, Lemma 1).
            // Displace the fleet by at most ~1e-6 m: near a barrier |U| reaches 1e5 m/s, and a
            // fixed time step would then difference across the curvature.
            let eps = 1e-6 / (1.0 + u.iter().map(|v| v.norm()).fold(0.0, f64::max));
            let step = |s: f64| -> Vec<Vec3> { x.iter().zip(&u).map(|(x, u)| x + s * u).collect() };
            let vp = law.cost_terms(&step(eps), &field).unwrap().v;
            let vm = law.cost_terms(&step(-eps), &field).unwrap().v;
            let vdot = (vp - vm) / (2.0 * eps);
            let running = t.consensus_rate + t.h + t.effort_rate;
            prop_assert!((vdot + running).abs() <= 1e-4 * (1.0 + running.abs()), "V' = {vdot}, running = {running}");
        }
    }

    #[test]
    fn parallel_fleet_command_is_bit_identical_to_serial() {
        let n = PARALLEL_MIN_VEHICLES + 1234;
        let x: Vec<Vec3> =
            (0..n).map(|i| Vec3::new((i as f64 * 0.37).sin() * 100.0, i as f64 * 0.01, (i % 17) as f64)).collect();
        let law = ConsensusLaw::new(LawParams { w_p: 0.8, w_c: 4.0 }, Graph::ring(n).unwrap(), None);
        let obstacles = [Obstacle::new(ObstacleId::new("o"), Vec3::new(0.0, 5.0, 8.0), 0.1, 3.0)];
        let field = ObstacleField::all(&obstacles);
        let (mut a, mut b) = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
        law.fleet_command(&x, &field, &mut a).unwrap();
        for threads in [2, 3] {
            law.fleet_command_parallel(&x, &field, &mut b, threads).unwrap();
            assert!(a == b, "{threads} threads");
        }
        // An error in the second half is reported as in the serial form.
        let mut bad = x.clone();
        bad[n - 10] = obstacles[0].centre;
        let e1 = law.fleet_command(&bad, &field, &mut a).unwrap_err();
        let e2 = law.fleet_command_parallel(&bad, &field, &mut b, 2).unwrap_err();
        assert_eq!(e1, e2);
    }

    #[test]
    fn inside_a_collision_zone_is_an_error_not_nan() {
        let obstacles = [Obstacle::new(ObstacleId::new("o"), Vec3::zeros(), 1.0, 2.0)];
        let law = ConsensusLaw::new(LawParams { w_p: 0.8, w_c: 4.0 }, Graph::line(2).unwrap(), None);
        let x = [Vec3::new(0.5, 0.0, 0.0), Vec3::new(5.0, 0.0, 0.0)];
        let mut u = [Vec3::zeros(); 2];
        let err = law.fleet_command(&x, &ObstacleField::all(&obstacles), &mut u).unwrap_err();
        assert_eq!(err, LawError::InsideCollisionZone { vehicle: 0, obstacle: 0, distance: 0.5, radius: 1.0 });
        // Exactly on the boundary d = r the potential is infinite: also an error.
        let x = [Vec3::new(1.0, 0.0, 0.0), Vec3::new(5.0, 0.0, 0.0)];
        assert!(law.fleet_command(&x, &ObstacleField::all(&obstacles), &mut u).is_err());
        assert!(law.cost_terms(&x, &ObstacleField::all(&obstacles)).is_err());
    }

    #[test]
    fn paper_first_command_of_vehicle_2_is_about_18_m_s() {
        let x = [
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(30.0, 30.0, 30.0),
            Vec3::new(2.0, 14.0, 0.0),
            Vec3::new(15.0, 30.0, 25.0),
            Vec3::new(30.0, 18.0, 20.0),
        ];
        let law = ConsensusLaw::new(LawParams { w_p: 0.8, w_c: 4.0 }, Graph::ring(5).unwrap(), None);
        let u = law.command_for(1, &x, &ObstacleField::default()).unwrap();
        assert!((u - Vec3::new(-11.4, -8.8, -11.4)).norm() < 1e-12);
        assert!((u.norm() - 18.37).abs() < 0.01);
    }
}
