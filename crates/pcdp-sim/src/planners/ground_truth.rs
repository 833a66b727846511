//! `ground_truth`: DARE's expert demonstrator. **Privileged**: it reads the true map.
//!
//! Once per episode it builds the full-knowledge lattice graph ([`LatticeGraph::build`] on the
//! truth), all-pairs shortest paths over it, and the wall targets: free truth cells (in the
//! start's free component) with an obstacle among their 8 neighbours, thinned to one per
//! 1.6 m bin aligned to the start (the cell nearest the bin centre). Each decision the targets are
//! the wall targets the team has not observed (still unknown in the belief) plus the current
//! thinned belief frontiers; a node covers the targets within 16 m with a clear line of sight in
//! the truth. Viewpoints: random greedy set cover over unvisited full-knowledge nodes reachable
//! from the robots, best of 10 restarts (plus the previous plan as a warm start), ordered by the
//! min-max open VRP (the open-path TSP for one robot); see [`super::coverage`]. Each robot gets
//! the full-knowledge shortest path through its viewpoints; the first hop is always a belief
//! edge (it is repaired to the best belief neighbour in the rare case it is not).

use std::collections::HashMap;
use std::time::Instant;

use pcdp_graph::line_of_sight::{Sight, sight};
use pcdp_graph::paths::nearest_useful;
use pcdp_graph::{LatticeGraph, LatticeId};
use pcdp_map::frontier::FRONTIER_BIN_CELLS;
use pcdp_map::{Cell, CellXY, OccupancyGrid};

use pcdp_graph::compact::{CompactGraph, PathTable};

use super::coverage::{CoverProblem, CoverageRouter, cell_key, route_path, signature};
use super::{Planner, TeamView};
use crate::world::World;

/// Coverage range in cells (16 m, the utility range).
pub(crate) const COVER_RANGE_CELLS: i32 = 40;
/// Restarts of DARE's expert.
pub const GROUND_TRUTH_RESTARTS: usize = 10;

/// The privileged full-knowledge coverage expert (DARE's demonstrator).
#[derive(Clone, Debug)]
pub struct GroundTruth {
    router: CoverageRouter,
    setup: Option<Setup>,
    /// Milliseconds the last episode set-up took (graph, all pairs, wall targets).
    pub setup_ms: f64,
}

#[derive(Clone, Debug)]
struct Setup {
    key: (usize, usize, CellXY),
    table: PathTable,
    walls: Vec<CellXY>,
    observed: Vec<bool>,
    /// Per compact node, the wall targets it covers.
    node_walls: Vec<Vec<u32>>,
    /// Per frontier point seen so far, the compact nodes covering it.
    frontier_cover: HashMap<CellXY, Vec<u32>>,
}

impl GroundTruth {
    /// The expert seeded by `seed` (decision `t` uses `seed + t`).
    pub fn new(seed: u64) -> Self {
        Self {
            router: CoverageRouter::new(GROUND_TRUTH_RESTARTS, seed),
            setup: None,
            setup_ms: 0.0,
        }
    }

    fn ensure_setup(&mut self, world: &World, step: usize) {
        let truth = &world.map.truth;
        let key = (truth.width(), truth.height(), world.graph.start());
        if step == 0 || self.setup.as_ref().is_none_or(|s| s.key != key) {
            let t = Instant::now();
            self.setup = Some(Setup::new(world, key));
            self.router.reset();
            self.setup_ms = t.elapsed().as_secs_f64() * 1e3;
        }
    }
}

impl Setup {
    fn new(world: &World, key: (usize, usize, CellXY)) -> Self {
        let truth = &world.map.truth;
        let tg = LatticeGraph::full_knowledge(truth, world.graph.start(), *world.graph.config());
        let mut table = PathTable::new(CompactGraph::new(&tg));
        table.fill_all();
        let (walls, bins) = wall_targets(truth, tg.connected_mask(), world.map.start);
        let g = table.graph();
        let node_walls = (0..g.len())
            .map(|i| covered_walls(truth, tg.lattice().cell(g.id(i)), &bins))
            .collect();
        Self {
            key,
            observed: vec![false; walls.len()],
            walls,
            table,
            node_walls,
            frontier_cover: HashMap::new(),
        }
    }
}

