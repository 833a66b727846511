//! The shared skeleton of the frontier-target planners (`nearest`, `info_gain`, directional):
//! each agent scores the nodes with utility it can reach and walks the shortest path to the best.
//!
//! Multi-agent form, as in the usual greedy implementations: agents choose in index order on the
//! shared graph and skip targets already claimed by an earlier agent this step; when every useful
//! node is claimed, an agent takes its best one anyway. Ties go to the smaller lattice id.

use pcdp_graph::paths::{ShortestPaths, dijkstra};
use pcdp_graph::{LatticeGraph, LatticeId};

use super::TeamView;

/// Scores a candidate target; lower is better.
pub trait TargetScore {
    /// Score of going from `from` to the useful node `target` at graph distance `dist_m`.
    fn score(&self, graph: &LatticeGraph, from: LatticeId, target: LatticeId, dist_m: f64) -> f64;
}

/// One path per agent to its best-scoring useful node (a single node when none is reachable).
pub fn plan_to_targets(view: &TeamView, scorer: &impl TargetScore) -> Vec<Vec<LatticeId>> {
    let graph = &view.world.graph;
    let mut claimed: Vec<LatticeId> = Vec::with_capacity(view.agents.len());
    view.agents
        .iter()
        .map(|&at| {
            let sp = dijkstra(graph, at);
            let best = |skip_claimed: bool| {
                best_target(graph, &sp, at, scorer, skip_claimed.then_some(&claimed[..]))
            };
            match best(true).or_else(|| best(false)) {
                Some(t) => {
                    claimed.push(t);
                    sp.path_to(t).unwrap_or_else(|| vec![at])
                }
                None => vec![at],
            }
        })
        .collect()
}

fn best_target(
    graph: &LatticeGraph,
    sp: &ShortestPaths,
    at: LatticeId,
    scorer: &impl TargetScore,
    claimed: Option<&[LatticeId]>,
) -> Option<LatticeId> {
    let mut best: Option<(f64, LatticeId)> = None;
    for &id in graph.nodes() {
        if graph.utility(id) == 0 || claimed.is_some_and(|c| c.contains(&id)) {
            continue;
        }
        let Some(d) = sp.distance(id) else { continue };
        let s = scorer.score(graph, at, id, d);
        if best.is_none_or(|(bs, _)| s < bs) {
            best = Some((s, id));
        }
    }
    best.map(|(_, id)| id)
}
