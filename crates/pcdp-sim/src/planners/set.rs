//! The planners a driven episode keeps from decision to decision, by name and seed.
//!
//! A caller that steps an episode one decision at a time (the Python binding's `Episode`) asks
//! for a planner by name at every call; the planner must be the same instance each time, since
//! planners keep state between steps (TARE's tour and warm start, the expert's all-pairs table).
//! A [`PlannerSet`] makes each `(name, seed)` on first use and keeps it: one team planner
//! ([`PlannerSet::team`]) and, apart from it, one instance per agent for solo planning
//! ([`PlannerSet::solo`], agent `a` seeded with `seed + a`, as [`crate::Episode::plan_solo`]
//! takes them). Cloning the set clones every kept planner with its state.

use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::fmt;

use super::{PLANNER_NAMES, Planner, planner_by_name};

/// A planner name that is neither built in nor registered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown planner {name:?}; known: {known}", known = PLANNER_NAMES.join(", "))]
pub struct UnknownPlanner {
    /// The name asked for.
    pub name: String,
}

/// The planner `name` seeded with `seed`, or the error naming it.
fn make(name: &str, seed: u64) -> Result<Box<dyn Planner>, UnknownPlanner> {
    planner_by_name(name, seed).ok_or_else(|| UnknownPlanner {
        name: name.to_owned(),
    })
}

/// Kept planners by `(name, seed)`: team planners, and per-agent solo planners.
#[derive(Clone, Default)]
pub struct PlannerSet {
    team: BTreeMap<(String, u64), Box<dyn Planner>>,
    solo: BTreeMap<(String, u64), Vec<Box<dyn Planner>>>,
}

impl PlannerSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// The kept team planner `name` of `seed` (made on first use).
    pub fn team(&mut self, name: &str, seed: u64) -> Result<&mut dyn Planner, UnknownPlanner> {
        let planner = match self.team.entry((name.to_owned(), seed)) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => e.insert(make(name, seed)?),
        };
        Ok(planner.as_mut())
    }

    /// The kept solo planners `name` of `seed`, one per agent, agent `a` seeded with `seed + a`
    /// (made for `agents` agents on first use).
    pub fn solo(
        &mut self,
        name: &str,
        seed: u64,
        agents: usize,
    ) -> Result<&mut [Box<dyn Planner>], UnknownPlanner> {
        let planners = match self.solo.entry((name.to_owned(), seed)) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => e.insert(
                (0..agents as u64)
                    .map(|a| make(name, seed.wrapping_add(a)))
                    .collect::<Result<_, _>>()?,
            ),
        };
        Ok(planners)
    }

    /// A copy holding, with their state, only the kept planners whose name `keep` accepts.
    pub fn filtered(&self, keep: impl Fn(&str) -> bool) -> Self {
        Self {
            team: (self.team.iter().filter(|((n, _), _)| keep(n)))
                .map(|(k, p)| (k.clone(), p.clone()))
                .collect(),
            solo: (self.solo.iter().filter(|((n, _), _)| keep(n)))
                .map(|(k, p)| (k.clone(), p.clone()))
                .collect(),
        }
    }

    /// The `(name, seed)` of every kept team planner, sorted.
    pub fn team_kept(&self) -> Vec<(&str, u64)> {
        self.team.keys().map(|(n, s)| (n.as_str(), *s)).collect()
    }

    /// The `(name, seed)` of every kept set of solo planners, sorted.
    pub fn solo_kept(&self) -> Vec<(&str, u64)> {
        self.solo.keys().map(|(n, s)| (n.as_str(), *s)).collect()
    }
}

