//! Methods as a spec: a learned method is a model x a way of proposing candidates x a
//! selection x a score, with an optional classical plan offered as one more candidate and an
//! optional guidance scale. One readable syntax, parsed once per run:
//!
//! ```text
//! MODEL/PROPOSER/SELECTION/SCORE[/extra:PLANNER][/guidance:W][/travel:W]
//! pcdp/per-planner:1/joint/paper        (the paper's PCDP + reranking)
//! dare/samples:1/independent/paper      (DARE as published)
//! ```
//!
//! `MODEL` is a name of the models index (`models/index.json`) or a `.safetensors` path;
//! `PROPOSER` is `per-planner:N` (N candidates per planner id), `null:K` (K samples under the
//! null id) or `samples:K` (K samples of an unconditioned model); `SELECTION` is `independent`
//! or `joint` (exhaustive joint selection in 25 m groups); `SCORE` one of
//! `pcdp_sim::selection::Score::NAMES`. The paper's rows and ours have preset names
//! ([`PRESETS`]); `pcdp methods` lists them.

use std::fmt;
use std::str::FromStr;

use pcdp_sim::selection::Score;

use crate::error::PolicyError;

/// How a learned method proposes candidates for each agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Proposer {
    /// `n` candidates per planner id (PCDP).
    PerPlanner(usize),
    /// `k` samples under the null id of a planner-conditioned model.
    Null(usize),
    /// `k` samples of an unconditioned model (DARE).
    Samples(usize),
}

/// How a team picks among its candidates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    /// Every agent alone.
    Independent,
    /// The paper's exhaustive joint selection in coordination groups.
    Joint,
}

/// A learned method.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnedMethod {
    /// A models-index name or a checkpoint path.
    pub model: String,
    /// Candidates per agent.
    pub proposer: Proposer,
    /// Independent or joint selection.
    pub selection: Selection,
    /// How candidates are scored.
    pub score: Score,
    /// A classical planner whose next moves are one more candidate per agent.
    pub extra: Option<String>,
    /// Classifier-free guidance scale of the planner ids (`per-planner` only).
    pub guidance: Option<f32>,
    /// Weight per metre of travel, if not the score's own.
    pub travel: Option<f64>,
}

/// A method of a table row: a classical planner by name, or a learned method.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// A planner of `pcdp_sim::planners::planner_names` (built-in or registered).
    Classical(String),
    /// A learned method.
    Learned(LearnedMethod),
}

/// The preset names: the paper's rows keep the paper's names; ours say what they are.
/// `(name, spec, description)`.
pub const PRESETS: &[(&str, &str, &str)] = &[
    (
        "dare-independent",
        "dare/samples:1/independent/paper",
        "DARE as published: one sample per agent and decision (paper)",
    ),
    (
        "dare-rerank",
        "dare/samples:8/joint/paper",
        "DARE, 8 samples per agent, the paper's joint reranking (paper)",
    ),
    (
        "dare8k-rerank",
        "dare8k/samples:8/joint/paper",
        "DARE trained on the 8000-episode data, joint reranking",
    ),
    (
        "pcdp-independent",
        "pcdp/per-planner:1/independent/paper",
        "PCDP, one candidate per planner id, every agent alone (paper)",
    ),
    (
        "pcdp-rerank",
        "pcdp/per-planner:1/joint/paper",
        "PCDP, one candidate per planner id, joint reranking (paper)",
    ),
    (
        "pcdp-null-rerank",
        "pcdp/null:8/joint/paper",
        "the PCDP network under the null id, 8 samples, joint reranking",
    ),
    (
        "pcdp-cfg05-rerank",
        "pcdp/per-planner:1/joint/paper/guidance:0.5",
        "pcdp-rerank with guidance 0.5 of the planner ids",
    ),
    (
        "pcdp-cfg2-rerank",
        "pcdp/per-planner:1/joint/paper/guidance:2",
        "pcdp-rerank with guidance 2 of the planner ids",
    ),
    (
        "pcdp-cfg3-rerank",
        "pcdp/per-planner:1/joint/paper/guidance:3",
        "pcdp-rerank with guidance 3",
    ),
    (
        "pcdp-cfg4-rerank",
        "pcdp/per-planner:1/joint/paper/guidance:4",
        "pcdp-rerank with guidance 4",
    ),
    (
        "pcdp-gain",
        "pcdp/per-planner:1/joint/frontier_gain",
        "PCDP candidates, joint selection by predicted frontier gain",
    ),
    (
        "pcdp-null-gain",
        "pcdp/null:8/joint/frontier_gain",
        "null-id samples, frontier-gain selection",
    ),
    (
        "dare-gain",
        "dare/samples:8/joint/frontier_gain",
        "DARE samples, frontier-gain selection",
    ),
    (
        "dare8k-gain",
        "dare8k/samples:8/joint/frontier_gain",
        "dare8k samples, frontier-gain selection",
    ),
    (
        "pcdp-tour",
        "pcdp/per-planner:1/independent/coverage_tour",
        "PCDP candidates, each agent takes the one leaving the shortest coverage route",
    ),
    (
        "dare-tour",
        "dare/samples:8/independent/coverage_tour",
        "DARE samples, coverage-route selection",
    ),
    (
        "pcdp-gain-tare",
        "pcdp/per-planner:1/joint/frontier_gain/extra:tare",
        "PCDP candidates and TARE's plan, frontier-gain selection",
    ),
    (
        "dare-gain-tare",
        "dare/samples:8/joint/frontier_gain/extra:tare",
        "DARE samples and TARE's plan, frontier-gain selection",
    ),
    (
        "pcdpteam-gain-tare",
        "pcdpteam/per-planner:1/joint/frontier_gain/extra:tare",
        "team-fine-tuned PCDP and TARE's plan, frontier gain",
    ),
    (
        "pcdpteam-tour-tare",
        "pcdpteam/per-planner:1/independent/coverage_tour/extra:tare",
        "team-fine-tuned PCDP and TARE's plan, coverage route",
    ),
    (
        "pcdpteam-teamtour-tare",
        "pcdpteam/per-planner:1/independent/team_tour/extra:tare",
        "team-fine-tuned PCDP and TARE's plan, agents choose in turn",
    ),
    (
        "dare-teamtour-tare",
        "dare/samples:8/independent/team_tour/extra:tare",
        "DARE samples and TARE's plan, agents choose in turn",
    ),
    (
        "pcdpteam2-teamtour-tare",
        "pcdpteam/per-planner:2/independent/team_tour/extra:tare",
        "pcdpteam-teamtour-tare with two candidates per planner id",
    ),
    (
        "pcdpteam3-teamtour-tare",
        "pcdpteam/per-planner:3/independent/team_tour/extra:tare",
        "pcdpteam-teamtour-tare with three candidates per planner id",
    ),
    (
        "daredagger-independent",
        "daredagger/samples:1/independent/paper",
        "DARE fine-tuned by DAgger, one sample per agent",
    ),
    (
        "daredagger-rerank",
        "daredagger/samples:8/joint/paper",
        "DARE fine-tuned by DAgger, joint reranking",
    ),
];

