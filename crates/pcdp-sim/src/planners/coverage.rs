//! Viewpoint coverage routing shared by `tare` and `ground_truth` (DARE's expert scheme).
//!
//! One decision: the targets still to see and, per candidate viewpoint node, the targets it
//! covers form a [`CoverProblem`]. A random greedy set cover picks viewpoints (each pick drawn
//! with probability proportional to the node's remaining uncovered count; a count <= 1 counts as
//! 0, as DARE's `MIN_UTILITY`), and the min-max open VRP of [`super::routing`] orders them over
//! graph shortest-path distances, one route per robot. [`CoverageRouter`] keeps the best of
//! several restarts plus a warm start from the previous decision's viewpoints (DARE keeps its
//! last viewpoints too), and keeps the previous plan outright while the target set is unchanged.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use pcdp_graph::{LatticeGraph, LatticeId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::routing::{self, DistanceMatrix};

/// A VRP objective `(longest, sum)`.
type Objective = (f64, f64);
/// One route of local matrix indices per agent.
type Routes = Vec<Vec<usize>>;

/// Node counts at or below this cover nothing (DARE's `MIN_UTILITY`).
const MIN_COUNT: u32 = 1;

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

/// Candidate viewpoints and the targets each covers, at one decision.
#[derive(Clone, Debug, Default)]
pub struct CoverProblem {
    /// Candidate viewpoints (compact node indices).
    pub candidates: Vec<usize>,
    node_targets: Vec<Vec<u32>>,
    target_nodes: Vec<Vec<u32>>,
}

impl CoverProblem {
    /// A problem from each candidate's covered target ids (`< n_targets`); candidates covering
    /// at most one target are dropped.
    pub fn new(candidates: Vec<(usize, Vec<u32>)>, n_targets: usize) -> Self {
        let mut p = Self {
            target_nodes: vec![Vec::new(); n_targets],
            ..Self::default()
        };
        for (node, targets) in candidates {
            if targets.len() as u32 <= MIN_COUNT {
                continue;
            }
            let k = p.candidates.len() as u32;
            for &t in &targets {
                p.target_nodes[t as usize].push(k);
            }
            p.candidates.push(node);
            p.node_targets.push(targets);
        }
        p
    }

    /// Whether no candidate covers anything.
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }

    /// Random greedy set cover: first the `preferred` candidate slots (in order) that still
    /// cover more than one target, then random picks weighted by remaining counts. Returns
    /// candidate slots.
    pub fn greedy(&self, rng: &mut ChaCha8Rng, preferred: &[usize]) -> Vec<usize> {
        let mut count: Vec<u32> = self.node_targets.iter().map(|t| t.len() as u32).collect();
        let mut covered = vec![false; self.target_nodes.len()];
        let mut chosen = Vec::new();
        let take = |k: usize, count: &mut Vec<u32>, covered: &mut Vec<bool>| {
            for &t in &self.node_targets[k] {
                if !covered[t as usize] {
                    covered[t as usize] = true;
                    for &u in &self.target_nodes[t as usize] {
                        count[u as usize] -= 1;
                    }
                }
            }
        };
        for &k in preferred {
            if count[k] > MIN_COUNT {
                chosen.push(k);
                take(k, &mut count, &mut covered);
            }
        }
        loop {
            let total: u64 = count
                .iter()
                .filter(|&&c| c > MIN_COUNT)
                .map(|&c| u64::from(c))
                .sum();
            if total == 0 {
                break;
            }
            let mut r = rng.random_range(0..total);
            let mut pick = 0;
            for (k, &c) in count.iter().enumerate() {
                if c > MIN_COUNT {
                    if r < u64::from(c) {
                        pick = k;
                        break;
                    }
                    r -= u64::from(c);
                }
            }
            chosen.push(pick);
            take(pick, &mut count, &mut covered);
        }
        chosen
    }
}

/// Best-of-restarts coverage routing with a receding horizon.
#[derive(Clone, Debug)]
pub struct CoverageRouter {
    /// Random set-cover restarts per decision (besides the warm start).
    pub restarts: usize,
    seed: u64,
    /// The previous plan's viewpoints (lattice ids, since compact indices change with the graph).
    last_routes: Vec<Vec<LatticeId>>,
    last_signature: Option<u64>,
}

impl CoverageRouter {
    /// A router with `restarts` restarts, seeded by `seed` (each decision uses `seed + step`).
    pub fn new(restarts: usize, seed: u64) -> Self {
        Self {
            restarts,
            seed,
            last_routes: Vec::new(),
            last_signature: None,
        }
    }

    /// Forgets the previous plan (a new episode).
    pub fn reset(&mut self) {
        self.last_routes.clear();
        self.last_signature = None;
    }

