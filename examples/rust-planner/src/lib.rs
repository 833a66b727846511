//! A planner of one's own in Rust: frontier choice by utility per metre (the rule of
//! `examples/planners/utility_per_metre.py`), registered with pcdp at start-up
//! ([`pcdp_sim::planners::register`]), so pcdp's command line and evaluation run it by name
//! beside the built-in planners without a change to pcdp's sources.
//!
//! ```text
//! cargo run --release -p pcdp-example-planner -- eval --generate 5 --methods nearest,utility_per_metre_rs --out runs/mine
//! ```

use pcdp_graph::LatticeId;
use pcdp_graph::paths::dijkstra;
use pcdp_sim::planners::{Planner, TeamView, register};

/// The name the planner is registered under.
pub const NAME: &str = "utility_per_metre_rs";

/// Each agent heads for the node with the most utility per metre (utility / (distance + 4 m)),
/// skipping targets an earlier agent took this step; ties go to the smaller lattice id.
#[derive(Clone, Copy, Debug, Default)]
pub struct UtilityPerMetre;

impl Planner for UtilityPerMetre {
    fn name(&self) -> &'static str {
        NAME
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        let graph = &view.world.graph;
        let mut claimed = Vec::new();
        view.agents
            .iter()
            .map(|&at| {
                let sp = dijkstra(graph, at);
                let scored: Vec<(f64, LatticeId)> = (graph.nodes().iter())
                    .filter(|&&id| graph.utility(id) > 0)
                    .filter_map(|&id| {
                        Some((f64::from(graph.utility(id)) / (sp.distance(id)? + 4.0), id))
                    })
                    .collect();
                let best = |skip: &[LatticeId]| {
                    (scored.iter()).filter(|(_, id)| !skip.contains(id)).fold(
                        None,
                        |best: Option<(f64, LatticeId)>, &(s, id)| match best {
                            Some((b, _)) if b >= s => best,
                            _ => Some((s, id)),
                        },
                    )
                };
                match best(&claimed).or_else(|| best(&[])) {
                    Some((_, target)) => {
                        claimed.push(target);
                        sp.path_to(target).unwrap_or_else(|| vec![at])
                    }
                    None => vec![at],
                }
            })
            .collect()
    }
}

/// Registers [`UtilityPerMetre`] as [`NAME`] (once; a second call is an error).
pub fn register_planner() -> Result<(), String> {
    register(NAME, |_seed| Box::new(UtilityPerMetre))
}
