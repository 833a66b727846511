//! Team-level entry point: one selection per coordination group.

use crate::anytime::{AnytimeConfig, anytime};
use crate::branch_and_bound::branch_and_bound;
use crate::candidate::Candidate;
use crate::error::{RerankError, Result};
use crate::exhaustive::exhaustive;
use crate::independent::independent;
use crate::overlap_table::OverlapTable;
use crate::score::GroupSelection;
use crate::weights::Weights;

/// Which joint selection to run inside every group.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Selector {
    /// [`crate::independent`]: no coordination.
    Independent,
    /// [`crate::exhaustive`]: all `K^|g|` combinations.
    Exhaustive,
    /// [`crate::branch_and_bound`]: exact, same answer as exhaustive.
    #[default]
    BranchAndBound,
    /// [`crate::anytime`]: heuristic for large groups.
    Anytime(AnytimeConfig),
}

impl Selector {
    /// The selectors' names, as the bindings and the command line spell them.
    pub const NAMES: [&'static str; 4] =
        ["independent", "exhaustive", "branch_and_bound", "anytime"];

    /// The selector's name (one of [`Self::NAMES`]).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Independent => Self::NAMES[0],
            Self::Exhaustive => Self::NAMES[1],
            Self::BranchAndBound => Self::NAMES[2],
            Self::Anytime(_) => Self::NAMES[3],
        }
    }

    /// The selector `name` ([`Self::NAMES`]) for an episode of seed `seed`: `anytime` restarts
    /// from `seed` (the others draw nothing).
    ///
    /// ```
    /// use pcdp_rerank::Selector;
    /// let Selector::Anytime(config) = Selector::seeded("anytime", 7).unwrap() else {
    ///     panic!("anytime")
    /// };
    /// assert_eq!(config.seed, 7);
    /// assert_eq!(Selector::seeded("exhaustive", 7), Ok(Selector::Exhaustive));
    /// assert!(Selector::seeded("nope", 7).is_err());
    /// ```
    pub fn seeded(name: &str, seed: u64) -> Result<Self> {
        let mut selector: Self = name.parse()?;
        if let Self::Anytime(config) = &mut selector {
            config.seed = seed;
        }
        Ok(selector)
    }
}

/// A selector by its name ([`Selector::NAMES`]); `anytime` gets the default
/// [`AnytimeConfig`].
///
/// ```
/// use pcdp_rerank::{RerankError, Selector};
/// assert_eq!("exhaustive".parse::<Selector>(), Ok(Selector::Exhaustive));
/// assert_eq!(Selector::default().name(), "branch_and_bound");
/// assert!(matches!("nope".parse::<Selector>(), Err(RerankError::UnknownSelector { .. })));
/// ```
impl std::str::FromStr for Selector {
    type Err = RerankError;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "independent" => Ok(Self::Independent),
            "exhaustive" => Ok(Self::Exhaustive),
            "branch_and_bound" => Ok(Self::BranchAndBound),
            "anytime" => Ok(Self::Anytime(AnytimeConfig::default())),
            other => Err(RerankError::UnknownSelector {
                name: other.to_string(),
            }),
        }
    }
}

/// The team's joint choice.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamSelection {
    /// Chosen candidate index for every agent of the team (team order).
    pub choice: Vec<usize>,
    /// Sum of the group scores, added in group order.
    pub score: f64,
    /// One selection per group, in the order of `groups`.
    pub groups: Vec<GroupSelection>,
}

/// Runs `selector` in every group and assembles the team's choice.
///
/// `groups` must partition `0..candidates.len()` (as produced by
/// [`crate::coordination_groups`]); `candidates[a]` are agent `a`'s
/// candidates. Rejects empty groups, out-of-range, repeated or missing
/// agents, agents with zero candidates and invalid weights.
///
/// ```
/// use pcdp_rerank::{Candidate, Selector, Weights, coordination_groups, select};
/// let c = |x: i32, t: f64| Candidate::new([(x, 0)], t).unwrap();
/// let cands = vec![vec![c(0, 1.0), c(1, 2.0)], vec![c(0, 1.0)], vec![c(7, 5.0), c(8, 4.0)]];
/// let groups = coordination_groups(&[[0.0, 0.0], [10.0, 0.0], [900.0, 0.0]], 25.0).unwrap();
/// let team = select(&groups, &cands, &Weights::default(), &Selector::BranchAndBound).unwrap();
/// assert_eq!(team.choice, vec![1, 0, 1]);
/// ```
pub fn select<C: AsRef<[Candidate]>>(
    groups: &[Vec<usize>],
    candidates: &[C],
    weights: &Weights,
    selector: &Selector,
) -> Result<TeamSelection> {
    weights.validate()?;
    let agents = candidates.len();
    let mut seen = vec![false; agents];
    for (g, group) in groups.iter().enumerate() {
        if group.is_empty() {
            return Err(RerankError::EmptyGroup { group: g });
        }
        for &a in group {
            if a >= agents {
                return Err(RerankError::AgentOutOfRange { agent: a, agents });
            }
            if std::mem::replace(&mut seen[a], true) {
                return Err(RerankError::DuplicateAgent { agent: a });
            }
            if candidates[a].as_ref().is_empty() {
                return Err(RerankError::NoCandidates { agent: a });
            }
        }
    }
    if let Some(agent) = seen.iter().position(|&s| !s) {
        return Err(RerankError::MissingAgent { agent });
    }
    let mut choice = vec![0; agents];
    let mut score = 0.0;
    let mut out = Vec::with_capacity(groups.len());
    for group in groups {
        let lists: Vec<&[Candidate]> = group.iter().map(|&a| candidates[a].as_ref()).collect();
        let table = OverlapTable::new(&lists, weights)?;
        let sel = match selector {
            Selector::Independent => independent(&table),
            Selector::Exhaustive => exhaustive(&table)?,
            Selector::BranchAndBound => branch_and_bound(&table),
            Selector::Anytime(config) => {
                let known = table
                    .combinations()
                    .filter(|&c| c <= config.verify_up_to)
                    .map(|_| branch_and_bound(&table).score);
                anytime(&table, config, known)
            }
        };
        for (&a, &c) in group.iter().zip(&sel.choice) {
            choice[a] = c;
        }
        score += sel.score;
        out.push(sel);
    }
    Ok(TeamSelection {
        choice,
        score,
        groups: out,
    })
}

/// Convenience: forms the coordination groups from `positions` (metres) and
/// `radius`, then calls [`select`]. Rejects `positions` and `candidates` of
/// different lengths.
///
/// ```
/// use pcdp_rerank::{Candidate, Selector, Weights, select_team, RerankError};
/// let cands = vec![vec![Candidate::new([(0, 0)], 1.0).unwrap()]];
/// let err = select_team(&[], 25.0, &cands, &Weights::default(), &Selector::Independent);
/// assert!(matches!(err, Err(RerankError::LengthMismatch { expected: 1, found: 0, .. })));
/// ```
pub fn select_team<C: AsRef<[Candidate]>>(
    positions: &[[f64; 2]],
    radius: f64,
    candidates: &[C],
    weights: &Weights,
    selector: &Selector,
) -> Result<TeamSelection> {
    if positions.len() != candidates.len() {
        return Err(RerankError::LengthMismatch {
            what: "agent positions vs candidate lists",
            expected: candidates.len(),
            found: positions.len(),
        });
    }
    let groups = crate::group::coordination_groups(positions, radius)?;
    select(&groups, candidates, weights, selector)
}
