//! The paper's law, computed exactly and from local information: the communication graph (CSR),
//! the obstacle potential m(x) and its gradient, the per-vehicle and fleet forms of Eq. 24, and
//! the terms of the optimality certificate (V, h, running cost). No physics, no IO.
#![warn(missing_docs)]

mod barrier;
mod graph;
mod law;

pub use barrier::{ObstacleField, barrier_one};
pub use graph::{Graph, GraphError, Lambda2, Lambda2Method};
pub use law::{ConsensusLaw, CostTerms, LawError, LawParams, PARALLEL_MIN_VEHICLES, local_command};
