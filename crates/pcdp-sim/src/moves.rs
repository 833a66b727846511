//! From a trajectory's lattice offsets to the nodes an agent moves along.
//!
//! A trajectory is a list of lattice offsets `(di, dj)` in `-2..=2` (4 m units), one per hop,
//! from the agent's node. Not every offset is an edge of the graph: the first move is repaired
//! as DARE does ([`first_move`]); the *reached path* follows the offsets while they are edges
//! ([`reached_path`]), and [`first_step`] is the first move of that path that leaves the node
//! (the move of the frontier-gain and tour scores, `crate::selection`).

use pcdp_graph::lattice::{Lattice, NEIGHBOURHOOD, SELF_BIT, bit_of_offset};
use pcdp_graph::{LatticeGraph, LatticeId};

/// One lattice offset `(di, dj)` of a trajectory, in lattice units (4 m).
pub type Offset = (i32, i32);

/// The lattice offset of the hop from node `from` to node `to` (`(0, 0)`: staying).
pub fn offset_between(lattice: &Lattice, from: LatticeId, to: LatticeId) -> Offset {
    let ((i0, j0), (i1, j1)) = (lattice.ij(from), lattice.ij(to));
    (i1 - i0, j1 - j0)
}

/// Which of the 25 lattice offsets (index `(dj + 2) * 5 + (di + 2)`) are edges of `node`; the
/// stay offset ([`SELF_BIT`]) always is.
pub fn action_mask(graph: &LatticeGraph, node: LatticeId) -> [bool; NEIGHBOURHOOD] {
    let mask = graph.edge_mask(node);
    let mut out = [false; NEIGHBOURHOOD];
    for (k, allowed) in out.iter_mut().enumerate() {
        *allowed = mask & (1 << k) != 0;
    }
    out[SELF_BIT as usize] = true;
    out
}

/// The node the first move of `offsets` leads to from `node`.
///
/// A move that is an edge is taken as is. Otherwise it is repaired as DARE does: among the
/// node's neighbours, the one whose direction best matches the next three predicted cumulative
/// displacements, weighted 3:2:1 (cosine similarity); staying is chosen only if nothing matches.
pub fn first_move(graph: &LatticeGraph, node: LatticeId, offsets: &[Offset]) -> LatticeId {
    let Some(&(di, dj)) = offsets.first() else {
        return node;
    };
    if (-2..=2).contains(&di) && (-2..=2).contains(&dj) {
        let bit = bit_of_offset(di, dj);
        if graph.edge_mask(node) & (1 << bit) != 0 {
            return graph.lattice().neighbour(node, bit).unwrap_or(node);
        }
    }
    let mut cum = (0.0, 0.0);
    let targets: Vec<(f64, f64, f64)> = offsets
        .iter()
        .take(3)
        .zip([3.0, 2.0, 1.0])
        .map(|(&(di, dj), w)| {
            cum = (cum.0 + f64::from(di), cum.1 + f64::from(dj));
            (cum.0, cum.1, w)
        })
        .collect();
    let (ni, nj) = graph.lattice().ij(node);
    let mut best = (0.0, node);
    for nb in graph.neighbours(node).filter(|&n| n != node) {
        let (i, j) = graph.lattice().ij(nb);
        let (vx, vy) = (f64::from(i - ni), f64::from(j - nj));
        let vn = vx.hypot(vy);
        let score: f64 = targets
            .iter()
            .map(|&(tx, ty, w)| {
                let tn = tx.hypot(ty);
                if tn == 0.0 {
                    0.0
                } else {
                    w * (vx * tx + vy * ty) / (vn * tn)
                }
            })
            .sum();
        if score > best.0 || (score == best.0 && best.1 != node && nb < best.1) {
            best = (score, nb);
        }
    }
    best.1
}

/// The nodes a trajectory reaches from `node`: `node`, the repaired first move, then every
/// further offset while it is an edge.
pub fn reached_path(graph: &LatticeGraph, node: LatticeId, offsets: &[Offset]) -> Vec<LatticeId> {
    let mut path = vec![node];
    let mut at = first_move(graph, node, offsets);
    path.push(at);
    for &(di, dj) in offsets.iter().skip(1) {
        if !((-2..=2).contains(&di) && (-2..=2).contains(&dj)) {
            break;
        }
        let bit = bit_of_offset(di, dj);
        if graph.edge_mask(at) & (1 << bit) == 0 {
            break;
        }
        match graph.lattice().neighbour(at, bit) {
            Some(next) => at = next,
            None => break,
        }
        path.push(at);
    }
    path
}

/// The node an agent moves to when it executes `offsets` under the frontier-gain score: the
/// first node of the reached path other than `node` (a leading "stay" only delays the same
/// path, so it is skipped), or `node` if the path never moves.
pub fn first_step(graph: &LatticeGraph, node: LatticeId, offsets: &[Offset]) -> LatticeId {
    reached_path(graph, node, offsets)
        .into_iter()
        .find(|&n| n != node)
        .unwrap_or(node)
}
