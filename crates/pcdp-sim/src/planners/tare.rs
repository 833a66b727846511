//! `tare`: TARE-like coverage routing on the belief only (no privileged knowledge).
//!
//! Targets are the current thinned belief frontier points; a belief-graph node covers the points
//! within 16 m with a clear line of sight through known free cells (the utility definition, so
//! the candidates are the nodes with utility > 0). Viewpoints: random greedy set cover, best of 5
//! restarts plus the previous plan as a warm start, ordered by the min-max open VRP over
//! belief-graph shortest paths (Dijkstra from each robot and viewpoint, per decision); the plan
//! is kept while the frontier set is unchanged. See [`super::coverage`].

use std::collections::HashMap;

use pcdp_graph::LatticeId;
use pcdp_graph::line_of_sight::{Sight, sight};
use pcdp_map::CellXY;

use super::coverage::{CoverProblem, CoverageRouter, cell_key, signature};
use super::ground_truth::{COVER_RANGE_CELLS, paths_from_routes};
use super::{Planner, TeamView};
use crate::world::World;
use pcdp_graph::compact::{CompactGraph, PathTable};

/// Restarts of the TARE-like planner.
pub const TARE_RESTARTS: usize = 5;

/// The belief-only coverage-routing planner.
#[derive(Clone, Debug)]
pub struct Tare {
    router: CoverageRouter,
}

impl Tare {
    /// The planner seeded by `seed` (decision `t` uses `seed + t`).
    pub fn new(seed: u64) -> Self {
        Self {
            router: CoverageRouter::new(TARE_RESTARTS, seed),
        }
    }
}

impl Planner for Tare {
    fn name(&self) -> &'static str {
        "tare"
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        let world = view.world;
        let graph = &world.graph;
        if view.step == 0 {
            self.router.reset();
        }
        let mut table = PathTable::new(CompactGraph::new(graph));
        let Some(agent_idx) = view
            .agents
            .iter()
            .map(|&a| table.graph().index(a))
            .collect::<Option<Vec<usize>>>()
        else {
            return view.agents.iter().map(|&a| vec![a]).collect();
        };
        for &a in &agent_idx {
            table.ensure(a);
        }
        let (problem, frontiers) = belief_cover_problem(world, &table, &agent_idx);
        let sig = signature(frontiers.iter().map(|&f| cell_key(f)));
        let routes = self
            .router
            .plan(&problem, &agent_idx, &mut table, view.step, sig);
        paths_from_routes(world, view.agents, &agent_idx, &table, &routes)
    }
}

/// TARE's cover problem at one decision: the thinned belief frontier points (returned too, in
/// target-id order) and, per node with utility reachable from one of `agents` (compact indices,
/// rows ensured in `table`), the points within 16 m it sees through known free cells.
pub(crate) fn belief_cover_problem(
    world: &World,
    table: &PathTable,
    agents: &[usize],
) -> (CoverProblem, Vec<CellXY>) {
    let graph = &world.graph;
    let frontiers: Vec<CellXY> = world.frontiers.points().collect();
    let id_of: HashMap<CellXY, u32> = frontiers
        .iter()
        .enumerate()
        .map(|(j, &f)| (f, j as u32))
        .collect();
    let r = COVER_RANGE_CELLS;
    let l = graph.lattice();
    let mut candidates = Vec::new();
    for (v, &id) in graph.nodes().iter().enumerate() {
        if graph.utility(id) == 0 || !agents.iter().any(|&a| table.dist(a, v).is_finite()) {
            continue;
        }
        let c = l.cell(id);
        let list: Vec<u32> = world
            .frontiers
            .points_in_box(CellXY::new(c.x - r, c.y - r), CellXY::new(c.x + r, c.y + r))
            .filter(|f| {
                let (dx, dy) = (f.x - c.x, f.y - c.y);
                dx * dx + dy * dy < r * r && sight(&world.belief, c, *f) == Sight::Clear
            })
            .map(|f| id_of[&f])
            .collect();
        candidates.push((v, list));
    }
    (CoverProblem::new(candidates, frontiers.len()), frontiers)
}