    /// Routes of viewpoints (compact node indices), one per agent at compact nodes `agents`.
    ///
    /// `signature` identifies the target set; while it is unchanged the previous plan's
    /// viewpoints are kept (minus those that no longer cover anything) without new restarts.
    /// Rows of `table` for the agents and every returned viewpoint are ensured.
    pub fn plan(
        &mut self,
        problem: &CoverProblem,
        agents: &[usize],
        table: &mut PathTable,
        step: usize,
        signature: u64,
    ) -> Vec<Vec<usize>> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed.wrapping_add(step as u64));
        let mut slot_of = vec![u32::MAX; table.graph().len()];
        for (k, &c) in problem.candidates.iter().enumerate() {
            slot_of[c] = k as u32;
        }
        let slot = |c: usize| (slot_of[c] != u32::MAX).then_some(slot_of[c] as usize);
        // The warm start: the previous viewpoints in route order.
        let last: Vec<Vec<usize>> = if self.last_routes.len() == agents.len() {
            self.last_routes
                .iter()
                .map(|r| r.iter().filter_map(|&id| table.graph().index(id)).collect())
                .collect()
        } else {
            Vec::new()
        };
        let last_flat: Vec<usize> = last.iter().flatten().filter_map(|&c| slot(c)).collect();
        let unchanged = self.last_signature == Some(signature) && !last_flat.is_empty();
        let mut sets = vec![problem.greedy(&mut rng, &last_flat)];
        if !unchanged {
            for _ in 0..self.restarts {
                sets.push(problem.greedy(&mut rng, &[]));
            }
        }
        // The local matrix: agents first, then every viewpoint of any set.
        let mut local_of = vec![u32::MAX; table.graph().len()];
        let mut nodes: Vec<usize> = Vec::new();
        for &a in agents {
            nodes.push(a);
        }
        for s in &sets {
            for &k in s {
                let c = problem.candidates[k];
                if local_of[c] == u32::MAX {
                    local_of[c] = nodes.len() as u32;
                    nodes.push(c);
                }
            }
        }
        for &n in &nodes {
            table.ensure(n);
        }
        let m = DistanceMatrix::from_fn(nodes.len(), |i, j| {
            let d = table.dist(nodes[i], nodes[j]);
            if d.is_finite() { d } else { 1e9 }
        });
        let depots: Vec<usize> = (0..agents.len()).collect();
        let mut best: Option<(Objective, Routes)> = None;
        for (si, s) in sets.iter().enumerate() {
            let customers: Vec<usize> = s
                .iter()
                .map(|&k| local_of[problem.candidates[k]] as usize)
                .collect();
            let mut candidates = vec![routing::solve_open_vrp(&m, &depots, &customers)];
            if si == 0 && !last_flat.is_empty() {
                // Also keep the previous order, completed by insertion.
                let mut seeded: Vec<Vec<usize>> = vec![Vec::new(); agents.len()];
                let mut used = vec![false; nodes.len()];
                for (r, route) in last.iter().enumerate() {
                    for &c in route {
                        let l = local_of[c];
                        if l != u32::MAX && customers.contains(&(l as usize)) && !used[l as usize] {
                            used[l as usize] = true;
                            seeded[r].push(l as usize);
                        }
                    }
                }
                let missing: Vec<usize> = customers.iter().copied().filter(|&c| !used[c]).collect();
                candidates.push(routing::solve_open_vrp_from(&m, &depots, seeded, &missing));
            }
            for routes in candidates {
                let obj = routing::objective(&m, &depots, &routes);
                if best.as_ref().is_none_or(|(b, _)| routing::better(obj, *b)) {
                    best = Some((obj, routes));
                }
            }
        }
        let routes: Vec<Vec<usize>> = best
            .map(|(_, r)| r)
            .unwrap_or_else(|| vec![Vec::new(); agents.len()])
            .into_iter()
            .map(|r| r.into_iter().map(|l| nodes[l]).collect())
            .collect();
        self.last_routes = routes
            .iter()
            .map(|r| r.iter().map(|&c| table.graph().id(c)).collect())
            .collect();
        self.last_signature = Some(signature);
        routes
    }
}

/// A 64-bit FNV-1a hash of a sequence of numbers (target-set signatures).
pub fn signature(values: impl IntoIterator<Item = u64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for b in v.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// The lattice path of one agent: from its node through its viewpoints, start included.
pub fn route_path(table: &PathTable, agent: usize, route: &[usize]) -> Vec<LatticeId> {
    let mut path = vec![table.graph().id(agent)];
    let mut at = agent;
    for &v in route {
        if v == at {
            continue;
        }
        table.append_path(at, v, &mut path);
        at = v;
    }
    path
}
