//! Multi-agent exploration episodes on one ground truth with one shared belief and graph.
//!
//! A decision step: the planner gives every agent a path, every agent executes one hop at the
//! same time, then each senses at its arrival node and the shared graph is updated.
//!
//! Two agents never end a step on the same node. Conflicts are resolved as DARE/MARVEL do:
//! agents claim their next node in order of hop length (shorter first, agent index on ties; an
//! agent that stays has hop 0 and claims first); an agent whose node is taken moves instead to the
//! unclaimed graph neighbour of its current node (itself included) nearest to the node it wanted,
//! lattice id on ties.
//!
//! The episode in files: what it is asked for (`config.rs`: [`EpisodeConfig`], [`StartRule`]),
//! where agents start (`start.rs`), a decision by a planner (`plan.rs`: [`Episode::step`],
//! [`Episode::plan`], [`Episode::plan_solo`]) or from proposals (`candidates.rs`:
//! [`Episode::step_with_candidates`] and the stall recovery), executing it (`execute.rs`:
//! [`Episode::execute`], with the conflict rule and the step aside in `conflicts.rs`), and its
//! metrics (`metrics.rs`: [`Episode::metrics`]).

use std::time::Instant;

use pcdp_graph::{LatticeId, Observation, observe};
use pcdp_map::MapFile;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::metrics::EpisodeMetrics;
use crate::physics::{RobotWorld, node_centres_m};
use crate::planners::Planner;
use crate::world::World;

mod candidates;
mod config;
mod conflicts;
mod execute;
mod metrics;
mod plan;
mod start;

pub use config::{EpisodeConfig, EpisodeError, StartRule};
pub use conflicts::resolve_conflicts;
use start::{apart_nodes, full_knowledge_nodes, near_start_nodes};

/// Blocked hops in a row after which an agent under physics steps aside ([`Episode::execute`]).
pub const STEP_ASIDE_AFTER: usize = 2;

/// One episode in progress.
#[derive(Clone, Debug)]
pub struct Episode {
    /// The shared world.
    pub world: World,
    /// Every agent's node.
    pub agents: Vec<LatticeId>,
    travel_m: Vec<f64>,
    /// Per agent, a bitset over cells it has sensed.
    sensed: Vec<Vec<u64>>,
    steps: usize,
    max_steps: usize,
    d_max_at_90: Option<f64>,
    plan_s: f64,
    started: Instant,
    /// Per agent, the node it left with its last move.
    left: Vec<Option<LatticeId>>,
    stand_still_steps: usize,
    return_steps: usize,
    /// The robots, when hops run under physics.
    robots: Option<RobotWorld>,
    blocked_hops: usize,
    /// Per agent: decisions in a row whose hop was blocked (physics only).
    blocked_streak: Vec<usize>,
    /// Whether agents sense where they arrive ([`Self::without_sensing`]).
    sensing: bool,
    /// The stall window of [`EpisodeConfig::recovery`].
    recovery: Option<usize>,
    /// Decisions since a node with utility was last used up (visited, or its frontiers seen).
    stalled: usize,
    /// Decisions the running stall recovery still moves.
    recovery_left: usize,
    /// The team score of the last selection from proposals, when its score gives one.
    selection_score: Option<f64>,
    /// Decisions whose moves the stall recovery made.
    recovery_steps: usize,
}

