//! `pcdp maps info`: what a map file holds, including its full-knowledge graph.

use pcdp_graph::{GraphConfig, LatticeGraph};
use pcdp_map::{CELL_SIZE_M, Cell, MapFile};
use serde::Serialize;

/// Summary of one map.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MapInfo {
    /// Width in cells.
    pub width_cells: usize,
    /// Height in cells.
    pub height_cells: usize,
    /// Width in metres.
    pub width_m: f64,
    /// Height in metres.
    pub height_m: f64,
    /// Start cell `[x, y]`.
    pub start: [i32; 2],
    /// Free cells.
    pub free_cells: usize,
    /// Free cells over all cells.
    pub free_fraction: f64,
    /// Free cells 8-connected to the start.
    pub connected_free_cells: usize,
    /// Nodes of the full-knowledge lattice graph.
    pub lattice_nodes: usize,
    /// Undirected edges (self loops excluded) of the full-knowledge graph.
    pub lattice_edges: usize,
}

/// Computes the summary of a map.
pub fn map_info(map: &MapFile) -> MapInfo {
    let t = &map.truth;
    let free_cells = t.count(Cell::Free);
    let graph = LatticeGraph::full_knowledge(t, map.start, GraphConfig::default());
    MapInfo {
        width_cells: t.width(),
        height_cells: t.height(),
        width_m: t.width() as f64 * CELL_SIZE_M,
        height_m: t.height() as f64 * CELL_SIZE_M,
        start: [map.start.x, map.start.y],
        free_cells,
        free_fraction: free_cells as f64 / (t.width() * t.height()) as f64,
        connected_free_cells: graph.connected_mask().iter().filter(|&&b| b).count(),
        lattice_nodes: graph.node_count(),
        lattice_edges: graph.edge_count(),
    }
}
