//! `[graph]`: the topology over the validated vehicles, built and connected.

use std::collections::HashMap;

use shoal_core::Vec3;
use shoal_law::{Graph, GraphError};

use super::Checker;
use crate::VehicleSpec;
use crate::raw::RawGraph;

/// `[graph]`: a connected graph over the vehicles, and how it was given (e.g. "ring"); `None`
/// when it could not be built (its problems reported, unless they lie in the vehicles).
pub(super) fn graph(
    c: &mut Checker<'_>,
    raw: &RawGraph,
    ids: &HashMap<&str, usize>,
    vehicles: &[VehicleSpec],
) -> Option<(Graph, String)> {
    let n = vehicles.len();
    let edges = match raw {
        RawGraph::Ring {} => n,
        RawGraph::Line {} | RawGraph::Star { .. } => n.saturating_sub(1),
        RawGraph::Complete {} => n * n.saturating_sub(1) / 2,
        RawGraph::KNearest { k } => n.saturating_mul(*k),
        RawGraph::Edges { edges, .. } => edges.len(),
    };
    if edges > crate::MAX_EDGES {
        c.fail(
            "graph",
            format!("{edges} edges over {n} vehicles, more than the {} a graph may have", crate::MAX_EDGES),
        );
        return None;
    }
    let (graph, topology) = match raw {
        RawGraph::Ring {} => (Graph::ring(n), "ring".to_string()),
        RawGraph::Line {} => (Graph::line(n), "line".to_string()),
        RawGraph::Complete {} => (Graph::complete(n), "complete".to_string()),
        RawGraph::Star { hub } => match ids.get(hub.as_str()).copied() {
            Some(h) => (Graph::star(n, h), format!("star (hub {hub})")),
            None => {
                c.fail("graph.hub", format!("names unknown vehicle \"{hub}\""));
                (Err(GraphError::Topology(String::new())), String::new())
            }
        },
        RawGraph::KNearest { k } => {
            let positions: Vec<Vec3> = vehicles.iter().map(|v| v.position).collect();
            let k_ok = c.in_range("graph.k", "graph.k", "", *k as f64);
            if k_ok && *k >= n.max(1) {
                c.fail("graph.k", format!("k-nearest needs 1 <= k < n (the vehicles), got k = {k}, n = {n}"));
            }
            let g = if !k_ok || *k >= n.max(1) {
                Err(GraphError::Topology(String::new()))
            } else if positions.iter().all(|p| p.iter().all(|c| c.is_finite())) {
                Graph::k_nearest(&positions, *k)
            } else {
                Err(GraphError::Topology(String::new()))
            };
            (g, format!("k-nearest (k = {k})"))
        }
        RawGraph::Edges { edges, weights } => (edge_list(c, edges, weights.as_deref(), ids, n), "edges".to_string()),
    };
    checked(c, graph, vehicles).map(|g| (g, topology))
}

/// `graph.edges` and `graph.weights`: one weight per edge, every end a known vehicle.
fn edge_list(
    c: &mut Checker<'_>,
    edges: &[[String; 2]],
    weights: Option<&[f64]>,
    ids: &HashMap<&str, usize>,
    n: usize,
) -> Result<Graph, GraphError> {
    let index_of = |id: &str| ids.get(id).copied();
    let mut list = Vec::with_capacity(edges.len());
    let mut ok = true;
    if let Some(w) = weights.filter(|w| w.len() != edges.len()) {
        c.fail("graph.weights", format!("has {} entries for {} edges", w.len(), edges.len()));
        ok = false;
    }
    for (k, [a, b]) in edges.iter().enumerate() {
        let w = weights.and_then(|w| w.get(k)).copied().unwrap_or(1.0);
        if weights.is_some() && !c.in_range(&format!("graph.weights[{k}]"), "graph.weights[]", "", w) {
            ok = false;
        }
        match (index_of(a), index_of(b)) {
            (Some(ia), Some(ib)) => list.push((ia, ib, w)),
            (ia, ib) => {
                ok = false;
                for (name, found) in [(a, ia), (b, ib)] {
                    if found.is_none() {
                        c.fail(format!("graph.edges[{k}]"), format!("names unknown vehicle \"{name}\""));
                    }
                }
            }
        }
    }
    if ok { Graph::from_edges(n, &list) } else { Err(GraphError::Topology(String::new())) }
}

/// The graph, connected, or its build error reported where the file gave the edge (an empty
/// topology message: already reported, or left to the vehicles' problems).
fn checked(c: &mut Checker<'_>, graph: Result<Graph, GraphError>, vehicles: &[VehicleSpec]) -> Option<Graph> {
    match graph {
        Ok(g) => {
            if !g.is_connected() && vehicles.len() >= 2 {
                disconnected(c, &g, vehicles);
            }
            Some(g)
        }
        Err(GraphError::Topology(msg)) if msg.is_empty() => None,
        Err(GraphError::Topology(msg)) => {
            c.fail("graph", msg);
            None
        }
        Err(GraphError::SelfLoop { edge, index }) => {
            c.fail(format!("graph.edges[{edge}]"), format!("links vehicle \"{}\" to itself", name_of(vehicles, index)));
            None
        }
        Err(GraphError::Duplicate { edge, a, b }) => {
            c.fail(
                format!("graph.edges[{edge}]"),
                format!("repeats the edge between \"{}\" and \"{}\"", name_of(vehicles, a), name_of(vehicles, b)),
            );
            None
        }
        Err(GraphError::BadWeight { edge, weight }) => {
            c.fail(format!("graph.weights[{edge}]"), format!("must be finite and > 0, got {weight}"));
            None
        }
        Err(e @ GraphError::UnknownVehicle { .. }) => {
            c.fail("graph", e.to_string());
            None
        }
    }
}

/// A graph in several components: names the vehicles of each.
fn disconnected(c: &mut Checker<'_>, g: &Graph, vehicles: &[VehicleSpec]) {
    let labels = g.components();
    let mut groups: Vec<Vec<String>> = Vec::new();
    for (i, &l) in labels.iter().enumerate() {
        if groups.len() <= l {
            groups.resize(l + 1, Vec::new());
        }
        groups[l].push(name_of(vehicles, i));
    }
    let parts: Vec<String> = groups.iter().map(|g| format!("{{{}}}", g.join(", "))).collect();
    c.fail(
        "graph",
        format!(
            "the graph is not connected ({} components: {}); the law needs a connected graph",
            groups.len(),
            parts.join(" ")
        ),
    );
}

/// The id of vehicle `i` ("?" past the end).
fn name_of(vehicles: &[VehicleSpec], i: usize) -> String {
    vehicles.get(i).map_or("?".to_string(), |v| v.id.to_string())
}