/// The wall-target bin grid: the target id per 1.6 m bin (aligned to `origin`).
#[derive(Clone, Debug)]
struct Bins {
    origin: CellXY,
    nx: i32,
    ny: i32,
    target: Vec<u32>,
    cells: Vec<CellXY>,
}

/// Thinned wall targets (free cells of `connected` with an obstacle 8-neighbour).
fn wall_targets(truth: &OccupancyGrid, connected: &[bool], start: CellXY) -> (Vec<CellXY>, Bins) {
    let b = FRONTIER_BIN_CELLS;
    let origin = CellXY::new(
        start.x - b * start.x.div_euclid(b) - b,
        start.y - b * start.y.div_euclid(b) - b,
    );
    let nx = (truth.width() as i32 - origin.x) / b + 1;
    let ny = (truth.height() as i32 - origin.y) / b + 1;
    let mut best: Vec<Option<(i32, CellXY)>> = vec![None; (nx * ny) as usize];
    for (i, _) in connected.iter().enumerate().filter(|(_, c)| **c) {
        let c = truth.cell_at(i);
        let wall = pcdp_map::grid::neighbours8(c)
            .iter()
            .any(|&n| truth.get(n) == Some(Cell::Occupied));
        if !wall {
            continue;
        }
        let (bx, by) = ((c.x - origin.x) / b, (c.y - origin.y) / b);
        // Distance (doubled) to the bin centre.
        let (dx, dy) = (
            2 * (c.x - origin.x - bx * b) - (b - 1),
            2 * (c.y - origin.y - by * b) - (b - 1),
        );
        let d = dx * dx + dy * dy;
        let slot = &mut best[(by * nx + bx) as usize];
        if slot.is_none_or(|(bd, _)| d < bd) {
            *slot = Some((d, c));
        }
    }
    let mut cells = Vec::new();
    let mut target = vec![u32::MAX; best.len()];
    for (k, s) in best.iter().enumerate() {
        if let Some((_, c)) = s {
            target[k] = cells.len() as u32;
            cells.push(*c);
        }
    }
    let bins = Bins {
        origin,
        nx,
        ny,
        target,
        cells: cells.clone(),
    };
    (cells, bins)
}

/// Wall targets within 16 m of `c` with a clear line of sight in the truth.
fn covered_walls(truth: &OccupancyGrid, c: CellXY, bins: &Bins) -> Vec<u32> {
    let b = FRONTIER_BIN_CELLS;
    let r = COVER_RANGE_CELLS;
    let bx0 = ((c.x - r - bins.origin.x) / b).max(0);
    let by0 = ((c.y - r - bins.origin.y) / b).max(0);
    let bx1 = ((c.x + r - bins.origin.x) / b).min(bins.nx - 1);
    let by1 = ((c.y + r - bins.origin.y) / b).min(bins.ny - 1);
    let mut out = Vec::new();
    for by in by0..=by1 {
        for bx in bx0..=bx1 {
            let t = bins.target[(by * bins.nx + bx) as usize];
            if t == u32::MAX {
                continue;
            }
            let p = bins.cells[t as usize];
            let (dx, dy) = (p.x - c.x, p.y - c.y);
            if dx * dx + dy * dy < r * r && sight(truth, c, p) == Sight::Clear {
                out.push(t);
            }
        }
    }
    out
}

/// Compact nodes of `table` within 16 m of `f` with a clear line of sight in `grid`.
pub(crate) fn covering_nodes(
    grid: &OccupancyGrid,
    graph: &LatticeGraph,
    table: &PathTable,
    f: CellXY,
) -> Vec<u32> {
    let r = COVER_RANGE_CELLS;
    let l = graph.lattice();
    l.ids_in_box(CellXY::new(f.x - r, f.y - r), CellXY::new(f.x + r, f.y + r))
        .filter_map(|id| {
            let i = table.graph().index(id)?;
            let c = l.cell(id);
            let (dx, dy) = (f.x - c.x, f.y - c.y);
            (dx * dx + dy * dy < r * r && sight(grid, c, f) == Sight::Clear).then_some(i as u32)
        })
        .collect()
}

