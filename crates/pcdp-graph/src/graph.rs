//! The lattice graph over the shared belief: nodes, line-of-sight edges and utility.
//!
//! Nodes are lattice points at belief-free cells 8-connected to the start's free space. An edge
//! joins two nodes of the 5 x 5 neighbourhood when the segment between them crosses only known
//! free cells (and, with a footprint radius, keeps its clearance); every node is its own
//! neighbour. Utility is the number of thinned frontier points within 16 m in line of sight; a
//! count <= 1 is 0, and a visited node has utility 0 for good.
//!
//! [`LatticeGraph::update`] applies one sensing incrementally. Known cells never change and the
//! free space only grows, so nodes and edges are only ever added: the update rechecks the pairs
//! whose segments can touch a revealed cell (nodes within 8 m of the revealed box) and recomputes
//! the utility of nodes within 16 m plus a bin of any revealed cell. The result equals
//! [`LatticeGraph::build`] on the same belief (tested on whole episodes).

use pcdp_map::{Cell, CellXY, FrontierSet, OccupancyGrid, grid::neighbours8, sensor::bounds};

use crate::clearance::Clearance;
use crate::lattice::{
    Lattice, LatticeId, NEIGHBOURHOOD, NODE_SPACING_CELLS, SELF_BIT, opposite_bit,
};
use crate::line_of_sight::{Sight, sight};

/// Utility range in metres (0.8 x the 20 m sensor range).
pub const UTILITY_RANGE_M: f64 = 16.0;
/// Utility counts at or below this are 0 (DARE's `MIN_UTILITY`).
pub const MIN_UTILITY: u32 = 1;

const UTILITY_RANGE_CELLS: i32 = 40;

/// The most thinned frontier points a node sees (and so the largest utility): one per 1.6 m bin
/// within 16 m, and the 16 m disc spans at most 22 bins per axis (its 80 cells are 20 bins, plus
/// a part-bin at each end). The observation space's bound on `utility` (Python's
/// `MAX_VISIBLE_FRONTIERS / UTILITY_SCALE`).
pub const MAX_VISIBLE_FRONTIERS: u32 = {
    let bins = (2 * UTILITY_RANGE_CELLS / pcdp_map::frontier::FRONTIER_BIN_CELLS + 2) as u32;
    bins * bins
};

/// Settings of the graph.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraphConfig {
    /// Footprint clearance of edges (radius 0 = DARE's point robot).
    pub clearance: Clearance,
}

impl Default for GraphConfig {
    fn default() -> Self {
        Self {
            clearance: Clearance { radius_m: 0.0 },
        }
    }
}

/// The shared lattice graph.
#[derive(Clone, Debug)]
pub struct LatticeGraph {
    lattice: Lattice,
    start: CellXY,
    config: GraphConfig,
    /// Grid mask of the free cells 8-connected to the start.
    connected: Vec<bool>,
    present: Vec<bool>,
    /// Edge mask per lattice point (bit = neighbourhood offset).
    edges: Vec<u32>,
    /// Offsets found blocked for good (an obstacle on the segment); a cache, not state.
    blocked: Vec<u32>,
    utility: Vec<u32>,
    visited: Vec<bool>,
    /// Present lattice points in lattice order (the node order of observations).
    nodes: Vec<LatticeId>,
    /// Node index of each lattice point (`u32::MAX` when absent).
    index_of: Vec<u32>,
}

