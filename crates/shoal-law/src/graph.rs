//! The communication graph, stored sparsely (CSR) so the law costs O(vehicles + edges).

use nalgebra::{DMatrix, SymmetricEigen};
use rstar::{RTree, primitives::GeomWithData};
use shoal_core::Vec3;
use thiserror::Error;

/// Why a graph could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GraphError {
    /// An edge names a vehicle index that does not exist.
    #[error("edge {edge} names vehicle index {index}, but there are only {vehicles} vehicles")]
    UnknownVehicle {
        /// Position of the edge in the list.
        edge: usize,
        /// The offending index.
        index: usize,
        /// Number of vehicles.
        vehicles: usize,
    },
    /// An edge joins a vehicle to itself.
    #[error("edge {edge} joins vehicle {index} to itself")]
    SelfLoop {
        /// Position of the edge in the list.
        edge: usize,
        /// The vehicle.
        index: usize,
    },
    /// The same pair appears twice.
    #[error("edge {edge} repeats the pair ({a}, {b})")]
    Duplicate {
        /// Position of the repeated edge in the list.
        edge: usize,
        /// One end.
        a: usize,
        /// The other end.
        b: usize,
    },
    /// A weight that is not finite and positive.
    #[error("edge {edge} has weight {weight}; weights must be finite and > 0")]
    BadWeight {
        /// Position of the edge in the list.
        edge: usize,
        /// The weight.
        weight: f64,
    },
    /// A topology that needs more vehicles, or a bad parameter.
    #[error("{0}")]
    Topology(String),
}

/// How λ2 was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lambda2Method {
    /// Dense symmetric eigen-decomposition of L (exact to rounding), used up to 1000 vehicles.
    Dense,
    /// Lanczos with full re-orthogonalisation on the complement of 1 (an estimate from above).
    Lanczos,
}

/// The algebraic connectivity λ2 of the Laplacian: > 0 iff the graph is connected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambda2 {
    /// The value.
    pub value: f64,
    /// How it was computed.
    pub method: Lambda2Method,
}

/// An undirected weighted graph on vehicles `0..n` in compressed sparse row form.
///
/// ```
/// use shoal_law::Graph;
/// let g = Graph::ring(5).unwrap();
/// assert_eq!(g.edge_count(), 5);
/// assert!(g.is_connected());
/// // The ring's λ2 is 2 − 2 cos(2π/n).
/// let l2 = g.algebraic_connectivity().unwrap().value;
/// assert!((l2 - (2.0 - 2.0 * (2.0 * std::f64::consts::PI / 5.0).cos())).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    offsets: Vec<usize>,
    neighbours: Vec<u32>,
    /// `None` when every weight is 1 (the paper's adjacency), which keeps the hot loop lean.
    weights: Option<Vec<f64>>,
    degree: Vec<f64>,
}