impl Episode {
    /// Places the agents and senses from each.
    pub fn new(map: MapFile, config: &EpisodeConfig) -> Result<Self, EpisodeError> {
        if config.agents == 0 {
            return Err(EpisodeError::NoAgents);
        }
        let started = Instant::now();
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let side = map.truth.width().max(map.truth.height());
        let max_steps = config
            .max_steps
            .unwrap_or(if side <= 250 { 128 } else { 256 });
        let mut graph = config.graph;
        if let Some(physics) = &config.physics {
            // Keep only edges the robot's footprint (plus 5 cm) clears.
            let needed = physics.footprint_radius_m() + 0.05;
            graph.clearance.radius_m = graph.clearance.radius_m.max(needed);
        }
        let (world, agents) = match config.start {
            StartRule::NearStart => {
                let world = World::new(map, graph);
                let agents = near_start_nodes(&world, config.agents, &mut rng)?;
                (world, agents)
            }
            StartRule::Apart { apart_m } => {
                if config.agents != 2 {
                    return Err(EpisodeError::ApartNeedsTwoAgents(config.agents));
                }
                let world = World::new(map, graph);
                let agents = apart_nodes(&world, apart_m, graph);
                (world, agents)
            }
            StartRule::RandomNode => {
                if config.agents != 1 {
                    return Err(EpisodeError::RandomStartNeedsOneAgent(config.agents));
                }
                let full = full_knowledge_nodes(&map, graph);
                let cell = full[rng.random_range(0..full.len())];
                (World::starting_at(map, graph, cell), Vec::new())
            }
        };
        let mut ep = Self {
            agents,
            travel_m: vec![0.0; config.agents],
            sensed: vec![vec![0; world.belief.cells().len().div_ceil(64)]; config.agents],
            world,
            steps: 0,
            max_steps,
            d_max_at_90: None,
            plan_s: 0.0,
            started,
            left: vec![None; config.agents],
            stand_still_steps: 0,
            return_steps: 0,
            robots: None,
            blocked_hops: 0,
            blocked_streak: vec![0; config.agents],
            sensing: true,
            recovery: config.recovery,
            stalled: 0,
            recovery_left: 0,
            selection_score: None,
            recovery_steps: 0,
        };
        if ep.agents.is_empty() {
            let first = ep.world.graph.start();
            ep.agents.push(
                ep.world
                    .graph
                    .node_at(first)
                    .expect("the first sensing cell is a node"),
            );
        }
        if let Some(physics) = config.physics {
            let starts = node_centres_m(ep.world.graph.lattice(), &ep.agents);
            ep.robots = Some(RobotWorld::new(&ep.world.map.truth, &starts, physics));
        }
        for a in 0..ep.agents.len() {
            ep.sense(a);
        }
        ep.check_90();
        Ok(ep)
    }

    /// Decision steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Adds `seconds` of planning done outside the episode (e.g. sampling candidates) to the
    /// planning time that [`EpisodeMetrics::plan_ms_per_step`] reports.
    pub fn add_plan_time(&mut self, seconds: f64) {
        if seconds.is_finite() && seconds > 0.0 {
            self.plan_s += seconds;
        }
    }

    /// The decision limit.
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// Whether the episode has ended (no reachable node with utility, or the step limit).
    pub fn finished(&self) -> bool {
        self.world.done(&self.agents) || self.steps >= self.max_steps
    }

    /// From now on agents do not sense where they arrive: the belief, frontiers and graph stay
    /// as they are, and a node an agent reaches only becomes visited (its utility 0). A
    /// roll-out on such a copy is a plan made on the current belief alone, without the
    /// look-ahead a sensing roll-out takes from the true map.
    pub fn without_sensing(mut self) -> Self {
        self.sensing = false;
        self
    }

    /// The observation of agent `agent`, with every other agent as occupancy.
    pub fn observe(&self, agent: usize) -> Observation {
        let others: Vec<LatticeId> = self
            .agents
            .iter()
            .enumerate()
            .filter(|&(b, _)| b != agent)
            .map(|(_, &n)| n)
            .collect();
        observe(&self.world.graph, self.agents[agent], &others).expect("agents stand on nodes")
    }

    /// Every agent's travel so far, in metres.
    pub fn travel_m(&self) -> &[f64] {
        &self.travel_m
    }

    /// Whether exploration is done: no node the agents can reach has utility (the episode may
    /// also end at the step limit, see [`Self::finished`]).
    pub fn exploration_done(&self) -> bool {
        self.world.done(&self.agents)
    }

    /// Runs to the end with `planner` and returns the metrics.
    pub fn run(mut self, planner: &mut dyn Planner) -> EpisodeMetrics {
        while !self.finished() {
            self.step(planner);
        }
        self.metrics()
    }

    /// The robots of an episode run with physics.
    pub fn robots(&self) -> Option<&RobotWorld> {
        self.robots.as_ref()
    }
}