impl LatticeGraph {
    /// Builds the graph of `belief` from scratch, grown from the free cell `start` (which also
    /// fixes the lattice: every 10th cell from it); `visited` nodes get utility 0.
    pub fn build(
        belief: &OccupancyGrid,
        frontiers: &FrontierSet,
        start: CellXY,
        config: GraphConfig,
        visited: &[LatticeId],
    ) -> Self {
        let lattice = Lattice::new(belief.width(), belief.height(), start);
        let n = lattice.len();
        let mut g = Self {
            lattice,
            start,
            config,
            connected: belief.free_component(start),
            present: vec![false; n],
            edges: vec![0; n],
            blocked: vec![0; n],
            utility: vec![0; n],
            visited: vec![false; n],
            nodes: Vec::new(),
            index_of: vec![u32::MAX; n],
        };
        for &v in visited {
            g.visited[v as usize] = true;
        }
        for id in 0..n as LatticeId {
            let c = g.lattice.cell(id);
            if belief.contains(c) && g.connected[belief.index(c)] {
                g.present[id as usize] = true;
            }
        }
        for id in 0..n as LatticeId {
            if g.present[id as usize] {
                g.connect(belief, id);
            }
        }
        g.reindex();
        for id in 0..n as LatticeId {
            g.utility[id as usize] = g.compute_utility(belief, frontiers, id);
        }
        g
    }

    /// The full-knowledge graph of a ground truth (no frontiers, so no utility), grown from
    /// `start`.
    pub fn full_knowledge(truth: &OccupancyGrid, start: CellXY, config: GraphConfig) -> Self {
        Self::build(truth, &FrontierSet::new(truth, start), start, config, &[])
    }

    /// Applies one sensing: `revealed` are the row-major indices of the cells it revealed (see
    /// `pcdp_map::Scan`), `frontiers` already updated with them.
    pub fn update(&mut self, belief: &OccupancyGrid, frontiers: &FrontierSet, revealed: &[u32]) {
        // Grow the connected free space from revealed cells that touch it.
        let mut grown = Vec::new();
        for &i in revealed {
            let c = belief.cell_at(i as usize);
            if belief.get_index(i as usize) != Cell::Free || self.connected[i as usize] {
                continue;
            }
            let touches = neighbours8(c)
                .iter()
                .any(|&n| belief.contains(n) && self.connected[belief.index(n)]);
            if touches {
                self.flood(belief, c, &mut grown);
            }
        }
        let Some((lo, hi)) = bounds(
            revealed
                .iter()
                .chain(&grown)
                .map(|&i| belief.cell_at(i as usize)),
        ) else {
            return;
        };
        // New nodes among the newly connected cells.
        let mut new_nodes = Vec::new();
        for &i in &grown {
            if let Some(id) = self.lattice.id_of_cell(belief.cell_at(i as usize)) {
                self.present[id as usize] = true;
                new_nodes.push(id);
            }
        }
        // Edges whose segment can touch a changed cell: an endpoint within 8 m of the box.
        let reach = 2 * NODE_SPACING_CELLS + self.clearance_pad();
        let (elo, ehi) = (
            CellXY::new(lo.x - reach, lo.y - reach),
            CellXY::new(hi.x + reach, hi.y + reach),
        );
        let ids: Vec<LatticeId> = self.lattice.ids_in_box(elo, ehi).collect();
        for id in ids {
            if self.present[id as usize] {
                self.connect(belief, id);
            }
        }
        if !new_nodes.is_empty() {
            self.reindex();
        }
        // Utility: within 16 m of any changed cell or changed frontier point (a bin away).
        let reach = UTILITY_RANGE_CELLS + pcdp_map::frontier::FRONTIER_BIN_CELLS + 1;
        let (ulo, uhi) = (
            CellXY::new(lo.x - reach, lo.y - reach),
            CellXY::new(hi.x + reach, hi.y + reach),
        );
        let ids: Vec<LatticeId> = self.lattice.ids_in_box(ulo, uhi).collect();
        for id in ids {
            let c = self.lattice.cell(id);
            let dx = (lo.x - c.x).max(c.x - hi.x).max(0);
            let dy = (lo.y - c.y).max(c.y - hi.y).max(0);
            if dx * dx + dy * dy < reach * reach {
                self.utility[id as usize] = self.compute_utility(belief, frontiers, id);
            }
        }
    }

    /// Marks a node visited: its utility is 0 from now on.
    pub fn mark_visited(&mut self, id: LatticeId) {
        self.visited[id as usize] = true;
        self.utility[id as usize] = 0;
    }

