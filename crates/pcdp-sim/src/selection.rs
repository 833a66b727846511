//! From candidate trajectories to moves: coordination groups, joint selection and the repair
//! of decoded moves (the "select" and "execute" stages of a planning step).
//!
//! A candidate is 8 lattice offsets `(di, dj)` in `-2..=2` (4 m units) from the agent's node.
//! It becomes the set of cells its straight segments cross (supercover, the paper's definition)
//! and its travel (cumulative Euclidean length, m). Agents within 25 m form groups; each group
//! picks the combination minimising `1.0 * overlap + 0.02 * travel` (`pcdp-rerank`).
//!
//! [`Score::FrontierGain`] is our alternative description of the same candidates (what each
//! would see, see [`crate::gain`]); [`Score::CoverageTour`] prices each by the coverage route it
//! would leave ([`crate::tour`], ours; [`Score::TeamTour`] with agents in turn); [`Score::Paper`]
//! is the paper's.

use std::str::FromStr;

use pcdp_graph::lattice::{NODE_SPACING_CELLS, bit_of_offset};
use pcdp_graph::paths::distance_to_useful;
use pcdp_graph::{LatticeGraph, LatticeId};
use pcdp_rerank::{
    Candidate, DEFAULT_CELL_SIZE, DEFAULT_RADIUS, Footprint, RerankError, Selector, Weights,
};

use crate::gain::gain_candidate;
use crate::tour::{Turns, select_by_tour};
use crate::world::World;

/// One lattice offset `(di, dj)` of a trajectory, in lattice units (4 m).
pub type Offset = (i32, i32);

/// How candidates are described to the reranker, with the weights that go with it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Score {
    /// The paper: the cells a candidate's segments cross, its length; `1.0 * overlap + 0.02 *
    /// travel`.
    #[default]
    Paper,
    /// Predicted gain ([`crate::gain`]): the frontier points a candidate would see, counted once
    /// per group, against its length and cost to go; `1.0 * overlap − 1.0 * gain + 0.1 * travel`.
    FrontierGain,
    /// Coverage tour ([`crate::tour`]): every agent alone takes the candidate after which TARE's
    /// min-max route over the remaining viewpoints is shortest (no weights, no groups).
    CoverageTour,
    /// Team tour ([`crate::tour`]): the coverage tour with agents choosing one at a time, each
    /// knowing the choices before it (multi-agent rollout).
    TeamTour,
}

impl Score {
    /// Every score by name.
    pub const NAMES: [&'static str; 4] = ["paper", "frontier_gain", "coverage_tour", "team_tour"];

    /// The name of the score.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::FrontierGain => "frontier_gain",
            Self::CoverageTour => "coverage_tour",
            Self::TeamTour => "team_tour",
        }
    }

    /// The weights the score is used with.
    pub fn weights(self) -> Weights {
        match self {
            Self::Paper | Self::CoverageTour | Self::TeamTour => Weights::default(),
            Self::FrontierGain => Weights {
                overlap: 1.0,
                travel: 0.1,
                gain: 1.0,
                ..Weights::default()
            },
        }
    }
}

impl FromStr for Score {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(Self::Paper),
            "frontier_gain" => Ok(Self::FrontierGain),
            "coverage_tour" => Ok(Self::CoverageTour),
            "team_tour" => Ok(Self::TeamTour),
            other => Err(format!(
                "unknown score {other:?}; known: {}",
                Self::NAMES.join(", ")
            )),
        }
    }
}

/// How a team picks among its candidates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelectionConfig {
    /// Group radius in metres (the paper's R_local = 25 m).
    pub radius_m: f64,
    /// Score weights.
    pub weights: Weights,
    /// Selection inside each group.
    pub selector: Selector,
    /// Cells a candidate is predicted to occupy (with [`Score::Paper`]).
    pub footprint: Footprint,
    /// How candidates are described.
    pub score: Score,
}

impl SelectionConfig {
    /// The default configuration with `score` and its weights.
    pub fn with_score(score: Score) -> Self {
        Self {
            weights: score.weights(),
            score,
            ..Self::default()
        }
    }
}

impl Default for SelectionConfig {
    fn default() -> Self {
        Self {
            radius_m: DEFAULT_RADIUS,
            weights: Weights::default(),
            selector: Selector::default(),
            footprint: Footprint::Supercover,
            score: Score::Paper,
        }
    }
}

/// The rerank candidate of an offset trajectory from `node`.
pub fn candidate(
    graph: &LatticeGraph,
    node: LatticeId,
    offsets: &[Offset],
    footprint: Footprint,
) -> Candidate {
    let c = graph.lattice().cell(node);
    let steps: Vec<(i32, i32)> = offsets
        .iter()
        .map(|&(di, dj)| (di * NODE_SPACING_CELLS, dj * NODE_SPACING_CELLS))
        .collect();
    Candidate::from_path((c.x, c.y), &steps, DEFAULT_CELL_SIZE, footprint)
        .expect("the cell size is positive")
}

/// The chosen candidate index of every agent: `candidates[a][k]` is agent `a`'s `k`-th
/// trajectory.
pub fn select_candidates(
    world: &World,
    agents: &[LatticeId],
    candidates: &[Vec<Vec<Offset>>],
    config: &SelectionConfig,
) -> Result<Vec<usize>, RerankError> {
    let graph = &world.graph;
    let positions: Vec<[f64; 2]> = agents
        .iter()
        .map(|&id| {
            let c = graph.lattice().cell(id);
            [
                f64::from(c.x) * DEFAULT_CELL_SIZE,
                f64::from(c.y) * DEFAULT_CELL_SIZE,
            ]
        })
        .collect();
    let cands: Vec<Vec<Candidate>> = match config.score {
        Score::CoverageTour => return Ok(select_by_tour(world, agents, candidates, Turns::Alone)),
        Score::TeamTour => return Ok(select_by_tour(world, agents, candidates, Turns::InTurn)),
        Score::Paper => agents
            .iter()
            .zip(candidates)
            .map(|(&id, list)| {
                list.iter()
                    .map(|t| candidate(graph, id, t, config.footprint))
                    .collect()
            })
            .collect(),
        Score::FrontierGain => {
            let to_useful = distance_to_useful(graph);
            agents
                .iter()
                .zip(candidates)
                .map(|(&id, list)| {
                    list.iter()
                        .map(|t| gain_candidate(world, id, t, &to_useful))
                        .collect::<Result<Vec<_>, _>>()
                })
                .collect::<Result<_, _>>()?
        }
    };
    let cands = if config.weights.conflict > 0.0 {
        with_half_steps(cands)?
    } else {
        cands
    };
    let team = pcdp_rerank::select_team(
        &positions,
        config.radius_m,
        &cands,
        &config.weights,
        &config.selector,
    )?;
    Ok(team.choice)
}

/// The candidates with a sample point in the middle of every hop besides its nodes, so the
/// conflict term also sees two agents that swap or cross within one step.
fn with_half_steps(cands: Vec<Vec<Candidate>>) -> Result<Vec<Vec<Candidate>>, RerankError> {
    cands
        .into_iter()
        .map(|list| {
            list.into_iter()
                .map(|c| {
                    let w = c.waypoints();
                    let mut dense = Vec::with_capacity(2 * w.len());
                    for (i, p) in w.iter().enumerate() {
                        if i > 0 {
                            let q = w[i - 1];
                            dense.push([(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0]);
                        }
                        dense.push(*p);
                    }
                    c.with_waypoints(dense)
                })
                .collect()
        })
        .collect()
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
