//! `nbvp`: receding-horizon next-best-view planning (Bircher et al. 2016) on the lattice graph.
//!
//! Each step a random tree is grown from the robot over the graph: sample a node, take the tree
//! vertex nearest to it (Euclidean) and extend by the graph neighbour of that vertex closest to
//! the sample. A vertex's gain adds the frontier points it newly sees (visible within 16 m, not
//! already seen along its branch) discounted by `exp(-lambda * branch length)`. The robot executes
//! the first hop of the best branch; the rest of that branch seeds the next tree.
//!
//! When no branch sees anything, the tree is regrown with a larger budget; if it still sees
//! nothing the robot walks to the nearest node with utility (the usual global fallback), so
//! episodes do not stall on a local minimum.
//!
//! Multi-agent form: each robot plans for itself on the shared map, in index order; nodes on the
//! best branches of earlier robots this step are excluded from later trees, and the frontier
//! points those branches see count zero for later robots.

use std::collections::HashSet;

use pcdp_graph::LatticeId;
use pcdp_graph::graph::visible_frontiers;
use pcdp_graph::paths::nearest_useful;
use pcdp_map::{CELL_SIZE_M, CellXY};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Planner, TeamView};

/// Gain discount per metre of branch length.
pub const LAMBDA_PER_M: f64 = 0.05;
/// Tree vertices grown per step (first try).
pub const TREE_VERTICES: usize = 30;
/// Vertices of the larger retry.
pub const RETRY_VERTICES: usize = 120;
/// Samples are drawn within this many metres of the robot.
pub const SAMPLE_RADIUS_M: f64 = 24.0;

/// The NBVP baseline.
#[derive(Clone, Debug)]
pub struct Nbvp {
    rng: ChaCha8Rng,
    /// Per agent, the remainder of last step's best branch.
    kept: Vec<Vec<LatticeId>>,
}

impl Nbvp {
    /// A seeded NBVP planner.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            kept: Vec::new(),
        }
    }
}

struct Vertex {
    node: LatticeId,
    parent: usize,
    length_m: f64,
    gain: f64,
    seen: Vec<CellXY>,
}

impl Planner for Nbvp {
    fn name(&self) -> &'static str {
        "nbvp"
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        let w = view.world;
        self.kept.resize(view.agents.len(), Vec::new());
        let mut reserved_nodes: HashSet<LatticeId> = HashSet::new();
        let mut reserved_points: HashSet<CellXY> = HashSet::new();
        let mut plans = Vec::with_capacity(view.agents.len());
        for (a, &at) in view.agents.iter().enumerate() {
            let kept = std::mem::take(&mut self.kept[a]);
            let mut best = None;
            for budget in [TREE_VERTICES, RETRY_VERTICES] {
                let tree = self.grow(view, at, &kept, budget, &reserved_nodes, &reserved_points);
                let top = (1..tree.len())
                    .max_by(|&i, &j| tree[i].gain.total_cmp(&tree[j].gain).then(j.cmp(&i)));
                if let Some(i) = top.filter(|&i| tree[i].gain > 0.0) {
                    best = Some(branch(&tree, i));
                    for v in branch_vertices(&tree, i) {
                        reserved_points.extend(tree[v].seen.iter().copied());
                    }
                    break;
                }
            }
            let path = best
                .or_else(|| nearest_useful(&w.graph, at).map(|(_, p)| p))
                .unwrap_or_else(|| vec![at]);
            reserved_nodes.extend(path.iter().skip(1).copied());
            self.kept[a] = path.get(1..).map(<[_]>::to_vec).unwrap_or_default();
            plans.push(path);
        }
        plans
    }
}

impl Nbvp {
    fn grow(
        &mut self,
        view: &TeamView,
        at: LatticeId,
        kept: &[LatticeId],
        budget: usize,
        reserved_nodes: &HashSet<LatticeId>,
        reserved_points: &HashSet<CellXY>,
    ) -> Vec<Vertex> {
        let w = view.world;
        let g = &w.graph;
        let l = g.lattice();
        let mut tree = vec![Vertex {
            node: at,
            parent: 0,
            length_m: 0.0,
            gain: 0.0,
            seen: Vec::new(),
        }];
        let mut in_tree: HashSet<LatticeId> = HashSet::from([at]);
        let add = |tree: &mut Vec<Vertex>,
                   in_tree: &mut HashSet<LatticeId>,
                   parent: usize,
                   node: LatticeId| {
            let length_m = tree[parent].length_m + l.hop_m(tree[parent].node, node);
            let mut on_branch: HashSet<CellXY> = HashSet::new();
            for v in branch_vertices(tree, parent) {
                on_branch.extend(tree[v].seen.iter().copied());
            }
            let seen: Vec<CellXY> = visible_frontiers(&w.belief, &w.frontiers, l.cell(node))
                .filter(|p| !on_branch.contains(p) && !reserved_points.contains(p))
                .collect();
            let gain = tree[parent].gain + seen.len() as f64 * (-LAMBDA_PER_M * length_m).exp();
            tree.push(Vertex {
                node,
                parent,
                length_m,
                gain,
                seen,
            });
            in_tree.insert(node);
        };
        // Seed with last step's best branch, while it still follows graph edges.
        let mut parent = 0;
        for &node in kept.iter().skip_while(|&&n| n == at) {
            let edge = g.neighbours(tree[parent].node).any(|n| n == node);
            if !edge || in_tree.contains(&node) || reserved_nodes.contains(&node) {
                break;
            }
            add(&mut tree, &mut in_tree, parent, node);
            parent = tree.len() - 1;
        }
        let here = l.cell(at);
        let r = (SAMPLE_RADIUS_M / CELL_SIZE_M) as i32;
        let candidates: Vec<LatticeId> = g
            .nodes()
            .iter()
            .copied()
            .filter(|&id| {
                let c = l.cell(id);
                (c.x - here.x).abs() <= r && (c.y - here.y).abs() <= r
            })
            .collect();
        let mut tries = 0;
        while tree.len() < budget && tries < 4 * budget && !candidates.is_empty() {
            tries += 1;
            let sample = l.cell(candidates[self.rng.random_range(0..candidates.len())]);
            let d2 =
                |c: CellXY| i64::from(c.x - sample.x).pow(2) + i64::from(c.y - sample.y).pow(2);
            let nearest = (0..tree.len())
                .min_by_key(|&i| (d2(l.cell(tree[i].node)), i))
                .expect("tree has a root");
            let step = g
                .neighbours(tree[nearest].node)
                .filter(|n| !in_tree.contains(n) && !reserved_nodes.contains(n))
                .min_by_key(|&n| (d2(l.cell(n)), n));
            if let Some(node) = step {
                add(&mut tree, &mut in_tree, nearest, node);
            }
        }
        tree
    }
}

/// Vertex indices from the root to `i` (root excluded).
fn branch_vertices(tree: &[Vertex], mut i: usize) -> Vec<usize> {
    let mut out = Vec::new();
    while i != 0 {
        out.push(i);
        i = tree[i].parent;
    }
    out.reverse();
    out
}

/// The node path from the root to vertex `i`, root included.
fn branch(tree: &[Vertex], i: usize) -> Vec<LatticeId> {
    std::iter::once(tree[0].node)
        .chain(branch_vertices(tree, i).into_iter().map(|v| tree[v].node))
        .collect()
}
