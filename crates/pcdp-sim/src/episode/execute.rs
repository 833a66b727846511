//! Executing a decision: conflicts resolved, hops driven (under physics, a blocked robot keeps
//! its node), travel and returns counted, then every agent senses where it arrived.

use pcdp_graph::LatticeId;
use pcdp_map::CellXY;

use super::Episode;
use super::conflicts::resolve_conflicts;
use crate::moves::{Offset, first_move};
use crate::physics::node_centres_m;

impl Episode {
    /// Executes one lattice move per agent, `offsets[a]` from agent `a`'s node, repaired to an
    /// edge when it is not one ([`first_move`]).
    pub fn execute_offsets(&mut self, offsets: &[Offset]) {
        let wanted: Vec<LatticeId> = offsets
            .iter()
            .zip(&self.agents)
            .map(|(&offset, &at)| first_move(&self.world.graph, at, &[offset]))
            .collect();
        self.execute(&wanted);
    }

    /// Moves every agent one hop towards `wanted` (resolving conflicts), then senses.
    pub fn execute(&mut self, wanted: &[LatticeId]) {
        let useful = self.useful_nodes();
        let mut next = resolve_conflicts(&self.world, &self.agents, wanted);
        if self.robots.is_some() {
            self.step_aside(&mut next);
        }
        if let Some(robots) = &mut self.robots {
            // Drive every hop; a robot that is blocked keeps its node (and its real pose).
            let waypoints = node_centres_m(self.world.graph.lattice(), &next);
            let hop = robots.drive(&waypoints);
            for (a, reached) in hop.reached.into_iter().enumerate() {
                if !reached && next[a] != self.agents[a] {
                    next[a] = self.agents[a];
                    self.blocked_hops += 1;
                    self.blocked_streak[a] += 1;
                } else {
                    self.blocked_streak[a] = 0;
                }
            }
        }
        let useful_left = !self.world.done(&self.agents);
        for (a, &n) in next.iter().enumerate() {
            let at = self.agents[a];
            if n == at {
                self.stand_still_steps += usize::from(useful_left);
            } else {
                self.return_steps += usize::from(self.left[a] == Some(n));
                self.left[a] = Some(at);
            }
            self.travel_m[a] += self.world.graph.lattice().hop_m(at, n);
            self.agents[a] = n;
        }
        for a in 0..self.agents.len() {
            if self.sensing {
                self.sense(a);
            } else {
                self.world.graph.mark_visited(self.agents[a]);
            }
        }
        self.steps += 1;
        let g = &self.world.graph;
        if useful.iter().any(|&n| g.utility(n) == 0) {
            self.stalled = 0;
        } else {
            self.stalled += 1;
        }
        self.check_90();
    }

    /// Senses from agent `agent` (from its robot's cell under physics) and marks what it saw.
    pub(super) fn sense(&mut self, agent: usize) {
        let node = self.agents[agent];
        let scan = match &self.robots {
            Some(robots) => {
                let [x, y] = robots.position(agent);
                let s = pcdp_map::CELL_SIZE_M;
                let at = CellXY::new((x / s).floor() as i32, (y / s).floor() as i32);
                self.world.sense_from(at, node)
            }
            None => self.world.sense_at(node),
        };
        for &i in &scan.observed {
            self.sensed[agent][i as usize / 64] |= 1 << (i % 64);
        }
    }
}
