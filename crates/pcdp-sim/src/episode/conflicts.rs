//! Agents that want the same node, and robots that keep blocking each other: who moves where.

use pcdp_graph::LatticeId;

use super::{Episode, STEP_ASIDE_AFTER};
use crate::world::World;

/// The nodes agents end the step on: `wanted` where possible, never two on one node.
pub fn resolve_conflicts(
    world: &World,
    agents: &[LatticeId],
    wanted: &[LatticeId],
) -> Vec<LatticeId> {
    let g = &world.graph;
    let l = g.lattice();
    let mut order: Vec<usize> = (0..agents.len()).collect();
    order.sort_by(|&a, &b| {
        l.hop_m(agents[a], wanted[a])
            .total_cmp(&l.hop_m(agents[b], wanted[b]))
            .then(a.cmp(&b))
    });
    let mut claimed: Vec<LatticeId> = Vec::with_capacity(agents.len());
    let mut next = agents.to_vec();
    for a in order {
        let choice = if claimed.contains(&wanted[a]) {
            let target = l.cell(wanted[a]);
            g.neighbours(agents[a])
                .filter(|n| !claimed.contains(n))
                .min_by(|&x, &y| {
                    l.cell(x)
                        .dist_cells(target)
                        .total_cmp(&l.cell(y).dist_cells(target))
                        .then(x.cmp(&y))
                })
                .unwrap_or(agents[a])
        } else {
            wanted[a]
        };
        claimed.push(choice);
        next[a] = choice;
    }
    next
}

impl Episode {
    /// Breaks deadlocks under physics (two robots that keep yielding to each other, e.g. head on
    /// in a corridor): an agent whose hop was blocked [`STEP_ASIDE_AFTER`] decisions in a row
    /// moves instead to the neighbour farthest from the nearest other robot that no robot holds
    /// or wants (ties by node id), and plans from there on the next decision.
    pub(super) fn step_aside(&self, next: &mut [LatticeId]) {
        let lattice = self.world.graph.lattice();
        let dist2 = |a: LatticeId, b: LatticeId| {
            let (p, q) = (lattice.cell(a), lattice.cell(b));
            i64::from(p.x - q.x).pow(2) + i64::from(p.y - q.y).pow(2)
        };
        for a in 0..self.agents.len() {
            let at = self.agents[a];
            if self.blocked_streak[a] < STEP_ASIDE_AFTER || next[a] == at {
                continue;
            }
            let Some(other) = (0..self.agents.len())
                .filter(|&b| b != a)
                .map(|b| self.agents[b])
                .min_by_key(|&n| (dist2(at, n), n))
            else {
                continue;
            };
            let taken = |n: LatticeId| {
                (0..self.agents.len()).any(|b| b != a && (self.agents[b] == n || next[b] == n))
            };
            if let Some(aside) = self
                .world
                .graph
                .neighbours(at)
                .filter(|&n| !taken(n))
                .max_by_key(|&n| (dist2(n, other), std::cmp::Reverse(n)))
            {
                next[a] = aside;
            }
        }
    }
}
