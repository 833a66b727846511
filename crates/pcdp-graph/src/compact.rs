//! Lattice graphs in compact form (node indices `0..n`, adjacency in one array) for repeated
//! shortest-path searches, and a table of single-source shortest paths computed on demand (the
//! viewpoint routing of `tare` and `ground_truth` asks for many of them). [`crate::paths`]
//! answers one query on the lattice graph itself.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::{LatticeGraph, LatticeId};

/// A lattice graph in compact form (node indices `0..n`) for repeated shortest-path searches.
#[derive(Clone, Debug)]
pub struct CompactGraph {
    ids: Vec<LatticeId>,
    index: Vec<u32>,
    adj_start: Vec<u32>,
    adj: Vec<(u32, f64)>,
}

impl CompactGraph {
    /// The compact form of `graph` (self-loops dropped).
    pub fn new(graph: &LatticeGraph) -> Self {
        let l = graph.lattice();
        let ids = graph.nodes().to_vec();
        let mut index = vec![u32::MAX; l.len()];
        for (i, &id) in ids.iter().enumerate() {
            index[id as usize] = i as u32;
        }
        let mut adj_start = Vec::with_capacity(ids.len() + 1);
        let mut adj = Vec::new();
        for &id in &ids {
            adj_start.push(adj.len() as u32);
            for nb in graph.neighbours(id) {
                if nb != id {
                    adj.push((index[nb as usize], l.hop_m(id, nb)));
                }
            }
        }
        adj_start.push(adj.len() as u32);
        Self {
            ids,
            index,
            adj_start,
            adj,
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Lattice id of compact node `i`.
    #[inline]
    pub fn id(&self, i: usize) -> LatticeId {
        self.ids[i]
    }

    /// Compact index of a lattice id, if it is a node.
    #[inline]
    pub fn index(&self, id: LatticeId) -> Option<usize> {
        let i = *self.index.get(id as usize)?;
        (i != u32::MAX).then_some(i as usize)
    }

    /// Dijkstra from `src`: distances (m, infinite when unreachable) and predecessors.
    pub fn dijkstra(&self, src: usize) -> Row {
        let n = self.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut prev = vec![u32::MAX; n];
        let mut heap = BinaryHeap::new();
        dist[src] = 0.0;
        heap.push(HeapEntry(0.0, src as u32));
        while let Some(HeapEntry(d, u)) = heap.pop() {
            let u = u as usize;
            if d > dist[u] {
                continue;
            }
            let (s, e) = (self.adj_start[u] as usize, self.adj_start[u + 1] as usize);
            for &(v, w) in &self.adj[s..e] {
                let nd = d + w;
                if nd < dist[v as usize] {
                    dist[v as usize] = nd;
                    prev[v as usize] = u as u32;
                    heap.push(HeapEntry(nd, v));
                }
            }
        }
        Row { dist, prev }
    }
}

#[derive(Clone, Copy, PartialEq)]
struct HeapEntry(f64, u32);

impl Eq for HeapEntry {}

impl Ord for HeapEntry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .0
            .total_cmp(&self.0)
            .then_with(|| other.1.cmp(&self.1))
    }
}

impl PartialOrd for HeapEntry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Single-source shortest paths over a [`CompactGraph`].
#[derive(Clone, Debug)]
pub struct Row {
    /// Distance per compact node (m).
    pub dist: Vec<f64>,
    prev: Vec<u32>,
}

/// Shortest-path rows computed on demand and kept (all pairs once every row is filled).
#[derive(Clone, Debug)]
pub struct PathTable {
    graph: CompactGraph,
    rows: Vec<Option<Row>>,
}

impl PathTable {
    /// An empty table over `graph`.
    pub fn new(graph: CompactGraph) -> Self {
        let n = graph.len();
        Self {
            graph,
            rows: vec![None; n],
        }
    }

    /// Fills every row (all pairs).
    pub fn fill_all(&mut self) {
        for i in 0..self.graph.len() {
            self.ensure(i);
        }
    }

    /// The graph.
    pub fn graph(&self) -> &CompactGraph {
        &self.graph
    }

    /// Computes the row of `src` if missing.
    pub fn ensure(&mut self, src: usize) {
        if self.rows[src].is_none() {
            self.rows[src] = Some(self.graph.dijkstra(src));
        }
    }

    /// The row of `src` (computed if missing).
    pub fn row(&mut self, src: usize) -> &Row {
        self.ensure(src);
        self.rows[src].as_ref().expect("row just ensured")
    }

    /// Distance between two compact nodes; the row of `a` must have been ensured.
    pub fn dist(&self, a: usize, b: usize) -> f64 {
        self.rows[a].as_ref().expect("row not computed").dist[b]
    }

    /// Appends the lattice path from `a` to `b` to `out`, `a` excluded (the row of `a` must be
    /// ensured and `b` reachable).
    pub fn append_path(&self, a: usize, b: usize, out: &mut Vec<LatticeId>) {
        let row = self.rows[a].as_ref().expect("row not computed");
        let start = out.len();
        let mut at = b;
        while at != a {
            out.push(self.graph.id(at));
            at = row.prev[at] as usize;
            if at == u32::MAX as usize {
                out.truncate(start);
                return;
            }
        }
        out[start..].reverse();
    }
}
