//! Predicted-gain candidates: what a trajectory would see, for the `frontier_gain` score.
//!
//! The paper scores a candidate by the cells its segments cross and its length, so a short or
//! standing candidate always wins an isolated agent. The frontier-gain model describes the same
//! trajectory by what it would reveal:
//!
//! - its *reached path* ([`reached_path`]): the repaired first move
//!   ([`crate::moves::first_move`]), then each further offset while it is an edge of the graph
//!   (the rest leaves the known free space and is cut); the agent executes the path's first
//!   move that leaves its node ([`crate::moves::first_step`]);
//! - its *cells*: the thinned frontier points visible (16 m, line of sight, as utility counts
//!   them) from the reached nodes that still have utility, so the reranker's overlap term counts
//!   a frontier point seen by two agents of a group twice and `gain − overlap` is the group's
//!   union to first order;
//! - its *gain*: the number of those points;
//! - its *travel*: the reached path's length, plus, when it sees nothing, the graph distance
//!   from its end to the nearest node with utility (the cost to go), so an agent with nothing
//!   in reach heads for the nearest useful region instead of standing still.

use pcdp_graph::LatticeId;
use pcdp_graph::graph::visible_frontiers;
use pcdp_graph::lattice::NODE_SPACING_CELLS;
use pcdp_rerank::{Candidate, DEFAULT_CELL_SIZE, RerankError};

use crate::moves::{Offset, reached_path};
use crate::world::World;

/// The frontier-gain candidate of `offsets` from `node`; `to_useful` is
/// [`pcdp_graph::paths::distance_to_useful`] of the current graph.
pub fn gain_candidate(
    world: &World,
    node: LatticeId,
    offsets: &[Offset],
    to_useful: &[f64],
) -> Result<Candidate, RerankError> {
    let graph = &world.graph;
    let lattice = graph.lattice();
    let path = reached_path(graph, node, offsets);
    let mut seen = Vec::new();
    for &n in &path[1..] {
        if graph.utility(n) > 0 {
            let at = lattice.cell(n);
            seen.extend(visible_frontiers(&world.belief, &world.frontiers, at).map(|f| (f.x, f.y)));
        }
    }
    let travel: f64 = path.windows(2).map(|w| lattice.hop_m(w[0], w[1])).sum();
    let start = lattice.cell(node);
    let steps: Vec<(i32, i32)> = path
        .windows(2)
        .map(|w| {
            let (a, b) = (lattice.cell(w[0]), lattice.cell(w[1]));
            (b.x - a.x, b.y - a.y)
        })
        .collect();
    debug_assert!(steps.iter().all(|s| s.0 % NODE_SPACING_CELLS == 0));
    let probe = Candidate::from_path_sensed((start.x, start.y), &steps, DEFAULT_CELL_SIZE, seen)?;
    let gain = probe.cells().len() as f64;
    let to_go = if gain > 0.0 {
        0.0
    } else {
        let end = *path.last().expect("the path holds the start");
        let d = to_useful[end as usize];
        if d.is_finite() { d } else { 0.0 }
    };
    Candidate::new(probe.cells().iter().copied(), travel + to_go)?
        .with_waypoints(probe.waypoints().to_vec())?
        .with_gain(gain)
}
