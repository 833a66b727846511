//! `directional_+x`, `directional_-x`, `directional_+y`, `directional_-y`: frontier choice biased
//! toward one direction of the world frame.
//!
//! Score (lower is better): `distance - 0.7 * progress`, with `progress` the target's
//! displacement from the agent along the direction in metres. Any target ahead is preferred to
//! a nearer one behind unless it is much farther, so the four planners sweep the same map in
//! visibly different orders. Multi-agent form: see [`super::targeted`].

use pcdp_graph::{LatticeGraph, LatticeId};
use pcdp_map::CELL_SIZE_M;

use super::targeted::{TargetScore, plan_to_targets};
use super::{Planner, TeamView};

/// Metres of graph distance one metre of progress along the direction is worth.
pub const BIAS: f64 = 0.7;

/// A direction of the world frame (`+y` points down the image rows).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Towards larger x (image right).
    PlusX,
    /// Towards smaller x.
    MinusX,
    /// Towards larger y (image down).
    PlusY,
    /// Towards smaller y.
    MinusY,
}

impl Direction {
    /// All four, in the planner-class order of the paper.
    pub const ALL: [Direction; 4] = [
        Direction::PlusX,
        Direction::MinusX,
        Direction::PlusY,
        Direction::MinusY,
    ];

    /// Unit vector `(x, y)`.
    pub fn unit(self) -> (f64, f64) {
        match self {
            Direction::PlusX => (1.0, 0.0),
            Direction::MinusX => (-1.0, 0.0),
            Direction::PlusY => (0.0, 1.0),
            Direction::MinusY => (0.0, -1.0),
        }
    }

    /// The planner name.
    pub fn planner_name(self) -> &'static str {
        match self {
            Direction::PlusX => "directional_+x",
            Direction::MinusX => "directional_-x",
            Direction::PlusY => "directional_+y",
            Direction::MinusY => "directional_-y",
        }
    }
}

/// A directional-bias planner.
#[derive(Clone, Copy, Debug)]
pub struct Directional(pub Direction);

impl TargetScore for Directional {
    fn score(&self, graph: &LatticeGraph, from: LatticeId, target: LatticeId, dist_m: f64) -> f64 {
        let (a, b) = (graph.lattice().cell(from), graph.lattice().cell(target));
        let (ux, uy) = self.0.unit();
        let progress = (f64::from(b.x - a.x) * ux + f64::from(b.y - a.y) * uy) * CELL_SIZE_M;
        dist_m - BIAS * progress
    }
}

impl Planner for Directional {
    fn name(&self) -> &'static str {
        self.0.planner_name()
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        plan_to_targets(view, self)
    }
}