    /// The lattice.
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// The cell the graph grows from (the first sensing position; it fixes the lattice).
    pub fn start(&self) -> CellXY {
        self.start
    }

    /// The settings.
    pub fn config(&self) -> &GraphConfig {
        &self.config
    }

    /// Present nodes in lattice order.
    pub fn nodes(&self) -> &[LatticeId] {
        &self.nodes
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of undirected edges between distinct nodes.
    pub fn edge_count(&self) -> usize {
        self.nodes
            .iter()
            .map(|&id| (self.edges[id as usize] & !(1 << SELF_BIT)).count_ones() as usize)
            .sum::<usize>()
            / 2
    }

    /// Whether a lattice point is a node.
    #[inline]
    pub fn contains(&self, id: LatticeId) -> bool {
        self.present.get(id as usize).copied().unwrap_or(false)
    }

    /// The node at a cell, if the cell is a node.
    pub fn node_at(&self, c: CellXY) -> Option<LatticeId> {
        self.lattice.id_of_cell(c).filter(|&id| self.contains(id))
    }

    /// Index of a node in [`Self::nodes`].
    #[inline]
    pub fn index_of(&self, id: LatticeId) -> Option<u32> {
        let i = self.index_of[id as usize];
        (i != u32::MAX).then_some(i)
    }

    /// Edge mask of a node (bit = neighbourhood offset, self bit included).
    #[inline]
    pub fn edge_mask(&self, id: LatticeId) -> u32 {
        self.edges[id as usize]
    }

    /// Neighbours of a node, itself included, in offset order.
    pub fn neighbours(&self, id: LatticeId) -> impl Iterator<Item = LatticeId> + '_ {
        let mask = self.edges[id as usize];
        (0..NEIGHBOURHOOD as u32)
            .filter(move |b| mask & (1 << b) != 0)
            .filter_map(move |b| self.lattice.neighbour(id, b))
    }

    /// Utility of a node.
    #[inline]
    pub fn utility(&self, id: LatticeId) -> u32 {
        self.utility[id as usize]
    }

    /// Whether a node was visited.
    pub fn visited(&self, id: LatticeId) -> bool {
        self.visited[id as usize]
    }

    /// Sum of utilities; 0 means exploration is done.
    pub fn total_utility(&self) -> u64 {
        self.nodes
            .iter()
            .map(|&id| u64::from(self.utility[id as usize]))
            .sum()
    }

    /// Whether the graph equals another in nodes, edges, utility and visits (caches ignored).
    pub fn same_as(&self, other: &Self) -> bool {
        self.lattice == other.lattice
            && self.present == other.present
            && self.edges == other.edges
            && self.utility == other.utility
            && self.visited == other.visited
            && self.nodes == other.nodes
    }

    /// Cells of the connected free space (a row-major mask).
    pub fn connected_mask(&self) -> &[bool] {
        &self.connected
    }

    fn clearance_pad(&self) -> i32 {
        (self.config.clearance.radius_m / pcdp_map::CELL_SIZE_M).ceil() as i32 + 1
    }

    fn flood(&mut self, belief: &OccupancyGrid, seed: CellXY, grown: &mut Vec<u32>) {
        let i = belief.index(seed);
        self.connected[i] = true;
        grown.push(i as u32);
        let mut stack = vec![seed];
        while let Some(c) = stack.pop() {
            for n in neighbours8(c) {
                if belief.is_free(n) {
                    let j = belief.index(n);
                    if !self.connected[j] {
                        self.connected[j] = true;
                        grown.push(j as u32);
                        stack.push(n);
                    }
                }
            }
        }
    }

