//! `pcdp._core.Episode`: a multi-agent episode driven from Python.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyReadonlyArray4};
use pcdp_graph::Observation;
use pcdp_graph::lattice::NEIGHBOURHOOD;
use pcdp_rerank::Selector;
use pcdp_sim::frames::{Frame, FrameHistory, PaddedBatch};
use pcdp_sim::moves::{Offset, action_mask};
use pcdp_sim::physics::PhysicsConfig;
use pcdp_sim::planners::{PlannerSet, UnknownPlanner};
use pcdp_sim::selection::{Score, SelectionConfig};
use pcdp_sim::{Episode, EpisodeConfig, EpisodeMetrics, StartRule};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::batch::padded_dict;
use crate::errors::{EpisodeError, RerankError, episode_error, rerank_error};
use crate::map::PyMap;
use pythonize::pythonize;

/// One episode: a shared belief and graph, several agents.
#[pyclass(name = "Episode", module = "pcdp._core")]
pub struct PyEpisode {
    pub(crate) ep: Episode,
    seed: u64,
    /// The kept classical planners by name and seed, team and solo (each keeps its state
    /// across calls).
    planners: PlannerSet,
    /// The frames of the last `observe` call.
    history: FrameHistory,
}

#[pymethods]
impl PyEpisode {
    /// An episode on `map` with `agents` agents near the start (or one at a random node);
    /// with `physics`, every hop is driven by mecanum robots under rapier (see `pcdp run
    /// --physics`) and the metrics gain a `physics` dict; with `recovery`, `step_candidates`
    /// hands the team to its guideposts after that many decisions without progress
    /// (`pcdp_sim::EpisodeConfig::recovery`) and the metrics gain `recovery_steps`.
    #[new]
    #[pyo3(signature = (map, agents = 1, seed = 0, max_steps = None, random_start = false,
        physics = false, recovery = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        map: &PyMap,
        agents: usize,
        seed: u64,
        max_steps: Option<usize>,
        random_start: bool,
        physics: bool,
        recovery: Option<usize>,
    ) -> PyResult<Self> {
        let start = if random_start {
            StartRule::RandomNode
        } else {
            StartRule::NearStart
        };
        let config = EpisodeConfig {
            agents,
            seed,
            max_steps,
            start,
            physics: physics.then(PhysicsConfig::default),
            recovery,
            ..EpisodeConfig::default()
        };
        let map = map.inner.clone();
        let ep = py
            .detach(|| Episode::new(map, &config))
            .map_err(episode_error)?;
        Ok(Self {
            ep,
            seed,
            planners: PlannerSet::new(),
            history: FrameHistory::new(),
        })
    }

    /// Every agent's current and previous observation as one padded batch [A, 2, N, ...]
    /// (the first call repeats the current frame, as the training windows pad): `features`
    /// float32 [A, 2, N, 5], `node_mask` bool [A, 2, N], `neighbours` int64 [A, 2, N, 25]
    /// (-1 padded), `current` int64 [A, 2]. N is the largest graph, or `pad_to` if more.
    #[pyo3(signature = (pad_to = None))]
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        pad_to: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let step = self.ep.steps();
        let now: Vec<Observation> = (0..self.ep.agents.len())
            .map(|a| self.ep.observe(a))
            .collect();
        let [prev, now] = self.history.frames(step, now);
        let frames: Vec<Vec<Frame<'_>>> = prev
            .iter()
            .zip(now)
            .map(|(p, n)| vec![p.into(), n.into()])
            .collect();
        padded_dict(
            py,
            PaddedBatch::with_min_nodes(&frames, pad_to.unwrap_or(1)),
        )
    }

    /// Executes one step with the classical planner `name` (kept across calls).
    fn step_planner(&mut self, py: Python<'_>, name: &str) -> PyResult<()> {
        self.ensure_running()?;
        refused(self.ep.planner_problem(name))?;
        let planner = self.planners.team(name, self.seed).map_err(unknown)?;
        let ep = &mut self.ep;
        py.detach(|| ep.step(planner));
        Ok(())
    }

    /// Runs the episode to its end with the classical planner `name`; returns the metrics.
    fn run_planner<'py>(&mut self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        refused(self.ep.planner_problem(name))?;
        let planner = self.planners.team(name, self.seed).map_err(unknown)?;
        let ep = &mut self.ep;
        py.detach(|| {
            while !ep.finished() {
                ep.step(&mut *planner);
            }
        });
        self.metrics(py)
    }

    /// The lattice offset (di, dj) of every agent's next hop under the classical planner `name`
    /// (kept across calls, each name and seed its own), as int64 [A, 2], without moving:
    /// `step_actions` of the result is `step_planner(name)`. (0, 0) means stay. `seed` (default:
    /// the episode's) seeds a planner of its own, e.g. another draw of the expert's random
    /// restarts. With `solo`, each agent is planned as if it explored alone on the shared belief
    /// (one kept planner per agent, agent `a` seeded with the seed + `a`): a single-agent
    /// demonstrator's move.
    #[pyo3(signature = (name, solo = false, seed = None))]
    fn planner_moves<'py>(
        &mut self,
        py: Python<'py>,
        name: &str,
        solo: bool,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray2<i64>>> {
        refused(self.ep.planner_problem(name))?;
        let ep = &mut self.ep;
        let seed = seed.unwrap_or(self.seed);
        let wanted = if solo {
            let planners = self
                .planners
                .solo(name, seed, ep.agents.len())
                .map_err(unknown)?;
            py.detach(|| ep.plan_solo(planners))
        } else {
            let planner = self.planners.team(name, seed).map_err(unknown)?;
            py.detach(|| ep.plan(planner))
        };
        let offsets = self.ep.offsets_to(&wanted);
        let mut out = Array2::<i64>::zeros((offsets.len(), 2));
        for (a, &(di, dj)) in offsets.iter().enumerate() {
            out[[a, 0]] = i64::from(di);
            out[[a, 1]] = i64::from(dj);
        }
        Ok(out.into_pyarray(py))
    }

    /// Which of the 25 lattice offsets (index `(dj + 2) * 5 + (di + 2)`) are edges of each
    /// agent's node, as bool [A, 25] (the stay offset 12 always is).
    fn action_masks<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        let g = &self.ep.world.graph;
        let mut out = Array2::<bool>::from_elem((self.ep.agents.len(), NEIGHBOURHOOD), false);
        for (a, &at) in self.ep.agents.iter().enumerate() {
            for (k, allowed) in action_mask(g, at).into_iter().enumerate() {
                out[[a, k]] = allowed;
            }
        }
        out.into_pyarray(py)
    }

    /// Executes one lattice move per agent: int [A, 2] offsets (di, dj) in -2..=2 (others are
    /// an error naming the agent), repaired to an edge when they are not one.
    fn step_actions(&mut self, actions: PyReadonlyArray2<'_, i64>) -> PyResult<()> {
        self.ensure_running()?;
        let a = actions.as_array();
        if a.shape() != [self.ep.agents.len(), 2] {
            return Err(EpisodeError::new_err(format!(
                "actions must have shape [{}, 2], got {:?}",
                self.ep.agents.len(),
                a.shape()
            )));
        }
        let offsets = action_offsets(&a.view())?;
        self.ep.execute_offsets(&offsets);
        Ok(())
    }

    /// Selects one of K candidates per agent (int [A, K, 8, 2] offsets in -2..=2) with
    /// `selector` (independent, exhaustive, branch_and_bound, anytime) and `score` (`paper`:
    /// overlap + 0.02 x travel; `frontier_gain`: predicted frontier gain, counted once per group,
    /// against travel and cost to go; `coverage_tour`: every agent alone, the coverage route the
    /// candidate would leave, see `pcdp_sim::selection::tour`; `team_tour`: the same with agents
    /// in turn), executes the first move of each choice and returns the chosen indices.
    /// `travel_weight` overrides the score's weight per metre of travel.
    #[pyo3(signature = (candidates, selector = "branch_and_bound", radius_m = pcdp_rerank::DEFAULT_RADIUS, score = "paper",
        travel_weight = None))]
    fn step_candidates(
        &mut self,
        py: Python<'_>,
        candidates: PyReadonlyArray4<'_, i64>,
        selector: &str,
        radius_m: f64,
        score: &str,
        travel_weight: Option<f64>,
    ) -> PyResult<Vec<usize>> {
        self.ensure_running()?;
        let score: Score = score.parse().map_err(RerankError::new_err)?;
        let lists = candidate_offsets(&candidates, self.ep.agents.len())?;
        let mut config = SelectionConfig {
            selector: Selector::seeded(selector, self.seed).map_err(rerank_error)?,
            radius_m,
            ..SelectionConfig::with_score(score)
        };
        if let Some(w) = travel_weight {
            config.weights.travel = w;
        }
        config.weights.validate().map_err(rerank_error)?;
        let ep = &mut self.ep;
        py.detach(|| ep.step_with_candidates(&lists, &config))
            .map_err(rerank_error)
    }

    /// Adds `seconds` of decision time spent outside the episode (sampling candidates) to
    /// the planning time of the metrics (`plan_ms_per_step`).
    fn add_plan_time(&mut self, seconds: f64) {
        self.ep.add_plan_time(seconds);
    }

    /// An independent copy of the episode, with the state of its kept classical planners (so a
    /// roll-out on the copy continues each planner's plan, e.g. TARE's tour and warm start);
    /// with `planners`, only the kept planners of those names travel (a planner's state can be
    /// large: the expert's all-pairs table), the others start afresh on the copy. With
    /// `sensing=False` the copy's agents no longer sense where they arrive (a roll-out on the
    /// current belief alone, `pcdp_sim::Episode::without_sensing`).
    #[pyo3(signature = (planners = None, sensing = true))]
    fn copy(&self, planners: Option<Vec<String>>, sensing: bool) -> Self {
        let wanted = |name: &str| {
            planners
                .as_ref()
                .is_none_or(|p| p.iter().any(|n| n == name))
        };
        let ep = self.ep.clone();
        Self {
            ep: if sensing { ep } else { ep.without_sensing() },
            seed: self.seed,
            planners: self.planners.filtered(wanted),
            history: FrameHistory::new(),
        }
    }

    /// Whether the episode has ended.
    #[getter]
    fn finished(&self) -> bool {
        self.ep.finished()
    }

    /// Whether no node the agents can reach has utility left (exploration is done; `finished`
    /// is also true at the step limit).
    #[getter]
    fn exploration_done(&self) -> bool {
        self.ep.exploration_done()
    }

    /// The decision limit of the episode.
    #[getter]
    fn max_steps(&self) -> usize {
        self.ep.max_steps()
    }

    /// Free cells of the shared belief (each `cell_size_m` squared; 0.4 m cells in DARE's maps).
    #[getter]
    fn known_free_cells(&self) -> usize {
        self.ep.world.known_free()
    }

    /// Every agent's travel so far, in metres.
    #[getter]
    fn travel_m(&self) -> Vec<f64> {
        self.ep.travel_m().to_vec()
    }

    /// Decision steps taken.
    #[getter]
    fn steps(&self) -> usize {
        self.ep.steps()
    }

    /// Every agent's cell `(x, y)`.
    #[getter]
    fn agent_cells(&self) -> Vec<(i32, i32)> {
        let l = self.ep.world.graph.lattice();
        self.ep
            .agents
            .iter()
            .map(|&id| {
                let c = l.cell(id);
                (c.x, c.y)
            })
            .collect()
    }

    /// The shared belief as uint8 [height, width]: 0 unknown, 1 free, 2 occupied.
    fn belief<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u8>> {
        let b = &self.ep.world.belief;
        let cells: Vec<u8> = b.cells().iter().map(|&c| c as u8).collect();
        Array2::from_shape_vec((b.height(), b.width()), cells)
            .expect("belief shape")
            .into_pyarray(py)
    }

    /// The thinned frontier points `(x, y)` of the belief.
    fn frontier_cells(&self) -> Vec<(i32, i32)> {
        self.ep
            .world
            .frontiers
            .points()
            .map(|p| (p.x, p.y))
            .collect()
    }

    /// The episode's metrics so far.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, &self.ep.metrics())
    }
}

