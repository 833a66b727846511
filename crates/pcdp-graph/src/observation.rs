//! The observation of one agent: DARE's 5 node features, sparse edges, current node.
//!
//! Features per node, in lattice order: `dx / 192 m`, `dy / 192 m` (relative to the agent's
//! node), `utility / 39`, guidepost (1 on the shortest path to the nearest node with utility,
//! start excluded, destination included), occupancy (-1 at this agent's node, +1 at nodes
//! holding other agents, else 0). Edges are directed pairs `(from, to)` of node indices, self
//! loops included, sorted. Any number of nodes: padding is the batcher's business.

use pcdp_map::CELL_SIZE_M;

use crate::graph::LatticeGraph;
use crate::lattice::LatticeId;
use crate::paths::nearest_useful;

/// Position features are divided by this many metres.
pub const POSITION_SCALE_M: f64 = 192.0;
/// Utility features are divided by this.
pub const UTILITY_SCALE: f64 = 39.0;
/// Number of node features.
pub const NODE_FEATURES: usize = 5;

/// One agent's view of the shared graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Lattice ids of the nodes, in lattice order.
    pub nodes: Vec<LatticeId>,
    /// Per node: dx, dy, utility, guidepost, occupancy.
    pub features: Vec<[f32; NODE_FEATURES]>,
    /// Directed edges `(from, to)` between node indices, self loops included, sorted.
    pub edges: Vec<[u32; 2]>,
    /// Index of the agent's node.
    pub current: u32,
}

/// The observation of the agent at `agent`, with other agents at `others`.
///
/// Returns `None` when `agent` is not a node of the graph.
pub fn observe(
    graph: &LatticeGraph,
    agent: LatticeId,
    others: &[LatticeId],
) -> Option<Observation> {
    let current = graph.index_of(agent)?;
    let lattice = graph.lattice();
    let here = lattice.cell(agent);
    let nodes = graph.nodes().to_vec();
    let scale = CELL_SIZE_M / POSITION_SCALE_M;
    let mut features: Vec<[f32; NODE_FEATURES]> = nodes
        .iter()
        .map(|&id| {
            let c = lattice.cell(id);
            [
                (f64::from(c.x - here.x) * scale) as f32,
                (f64::from(c.y - here.y) * scale) as f32,
                (f64::from(graph.utility(id)) / UTILITY_SCALE) as f32,
                0.0,
                0.0,
            ]
        })
        .collect();
    if let Some((_, path)) = nearest_useful(graph, agent) {
        for &id in &path[1..] {
            features[graph.index_of(id)? as usize][3] = 1.0;
        }
    }
    for &o in others {
        if let Some(i) = graph.index_of(o) {
            features[i as usize][4] = 1.0;
        }
    }
    features[current as usize][4] = -1.0;
    let mut edges = Vec::with_capacity(nodes.len() * 12);
    for (i, &id) in nodes.iter().enumerate() {
        for nb in graph.neighbours(id) {
            edges.push([i as u32, graph.index_of(nb)?]);
        }
    }
    edges.sort_unstable();
    Some(Observation {
        nodes,
        features,
        edges,
        current,
    })
}
