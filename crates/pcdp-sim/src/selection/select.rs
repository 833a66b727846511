//! The selection itself: every agent's candidates described under the configured score, then
//! one choice per agent (jointly per coordination group, or by the tour scores' rollout).

use pcdp_graph::lattice::NODE_SPACING_CELLS;
use pcdp_graph::paths::distance_to_useful;
use pcdp_graph::{LatticeGraph, LatticeId};
use pcdp_rerank::{Candidate, DEFAULT_CELL_SIZE, Footprint, RerankError};

use super::config::SelectionConfig;
use super::gain::gain_candidate;
use super::score::Score;
use super::tour::{Turns, select_by_tour};
use crate::moves::Offset;
use crate::world::World;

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
    select_candidates_scored(world, agents, candidates, config).map(|(choice, _)| choice)
}

/// [`select_candidates`], with the team score of the choice (the selection's objective summed
/// over coordination groups; lower is better) for the `paper` and `frontier_gain` scores, and
/// `None` for the tour scores.
pub fn select_candidates_scored(
    world: &World,
    agents: &[LatticeId],
    candidates: &[Vec<Vec<Offset>>],
    config: &SelectionConfig,
) -> Result<(Vec<usize>, Option<f64>), RerankError> {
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
        Score::CoverageTour => {
            return Ok((
                select_by_tour(world, agents, candidates, Turns::Alone),
                None,
            ));
        }
        Score::TeamTour => {
            return Ok((
                select_by_tour(world, agents, candidates, Turns::InTurn),
                None,
            ));
        }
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
    Ok((team.choice, Some(team.score)))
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
