//! Viewpoint coverage routing shared by `tare` and `ground_truth` (DARE's expert scheme).
//!
//! One decision: the targets still to see and, per candidate viewpoint node, the targets it
//! covers form a [`CoverProblem`]. A random greedy set cover picks viewpoints (each pick drawn
//! with probability proportional to the node's remaining uncovered count; a count <= 1 counts as
//! 0, as DARE's `MIN_UTILITY`), and the min-max open VRP of [`super::routing`] orders them over
//! graph shortest-path distances, one route per robot. [`CoverageRouter`] keeps the best of
//! several restarts plus a warm start from the previous decision's viewpoints (DARE keeps its
//! last viewpoints too), and keeps the previous plan outright while the target set is unchanged.

use pcdp_graph::LatticeId;
use pcdp_graph::compact::PathTable;
use pcdp_map::CellXY;
use pcdp_map::hash::Fnv1a;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::routing::{self, DistanceMatrix};

/// A VRP objective `(longest, sum)`.
type Objective = (f64, f64);
/// One route of local matrix indices per agent.
type Routes = Vec<Vec<usize>>;

/// Node counts at or below this cover nothing (DARE's `MIN_UTILITY`).
const MIN_COUNT: u32 = 1;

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

    /// The target ids candidate slot `k` covers.
    pub fn targets(&self, k: usize) -> &[u32] {
        &self.node_targets[k]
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

/// One cell as a number for [`signature`] (x in the high 32 bits, y in the low).
pub fn cell_key(c: CellXY) -> u64 {
    (u64::from(c.x as u32) << 32) | u64::from(c.y as u32)
}

/// A 64-bit FNV-1a hash of a sequence of numbers (target-set signatures).
pub fn signature(values: impl IntoIterator<Item = u64>) -> u64 {
    let mut h = Fnv1a::new();
    for v in values {
        h.write(v.to_le_bytes());
    }
    h.finish()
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
