//! The paper's two-robot scenario: two robots that start inside or outside the 25 m
//! coordination range, choosing among planner-style candidates ([`pcdp_sim::proposals`]) with the
//! frontier-gain score, coordinated (one group while within range: joint selection) or not
//! (each robot alone). Whether coordinated robots diverge to different frontiers shows in how
//! far apart they end up and how much of what they sense overlaps.

use serde::Serialize;

use pcdp_map::{CELL_SIZE_M, MapFile};
use pcdp_rerank::{RerankError, Selector};
use pcdp_sim::proposals::PlannerProposals;
use pcdp_sim::selection::{Score, SelectionConfig};
use pcdp_sim::{Episode, EpisodeConfig, EpisodeError, StartRule};

/// One run of the scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TwoRobotRun {
    /// Asked distance between the starts (m).
    pub apart_m: f64,
    /// Joint selection when within range (else each robot alone).
    pub coordinated: bool,
    /// Distance between the robots after every step, the start first (m).
    pub separation_m: Vec<f64>,
    /// Steps at which the robots were within the coordination range (one group).
    pub steps_in_range: usize,
    /// The episode's overlap ratio: cells sensed per robot over cells sensed by the pair,
    /// minus 1 (0: nothing sensed twice).
    pub overlap_ratio: f64,
    /// Explored rate at the end.
    pub explored_rate: f64,
    /// Team travel (m).
    pub d_sum: f64,
}

/// Why the scenario cannot run.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The episode cannot start.
    #[error("{0}")]
    Episode(#[from] EpisodeError),
    /// The selection rejected its input.
    #[error("selection: {0}")]
    Selection(#[from] RerankError),
}

/// Runs `steps` decisions of two robots `apart_m` apart on `map`, coordinated or not.
pub fn two_robot_run(
    map: &MapFile,
    apart_m: f64,
    coordinated: bool,
    steps: usize,
    seed: u64,
) -> Result<TwoRobotRun, ScenarioError> {
    let mut ep = Episode::new(
        map.clone(),
        &EpisodeConfig {
            agents: 2,
            seed,
            max_steps: Some(steps),
            start: StartRule::Apart { apart_m },
            ..EpisodeConfig::default()
        },
    )?;
    let mut selection = SelectionConfig::with_score(Score::FrontierGain);
    if !coordinated {
        selection.selector = Selector::Independent;
    }
    let separation = |ep: &Episode| {
        let l = ep.world.graph.lattice();
        let (a, b) = (l.cell(ep.agents[0]), l.cell(ep.agents[1]));
        f64::from(a.x - b.x).hypot(f64::from(a.y - b.y)) * CELL_SIZE_M
    };
    let mut proposals = PlannerProposals::demonstrators(seed);
    let mut separation_m = vec![separation(&ep)];
    let mut steps_in_range = 0;
    while !ep.finished() {
        steps_in_range += usize::from(separation(&ep) <= selection.radius_m);
        let candidates = proposals.propose(&mut ep);
        ep.step_with_candidates(&candidates, &selection)?;
        separation_m.push(separation(&ep));
    }
    let m = ep.metrics();
    Ok(TwoRobotRun {
        apart_m,
        coordinated,
        separation_m,
        steps_in_range,
        overlap_ratio: m.overlap_ratio,
        explored_rate: m.explored_rate,
        d_sum: m.d_sum,
    })
}

/// The runs as a Markdown table.
pub fn markdown(runs: &[TwoRobotRun]) -> String {
    let mut t = String::from(
        "| Start apart (m) | Selection | Start separation (m) | Mean separation (m) | End separation (m) | Steps in range | Overlap ratio | Explored | D_sum (m) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let mean = r.separation_m.iter().sum::<f64>() / r.separation_m.len() as f64;
        t.push_str(&format!(
            "| {} | {} | {:.1} | {:.1} | {:.1} | {}/{} | {:.3} | {:.3} | {:.1} |\n",
            r.apart_m,
            if r.coordinated {
                "joint (25 m groups)"
            } else {
                "independent"
            },
            r.separation_m[0],
            mean,
            r.separation_m.last().copied().unwrap_or(0.0),
            r.steps_in_range,
            r.separation_m.len() - 1,
            r.overlap_ratio,
            r.explored_rate,
            r.d_sum,
        ));
    }
    t
}
