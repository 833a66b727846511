//! Coverage-tour score (ours): each candidate judged by the exploration it would leave behind.
//!
//! The frontier-gain score ([`super::gain`]) is greedy: it values what a candidate would see
//! next. Late in an episode, when what is left is scattered, a team that chooses that way leaves
//! stragglers behind and comes back for them, and most of its extra travel against TARE is
//! spent there. The tour score prices a candidate as a rollout with TARE's router as the base
//! policy: the candidate's reached path (as with frontier gain), then the min-max open VRP over
//! the viewpoints of one greedy set cover of the belief frontiers (TARE's cover problem) that
//! still see more than one point the candidate would not, from the candidate's end for its agent
//! and from the current nodes for the others. The score is the VRP objective `(longest route,
//! sum)` with the candidate's own travel added to its agent's route; the lowest wins, and of two
//! equal ones the candidate that travels farther (the same total with more of it done now).
//! A candidate that never leaves its node is taken only when no candidate moves: moving along
//! the route and standing still cost the same total, and a standing agent would see the same
//! choice again at the next decision. With [`Turns::Alone`] every agent chooses alone, the
//! others assumed where they are; with [`Turns::InTurn`] agents choose one at a time (the
//! multi-agent rollout of Bertsekas 2020): each takes its candidate knowing the ones chosen
//! before it (their ends are their depots, their travel counts, what they see is no longer
//! left), so two agents do not both take the same region; further rounds let each choose again
//! knowing all the others' choices (best responses) until no one changes. The set cover is
//! seeded by the frontier set, so the choice is a function of the world and the candidates.

use std::collections::HashMap;

use pcdp_graph::LatticeId;
use pcdp_graph::compact::{CompactGraph, PathTable};
use pcdp_graph::graph::visible_frontiers;
use pcdp_map::CellXY;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::moves::{Offset, reached_path};
use crate::planners::coverage::{cell_key, signature};
use crate::planners::routing::{self, DistanceMatrix};
use crate::planners::tare::belief_cover_problem;
use crate::world::World;

/// A VRP objective `(longest, sum)`.
type Objective = (f64, f64);

/// Travels closer than this (m) are equal when two objectives tie.
const TIE_M: f64 = 1e-6;

/// The most rounds of turns with [`Turns::InTurn`] (it stops when a round changes nothing).
pub const IN_TURN_PASSES: usize = 3;

/// How agents take their turns under the coverage-tour score.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Turns {
    /// Every agent chooses alone, the others assumed at their current nodes.
    Alone,
    /// Agents choose in index order, each knowing the choices before it; then, in further
    /// rounds, each chooses again knowing every other agent's choice, until a round changes
    /// nothing (at most [`IN_TURN_PASSES`] rounds).
    InTurn,
}

/// The chosen candidate index of every agent under the coverage-tour score; `candidates[a][k]`
/// is agent `a`'s `k`-th trajectory (ties go to the lower index).
pub fn select_by_tour(
    world: &World,
    agents: &[LatticeId],
    candidates: &[Vec<Vec<Offset>>],
    turns: Turns,
) -> Vec<usize> {
    let graph = &world.graph;
    let lattice = graph.lattice();
    let mut table = PathTable::new(CompactGraph::new(graph));
    let Some(agent_idx) = agents
        .iter()
        .map(|&a| table.graph().index(a))
        .collect::<Option<Vec<usize>>>()
    else {
        return vec![0; agents.len()];
    };
    for &a in &agent_idx {
        table.ensure(a);
    }
    let (problem, frontiers) = belief_cover_problem(world, &table, &agent_idx);
    let id_of: HashMap<CellXY, usize> =
        frontiers.iter().enumerate().map(|(j, &f)| (f, j)).collect();
    let sig = signature(frontiers.iter().map(|&f| cell_key(f)));
    let cover = problem.greedy(&mut ChaCha8Rng::seed_from_u64(sig), &[]);
    let views: Vec<(usize, &[u32])> = cover
        .iter()
        .map(|&k| (problem.candidates[k], problem.targets(k)))
        .collect();
    for &(v, _) in &views {
        table.ensure(v);
    }
    // Every candidate's reached path, its end (a compact index) and the frontier points it sees.
    let options: Vec<Vec<TourCandidate>> = agents
        .iter()
        .zip(candidates)
        .map(|(&at, list)| {
            list.iter()
                .map(|o| {
                    let path = reached_path(graph, at, o);
                    let mut sees = Vec::new();
                    mark_seen(world, &id_of, &path, &mut sees);
                    TourCandidate {
                        stays: path.iter().all(|&n| n == at),
                        travel: path.windows(2).map(|w| lattice.hop_m(w[0], w[1])).sum(),
                        end: path.last().and_then(|&n| table.graph().index(n)),
                        sees,
                    }
                })
                .collect()
        })
        .collect();
    for end in options.iter().flatten().filter_map(|o| o.end) {
        table.ensure(end);
    }
    let n = agents.len();
    let mut choice = vec![0; n];
    // Where every agent is taken to be (its current node, or its chosen candidate's end) and
    // how far it has travelled to get there; an agent's own entries are its candidate's.
    let mut depots_now = agent_idx.clone();
    let mut committed = vec![0.0; n];
    let passes = match turns {
        Turns::Alone => 1,
        Turns::InTurn => IN_TURN_PASSES,
    };
    for pass in 0..passes {
        let mut changed = false;
        for a in 0..n {
            let mut taken = vec![false; frontiers.len()];
            if turns == Turns::InTurn {
                // Those before `a` in the first round, every other agent after it.
                for b in (0..n).filter(|&b| b != a && (pass > 0 || b < a)) {
                    for &j in &options[b][choice[b]].sees {
                        taken[j] = true;
                    }
                }
            }
            let k = best_option(
                &table,
                &views,
                &options[a],
                a,
                &depots_now,
                &committed,
                &taken,
            );
            changed |= pass == 0 || k != choice[a];
            choice[a] = k;
            if turns == Turns::InTurn {
                depots_now[a] = options[a][k].end.unwrap_or(agent_idx[a]);
                committed[a] = options[a][k].travel;
            }
        }
        if !changed {
            break;
        }
    }
    choice
}

