//! What an episode is asked for: how many agents, where they start, the seed, the limits, and
//! why an episode cannot start.

use pcdp_graph::GraphConfig;

use crate::physics::PhysicsConfig;

/// How agents are placed at the start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StartRule {
    /// On the distinct nodes nearest the start cell by graph distance (agent 0 on the start's
    /// node; equal distances ordered by the seed).
    NearStart,
    /// A single agent on a random node of the full-knowledge graph (training-style episodes).
    RandomNode,
    /// Two agents of the paper's two-robot scenario: agent 0 on the start's node, agent 1 on
    /// the node reachable from it (in the true map; it may lie in unknown space) nearest to
    /// `apart_m` metres away (straight-line distance, ties by node id), so a pair starts inside
    /// or outside the 25 m coordination range on purpose.
    Apart {
        /// Distance between the two starts in metres.
        apart_m: f64,
    },
}

/// Settings of one episode.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeConfig {
    /// Number of agents (at least 1).
    pub agents: usize,
    /// Seed of every random choice of the episode.
    pub seed: u64,
    /// Decision limit; `None` picks 128 on maps up to 250 cells a side, 256 above.
    pub max_steps: Option<usize>,
    /// Where agents start.
    pub start: StartRule,
    /// Graph settings.
    pub graph: GraphConfig,
    /// Execute every hop with mecanum robots under rapier (None: hops are instantaneous). The
    /// graph then keeps only edges the footprint clears (its circumradius plus 5 cm).
    pub physics: Option<PhysicsConfig>,
    /// Stall recovery of proposal-driven steps
    /// ([`Episode::step_with_candidates`](super::Episode::step_with_candidates)): after this
    /// many decisions in a row in which no node with utility was used up, every agent follows
    /// its guidepost for as many decisions
    /// ([`Episode::recovering`](super::Episode::recovering)). `None`: never (the paper's runs).
    pub recovery: Option<usize>,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            agents: 1,
            seed: 0,
            max_steps: None,
            start: StartRule::NearStart,
            graph: GraphConfig::default(),
            physics: None,
            recovery: None,
        }
    }
}

/// Why an episode cannot start.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum EpisodeError {
    /// Zero agents.
    #[error("an episode needs at least 1 agent, got 0")]
    NoAgents,
    /// Not enough start nodes near the start cell.
    #[error("{agents} agents but only {nodes} start nodes are reachable from the start cell")]
    TooManyAgents {
        /// Agents asked for.
        agents: usize,
        /// Nodes available.
        nodes: usize,
    },
    /// Random starts are single-agent.
    #[error("random-node starts are for single-agent episodes, got {0} agents")]
    RandomStartNeedsOneAgent(usize),
    /// The two-robot start is for two agents.
    #[error("apart starts are for two agents, got {0}")]
    ApartNeedsTwoAgents(usize),
}
