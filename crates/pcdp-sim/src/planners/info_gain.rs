//! `info_gain`: the node with the best utility traded against distance.
//!
//! The trade-off is the usual exponential discount of next-best-view planners:
//! `gain = utility * exp(-distance / 20 m)` (20 m = the sensor range), and the agent goes to the
//! node of highest gain, so a node twice as useful is worth a detour of 13.9 m.
//! Multi-agent form: see [`super::targeted`].

use pcdp_graph::{LatticeGraph, LatticeId};

use super::targeted::{TargetScore, plan_to_targets};
use super::{Planner, TeamView};

/// Distance scale of the discount in metres.
pub const DISCOUNT_M: f64 = 20.0;

/// The information-gain planner.
#[derive(Clone, Copy, Debug, Default)]
pub struct InfoGain;

impl TargetScore for InfoGain {
    fn score(&self, graph: &LatticeGraph, _: LatticeId, target: LatticeId, dist_m: f64) -> f64 {
        -f64::from(graph.utility(target)) * (-dist_m / DISCOUNT_M).exp()
    }
}

impl Planner for InfoGain {
    fn name(&self) -> &'static str {
        "info_gain"
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        plan_to_targets(view, self)
    }
}