/// One candidate of one agent, as the tour score sees it.
struct TourCandidate {
    /// Its reached path never leaves the agent's node.
    stays: bool,
    /// The reached path's length (m).
    travel: f64,
    /// The path's end (compact index), if it is in the graph.
    end: Option<usize>,
    /// The ids of the frontier points it would see.
    sees: Vec<usize>,
}

/// The index of agent `a`'s best option, the others at `depots_now` having travelled
/// `travelled` and leaving `taken` seen (`a`'s own entries are replaced by each option's).
fn best_option(
    table: &PathTable,
    views: &[(usize, &[u32])],
    options: &[TourCandidate],
    a: usize,
    depots_now: &[usize],
    travelled: &[f64],
    taken: &[bool],
) -> usize {
    let any_moves = options.iter().any(|o| !o.stays);
    let mut seen = taken.to_vec();
    // (objective, travel, index) of the best candidate so far.
    let mut best: Option<(Objective, f64, usize)> = None;
    for (k, o) in options.iter().enumerate() {
        if any_moves && o.stays {
            continue;
        }
        let Some(end) = o.end else { continue };
        seen.copy_from_slice(taken);
        for &j in &o.sees {
            seen[j] = true;
        }
        let mut nodes = depots_now.to_vec();
        nodes[a] = end;
        let depots: Vec<usize> = (0..nodes.len()).collect();
        nodes.extend(
            views
                .iter()
                .filter(|(_, t)| t.iter().filter(|&&j| !seen[j as usize]).count() > 1)
                .map(|&(v, _)| v),
        );
        let m = DistanceMatrix::from_fn(nodes.len(), |i, j| {
            let d = table.dist(nodes[i], nodes[j]);
            if d.is_finite() { d } else { 1e9 }
        });
        let customers: Vec<usize> = (depots.len()..nodes.len()).collect();
        let routes = routing::solve_open_vrp(&m, &depots, &customers);
        let lens = depots
            .iter()
            .zip(&routes)
            .enumerate()
            .map(|(r, (&d, route))| {
                routing::route_length(&m, d, route) + if r == a { o.travel } else { travelled[r] }
            });
        let obj = lens.fold((0.0, 0.0), |(max, sum): Objective, l| (max.max(l), sum + l));
        let wins = best.is_none_or(|(b, bt, _)| {
            routing::better(obj, b) || (!routing::better(b, obj) && o.travel > bt + TIE_M)
        });
        if wins {
            best = Some((obj, o.travel, k));
        }
    }
    best.map_or(0, |(_, _, k)| k)
}

/// Adds to `sees` the ids of the frontier points that `path` would see (from its nodes with
/// utility), each once.
fn mark_seen(
    world: &World,
    id_of: &HashMap<CellXY, usize>,
    path: &[LatticeId],
    sees: &mut Vec<usize>,
) {
    let graph = &world.graph;
    for &n in &path[1..] {
        if graph.utility(n) > 0 {
            let at = graph.lattice().cell(n);
            for f in visible_frontiers(&world.belief, &world.frontiers, at) {
                if let Some(&j) = id_of.get(&f) {
                    sees.push(j);
                }
            }
        }
    }
    sees.sort_unstable();
    sees.dedup();
}
