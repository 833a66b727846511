//! `nearest`: each agent goes to the nearest node with utility by graph distance.
//!
//! Multi-agent form (as in the usual greedy-frontier implementations): agents plan in index
//! order on the shared graph, and an agent skips targets already claimed by an earlier agent
//! this step; when every useful node is claimed it takes the nearest one anyway.

use pcdp_graph::LatticeId;
use pcdp_graph::paths::dijkstra_until;

use super::{Planner, TeamView};

/// The greedy nearest-frontier planner.
#[derive(Clone, Copy, Debug, Default)]
pub struct Nearest;

impl Planner for Nearest {
    fn name(&self) -> &'static str {
        "nearest"
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        let graph = &view.world.graph;
        let mut claimed: Vec<LatticeId> = Vec::new();
        view.agents
            .iter()
            .map(|&at| {
                let useful = |id: LatticeId| graph.utility(id) > 0;
                let (sp, free) =
                    dijkstra_until(graph, at, |id| useful(id) && !claimed.contains(&id));
                let target = free.or_else(|| dijkstra_until(graph, at, useful).1);
                match target {
                    Some(t) => {
                        claimed.push(t);
                        let sp = if free.is_some() {
                            sp
                        } else {
                            dijkstra_until(graph, at, |id| id == t).0
                        };
                        sp.path_to(t).unwrap_or_else(|| vec![at])
                    }
                    None => vec![at],
                }
            })
            .collect()
    }
}