impl PyEpisode {
    /// Wraps an episode built in Rust (`seed` seeds selectors and planners).
    pub(crate) fn from_episode(ep: Episode, seed: u64) -> Self {
        Self {
            ep,
            seed,
            planners: PlannerSet::new(),
            history: FrameHistory::new(),
        }
    }

    fn ensure_running(&self) -> PyResult<()> {
        if self.ep.finished() {
            return Err(EpisodeError::new_err(
                "the episode has finished; no further steps",
            ));
        }
        Ok(())
    }
}

/// An unknown planner name as the binding's `EpisodeError`.
fn unknown(e: UnknownPlanner) -> PyErr {
    EpisodeError::new_err(e.to_string())
}

/// A planner's refusal of the episode's map (`pcdp_sim::Episode::planner_problem`) as the
/// binding's `EpisodeError`.
fn refused(problem: Option<String>) -> PyResult<()> {
    problem.map_or(Ok(()), |p| Err(EpisodeError::new_err(p)))
}

/// Actions int64 `[agents, 2]` as offsets, checked on the int64 values before narrowing: one
/// outside -2..=2 is an error naming its agent.
fn action_offsets(a: &numpy::ndarray::ArrayView2<'_, i64>) -> PyResult<Vec<Offset>> {
    if let Some(((agent, axis), v)) = a.indexed_iter().find(|(_, v)| !(-2..=2).contains(*v)) {
        let axis = if axis == 0 { "di" } else { "dj" };
        return Err(EpisodeError::new_err(format!(
            "action offset {axis} = {v} of agent {agent} is outside -2..=2"
        )));
    }
    Ok(a.outer_iter()
        .map(|row| (row[0] as i32, row[1] as i32))
        .collect())
}