/// Final paths from viewpoint routes: falls back to the nearest useful belief node for a robot
/// without viewpoints, and repairs a first hop that is not a belief edge.
pub(crate) fn paths_from_routes(
    world: &World,
    agents: &[LatticeId],
    agent_idx: &[usize],
    table: &PathTable,
    routes: &[Vec<usize>],
) -> Vec<Vec<LatticeId>> {
    let graph = &world.graph;
    agents
        .iter()
        .zip(agent_idx)
        .zip(routes)
        .map(|((&at, &ai), route)| {
            if route.is_empty() {
                return nearest_useful(graph, at).map_or_else(|| vec![at], |(_, p)| p);
            }
            let path = route_path(table, ai, route);
            match path.get(1) {
                Some(&next) if graph.neighbours(at).any(|n| n == next) => path,
                _ => {
                    // Best belief neighbour towards the first viewpoint.
                    let v = route[0];
                    let l = graph.lattice();
                    let nb = graph
                        .neighbours(at)
                        .filter(|&n| n != at)
                        .filter_map(|n| {
                            let i = table.graph().index(n)?;
                            let d = table.dist(v, i);
                            d.is_finite().then_some((l.hop_m(at, n) + d, n, i))
                        })
                        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    match nb {
                        Some((_, _, i)) => {
                            let mut p = vec![at];
                            p.extend(route_path(table, i, route));
                            p
                        }
                        None => vec![at],
                    }
                }
            }
        })
        .collect()
}

impl Planner for GroundTruth {
    fn name(&self) -> &'static str {
        "ground_truth"
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        let world = view.world;
        self.ensure_setup(world, view.step);
        let s = self.setup.as_mut().expect("set up");
        let belief = &world.belief;
        for (k, &c) in s.walls.iter().enumerate() {
            if !s.observed[k] && belief.get(c) != Some(Cell::Unknown) {
                s.observed[k] = true;
            }
        }
        let Some(agent_idx) = view
            .agents
            .iter()
            .map(|&a| s.table.graph().index(a))
            .collect::<Option<Vec<usize>>>()
        else {
            return view.agents.iter().map(|&a| vec![a]).collect();
        };
        let n = s.table.graph().len();
        let reachable: Vec<bool> = (0..n)
            .map(|v| agent_idx.iter().any(|&a| s.table.dist(a, v).is_finite()))
            .collect();
        let frontiers: Vec<CellXY> = world.frontiers.points().collect();
        let w = s.walls.len();
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (j, &f) in frontiers.iter().enumerate() {
            if !s.frontier_cover.contains_key(&f) {
                let tg_cover = covering_nodes_truth(world, &s.table, f);
                s.frontier_cover.insert(f, tg_cover);
            }
            for &v in &s.frontier_cover[&f] {
                lists[v as usize].push((w + j) as u32);
            }
        }
        let mut candidates = Vec::new();
        for (v, mut list) in lists.into_iter().enumerate() {
            let id = s.table.graph().id(v);
            if !reachable[v] || world.graph.visited(id) || agent_idx.contains(&v) {
                continue;
            }
            list.extend(
                s.node_walls[v]
                    .iter()
                    .copied()
                    .filter(|&t| !s.observed[t as usize]),
            );
            candidates.push((v, list));
        }
        let problem = CoverProblem::new(candidates, w + frontiers.len());
        let sig = signature(
            frontiers
                .iter()
                .map(|&f| cell_key(f))
                .chain(std::iter::once(
                    s.observed.iter().filter(|&&o| o).count() as u64
                )),
        );
        let routes = self
            .router
            .plan(&problem, &agent_idx, &mut s.table, view.step, sig);
        paths_from_routes(world, view.agents, &agent_idx, &s.table, &routes)
    }
}

/// Full-knowledge nodes covering a frontier point (line of sight in the truth).
fn covering_nodes_truth(world: &World, table: &PathTable, f: CellXY) -> Vec<u32> {
    covering_nodes(&world.map.truth, &world.graph, table, f)
}