    /// Checks the offsets of `id` that are neither edges nor blocked for good.
    fn connect(&mut self, belief: &OccupancyGrid, id: LatticeId) {
        self.edges[id as usize] |= 1 << SELF_BIT;
        let unresolved =
            !(self.edges[id as usize] | self.blocked[id as usize]) & ((1 << NEIGHBOURHOOD) - 1);
        let a = self.lattice.cell(id);
        for bit in 0..NEIGHBOURHOOD as u32 {
            if unresolved & (1 << bit) == 0 {
                continue;
            }
            let Some(nb) = self.lattice.neighbour(id, bit) else {
                self.blocked[id as usize] |= 1 << bit;
                continue;
            };
            if !self.present[nb as usize] {
                continue;
            }
            let b = self.lattice.cell(nb);
            let mut s = sight(belief, a, b);
            if s == Sight::Clear && self.config.clearance.is_active() {
                s = self.config.clearance.sight(belief, a, b);
            }
            match s {
                Sight::Clear => {
                    self.edges[id as usize] |= 1 << bit;
                    self.edges[nb as usize] |= 1 << opposite_bit(bit);
                }
                Sight::Blocked => {
                    self.blocked[id as usize] |= 1 << bit;
                    self.blocked[nb as usize] |= 1 << opposite_bit(bit);
                }
                Sight::Unknown => {}
            }
        }
    }

    fn reindex(&mut self) {
        self.nodes.clear();
        self.index_of.fill(u32::MAX);
        for id in 0..self.present.len() {
            if self.present[id] {
                self.index_of[id] = self.nodes.len() as u32;
                self.nodes.push(id as LatticeId);
            }
        }
    }

    fn compute_utility(
        &self,
        belief: &OccupancyGrid,
        frontiers: &FrontierSet,
        id: LatticeId,
    ) -> u32 {
        if !self.present[id as usize] || self.visited[id as usize] {
            return 0;
        }
        let count = visible_frontiers(belief, frontiers, self.lattice.cell(id)).count() as u32;
        if count <= MIN_UTILITY { 0 } else { count }
    }
}

/// The thinned frontier points within 16 m of cell `at` in line of sight through known free
/// cells (what a node's utility counts).
pub fn visible_frontiers<'a>(
    belief: &'a OccupancyGrid,
    frontiers: &'a FrontierSet,
    at: CellXY,
) -> impl Iterator<Item = CellXY> + 'a {
    let r = UTILITY_RANGE_CELLS;
    let lo = CellXY::new(at.x - r, at.y - r);
    let hi = CellXY::new(at.x + r, at.y + r);
    frontiers.points_in_box(lo, hi).filter(move |f| {
        let (dx, dy) = (f.x - at.x, f.y - at.y);
        dx * dx + dy * dy < r * r && sight(belief, at, *f) == Sight::Clear
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use pcdp_map::frontier::FRONTIER_BIN_CELLS;

    #[test]
    fn no_node_sees_more_than_max_visible_frontiers_points() {
        // Unknown cells at even (x, y), free elsewhere: every free cell is a frontier cell, so
        // every thinning bin holds a point (the sight test can only lower the count).
        let n = 120;
        let cells = (0..n * n)
            .map(|i| {
                if (i % n) % 2 == 0 && (i / n) % 2 == 0 {
                    Cell::Unknown
                } else {
                    Cell::Free
                }
            })
            .collect();
        let belief = OccupancyGrid::from_cells(n, n, cells).unwrap();
        let (at, r) = (CellXY::new(61, 61), UTILITY_RANGE_CELLS);
        let mut most = 0;
        for sx in 0..FRONTIER_BIN_CELLS {
            for sy in 0..FRONTIER_BIN_CELLS {
                let frontiers = FrontierSet::new(&belief, CellXY::new(at.x + sx, at.y + sy));
                let lo = CellXY::new(at.x - r, at.y - r);
                let hi = CellXY::new(at.x + r, at.y + r);
                let seen = frontiers
                    .points_in_box(lo, hi)
                    .filter(|f| (f.x - at.x).pow(2) + (f.y - at.y).pow(2) < r * r)
                    .count();
                most = most.max(seen);
            }
        }
        assert!(most > 300 && most as u32 <= MAX_VISIBLE_FRONTIERS, "{most}");
    }
}
