//! A decision by a planner: every agent's next hop under a team planner, or under one planner
//! per agent as if each explored alone.

use std::time::Instant;

use pcdp_graph::LatticeId;

use super::Episode;
use crate::moves::{Offset, offset_between};
use crate::planners::{Planner, TeamView, map_problem};

impl Episode {
    /// Why the classical planner `name` cannot run on this episode's map at a bounded cost, if
    /// it cannot ([`map_problem`]).
    pub fn planner_problem(&self, name: &str) -> Option<String> {
        map_problem(name, &self.world.map)
    }

    /// The lattice offset of every agent's hop to `wanted[a]` (`(0, 0)`: staying), e.g. the
    /// moves of a [`Self::plan`].
    pub fn offsets_to(&self, wanted: &[LatticeId]) -> Vec<Offset> {
        let lattice = self.world.graph.lattice();
        (self.agents.iter().zip(wanted))
            .map(|(&at, &to)| offset_between(lattice, at, to))
            .collect()
    }

    /// One decision step with `planner`; returns the nodes the agents moved from.
    pub fn step(&mut self, planner: &mut dyn Planner) -> Vec<LatticeId> {
        let wanted = self.plan(planner);
        let from = self.agents.clone();
        self.execute(&wanted);
        from
    }

    /// The node every agent's next hop under `planner` leads to (its own node to stay), without
    /// moving; the planning time counts. [`Self::step`] is `plan` then [`Self::execute`].
    pub fn plan(&mut self, planner: &mut dyn Planner) -> Vec<LatticeId> {
        let t = Instant::now();
        let paths = planner.plan(&TeamView {
            world: &self.world,
            agents: &self.agents,
            step: self.steps,
        });
        self.plan_s += t.elapsed().as_secs_f64();
        self.first_hops(&paths)
    }

    /// Like [`Self::plan`], but each agent is planned as if it explored alone: agent `a` asks
    /// `planners[a]` (its own instance, with its own state) with a view holding only its node.
    /// That is the move a single-agent demonstrator would make on the team's shared belief.
    ///
    /// # Panics
    /// If `planners` does not hold one planner per agent.
    pub fn plan_solo(&mut self, planners: &mut [Box<dyn Planner>]) -> Vec<LatticeId> {
        assert_eq!(planners.len(), self.agents.len(), "one planner per agent");
        let t = Instant::now();
        let paths: Vec<Vec<LatticeId>> = planners
            .iter_mut()
            .zip(&self.agents)
            .map(|(planner, at)| {
                let view = TeamView {
                    world: &self.world,
                    agents: std::slice::from_ref(at),
                    step: self.steps,
                };
                let path = planner.plan(&view).into_iter().next();
                path.unwrap_or_else(|| vec![*at]) // no path: stay
            })
            .collect();
        self.plan_s += t.elapsed().as_secs_f64();
        self.first_hops(&paths)
    }

    /// The first hop of each agent's path when it is an edge of its node, else its own node.
    fn first_hops(&self, paths: &[Vec<LatticeId>]) -> Vec<LatticeId> {
        paths
            .iter()
            .zip(&self.agents)
            .map(|(p, &at)| match p.get(1) {
                Some(&next) if self.world.graph.neighbours(at).any(|n| n == next) => next,
                _ => at,
            })
            .collect()
    }
}
