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

use std::time::Instant;

use pcdp_graph::{GraphConfig, LatticeId, Observation, observe};
use pcdp_map::{CellXY, MapFile};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::metrics::{EpisodeMetrics, PhysicsMetrics};
use crate::moves::{Offset, first_move, first_step};
use crate::physics::{PhysicsConfig, RobotWorld, node_centres_m};
use crate::planners::{Planner, TeamView};
use crate::selection::{Score, SelectionConfig, select_candidates};
use crate::world::World;

mod conflicts;
mod start;

pub use conflicts::resolve_conflicts;
use pcdp_rerank::RerankError;
use start::{apart_nodes, full_knowledge_nodes, near_start_nodes};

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
    /// Stall recovery of proposal-driven steps ([`Episode::step_with_candidates`]): after this
    /// many decisions in a row in which no node with utility was used up, every agent follows
    /// its guidepost for as many decisions ([`Episode::recovering`]). `None`: never (the
    /// paper's runs).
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

/// Blocked hops in a row after which an agent under physics steps aside ([`Episode::execute`]).
pub const STEP_ASIDE_AFTER: usize = 2;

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

    /// One decision step with `planner`; returns the nodes the agents moved from.
    pub fn step(&mut self, planner: &mut dyn Planner) -> Vec<LatticeId> {
        let wanted = self.plan(planner);
        let from = self.agents.clone();
        self.execute(&wanted);
        from
    }

    /// The node every agent's next hop under `planner` leads to (its own node to stay), without
    /// moving; the planning time counts. [`Self::step`] is `plan` then [`Self::execute`].
    pub fn plan(&mut self, planner: &mut dyn Planner) -> Vec<LatticeId> {
        let t = Instant::now();
        let paths = planner.plan(&TeamView {
            world: &self.world,
            agents: &self.agents,
            step: self.steps,
        });
        self.plan_s += t.elapsed().as_secs_f64();
        self.first_hops(&paths)
    }

    /// Like [`Self::plan`], but each agent is planned as if it explored alone: agent `a` asks
    /// `planners[a]` (its own instance, with its own state) with a view holding only its node.
    /// That is the move a single-agent demonstrator would make on the team's shared belief.
    ///
    /// # Panics
    /// If `planners` does not hold one planner per agent.
    pub fn plan_solo(&mut self, planners: &mut [Box<dyn Planner>]) -> Vec<LatticeId> {
        assert_eq!(planners.len(), self.agents.len(), "one planner per agent");
        let t = Instant::now();
        let paths: Vec<Vec<LatticeId>> = planners
            .iter_mut()
            .zip(&self.agents)
            .map(|(planner, at)| {
                let view = TeamView {
                    world: &self.world,
                    agents: std::slice::from_ref(at),
                    step: self.steps,
                };
                let path = planner.plan(&view).into_iter().next();
                path.unwrap_or_else(|| vec![*at]) // no path: stay
            })
            .collect();
        self.plan_s += t.elapsed().as_secs_f64();
        self.first_hops(&paths)
    }

    /// The first hop of each agent's path when it is an edge of its node, else its own node.
    fn first_hops(&self, paths: &[Vec<LatticeId>]) -> Vec<LatticeId> {
        paths
            .iter()
            .zip(&self.agents)
            .map(|(p, &at)| match p.get(1) {
                Some(&next) if self.world.graph.neighbours(at).any(|n| n == next) => next,
                _ => at,
            })
            .collect()
    }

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
        let choice = select_candidates(&self.world, &self.agents, candidates, config)?;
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

    /// Whether the stall recovery moves the team this decision: [`EpisodeConfig::recovery`]
    /// is set to `W` and either for `W` decisions in a row no node with utility lost it (the
    /// agents circle or wait in explored space, perhaps seeing a few cells now and then), or a
    /// recovery so started has moved fewer than `W` decisions. Holding it for `W` decisions,
    /// not until the first useful node is used up, keeps a policy that walks back to where it
    /// circled from undoing it.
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
    fn useful_nodes(&self) -> Vec<LatticeId> {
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

    /// From now on agents do not sense where they arrive: the belief, frontiers and graph stay
    /// as they are, and a node an agent reaches only becomes visited (its utility 0). A
    /// roll-out on such a copy is a plan made on the current belief alone, without the
    /// look-ahead a sensing roll-out takes from the true map.
    pub fn without_sensing(mut self) -> Self {
        self.sensing = false;
        self
    }

    /// Moves every agent one hop towards `wanted` (resolving conflicts), then senses.
    pub fn execute(&mut self, wanted: &[LatticeId]) {
        let useful = self.useful_nodes();
        let mut next = resolve_conflicts(&self.world, &self.agents, wanted);
        if self.robots.is_some() {
            self.step_aside(&mut next);
        }
        if let Some(robots) = &mut self.robots {
            // Drive every hop; a robot that is blocked keeps its node (and its real pose).
            let waypoints = node_centres_m(self.world.graph.lattice(), &next);
            let hop = robots.drive(&waypoints);
            for (a, reached) in hop.reached.into_iter().enumerate() {
                if !reached && next[a] != self.agents[a] {
                    next[a] = self.agents[a];
                    self.blocked_hops += 1;
                    self.blocked_streak[a] += 1;
                } else {
                    self.blocked_streak[a] = 0;
                }
            }
        }
        let useful_left = !self.world.done(&self.agents);
        for (a, &n) in next.iter().enumerate() {
            let at = self.agents[a];
            if n == at {
                self.stand_still_steps += usize::from(useful_left);
            } else {
                self.return_steps += usize::from(self.left[a] == Some(n));
                self.left[a] = Some(at);
            }
            self.travel_m[a] += self.world.graph.lattice().hop_m(at, n);
            self.agents[a] = n;
        }
        for a in 0..self.agents.len() {
            if self.sensing {
                self.sense(a);
            } else {
                self.world.graph.mark_visited(self.agents[a]);
            }
        }
        self.steps += 1;
        let g = &self.world.graph;
        if useful.iter().any(|&n| g.utility(n) == 0) {
            self.stalled = 0;
        } else {
            self.stalled += 1;
        }
        self.check_90();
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

    /// The metrics so far.
    pub fn metrics(&self) -> EpisodeMetrics {
        let (d_max, d_sum, d_imbalance) = EpisodeMetrics::travel_stats(&self.travel_m);
        let per_agent: u64 = self
            .sensed
            .iter()
            .flatten()
            .map(|w| u64::from(w.count_ones()))
            .sum();
        let words = self.sensed[0].len();
        let team: u64 = (0..words)
            .map(|i| {
                u64::from(
                    self.sensed
                        .iter()
                        .fold(0u64, |acc, s| acc | s[i])
                        .count_ones(),
                )
            })
            .sum();
        EpisodeMetrics {
            success: self.world.done(&self.agents),
            explored_rate: self.world.explored_rate(),
            steps: self.steps,
            travel_m: self.travel_m.clone(),
            d_max,
            d_sum,
            d_imbalance,
            d_max_at_90: self.d_max_at_90,
            overlap_ratio: if team == 0 {
                0.0
            } else {
                per_agent as f64 / team as f64 - 1.0
            },
            wall_s: self.started.elapsed().as_secs_f64(),
            plan_ms_per_step: if self.steps == 0 {
                0.0
            } else {
                1e3 * self.plan_s / self.steps as f64
            },
            stand_still_steps: self.stand_still_steps,
            return_steps: self.return_steps,
            recovery_steps: self.recovery.map(|_| self.recovery_steps),
            physics: self.robots.as_ref().map(|r| {
                let c = r.counts();
                PhysicsMetrics {
                    makespan_s: r.time_s(),
                    driven_m: r.driven_m().to_vec(),
                    collisions: c.collisions,
                    wall_contacts: c.wall_contacts,
                    near_misses: c.near_misses,
                    blocked_hops: self.blocked_hops,
                }
            }),
        }
    }

    /// The robots of an episode run with physics.
    pub fn robots(&self) -> Option<&RobotWorld> {
        self.robots.as_ref()
    }

    fn sense(&mut self, agent: usize) {
        let node = self.agents[agent];
        let scan = match &self.robots {
            Some(robots) => {
                let [x, y] = robots.position(agent);
                let s = pcdp_map::CELL_SIZE_M;
                let at = CellXY::new((x / s).floor() as i32, (y / s).floor() as i32);
                self.world.sense_from(at, node)
            }
            None => self.world.sense_at(node),
        };
        for &i in &scan.observed {
            self.sensed[agent][i as usize / 64] |= 1 << (i % 64);
        }
    }

    fn check_90(&mut self) {
        if self.d_max_at_90.is_none() && self.world.explored_rate() >= 0.9 {
            self.d_max_at_90 = Some(EpisodeMetrics::travel_stats(&self.travel_m).0);
        }
    }
}