/// Candidates int64 `[agents, K >= 1, T, 2]` as offset lists `[agent][candidate][step]`; an
/// offset outside -2..=2 is an error naming its agent, candidate and step.
pub(crate) fn candidate_offsets(
    candidates: &PyReadonlyArray4<'_, i64>,
    agents: usize,
) -> PyResult<Vec<Vec<Vec<Offset>>>> {
    let c = candidates.as_array();
    let sh = c.shape();
    if sh[0] != agents || sh[3] != 2 || sh[1] == 0 {
        return Err(RerankError::new_err(format!(
            "candidates must have shape [{agents}, K >= 1, steps, 2], got {sh:?}"
        )));
    }
    if let Some(((a, k, s, _), v)) = c.indexed_iter().find(|(_, v)| !(-2..=2).contains(*v)) {
        return Err(RerankError::new_err(format!(
            "candidate offset {v} of agent {a}, candidate {k}, step {s} is outside -2..=2"
        )));
    }
    Ok((0..sh[0])
        .map(|a| {
            (0..sh[1])
                .map(|k| {
                    (0..sh[2])
                        .map(|s| (c[[a, k, s, 0]] as i32, c[[a, k, s, 1]] as i32))
                        .collect()
                })
                .collect()
        })
        .collect())
}

/// The metrics as a dict: the fields of [`EpisodeMetrics`] in order, the stand-still and return
/// rates after `return_steps`, then `physics` (a dict, only under physics).
pub(crate) fn metrics_dict<'py>(
    py: Python<'py>,
    m: &EpisodeMetrics,
) -> PyResult<Bound<'py, PyDict>> {
    let d = pythonize(py, m)?.cast_into::<PyDict>()?;
    let physics = d.get_item("physics")?;
    if physics.is_some() {
        d.del_item("physics")?;
    }
    d.set_item("stand_still_rate", m.stand_still_rate())?;
    d.set_item("return_rate", m.return_rate())?;
    if let Some(p) = physics {
        d.set_item("physics", p)?;
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `step_candidates`' `selector` default is spelled in its signature; it must be the
    /// library's default selector.
    #[test]
    fn the_signature_default_is_the_library_default_selector() {
        assert_eq!(Selector::default().name(), "branch_and_bound");
        assert_eq!(
            Selector::seeded("branch_and_bound", 0).unwrap(),
            Selector::default()
        );
    }
}