impl Method {
    /// A preset name, a classical planner's name or a spec; anything else is an error naming
    /// the closest presets.
    pub fn parse(text: &str) -> Result<Method, PolicyError> {
        if let Some((_, spec, _)) = PRESETS.iter().find(|(n, _, _)| *n == text) {
            return Ok(Method::Learned(spec.parse()?));
        }
        if pcdp_sim::planners::is_planner(text) {
            return Ok(Method::Classical(text.to_string()));
        }
        if text.contains('/') {
            return Ok(Method::Learned(text.parse()?));
        }
        let mut names: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
        names.extend(pcdp_sim::planners::planner_names());
        names.sort_by_key(|n| distance(n, text));
        Err(PolicyError::Invalid(format!(
            "unknown method {text:?}: no preset, planner or spec (MODEL/PROPOSER/SELECTION/SCORE); \
             closest: {}; `pcdp methods` lists them all",
            names[..3].join(", ")
        )))
    }
}

/// Edit distance (Levenshtein) of two names.
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

fn count(text: &str, what: &str) -> Result<usize, PolicyError> {
    match text.parse::<usize>() {
        Ok(n) if (1..=64).contains(&n) => Ok(n),
        _ => Err(PolicyError::Invalid(format!(
            "{what} needs a count in 1..=64, got {text:?}"
        ))),
    }
}

