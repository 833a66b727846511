//! Planners: each proposes, for every agent, the lattice path it means to follow.
//!
//! A path starts at the agent's current node; the episode executes its first hop. Planners see
//! the shared world and every agent's node, and may keep state between steps (receding horizon).

pub mod coverage;
pub mod directional;
pub mod ground_truth;
pub mod info_gain;
pub mod nbvp;
pub mod nearest;
pub mod routing;
mod set;
pub mod tare;
pub mod targeted;

use std::collections::BTreeMap;
use std::sync::RwLock;

use dyn_clone::DynClone;
use pcdp_graph::LatticeId;

use crate::world::World;

pub use set::{PlannerSet, UnknownPlanner};

/// What a planner sees at one decision step.
#[derive(Clone, Copy, Debug)]
pub struct TeamView<'a> {
    /// The shared world (belief, frontiers, graph, and the truth for privileged planners).
    pub world: &'a World,
    /// Every agent's node.
    pub agents: &'a [LatticeId],
    /// Decision step index.
    pub step: usize,
}

/// A planner for a team of agents. A boxed planner clones with its state
/// (`dyn_clone::clone_box`, or `Clone` on `Box<dyn Planner>`).
pub trait Planner: Send + Sync + DynClone {
    /// The planner's name (as on the command line).
    fn name(&self) -> &'static str;
    /// One path per agent, each starting at that agent's node (a single node means stay).
    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>>;
    /// Why a `plan` call failed, if one did (taken: reported once). The built-in planners
    /// never fail; a planner in another language (a Python one) may, and then stays.
    fn take_error(&mut self) -> Option<String> {
        None
    }
}

dyn_clone::clone_trait_object!(Planner);

/// The eight demonstrator classes of the paper, in class-id order.
pub const DEMONSTRATOR_CLASSES: [&str; 8] = [
    "nearest",
    "info_gain",
    "directional_+x",
    "directional_-x",
    "directional_+y",
    "directional_-y",
    "tare",
    "ground_truth",
];

/// Names accepted by [`planner_by_name`]: the demonstrator classes, then the `nbvp` baseline.
pub const PLANNER_NAMES: &[&str] = &{
    let mut names = [""; DEMONSTRATOR_CLASSES.len() + 1];
    let mut i = 0;
    while i < DEMONSTRATOR_CLASSES.len() {
        names[i] = DEMONSTRATOR_CLASSES[i];
        i += 1;
    }
    names[i] = "nbvp";
    names
};

/// Lattice points of a map above which the privileged planner refuses it: its set-up holds
/// all-pairs shortest paths over the map's lattice (12 bytes per pair), which this keeps under
/// 1 GiB (9,000 points: a 380 m x 380 m map; the paper's 140 m maps have about 1,300).
pub const GROUND_TRUTH_MAX_LATTICE: usize = 9_000;

/// Why planner `name` cannot run on `map` at a bounded cost, if it cannot (today only the
/// privileged planner, whose set-up grows with the square of the map's lattice).
pub fn map_problem(name: &str, map: &pcdp_map::MapFile) -> Option<String> {
    if name != "ground_truth" {
        return None;
    }
    let (w, h) = (map.truth.width(), map.truth.height());
    let points = pcdp_graph::Lattice::new(w, h, map.start).len();
    (points > GROUND_TRUTH_MAX_LATTICE).then(|| {
        format!(
            "a {w} x {h} cell map has {points} lattice points; the ground_truth planner's \
             all-pairs table is limited to {GROUND_TRUTH_MAX_LATTICE} (1 GiB)"
        )
    })
}

/// Makes a registered planner for an episode seed.
pub type PlannerMaker = fn(u64) -> Box<dyn Planner>;

/// Planners registered by other crates ([`register`]), by name.
static REGISTERED: RwLock<BTreeMap<&'static str, PlannerMaker>> = RwLock::new(BTreeMap::new());

/// Registers a planner of another crate under `name`, so that [`planner_by_name`], `pcdp run
/// --planner`, `pcdp eval --methods` and the `extra:` of a learned method know it (call it
/// before running pcdp's command line or evaluation, as `examples/rust-planner` does). A name
/// that is taken, built-in or registered, is refused.
pub fn register(name: &'static str, make: PlannerMaker) -> Result<(), String> {
    let mut registered = REGISTERED.write().unwrap_or_else(|e| e.into_inner());
    if PLANNER_NAMES.contains(&name) || registered.contains_key(name) {
        return Err(format!("planner {name:?} is already a planner"));
    }
    if name.is_empty() || name.contains([',', '/', ':']) || name.chars().any(char::is_whitespace) {
        return Err(format!(
            "planner name {name:?}: use a non-empty name without ',', '/', ':' or spaces"
        ));
    }
    registered.insert(name, make);
    Ok(())
}

/// Every planner name: the built-in ones ([`PLANNER_NAMES`]), then the registered ones.
pub fn planner_names() -> Vec<&'static str> {
    let registered = REGISTERED.read().unwrap_or_else(|e| e.into_inner());
    PLANNER_NAMES
        .iter()
        .copied()
        .chain(registered.keys().copied())
        .collect()
}

/// Whether `name` is a planner, built-in or registered.
pub fn is_planner(name: &str) -> bool {
    PLANNER_NAMES.contains(&name)
        || (REGISTERED.read().unwrap_or_else(|e| e.into_inner())).contains_key(name)
}

/// The planner called `name` (built-in or registered), seeded; `None` for an unknown name.
pub fn planner_by_name(name: &str, seed: u64) -> Option<Box<dyn Planner>> {
    let registered = || {
        let make = *REGISTERED
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(name)?;
        Some(make(seed))
    };
    match name {
        "nearest" => Some(Box::new(nearest::Nearest)),
        "nbvp" => Some(Box::new(nbvp::Nbvp::new(seed))),
        "info_gain" => Some(Box::new(info_gain::InfoGain)),
        "directional_+x" => Some(Box::new(directional::Directional(
            directional::Direction::PlusX,
        ))),
        "directional_-x" => Some(Box::new(directional::Directional(
            directional::Direction::MinusX,
        ))),
        "directional_+y" => Some(Box::new(directional::Directional(
            directional::Direction::PlusY,
        ))),
        "directional_-y" => Some(Box::new(directional::Directional(
            directional::Direction::MinusY,
        ))),
        "tare" => Some(Box::new(tare::Tare::new(seed))),
        "ground_truth" => Some(Box::new(ground_truth::GroundTruth::new(seed))),
        _ => registered(),
    }
}
