//! The shared exploration state: ground truth, the team's belief, frontiers and the graph.

use pcdp_graph::{GraphConfig, LatticeGraph, LatticeId};
use pcdp_map::{Cell, CellXY, FrontierSet, MapFile, OccupancyGrid, Scan, Sensor};

/// Everything the team knows and the truth it is discovering.
#[derive(Clone, Debug)]
pub struct World {
    /// The ground-truth map.
    pub map: MapFile,
    /// The shared belief.
    pub belief: OccupancyGrid,
    /// Frontiers of the belief.
    pub frontiers: FrontierSet,
    /// The shared lattice graph.
    pub graph: LatticeGraph,
    /// The range sensor.
    pub sensor: Sensor,
    /// Free cells reachable from the start in the truth (the explored-rate denominator).
    reachable_free: usize,
    /// Free cells of the belief (kept up to date from each scan).
    known_free: usize,
}

impl World {
    /// A world whose belief holds one sensing from the map's start cell.
    pub fn new(map: MapFile, config: GraphConfig) -> Self {
        let start = map.start;
        Self::starting_at(map, config, start)
    }

    /// A world whose belief holds one sensing from `first`, a free cell on the start's lattice
    /// (the start cell itself, or a node for training-style random starts).
    pub fn starting_at(map: MapFile, config: GraphConfig, first: CellXY) -> Self {
        let sensor = Sensor::default();
        let mut belief =
            OccupancyGrid::filled(map.truth.width(), map.truth.height(), Cell::Unknown);
        sensor.sense(&map.truth, &mut belief, first);
        // Frontier bins follow the map's start; the lattice is the same from any node.
        let frontiers = FrontierSet::new(&belief, map.start);
        let graph = LatticeGraph::build(&belief, &frontiers, first, config, &[]);
        let known_free = belief.count(Cell::Free);
        let reachable_free = map
            .truth
            .free_component(map.start)
            .iter()
            .filter(|&&b| b)
            .count();
        Self {
            map,
            belief,
            frontiers,
            graph,
            sensor,
            reachable_free,
            known_free,
        }
    }

    /// Senses from a node and updates the frontiers and the graph; the node becomes visited.
    pub fn sense_at(&mut self, node: LatticeId) -> Scan {
        let scan = self.sense_only(node);
        self.update_graph(&scan);
        self.graph.mark_visited(node);
        scan
    }

    /// Senses from cell `at` (a robot off its node under physics), then updates the graph and
    /// marks `node`, the robot's node, visited.
    pub fn sense_from(&mut self, at: CellXY, node: LatticeId) -> Scan {
        let scan = self.sense_cell(at);
        self.update_graph(&scan);
        self.graph.mark_visited(node);
        scan
    }

    /// Senses from a node into the belief and updates the frontiers (no graph update).
    pub fn sense_only(&mut self, node: LatticeId) -> Scan {
        self.sense_cell(self.graph.lattice().cell(node))
    }

    fn sense_cell(&mut self, at: CellXY) -> Scan {
        let scan = self.sensor.sense(&self.map.truth, &mut self.belief, at);
        self.known_free += scan
            .revealed
            .iter()
            .filter(|&&i| self.belief.get_index(i as usize) == Cell::Free)
            .count();
        self.frontiers.update(&self.belief, &scan.revealed);
        scan
    }

    /// Updates the graph after a scan from [`Self::sense_only`].
    pub fn update_graph(&mut self, scan: &Scan) {
        self.graph
            .update(&self.belief, &self.frontiers, &scan.revealed);
    }

    /// Free cells of the belief (the explored area, in cells).
    pub fn known_free(&self) -> usize {
        self.known_free
    }

    /// Known free cells over free cells reachable from the start in the truth.
    pub fn explored_rate(&self) -> f64 {
        self.known_free as f64 / self.reachable_free.max(1) as f64
    }

    /// Whether exploration is done for agents at `agents`: no node they can reach by graph
    /// edges has utility.
    pub fn done(&self, agents: &[LatticeId]) -> bool {
        !pcdp_graph::paths::utility_reachable(&self.graph, agents)
    }
}
