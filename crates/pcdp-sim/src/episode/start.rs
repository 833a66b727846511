//! Where an episode's agents start ([`super::StartRule`]): nodes near the map's start in
//! seeded order, a random node of the full-knowledge graph, or two nodes a distance apart.

use pcdp_graph::paths::dijkstra;
use pcdp_graph::{GraphConfig, LatticeId};
use pcdp_map::{CellXY, MapFile};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::config::EpisodeError;
use crate::world::World;

/// Lattice cells of the full-knowledge graph's nodes (random starts draw from these).
pub(super) fn full_knowledge_nodes(map: &MapFile, config: GraphConfig) -> Vec<CellXY> {
    let g = pcdp_graph::LatticeGraph::full_knowledge(&map.truth, map.start, config);
    g.nodes().iter().map(|&id| g.lattice().cell(id)).collect()
}

/// The start's node and the node of the full-knowledge graph (reachable from the start, maybe
/// not yet seen) whose straight-line distance from it is nearest `apart_m` (ties by node id).
pub(super) fn apart_nodes(world: &World, apart_m: f64, config: GraphConfig) -> Vec<LatticeId> {
    let g = &world.graph;
    let start = g
        .node_at(world.map.start)
        .expect("the start cell is a node");
    let lattice = g.lattice();
    let c0 = lattice.cell(start);
    let distance =
        |c: CellXY| f64::from(c.x - c0.x).hypot(f64::from(c.y - c0.y)) * pcdp_map::CELL_SIZE_M;
    let other = full_knowledge_nodes(&world.map, config)
        .into_iter()
        .filter_map(|c| lattice.id_of_cell(c).map(|id| (id, distance(c))))
        .filter(|&(id, _)| id != start)
        .min_by(|a, b| {
            (a.1 - apart_m)
                .abs()
                .total_cmp(&(b.1 - apart_m).abs())
                .then(a.0.cmp(&b.0))
        })
        .map_or(start, |(id, _)| id);
    vec![start, other]
}

pub(super) fn near_start_nodes(
    world: &World,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<LatticeId>, EpisodeError> {
    let g = &world.graph;
    let start = g
        .node_at(world.map.start)
        .expect("the start cell is a node");
    let sp = dijkstra(g, start);
    let mut nodes: Vec<(f64, u64, LatticeId)> = g
        .nodes()
        .iter()
        .filter_map(|&id| sp.distance(id).map(|d| (d, 0, id)))
        .collect();
    // Seeded order among equal distances.
    let mut keys: Vec<u64> = (0..nodes.len() as u64).collect();
    keys.shuffle(rng);
    for (node, k) in nodes.iter_mut().zip(keys) {
        node.1 = k;
    }
    nodes.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    if nodes.len() < n {
        return Err(EpisodeError::TooManyAgents {
            agents: n,
            nodes: nodes.len(),
        });
    }
    Ok(nodes[..n].iter().map(|&(_, _, id)| id).collect())
}