impl FromStr for LearnedMethod {
    type Err = PolicyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |why: String| PolicyError::Invalid(format!("method spec {s:?}: {why}"));
        let all: Vec<&str> = s.split('/').collect();
        // The model may be a path with slashes of its own: it ends before the proposer.
        let proposer_at = all
            .iter()
            .position(|p| {
                ["per-planner:", "null:", "samples:"]
                    .iter()
                    .any(|k| p.starts_with(k))
            })
            .unwrap_or(1);
        let model = all[..proposer_at.min(all.len())].join("/");
        let parts: Vec<&str> = std::iter::once(model.as_str())
            .chain(all[proposer_at.min(all.len())..].iter().copied())
            .collect();
        if parts.len() < 4 {
            return Err(bad(
                "expected MODEL/PROPOSER/SELECTION/SCORE[/extra:P][/guidance:W][/travel:W]".into(),
            ));
        }
        let model = model.clone();
        if model.is_empty() {
            return Err(bad("no model".into()));
        }
        let proposer = match parts[1].split_once(':') {
            Some(("per-planner", n)) => Proposer::PerPlanner(count(n, "per-planner")?),
            Some(("null", n)) => Proposer::Null(count(n, "null")?),
            Some(("samples", n)) => Proposer::Samples(count(n, "samples")?),
            _ => {
                return Err(bad(format!(
                    "proposer {:?} is not per-planner:N, null:K or samples:K",
                    parts[1]
                )));
            }
        };
        let selection = match parts[2] {
            "independent" => Selection::Independent,
            "joint" => Selection::Joint,
            other => {
                return Err(bad(format!(
                    "selection {other:?} is not independent or joint"
                )));
            }
        };
        let score: Score = parts[3].parse().map_err(bad)?;
        let mut m = LearnedMethod {
            model,
            proposer,
            selection,
            score,
            extra: None,
            guidance: None,
            travel: None,
        };
        for opt in &parts[4..] {
            match opt.split_once(':') {
                Some(("extra", p)) if pcdp_sim::planners::is_planner(p) => {
                    m.extra = Some(p.to_string())
                }
                Some(("guidance", w)) => match w.parse::<f32>() {
                    Ok(w) if w.is_finite() && (0.0..=100.0).contains(&w) => m.guidance = Some(w),
                    _ => return Err(bad(format!("guidance {w:?} is not a number in 0..=100"))),
                },
                Some(("travel", w)) => match w.parse::<f64>() {
                    Ok(w) if w.is_finite() && w >= 0.0 => m.travel = Some(w),
                    _ => return Err(bad(format!("travel {w:?} is not a number >= 0"))),
                },
                _ => {
                    return Err(bad(format!(
                        "option {opt:?} is not extra:PLANNER, guidance:W or travel:W"
                    )));
                }
            }
        }
        if m.guidance.is_some() && !matches!(m.proposer, Proposer::PerPlanner(_)) {
            return Err(bad("guidance needs per-planner candidates".into()));
        }
        Ok(m)
    }
}

impl fmt::Display for LearnedMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let proposer = match self.proposer {
            Proposer::PerPlanner(n) => format!("per-planner:{n}"),
            Proposer::Null(k) => format!("null:{k}"),
            Proposer::Samples(k) => format!("samples:{k}"),
        };
        let selection = match self.selection {
            Selection::Independent => "independent",
            Selection::Joint => "joint",
        };
        write!(
            f,
            "{}/{proposer}/{selection}/{}",
            self.model,
            self.score.name()
        )?;
        if let Some(p) = &self.extra {
            write!(f, "/extra:{p}")?;
        }
        if let Some(w) = self.guidance {
            write!(f, "/guidance:{w}")?;
        }
        if let Some(w) = self.travel {
            write!(f, "/travel:{w}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_round_trips() {
        for (name, spec, _) in PRESETS {
            let m: LearnedMethod = spec.parse().unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(m.to_string(), *spec, "{name}");
            assert_eq!(m.to_string().parse::<LearnedMethod>().unwrap(), m);
        }
        let names: std::collections::HashSet<_> = PRESETS.iter().map(|p| p.0).collect();
        assert_eq!(names.len(), PRESETS.len());
    }

    #[test]
    fn the_paper_row_is_the_spec_it_says() {
        let Method::Learned(m) = Method::parse("pcdp-rerank").unwrap() else {
            panic!("learned")
        };
        assert_eq!(m.proposer, Proposer::PerPlanner(1));
        assert_eq!((m.selection, m.score), (Selection::Joint, Score::Paper));
        assert_eq!(
            Method::parse("nearest").unwrap(),
            Method::Classical("nearest".into())
        );
    }

    #[test]
    fn a_model_path_with_slashes_is_one_model() {
        let m: LearnedMethod = "runs/x/m.safetensors/null:4/independent/paper"
            .parse()
            .unwrap();
        assert_eq!(m.model, "runs/x/m.safetensors");
        assert_eq!(m.proposer, Proposer::Null(4));
        assert_eq!(m.to_string().parse::<LearnedMethod>().unwrap(), m);
    }

    #[test]
    fn bad_specs_name_what_is_wrong() {
        let err = |s: &str| Method::parse(s).unwrap_err().to_string();
        assert!(err("pcdp-rerenk").contains("closest: pcdp-rerank"));
        assert!(err("pcdp/per-planner:0/joint/paper").contains("1..=64"));
        assert!(err("pcdp/best:1/joint/paper").contains("proposer"));
        assert!(err("pcdp/per-planner:1/together/paper").contains("selection"));
        assert!(err("pcdp/per-planner:1/joint/overlap").contains("overlap"));
        assert!(err("dare/samples:8/joint/paper/guidance:2").contains("per-planner"));
        assert!(err("pcdp/per-planner:1/joint/paper/extra:oracle").contains("option"));
        assert!(err("pcdp/per-planner:1/joint/paper/guidance:nan").contains("guidance"));
    }
}
