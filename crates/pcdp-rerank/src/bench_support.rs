//! Synthetic instances for benchmarks, the `pcdp bench rerank` CLI and the
//! plain-Python reference script, and that script itself ([`PLAIN_RERANK_PY`]), so a user of
//! it (the CLI ships it in its binary) takes it from here, not from this crate's files.

use crate::candidate::{Candidate, DEFAULT_CELL_SIZE};
use crate::footprint::Footprint;
use crate::rng::SplitMix64;
use crate::supercover::Cell;

/// Lattice spacing of agent nodes and steps, in cells (4 m at 0.4 m cells).
pub const LATTICE_CELLS: i32 = 10;
/// Steps per candidate walk.
pub const WALK_STEPS: usize = 8;

/// The paper's joint reranking written plainly in Python (`benches/plain_rerank.py`:
/// `itertools.product` over sets), the reference the Rust selectors are timed and checked
/// against. Run as `python3 plain_rerank.py INSTANCE.json [REPEATS]` on an instance written by
/// [`instance_to_json`]; it prints `{"best": [...], "score": f, "seconds_per_group": f}`.
///
/// ```
/// use pcdp_rerank::bench_support::PLAIN_RERANK_PY;
/// assert!(PLAIN_RERANK_PY.contains("itertools.product"));
/// ```
pub const PLAIN_RERANK_PY: &str = include_str!("../benches/plain_rerank.py");

/// A synthetic team: agent positions (metres) and candidates per agent.
#[derive(Debug, Clone)]
pub struct Instance {
    /// Agent positions in metres.
    pub positions: Vec<[f64; 2]>,
    /// `candidates[a]`: agent `a`'s candidates.
    pub candidates: Vec<Vec<Candidate>>,
}

/// Builds a seeded synthetic instance like the paper's: `agents` agents on
/// distinct lattice nodes (10-cell lattice) within 12 m of the origin (so
/// within 25 m of each other while 29 nodes suffice, further out otherwise),
/// each with `k` random 8-step lattice walks (steps in
/// `{-20, -10, 0, 10, 20}` cells per axis), supercover footprint, 0.4 m cells.
///
/// ```
/// use pcdp_rerank::bench_support::synthetic_instance;
/// let inst = synthetic_instance(4, 8, 42);
/// assert_eq!(inst.candidates.len(), 4);
/// assert!(inst.candidates.iter().all(|c| c.len() == 8));
/// assert_eq!(pcdp_rerank::coordination_groups(&inst.positions, 25.0).unwrap().len(), 1);
/// ```
pub fn synthetic_instance(agents: usize, k: usize, seed: u64) -> Instance {
    let mut rng = SplitMix64::new(seed);
    let mut radius = 3_i32;
    let nodes = loop {
        let mut nodes: Vec<Cell> = Vec::new();
        for i in -radius..=radius {
            for j in -radius..=radius {
                if i * i + j * j <= radius * radius {
                    nodes.push((i * LATTICE_CELLS, j * LATTICE_CELLS));
                }
            }
        }
        if nodes.len() >= agents {
            break nodes;
        }
        radius += 1;
    };
    let mut nodes = nodes;
    // partial Fisher-Yates
    for a in 0..agents {
        let pick = a + rng.below(nodes.len() - a);
        nodes.swap(a, pick);
    }
    let steps = [-2, -1, 0, 1, 2].map(|s| s * LATTICE_CELLS);
    let mut positions = Vec::with_capacity(agents);
    let mut candidates = Vec::with_capacity(agents);
    for &start in &nodes[..agents] {
        positions.push([
            f64::from(start.0) * DEFAULT_CELL_SIZE,
            f64::from(start.1) * DEFAULT_CELL_SIZE,
        ]);
        let list = (0..k)
            .map(|_| {
                let walk: Vec<Cell> = (0..WALK_STEPS)
                    .map(|_| (steps[rng.below(5)], steps[rng.below(5)]))
                    .collect();
                Candidate::from_path(start, &walk, DEFAULT_CELL_SIZE, Footprint::Supercover)
                    .expect("valid cell size")
            })
            .collect();
        candidates.push(list);
    }
    Instance {
        positions,
        candidates,
    }
}

/// Serialises candidates as the JSON read by [`PLAIN_RERANK_PY`]:
/// `{"agents":[[{"cells":[[x,y],...],"travel":f},...],...]}`.
///
/// ```
/// use pcdp_rerank::{Candidate, bench_support::instance_to_json};
/// let c = Candidate::new([(1, -2)], 0.5).unwrap();
/// assert_eq!(instance_to_json(&[vec![c]]),
///     r#"{"agents":[[{"cells":[[1,-2]],"travel":0.5}]]}"#);
/// ```
pub fn instance_to_json<C: AsRef<[Candidate]>>(candidates: &[C]) -> String {
    use std::fmt::Write;
    let mut s = String::from("{\"agents\":[");
    for (a, list) in candidates.iter().enumerate() {
        if a > 0 {
            s.push(',');
        }
        s.push('[');
        for (i, c) in list.as_ref().iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            s.push_str("{\"cells\":[");
            for (j, (x, y)) in c.cells().iter().enumerate() {
                if j > 0 {
                    s.push(',');
                }
                let _ = write!(s, "[{x},{y}]");
            }
            // `{:?}` prints the shortest round-trip form, valid JSON for finite values.
            let _ = write!(s, "],\"travel\":{:?}}}", c.travel());
        }
        s.push(']');
    }
    s.push_str("]}");
    s
}
