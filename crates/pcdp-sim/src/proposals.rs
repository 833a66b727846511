//! Candidates from the demonstrator planners themselves: for every agent, one trajectory per
//! planner class (the first [`PRED_HORIZON`] hops of that planner's plan, as lattice offsets).
//! This is what PCDP's planner-conditioned samples imitate, so it studies the selection stage
//! (e.g. the conflict term of `pcdp_eval::studies::safety`) without a trained model.

use pcdp_graph::LatticeId;

use crate::Episode;
use crate::frames::PRED_HORIZON;
use crate::moves::Offset;
use crate::planners::{DEMONSTRATOR_CLASSES, Planner, TeamView, planner_by_name};

/// One planner per demonstrator class, proposing a candidate each for every agent.
pub struct PlannerProposals {
    planners: Vec<Box<dyn Planner>>,
}

impl PlannerProposals {
    /// The eight demonstrator classes in id order, seeded with `seed`.
    pub fn demonstrators(seed: u64) -> Self {
        Self {
            planners: DEMONSTRATOR_CLASSES
                .iter()
                .map(|n| planner_by_name(n, seed).expect("every demonstrator class is built in"))
                .collect(),
        }
    }

    /// Candidates per agent (`[agent][planner][hop]`), each padded with stays to
    /// [`PRED_HORIZON`] hops; the planning time counts as the episode's.
    pub fn propose(&mut self, ep: &mut Episode) -> Vec<Vec<Vec<Offset>>> {
        let t = std::time::Instant::now();
        let view = TeamView {
            world: &ep.world,
            agents: &ep.agents,
            step: ep.steps(),
        };
        let lattice = ep.world.graph.lattice();
        let mut out = vec![Vec::with_capacity(self.planners.len()); ep.agents.len()];
        for planner in &mut self.planners {
            let paths = planner.plan(&view);
            for (a, &at) in ep.agents.iter().enumerate() {
                let path: &[LatticeId] = paths.get(a).map_or(&[], Vec::as_slice);
                let mut from = lattice.ij(at);
                let mut offsets: Vec<Offset> = Vec::with_capacity(PRED_HORIZON);
                // A path starts at the agent's node; a hop longer than the 5 x 5 neighbourhood
                // (not an edge) ends the usable part.
                for &n in path.iter().skip(usize::from(path.first() == Some(&at))) {
                    let to = lattice.ij(n);
                    let d = (to.0 - from.0, to.1 - from.1);
                    if offsets.len() == PRED_HORIZON || d.0.abs() > 2 || d.1.abs() > 2 {
                        break;
                    }
                    offsets.push(d);
                    from = to;
                }
                offsets.resize(PRED_HORIZON, (0, 0));
                out[a].push(offsets);
            }
        }
        ep.add_plan_time(t.elapsed().as_secs_f64());
        out
    }
}
