//! The scores: how candidates are described to the reranker, and the weights each is used with.

use std::str::FromStr;

use pcdp_rerank::Weights;

/// How candidates are described to the reranker, with the weights that go with it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Score {
    /// The paper: the cells a candidate's segments cross, its length; `1.0 * overlap + 0.02 *
    /// travel`.
    #[default]
    Paper,
    /// Predicted gain ([`super::gain`]): the frontier points a candidate would see, counted once
    /// per group, against its length and cost to go; `1.0 * overlap − 1.0 * gain + 0.1 * travel`.
    FrontierGain,
    /// Coverage tour ([`super::tour`]): every agent alone takes the candidate after which TARE's
    /// min-max route over the remaining viewpoints is shortest (no weights, no groups).
    CoverageTour,
    /// Team tour ([`super::tour`]): the coverage tour with agents choosing one at a time, each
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
