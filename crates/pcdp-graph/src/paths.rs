//! Shortest paths on the lattice graph: Dijkstra and A*, edge cost = Euclidean hop length (m).
//!
//! Ties are broken by the lattice id, so every search is deterministic.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::graph::LatticeGraph;
use crate::lattice::LatticeId;

#[derive(Clone, Copy, PartialEq)]
struct Entry {
    key: f64,
    cost: f64,
    id: LatticeId,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on (key, id).
        other
            .key
            .total_cmp(&self.key)
            .then_with(|| other.id.cmp(&self.id))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Distances and predecessors from one source over the whole lattice.
#[derive(Clone, Debug)]
pub struct ShortestPaths {
    source: LatticeId,
    /// Distance in metres per lattice point (`f64::INFINITY` when unreachable).
    pub dist: Vec<f64>,
    prev: Vec<LatticeId>,
}

impl ShortestPaths {
    /// The source node.
    pub fn source(&self) -> LatticeId {
        self.source
    }

    /// Distance to `id` in metres, if reachable.
    pub fn distance(&self, id: LatticeId) -> Option<f64> {
        let d = self.dist[id as usize];
        d.is_finite().then_some(d)
    }

    /// The path from the source to `id`, both included.
    pub fn path_to(&self, id: LatticeId) -> Option<Vec<LatticeId>> {
        self.distance(id)?;
        let mut path = vec![id];
        let mut at = id;
        while at != self.source {
            at = self.prev[at as usize];
            path.push(at);
        }
        path.reverse();
        Some(path)
    }
}

/// Dijkstra from `source` until `stop` accepts a settled node (or the graph is exhausted).
/// Returns the search state and the accepted node.
pub fn dijkstra_until(
    graph: &LatticeGraph,
    source: LatticeId,
    mut stop: impl FnMut(LatticeId) -> bool,
) -> (ShortestPaths, Option<LatticeId>) {
    let n = graph.lattice().len();
    let mut sp = ShortestPaths {
        source,
        dist: vec![f64::INFINITY; n],
        prev: vec![source; n],
    };
    if !graph.contains(source) {
        return (sp, None);
    }
    let mut done = vec![false; n];
    let mut heap = BinaryHeap::new();
    sp.dist[source as usize] = 0.0;
    heap.push(Entry {
        key: 0.0,
        cost: 0.0,
        id: source,
    });
    while let Some(Entry { cost, id, .. }) = heap.pop() {
        if done[id as usize] {
            continue;
        }
        done[id as usize] = true;
        if stop(id) {
            return (sp, Some(id));
        }
        for nb in graph.neighbours(id) {
            if nb == id || done[nb as usize] {
                continue;
            }
            let d = cost + graph.lattice().hop_m(id, nb);
            if d < sp.dist[nb as usize] {
                sp.dist[nb as usize] = d;
                sp.prev[nb as usize] = id;
                heap.push(Entry {
                    key: d,
                    cost: d,
                    id: nb,
                });
            }
        }
    }
    (sp, None)
}

/// Distances from `source` to every node.
pub fn dijkstra(graph: &LatticeGraph, source: LatticeId) -> ShortestPaths {
    dijkstra_until(graph, source, |_| false).0
}

/// The nearest node (by graph distance) with utility > 0 and the path to it, source included.
pub fn nearest_useful(graph: &LatticeGraph, source: LatticeId) -> Option<(f64, Vec<LatticeId>)> {
    let (sp, found) = dijkstra_until(graph, source, |id| graph.utility(id) > 0);
    let target = found?;
    Some((sp.dist[target as usize], sp.path_to(target)?))
}

/// Whether any node with utility > 0 is reachable by graph edges from one of `sources`.
pub fn utility_reachable(graph: &LatticeGraph, sources: &[LatticeId]) -> bool {
    let mut seen = vec![false; graph.lattice().len()];
    let mut stack: Vec<LatticeId> = sources
        .iter()
        .copied()
        .filter(|&s| graph.contains(s))
        .collect();
    for &s in &stack {
        seen[s as usize] = true;
    }
    while let Some(id) = stack.pop() {
        if graph.utility(id) > 0 {
            return true;
        }
        for nb in graph.neighbours(id) {
            if !seen[nb as usize] {
                seen[nb as usize] = true;
                stack.push(nb);
            }
        }
    }
    false
}

/// A* from `a` to `b` with the straight-line heuristic; the length (m) and the path.
pub fn astar(graph: &LatticeGraph, a: LatticeId, b: LatticeId) -> Option<(f64, Vec<LatticeId>)> {
    if !graph.contains(a) || !graph.contains(b) {
        return None;
    }
    let l = graph.lattice();
    let n = l.len();
    let mut g = vec![f64::INFINITY; n];
    let mut prev = vec![a; n];
    let mut done = vec![false; n];
    let mut heap = BinaryHeap::new();
    g[a as usize] = 0.0;
    heap.push(Entry {
        key: l.hop_m(a, b),
        cost: 0.0,
        id: a,
    });
    while let Some(Entry { cost, id, .. }) = heap.pop() {
        if done[id as usize] {
            continue;
        }
        done[id as usize] = true;
        if id == b {
            let mut path = vec![b];
            let mut at = b;
            while at != a {
                at = prev[at as usize];
                path.push(at);
            }
            path.reverse();
            return Some((cost, path));
        }
        for nb in graph.neighbours(id) {
            if nb == id || done[nb as usize] {
                continue;
            }
            let d = cost + l.hop_m(id, nb);
            if d < g[nb as usize] {
                g[nb as usize] = d;
                prev[nb as usize] = id;
                heap.push(Entry {
                    key: d + l.hop_m(nb, b),
                    cost: d,
                    id: nb,
                });
            }
        }
    }
    None
}

/// Graph distance in metres from every lattice point to its nearest node with utility > 0
/// (`f64::INFINITY` where no useful node is reachable): one multi-source Dijkstra.
pub fn distance_to_useful(graph: &LatticeGraph) -> Vec<f64> {
    let n = graph.lattice().len();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    let mut heap = BinaryHeap::new();
    for &id in graph.nodes() {
        if graph.utility(id) > 0 {
            dist[id as usize] = 0.0;
            heap.push(Entry {
                key: 0.0,
                cost: 0.0,
                id,
            });
        }
    }
    while let Some(Entry { cost, id, .. }) = heap.pop() {
        if done[id as usize] {
            continue;
        }
        done[id as usize] = true;
        for nb in graph.neighbours(id) {
            if nb == id || done[nb as usize] {
                continue;
            }
            let d = cost + graph.lattice().hop_m(id, nb);
            if d < dist[nb as usize] {
                dist[nb as usize] = d;
                heap.push(Entry {
                    key: d,
                    cost: d,
                    id: nb,
                });
            }
        }
    }
    dist
}
