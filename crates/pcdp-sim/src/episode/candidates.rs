//! A decision from proposals: the team selects one candidate per agent and executes its first
//! move, unless the stall recovery hands the team to its guideposts.

use std::time::Instant;

use pcdp_graph::LatticeId;
use pcdp_rerank::RerankError;

use super::Episode;
use crate::moves::{Offset, first_move, first_step};
use crate::selection::{Score, SelectionConfig, select_candidates_scored};

impl Episode {
    /// One decision step from proposals: `candidates[a]` are agent `a`'s trajectories (lattice
    /// offsets). The team selects one per agent, every agent executes the first move of its
    /// choice (repaired if it is not an edge; with [`Score::FrontierGain`] and
    /// the tour scores the first move that leaves its node, see [`first_step`]), and the
    /// chosen indices are returned. While the stall recovery runs ([`Self::recovering`]) the
    /// agents take their guidepost hops instead; the selector's choice is still returned.
    pub fn step_with_candidates(
        &mut self,
        candidates: &[Vec<Vec<Offset>>],
        config: &SelectionConfig,
    ) -> Result<Vec<usize>, RerankError> {
        if candidates.len() != self.agents.len() {
            return Err(RerankError::LengthMismatch {
                what: "candidate lists",
                expected: self.agents.len(),
                found: candidates.len(),
            });
        }
        let t = Instant::now();
        let (choice, score) =
            select_candidates_scored(&self.world, &self.agents, candidates, config)?;
        self.selection_score = score;
        let g = &self.world.graph;
        let wanted: Vec<LatticeId> = self
            .agents
            .iter()
            .zip(candidates.iter().zip(&choice))
            .map(|(&at, (list, &k))| match config.score {
                Score::Paper => first_move(g, at, &list[k]),
                Score::FrontierGain | Score::CoverageTour | Score::TeamTour => {
                    first_step(g, at, &list[k])
                }
            })
            .collect();
        let wanted = if self.recovering() {
            if self.recovery_left == 0 {
                self.recovery_left = self.recovery.unwrap_or(1).max(1);
            }
            self.recovery_left -= 1;
            self.recovery_steps += 1;
            self.guidepost_hops()
        } else {
            wanted
        };
        self.plan_s += t.elapsed().as_secs_f64();
        self.execute(&wanted);
        Ok(choice)
    }

    /// Whether the stall recovery moves the team this decision:
    /// [`EpisodeConfig::recovery`](super::EpisodeConfig::recovery) is set to `W` and either for
    /// `W` decisions in a row no node with utility lost it (the agents circle or wait in
    /// explored space, perhaps seeing a few cells now and then), or a recovery so started has
    /// moved fewer than `W` decisions. Holding it for `W` decisions, not until the first useful
    /// node is used up, keeps a policy that walks back to where it circled from undoing it.
    pub fn recovering(&self) -> bool {
        self.recovery_left > 0 || self.recovery.is_some_and(|w| self.stalled >= w)
    }

    /// Every agent's guidepost hop: the first hop of its shortest graph path to the nearest node
    /// with utility (its observation's guidepost feature), or its own node if none is left.
    pub fn guidepost_hops(&self) -> Vec<LatticeId> {
        let g = &self.world.graph;
        self.agents
            .iter()
            .map(|&at| {
                pcdp_graph::paths::nearest_useful(g, at)
                    .and_then(|(_, path)| path.get(1).copied())
                    .unwrap_or(at)
            })
            .collect()
    }

    /// The nodes with utility, when the stall recovery watches them (else none).
    pub(super) fn useful_nodes(&self) -> Vec<LatticeId> {
        let g = &self.world.graph;
        match self.recovery {
            Some(_) => g
                .nodes()
                .iter()
                .copied()
                .filter(|&n| g.utility(n) > 0)
                .collect(),
            None => Vec::new(),
        }
    }
}

impl Episode {
    /// The team score of the last decision from proposals (lower is better: the sum over
    /// coordination groups of the selection's objective, see `pcdp_rerank::select_team`), for
    /// the `paper` and `frontier_gain` scores; `None` before one and for the tour scores, which
    /// choose by the coverage route instead.
    pub fn selection_score(&self) -> Option<f64> {
        self.selection_score
    }
}
