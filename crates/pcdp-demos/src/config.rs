//! The settings of a demonstration run ([`GenerateConfig`]) and what its windows take as
//! labels ([`Labels`]): what [`crate::run`] generates and [`crate::resume`] checks a folder
//! against.

use std::path::{Path, PathBuf};

use pcdp_run::Progress;

use crate::DemoError;
use crate::classes::Classes;
use crate::plan::{EpisodePlan, MapSet, Shard};
use crate::writer::DEFAULT_ROTATE_BYTES;

/// Default decision limit of demonstration episodes: 256, twice the evaluation limit of 100 m
/// maps, so the slower planner styles finish their explorations too (with 128, `nearest` and
/// the directional planners completed only 12-19% of random-start episodes on DARE's training
/// maps; with 256, all of a 40-episode sample).
pub const DEMO_MAX_STEPS: usize = 256;

/// The default side in metres of generated demonstration maps (`pcdp demos --size-m`,
/// `pcdp-demos --size-m`, `pcdp.constants.DEMO_SIZE_M`).
pub const DEMO_SIZE_M: f64 = 100.0;

/// What the training windows take as the actions after the current one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Labels {
    /// The moves the demonstrator executed later (DARE's windows).
    #[default]
    Executed,
    /// The demonstrator's own plan at the step: its next moves rolled out on a copy of the
    /// episode that does not sense ([`pcdp_sim::Episode::without_sensing`]), so the targets
    /// are a function of the step's belief and the planner's state.
    Plan,
}

impl Labels {
    /// The name on the command line and in the files' metadata.
    pub fn name(self) -> &'static str {
        match self {
            Self::Executed => "executed",
            Self::Plan => "plan",
        }
    }

    /// The labels of a name (`executed` or `plan`).
    pub fn parse(s: &str) -> Result<Self, DemoError> {
        match s {
            "executed" => Ok(Self::Executed),
            "plan" => Ok(Self::Plan),
            _ => Err(DemoError::Config(format!(
                "unknown labels {s:?}; expected executed or plan"
            ))),
        }
    }
}

/// Moves a plan label holds after the executed one: the window's actions past `a_t`.
pub const PLAN_MOVES: usize = crate::windows::PRED_HORIZON - crate::windows::OBS_HORIZON;

/// Settings of a generation run.
#[derive(Clone, Debug)]
pub struct GenerateConfig {
    /// The maps.
    pub maps: MapSet,
    /// Planner class ids, in order (ids of [`Self::classes`]).
    pub planners: Vec<u8>,
    /// The class vocabulary: the built-in classes and the user's planners.
    pub classes: Classes,
    /// Episodes per planner.
    pub episodes_per_planner: u64,
    /// Run seed.
    pub seed: u64,
    /// Output folder.
    pub out: PathBuf,
    /// The shard this run computes.
    pub shard: Shard,
    /// Continue a run in `out` instead of refusing a folder that holds demonstrations.
    pub resume: bool,
    /// Agents per episode (1: a random start node; more: nodes near the map's start).
    pub agents: usize,
    /// Decision limit (`None`: the episode default, 128 on 100 m maps).
    pub max_steps: Option<usize>,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Rotation size of files in bytes.
    pub rotate_bytes: u64,
    /// What the windows take after the current action.
    pub labels: Labels,
    /// Where the run reports its progress (episodes written).
    pub progress: Progress,
}

impl GenerateConfig {
    /// Settings with defaults: 1 agent, default step limit, all cores, 64 MiB files, shard 1/1,
    /// no resume, no progress reports.
    pub fn new(
        maps: MapSet,
        planners: Vec<u8>,
        episodes_per_planner: u64,
        seed: u64,
        out: &Path,
    ) -> Self {
        Self {
            maps,
            planners,
            classes: Classes::default(),
            episodes_per_planner,
            seed,
            out: out.into(),
            shard: Shard::default(),
            resume: false,
            agents: 1,
            max_steps: Some(DEMO_MAX_STEPS),
            threads: None,
            rotate_bytes: DEFAULT_ROTATE_BYTES,
            labels: Labels::Executed,
            progress: Progress::none(),
        }
    }

    /// Refuses sizes beyond the bounds of [`pcdp_run::bounds`] and counts whose arithmetic
    /// overflows (episodes, generator seeds), before anything is allocated for them.
    pub fn check_sizes(&self) -> Result<(), DemoError> {
        use pcdp_run::bounds::{MAX_AGENTS, MAX_EPISODES_PER_PLANNER, MAX_MAPS, MAX_STEPS};
        let bad = |what: &str, v: u64, max: u64| {
            Err(DemoError::Config(format!(
                "{what} must be in 1..={max}, got {v}"
            )))
        };
        if self.episodes_per_planner > MAX_EPISODES_PER_PLANNER {
            return bad(
                "episodes per planner",
                self.episodes_per_planner,
                MAX_EPISODES_PER_PLANNER,
            );
        }
        if self.agents as u64 > MAX_AGENTS {
            return bad("agents", self.agents as u64, MAX_AGENTS);
        }
        if let Some(n) = self.max_steps
            && (n == 0 || n as u64 > MAX_STEPS)
        {
            return bad("the step limit", n as u64, MAX_STEPS);
        }
        if let MapSet::Generated {
            count, first_seed, ..
        } = self.maps
        {
            if count > MAX_MAPS {
                return bad("generated maps", count, MAX_MAPS);
            }
            if first_seed.checked_add(count).is_none() {
                return Err(DemoError::Config(format!(
                    "seed {first_seed} + {count} maps overflows the seed range"
                )));
            }
        }
        if (self.planners.len() as u64)
            .checked_mul(self.episodes_per_planner)
            .is_none()
        {
            return Err(DemoError::Config("the episode count overflows".into()));
        }
        Ok(())
    }

    /// The plan of the run.
    pub fn plan(&self) -> EpisodePlan {
        EpisodePlan::new(
            self.seed,
            self.planners.clone(),
            self.episodes_per_planner,
            self.maps.len(),
        )
    }
}
