//! `nearest`: each agent goes to the nearest node with utility by graph distance
//! (multi-agent form: see [`super::targeted`]).

use pcdp_graph::{LatticeGraph, LatticeId};

use super::targeted::{TargetScore, plan_to_targets};
use super::{Planner, TeamView};

/// The greedy nearest-frontier planner.
#[derive(Clone, Copy, Debug, Default)]
pub struct Nearest;

impl TargetScore for Nearest {
    fn score(&self, _: &LatticeGraph, _: LatticeId, _: LatticeId, dist_m: f64) -> f64 {
        dist_m
    }
}

impl Planner for Nearest {
    fn name(&self) -> &'static str {
        "nearest"
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        plan_to_targets(view, self)
    }
}