impl fmt::Debug for PlannerSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PlannerSet")
            .field("team", &self.team_kept())
            .field("solo", &self.solo_kept())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use pcdp_graph::LatticeId;
    use pcdp_map::generator::{GeneratorParams, generate};

    use super::*;
    use crate::planners::{TeamView, register};
    use crate::{Episode, EpisodeConfig};

    /// A test planner that stays, its path one node longer at every call (so its state shows),
    /// and reports its seed through `take_error`.
    #[derive(Clone)]
    struct Counter {
        seed: u64,
        calls: usize,
    }

    impl Planner for Counter {
        fn name(&self) -> &'static str {
            COUNTER
        }
        fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
            self.calls += 1;
            view.agents.iter().map(|&at| vec![at; self.calls]).collect()
        }
        fn take_error(&mut self) -> Option<String> {
            Some(self.seed.to_string())
        }
    }

    const COUNTER: &str = "planner_set_test_counter";

    fn episode(agents: usize) -> Episode {
        // Registered once per test binary; a second registration is refused and harmless.
        let _ = register(COUNTER, |seed| Box::new(Counter { seed, calls: 0 }));
        let map = generate(&GeneratorParams::for_size(45.0).unwrap(), 1).unwrap();
        let config = EpisodeConfig {
            agents,
            ..EpisodeConfig::default()
        };
        Episode::new(map, &config).unwrap()
    }

    /// The length of agent 0's path from `planner` (its call count).
    fn calls(planner: &mut dyn Planner, ep: &Episode) -> usize {
        let view = TeamView {
            world: &ep.world,
            agents: &ep.agents,
            step: 0,
        };
        planner.plan(&view)[0].len()
    }

    #[test]
    fn a_team_planner_is_kept_by_name_and_seed_with_its_state() {
        let ep = episode(2);
        let mut set = PlannerSet::new();
        assert_eq!(calls(set.team(COUNTER, 7).unwrap(), &ep), 1);
        assert_eq!(calls(set.team(COUNTER, 7).unwrap(), &ep), 2);
        // Another seed is another planner.
        assert_eq!(calls(set.team(COUNTER, 8).unwrap(), &ep), 1);
        set.team("nearest", 7).unwrap();
        // Sorted by name, then seed.
        assert_eq!(
            set.team_kept(),
            [("nearest", 7), (COUNTER, 7), (COUNTER, 8)]
        );
        assert!(set.solo_kept().is_empty());
    }

    #[test]
    fn solo_planners_are_one_per_agent_seeded_in_turn_and_apart_from_the_team_one() {
        let ep = episode(3);
        let mut set = PlannerSet::new();
        set.team(COUNTER, 5).unwrap();
        let solo = set.solo(COUNTER, 5, 3).unwrap();
        let seeds: Vec<String> = solo.iter_mut().filter_map(|p| p.take_error()).collect();
        assert_eq!(seeds, ["5", "6", "7"]);
        assert_eq!(calls(solo[1].as_mut(), &ep), 1);
        // Kept: the same instances come back, with their state.
        let again = set.solo(COUNTER, 5, 3).unwrap();
        assert_eq!(calls(again[1].as_mut(), &ep), 2);
        assert_eq!(calls(again[0].as_mut(), &ep), 1);
        assert_eq!(calls(set.team(COUNTER, 5).unwrap(), &ep), 1);
        assert_eq!(set.team_kept(), [(COUNTER, 5)]);
        assert_eq!(set.solo_kept(), [(COUNTER, 5)]);
    }

    #[test]
    fn a_filtered_copy_keeps_the_named_planners_with_their_state() {
        let ep = episode(1);
        let mut set = PlannerSet::new();
        calls(set.team(COUNTER, 1).unwrap(), &ep);
        set.team("nearest", 1).unwrap();
        set.solo(COUNTER, 1, 1).unwrap();
        set.solo("nearest", 1, 1).unwrap();
        let mut copy = set.filtered(|name| name == COUNTER);
        assert_eq!(copy.team_kept(), [(COUNTER, 1)]);
        assert_eq!(copy.solo_kept(), [(COUNTER, 1)]);
        assert_eq!(calls(copy.team(COUNTER, 1).unwrap(), &ep), 2);
        // The copy's planners are its own.
        assert_eq!(calls(set.team(COUNTER, 1).unwrap(), &ep), 2);
        assert_eq!(set.clone().team_kept(), set.team_kept());
    }

    #[test]
    fn an_unknown_name_is_an_error_naming_it_and_the_known_ones() {
        let mut set = PlannerSet::new();
        let err = set.team("nearst", 0).map(|_| ()).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "unknown planner \"nearst\"; known: {}",
                PLANNER_NAMES.join(", ")
            )
        );
        assert_eq!(set.solo("nearst", 0, 2).map(|_| ()).unwrap_err(), err);
        assert!(set.team_kept().is_empty() && set.solo_kept().is_empty());
    }
}