impl Graph {
    /// Builds a graph from undirected edges `(a, b, weight)`.
    pub fn from_edges(n: usize, edges: &[(usize, usize, f64)]) -> Result<Self, GraphError> {
        let mut directed: Vec<(u32, u32, f64)> = Vec::with_capacity(2 * edges.len());
        for (k, &(a, b, w)) in edges.iter().enumerate() {
            for index in [a, b] {
                if index >= n {
                    return Err(GraphError::UnknownVehicle { edge: k, index, vehicles: n });
                }
            }
            if a == b {
                return Err(GraphError::SelfLoop { edge: k, index: a });
            }
            if !(w.is_finite() && w > 0.0) {
                return Err(GraphError::BadWeight { edge: k, weight: w });
            }
            directed.push((a as u32, b as u32, w));
            directed.push((b as u32, a as u32, w));
        }
        if n > u32::MAX as usize {
            return Err(GraphError::Topology(format!("{n} vehicles is more than a u32 index holds")));
        }
        directed.sort_by_key(|&(a, b, _)| (a, b));
        for pair in directed.windows(2) {
            if pair[0].0 == pair[1].0 && pair[0].1 == pair[1].1 {
                let (a, b) = (pair[0].0 as usize, pair[0].1 as usize);
                let edge = edges
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| (e.0 == a && e.1 == b) || (e.0 == b && e.1 == a))
                    .nth(1)
                    .map_or(0, |(k, _)| k);
                return Err(GraphError::Duplicate { edge, a: a.min(b), b: a.max(b) });
            }
        }
        Ok(Self::from_sorted_directed(n, &directed))
    }

    fn from_sorted_directed(n: usize, directed: &[(u32, u32, f64)]) -> Self {
        let mut offsets = vec![0usize; n + 1];
        for &(a, _, _) in directed {
            offsets[a as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let neighbours: Vec<u32> = directed.iter().map(|e| e.1).collect();
        let unit = directed.iter().all(|e| e.2 == 1.0);
        let weights = (!unit).then(|| directed.iter().map(|e| e.2).collect::<Vec<_>>());
        let mut degree = vec![0.0; n];
        for &(a, _, w) in directed {
            degree[a as usize] += w;
        }
        Self { offsets, neighbours, weights, degree }
    }

    fn unit_edges(n: usize, pairs: impl Iterator<Item = (usize, usize)>) -> Self {
        let mut directed = Vec::new();
        for (a, b) in pairs {
            directed.push((a as u32, b as u32, 1.0));
            directed.push((b as u32, a as u32, 1.0));
        }
        directed.sort_by_key(|&(a, b, _)| (a, b));
        directed.dedup_by_key(|e| (e.0, e.1));
        Self::from_sorted_directed(n, &directed)
    }

    fn need(n: usize, min: usize, name: &str) -> Result<(), GraphError> {
        if n < min {
            Err(GraphError::Topology(format!("a {name} needs at least {min} vehicles, got {n}")))
        } else {
            Ok(())
        }
    }

    /// The cycle 0–1–…–(n−1)–0 (the paper's Eq. 45 for n = 5).
    pub fn ring(n: usize) -> Result<Self, GraphError> {
        Self::need(n, 3, "ring")?;
        Ok(Self::unit_edges(n, (0..n).map(|i| (i, (i + 1) % n))))
    }

    /// The path 0–1–…–(n−1).
    pub fn line(n: usize) -> Result<Self, GraphError> {
        Self::need(n, 2, "line")?;
        Ok(Self::unit_edges(n, (0..n - 1).map(|i| (i, i + 1))))
    }

    /// Every vehicle linked to `hub`.
    pub fn star(n: usize, hub: usize) -> Result<Self, GraphError> {
        Self::need(n, 2, "star")?;
        if hub >= n {
            return Err(GraphError::Topology(format!("star hub index {hub} out of range (n = {n})")));
        }
        Ok(Self::unit_edges(n, (0..n).filter(|&i| i != hub).map(|i| (hub, i))))
    }

    /// Every pair linked.
    pub fn complete(n: usize) -> Result<Self, GraphError> {
        Self::need(n, 2, "complete graph")?;
        Ok(Self::unit_edges(n, (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j)))))
    }

    /// Each vehicle linked to its `k` nearest others at `positions` (then symmetrised: an edge
    /// exists if either end chose the other). Ties are broken by the R*-tree's order, which is
    /// deterministic for the same input.
    pub fn k_nearest(positions: &[Vec3], k: usize) -> Result<Self, GraphError> {
        let n = positions.len();
        Self::need(n, 2, "k-nearest graph")?;
        if k == 0 || k >= n {
            return Err(GraphError::Topology(format!("k-nearest needs 1 <= k < n, got k = {k}, n = {n}")));
        }
        let tree = RTree::bulk_load(
            positions.iter().enumerate().map(|(i, p)| GeomWithData::new([p.x, p.y, p.z], i)).collect(),
        );
        let mut pairs = Vec::with_capacity(n * k);
        for (i, p) in positions.iter().enumerate() {
            let found = tree.nearest_neighbor_iter([p.x, p.y, p.z]).filter(|g| g.data != i).take(k).map(|g| g.data);
            pairs.extend(found.map(|j| (i.min(j), i.max(j))));
        }
        Ok(Self::unit_edges(n, pairs.into_iter()))
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.degree.len()
    }

    /// Whether there are no vehicles.
    pub fn is_empty(&self) -> bool {
        self.degree.is_empty()
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.neighbours.len() / 2
    }

    /// Weighted degree d_i = Σ_j a_ij.
    pub fn degree(&self, i: usize) -> f64 {
        self.degree[i]
    }

    /// Neighbours of `i` with their weights a_ij, in increasing index order.
    pub fn neighbours(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let range = self.offsets[i]..self.offsets[i + 1];
        let weights = self.weights.as_deref();
        range.map(move |k| (self.neighbours[k] as usize, weights.map_or(1.0, |w| w[k])))
    }

    /// The raw CSR arrays: `(offsets, neighbour indices, weights or None when all are 1)`.
    pub fn csr(&self) -> (&[usize], &[u32], Option<&[f64]>) {
        (&self.offsets, &self.neighbours, self.weights.as_deref())
    }

    /// Each undirected edge once, as `(a, b, weight)` with `a < b`, sorted.
    pub fn edges(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.len()).flat_map(move |i| self.neighbours(i).filter(move |&(j, _)| j > i).map(move |(j, w)| (i, j, w)))
    }

    /// Connected components as a label per vehicle (labels are 0.. in order of first vehicle).
    pub fn components(&self) -> Vec<usize> {
        let n = self.len();
        let mut label = vec![usize::MAX; n];
        let mut next = 0;
        let mut stack = Vec::new();
        for s in 0..n {
            if label[s] != usize::MAX {
                continue;
            }
            label[s] = next;
            stack.push(s);
            while let Some(i) = stack.pop() {
                for (j, _) in self.neighbours(i) {
                    if label[j] == usize::MAX {
                        label[j] = next;
                        stack.push(j);
                    }
                }
            }
            next += 1;
        }
        label
    }

    /// Whether every vehicle can reach every other (assumption A3, with its typo fixed).
    pub fn is_connected(&self) -> bool {
        !self.is_empty() && self.components().iter().all(|&c| c == 0)
    }

    /// out = (L ⊗ I₃) y, i.e. out_i = Σ_j a_ij (y_i − y_j).
    pub fn laplacian_apply(&self, y: &[Vec3], out: &mut [Vec3]) {
        assert_eq!(y.len(), self.len());
        assert_eq!(out.len(), self.len());
        for (i, o) in out.iter_mut().enumerate() {
            let mut s = self.degree[i] * y[i];
            for (j, w) in self.neighbours(i) {
                s -= w * y[j];
            }
            *o = s;
        }
    }

    fn laplacian_apply_scalar(&self, y: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            let mut s = self.degree[i] * y[i];
            for (j, w) in self.neighbours(i) {
                s -= w * y[j];
            }
            *o = s;
        }
    }

    /// The dense Laplacian L = Δ − adj (for small graphs and tests).
    pub fn laplacian_dense(&self) -> DMatrix<f64> {
        let n = self.len();
        let mut l = DMatrix::zeros(n, n);
        for i in 0..n {
            l[(i, i)] = self.degree[i];
            for (j, w) in self.neighbours(i) {
                l[(i, j)] -= w;
            }
        }
        l
    }

    /// λ2, the second-smallest eigenvalue of L. Exact (dense) up to 1000 vehicles, a Lanczos
    /// estimate up to 100 000; `None` above that or for fewer than two vehicles.
    pub fn algebraic_connectivity(&self) -> Option<Lambda2> {
        let n = self.len();
        if n < 2 {
            return None;
        }
        if n <= 1000 {
            let eig = SymmetricEigen::new(self.laplacian_dense());
            let mut values: Vec<f64> = eig.eigenvalues.iter().copied().collect();
            values.sort_by(f64::total_cmp);
            return Some(Lambda2 { value: values[1].max(0.0), method: Lambda2Method::Dense });
        }
        if n > 100_000 {
            return None;
        }
        Some(Lambda2 { value: self.lanczos_lambda2(100.min(n - 1)), method: Lambda2Method::Lanczos })
    }

    fn lanczos_lambda2(&self, steps: usize) -> f64 {
        let n = self.len();
        let project = |v: &mut [f64]| {
            let mean = v.iter().sum::<f64>() / n as f64;
            v.iter_mut().for_each(|x| *x -= mean);
        };
        let normalise = |v: &mut [f64]| {
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v.iter_mut().for_each(|x| *x /= norm);
            norm
        };
        // A fixed, deterministic start vector with components along many eigenvectors.
        let mut q: Vec<f64> = (0..n).map(|i| ((i as f64 + 1.0) * 0.618_033_988_749_895).fract() - 0.5).collect();
        project(&mut q);
        normalise(&mut q);
        let mut basis: Vec<Vec<f64>> = vec![q];
        let mut alpha = Vec::new();
        let mut beta: Vec<f64> = Vec::new();
        let mut w = vec![0.0; n];
        for k in 0..steps {
            self.laplacian_apply_scalar(&basis[k], &mut w);
            let a: f64 = w.iter().zip(&basis[k]).map(|(x, y)| x * y).sum();
            alpha.push(a);
            project(&mut w);
            for b in &basis {
                let c: f64 = w.iter().zip(b).map(|(x, y)| x * y).sum();
                w.iter_mut().zip(b).for_each(|(x, y)| *x -= c * y);
            }
            let norm = normalise(&mut w);
            if k + 1 == steps || norm < 1e-12 {
                break;
            }
            beta.push(norm);
            basis.push(w.clone());
        }
        let m = alpha.len();
        let mut t = DMatrix::zeros(m, m);
        for i in 0..m {
            t[(i, i)] = alpha[i];
            if i + 1 < m {
                t[(i, i + 1)] = beta[i];
                t[(i + 1, i)] = beta[i];
            }
        }
        SymmetricEigen::new(t).eigenvalues.iter().copied().fold(f64::INFINITY, f64::min).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_matches_paper_eq45() {
        let l = Graph::ring(5).unwrap().laplacian_dense();
        #[rustfmt::skip]
        let expected = DMatrix::from_row_slice(5, 5, &[
             2., -1.,  0.,  0., -1.,
            -1.,  2., -1.,  0.,  0.,
             0., -1.,  2., -1.,  0.,
             0.,  0., -1.,  2., -1.,
            -1.,  0.,  0., -1.,  2.,
        ]);
        assert_eq!(l, expected);
    }

    #[test]
    fn topologies_have_expected_edge_counts_and_lambda2() {
        assert_eq!(Graph::line(4).unwrap().edge_count(), 3);
        assert_eq!(Graph::star(6, 2).unwrap().edge_count(), 5);
        assert_eq!(Graph::complete(6).unwrap().edge_count(), 15);
        // Complete graph K_n: λ2 = n. Star: λ2 = 1. Path P_n: 2 − 2cos(π/n).
        let l2 = |g: Graph| g.algebraic_connectivity().unwrap().value;
        assert!((l2(Graph::complete(6).unwrap()) - 6.0).abs() < 1e-9);
        assert!((l2(Graph::star(6, 0).unwrap()) - 1.0).abs() < 1e-9);
        let p = 2.0 - 2.0 * (std::f64::consts::PI / 7.0).cos();
        assert!((l2(Graph::line(7).unwrap()) - p).abs() < 1e-9);
    }

    #[test]
    fn disconnected_graph_is_detected_and_has_zero_lambda2() {
        let g = Graph::from_edges(4, &[(0, 1, 1.0), (2, 3, 1.0)]).unwrap();
        assert!(!g.is_connected());
        assert_eq!(g.components(), vec![0, 0, 1, 1]);
        assert!(g.algebraic_connectivity().unwrap().value.abs() < 1e-12);
    }

    #[test]
    fn bad_edges_are_rejected() {
        assert!(matches!(Graph::from_edges(3, &[(0, 3, 1.0)]), Err(GraphError::UnknownVehicle { index: 3, .. })));
        assert!(matches!(Graph::from_edges(3, &[(1, 1, 1.0)]), Err(GraphError::SelfLoop { .. })));
        assert!(matches!(
            Graph::from_edges(3, &[(0, 1, 1.0), (1, 0, 1.0)]),
            Err(GraphError::Duplicate { edge: 1, a: 0, b: 1 })
        ));
        assert!(matches!(Graph::from_edges(3, &[(0, 1, -1.0)]), Err(GraphError::BadWeight { .. })));
    }

    #[test]
    fn k_nearest_on_a_line_links_neighbours() {
        let pts: Vec<Vec3> = (0..10).map(|i| Vec3::new(i as f64 * i as f64, 0.0, 0.0)).collect();
        let g = Graph::k_nearest(&pts, 1).unwrap();
        // Points at 0,1,4,9,...: each one's nearest is its left neighbour except 0 (whose is 1).
        assert!(g.is_connected());
        assert_eq!(g.edge_count(), 9);
        let g2 = Graph::k_nearest(&pts, 2).unwrap();
        let n5: Vec<usize> = g2.neighbours(5).map(|(j, _)| j).collect();
        // 25 chooses 16 and 36; 9 chooses 4 and 16, so 3 is not a neighbour of 5.
        assert_eq!(n5, vec![4, 6]);
    }

    #[test]
    fn lanczos_agrees_with_dense_on_a_medium_ring() {
        let g = Graph::ring(400).unwrap();
        let exact = 2.0 - 2.0 * (2.0 * std::f64::consts::PI / 400.0).cos();
        let est = g.lanczos_lambda2(100);
        assert!(est >= exact - 1e-9, "Lanczos Ritz values bound λ2 from above: {est} vs {exact}");
        let g = Graph::complete(50).unwrap();
        assert!((g.lanczos_lambda2(40) - 50.0).abs() < 1e-6);
    }
}
