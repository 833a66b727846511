//! Planners written in Python, run by the Rust episode loop: any object with a method
//! `plan(view) -> paths` (one path of node indices per agent, each starting at the agent's
//! node) is a [`Planner`] here, so a user's planner is a row of `pcdp-eval` (`py:` methods)
//! and a demonstrator of `pcdp-demos` on exactly the code path of the built-in planners.
//! The protocol is documented in `pcdp.user`.

use std::sync::{Arc, Mutex};

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pcdp_graph::LatticeId;
use pcdp_graph::lattice::{NEIGHBOURHOOD, SELF_BIT};
use pcdp_sim::physics::robots::node_centres_m;
use pcdp_sim::planners::{Planner, TeamView};
use pyo3::prelude::*;

use crate::errors::EpisodeError;

/// What a Python planner sees at one decision: the shared lattice graph as arrays over its
/// `N` nodes (in lattice order, so a node's index orders like its lattice id), every agent's
/// node and the shared belief. Distances are metres.
#[pyclass(name = "TeamView", module = "pcdp._core", frozen)]
pub struct PyTeamView {
    /// Decision step index.
    #[pyo3(get)]
    step: usize,
    /// Every agent's node, as an index into the node arrays: int64 [A].
    #[pyo3(get)]
    agents: Py<PyArray1<i64>>,
    /// Lattice id of each node: int64 [N].
    #[pyo3(get)]
    lattice_ids: Py<PyArray1<i64>>,
    /// Lattice column and row of each node: int64 [N, 2].
    #[pyo3(get)]
    ij: Py<PyArray2<i64>>,
    /// Centre of each node in metres (x, y): float64 [N, 2].
    #[pyo3(get)]
    xy_m: Py<PyArray2<f64>>,
    /// Frontier utility of each node (observable frontier points; 0: nothing to see): int64 [N].
    #[pyo3(get)]
    utility: Py<PyArray1<i64>>,
    /// Whether an agent has stood on each node: bool [N].
    #[pyo3(get)]
    visited: Py<PyArray1<bool>>,
    /// The node at each of the 25 neighbourhood offsets (`OFFSET_OF_BIT`) that is an edge of
    /// it, else -1 (the node itself, offset 12, is -1 too): int64 [N, 25].
    #[pyo3(get)]
    neighbours: Py<PyArray2<i64>>,
    /// Length in metres of each of those edges (infinity where there is none): float64 [N, 25].
    #[pyo3(get)]
    hop_m: Py<PyArray2<f64>>,
    /// The shared belief, one byte per 0.4 m cell (`Episode.belief()`'s values): uint8 [H, W].
    #[pyo3(get)]
    belief: Py<PyArray2<u8>>,
}

#[pymethods]
impl PyTeamView {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "TeamView(step={}, agents={}, nodes={})",
            self.step,
            self.agents.bind(py).len().unwrap_or(0),
            self.lattice_ids.bind(py).len().unwrap_or(0)
        )
    }
}

impl PyTeamView {
    /// The arrays of `view`.
    pub fn new(py: Python<'_>, view: &TeamView) -> PyResult<Self> {
        let graph = &view.world.graph;
        let lattice = graph.lattice();
        let nodes = graph.nodes();
        let n = nodes.len();
        let index = |id: LatticeId| graph.index_of(id).map_or(-1, i64::from);
        let agents: Array1<i64> = view.agents.iter().map(|&a| index(a)).collect();
        let mut ij = Array2::<i64>::zeros((n, 2));
        let mut xy = Array2::<f64>::zeros((n, 2));
        let mut nb = Array2::<i64>::from_elem((n, NEIGHBOURHOOD), -1);
        let mut hop = Array2::<f64>::from_elem((n, NEIGHBOURHOOD), f64::INFINITY);
        for (k, (&id, centre)) in nodes.iter().zip(node_centres_m(lattice, nodes)).enumerate() {
            let (i, j) = lattice.ij(id);
            ij[[k, 0]] = i64::from(i);
            ij[[k, 1]] = i64::from(j);
            xy[[k, 0]] = centre[0];
            xy[[k, 1]] = centre[1];
            let mask = graph.edge_mask(id);
            for bit in (0..NEIGHBOURHOOD as u32).filter(|&b| b != SELF_BIT && mask & (1 << b) != 0)
            {
                if let Some(other) = lattice.neighbour(id, bit) {
                    nb[[k, bit as usize]] = index(other);
                    hop[[k, bit as usize]] = lattice.hop_m(id, other);
                }
            }
        }
        let b = &view.world.belief;
        let cells: Vec<u8> = b.cells().iter().map(|&c| c as u8).collect();
        let belief = Array2::from_shape_vec((b.height(), b.width()), cells).expect("belief shape");
        let ids: Array1<i64> = nodes.iter().map(|&id| i64::from(id)).collect();
        let utility: Array1<i64> = nodes
            .iter()
            .map(|&id| i64::from(graph.utility(id)))
            .collect();
        let visited: Array1<bool> = nodes.iter().map(|&id| graph.visited(id)).collect();
        Ok(Self {
            step: view.step,
            agents: agents.into_pyarray(py).unbind(),
            lattice_ids: ids.into_pyarray(py).unbind(),
            ij: ij.into_pyarray(py).unbind(),
            xy_m: xy.into_pyarray(py).unbind(),
            utility: utility.into_pyarray(py).unbind(),
            visited: visited.into_pyarray(py).unbind(),
            neighbours: nb.into_pyarray(py).unbind(),
            hop_m: hop.into_pyarray(py).unbind(),
            belief: belief.into_pyarray(py).unbind(),
        })
    }
}

/// A Python object with `plan(view)` as a [`Planner`]. A call that raises or returns a bad
/// path is kept ([`Self::take_failure`]; it names `label`, the step and the agent) and every
/// agent stays from then on; the caller ends the episode and reports it.
pub struct PyPlanner {
    obj: Py<PyAny>,
    label: String,
    failure: Arc<Mutex<Option<PyErr>>>,
}

impl PyPlanner {
    /// `obj` planning under the name `label` (used in error messages).
    pub fn new(obj: Py<PyAny>, label: String) -> Self {
        Self {
            obj,
            label,
            failure: Arc::default(),
        }
    }

    /// The first failure of a `plan` call, if one failed (taken: asked once).
    pub fn take_failure(&self) -> Option<PyErr> {
        self.failure.lock().expect("failure lock").take()
    }

    fn failed(&self) -> bool {
        self.failure.lock().expect("failure lock").is_some()
    }

    fn call(&self, py: Python<'_>, view: &TeamView) -> PyResult<Vec<Vec<LatticeId>>> {
        let arrays = Py::new(py, PyTeamView::new(py, view)?)?;
        let out = self.obj.call_method1(py, "plan", (arrays,))?;
        let paths: Vec<Vec<i64>> = out.extract(py).map_err(|e| {
            self.error(
                view,
                format!("plan() must return one list of node indices per agent ({e})"),
            )
        })?;
        self.lattice_paths(view, &paths)
    }

    /// `paths` (node indices) as lattice paths, checked: one per agent, starting at its node,
    /// every hop an edge of the graph.
    fn lattice_paths(&self, view: &TeamView, paths: &[Vec<i64>]) -> PyResult<Vec<Vec<LatticeId>>> {
        let graph = &view.world.graph;
        if paths.len() != view.agents.len() {
            return Err(self.error(
                view,
                format!(
                    "plan() returned {} paths for {} agents",
                    paths.len(),
                    view.agents.len()
                ),
            ));
        }
        let mut out = Vec::with_capacity(paths.len());
        for (a, (path, &at)) in paths.iter().zip(view.agents).enumerate() {
            let ids = node_path(view, path, at)
                .map_err(|what| self.error(view, format!("agent {a}: {what}")))?;
            if let Some(w) = ids
                .windows(2)
                .position(|w| !graph.neighbours(w[0]).any(|n| n == w[1]))
            {
                return Err(self.error(
                    view,
                    format!("agent {a}: hop {w} of path {path:?} is not an edge of the graph"),
                ));
            }
            out.push(ids);
        }
        Ok(out)
    }

    fn error(&self, view: &TeamView, what: String) -> PyErr {
        EpisodeError::new_err(format!("{}, step {}: {what}", self.label, view.step))
    }
}

impl Clone for PyPlanner {
    fn clone(&self) -> Self {
        Python::attach(|py| Self {
            obj: self.obj.clone_ref(py),
            label: self.label.clone(),
            failure: Arc::default(),
        })
    }
}

impl Planner for PyPlanner {
    fn name(&self) -> &'static str {
        "python"
    }

    fn take_error(&mut self) -> Option<String> {
        self.take_failure().map(|e| e.to_string())
    }

    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        let stay = || view.agents.iter().map(|&a| vec![a]).collect();
        if self.failed() {
            return stay();
        }
        Python::attach(|py| match self.call(py, view) {
            Ok(paths) => paths,
            Err(e) => {
                let e = if e.is_instance_of::<EpisodeError>(py) {
                    e
                } else {
                    let wrapped = EpisodeError::new_err(format!(
                        "{}, step {}: plan() raised {}",
                        self.label,
                        view.step,
                        e.value(py)
                            .repr()
                            .map_or_else(|_| "an exception".into(), |r| r.to_string())
                    ));
                    wrapped.set_cause(py, Some(e));
                    wrapped
                };
                *self.failure.lock().expect("failure lock") = Some(e);
                stay()
            }
        })
    }
}

/// The user classes of a demonstration run: `factories` maps each class name to a Python
/// callable that takes the episode seed and returns a planner object.
pub fn user_classes(
    factories: Vec<(String, Py<PyAny>)>,
) -> Result<pcdp_demos::classes::Classes, pcdp_demos::DemoError> {
    let user = factories
        .into_iter()
        .map(|(name, factory)| {
            let label = format!("planner {name}");
            let make: pcdp_demos::classes::PlannerFactory = std::sync::Arc::new(move |seed| {
                Python::attach(|py| {
                    let obj = factory
                        .call1(py, (seed,))
                        .map_err(|e| format!("{label}: making it raised {e}"))?;
                    Ok(Box::new(PyPlanner::new(obj, label.clone())) as Box<dyn Planner>)
                })
            });
            pcdp_demos::classes::UserClass { name, make }
        })
        .collect();
    pcdp_demos::classes::Classes::with_user(user)
}

/// `path` (node indices of `view`) as lattice ids, or why it is not a path from the agent's
/// node `at`.
fn node_path(view: &TeamView, path: &[i64], at: LatticeId) -> Result<Vec<LatticeId>, String> {
    let graph = &view.world.graph;
    let nodes = graph.nodes();
    let ids: Vec<LatticeId> = (path.iter())
        .map(|&k| usize::try_from(k).ok().and_then(|k| nodes.get(k).copied()))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("path {path:?} names a node outside 0..{}", nodes.len()))?;
    if ids.first() != Some(&at) {
        let start = graph.index_of(at).map_or(-1, i64::from);
        return Err(format!(
            "path {path:?} does not start at the agent's node {start}"
        ));
    }
    Ok(ids)
}

/// Runs `episode` to its end with `planner`, stopping at the first failed `plan` call.
pub fn run_to_end(
    episode: &mut pcdp_sim::Episode,
    planner: &mut PyPlanner,
) -> PyResult<pcdp_sim::EpisodeMetrics> {
    while !episode.finished() {
        episode.step(planner);
        if let Some(e) = planner.take_failure() {
            return Err(e);
        }
    }
    Ok(episode.metrics())
}

/// A Python object with `propose(view)` (one list of candidate paths per agent, each a path of
/// node indices from the agent's node, hops of at most 2 lattice steps per axis): the team
/// picks one candidate per agent with the built-in selection, as the learned methods do.
/// `selection` (`"joint"`, the paper's exhaustive joint selection in 25 m groups, or
/// `"independent"`) and `score` (`Score::NAMES`) are read from the object (defaults: joint,
/// paper).
pub struct PyProposer {
    obj: Py<PyAny>,
    label: String,
    config: pcdp_sim::selection::SelectionConfig,
}

impl PyProposer {
    /// `obj` proposing under the name `label`; its `selection` and `score` checked.
    pub fn new(py: Python<'_>, obj: Py<PyAny>, label: String) -> PyResult<Self> {
        use pcdp_rerank::Selector;
        use pcdp_sim::selection::{Score, SelectionConfig};
        let text = |name: &str, default: &str| -> PyResult<String> {
            match obj.bind(py).getattr(name) {
                Ok(v) => v.extract::<String>(),
                Err(_) => Ok(default.to_string()),
            }
        };
        let score: Score = text("score", "paper")?
            .parse()
            .map_err(|e| EpisodeError::new_err(format!("{label}: score: {e}")))?;
        let mut config = SelectionConfig::with_score(score);
        config.selector = match text("selection", "joint")?.as_str() {
            "joint" => Selector::Exhaustive,
            "independent" => Selector::Independent,
            other => {
                return Err(EpisodeError::new_err(format!(
                    "{label}: selection {other:?}: use \"joint\" or \"independent\""
                )));
            }
        };
        Ok(Self { obj, label, config })
    }

    fn error(&self, step: usize, what: String) -> PyErr {
        EpisodeError::new_err(format!("{}, step {step}: {what}", self.label))
    }

    /// The candidates of one decision as lattice offsets [A][K][PRED_HORIZON] (padded with
    /// stays), checked.
    fn propose(
        &self,
        py: Python<'_>,
        view: &TeamView,
    ) -> PyResult<Vec<Vec<Vec<pcdp_sim::moves::Offset>>>> {
        let arrays = Py::new(py, PyTeamView::new(py, view)?)?;
        let out = self
            .obj
            .call_method1(py, "propose", (arrays,))
            .map_err(|e| self.raised(py, view.step, e))?;
        let lists: Vec<Vec<Vec<i64>>> = out.extract(py).map_err(|e| {
            self.error(
                view.step,
                format!("propose() must return, per agent, a list of paths of node indices ({e})"),
            )
        })?;
        if lists.len() != view.agents.len() {
            return Err(self.error(
                view.step,
                format!(
                    "propose() returned {} lists for {} agents",
                    lists.len(),
                    view.agents.len()
                ),
            ));
        }
        let graph = &view.world.graph;
        let lattice = graph.lattice();
        let horizon = pcdp_sim::frames::PRED_HORIZON;
        let mut all = Vec::with_capacity(lists.len());
        for (a, (list, &at)) in lists.iter().zip(view.agents).enumerate() {
            if list.is_empty() {
                return Err(self.error(view.step, format!("agent {a}: no candidate")));
            }
            let mut candidates = Vec::with_capacity(list.len());
            for (c, path) in list.iter().enumerate() {
                let ids = node_path(view, path, at).map_err(|what| {
                    self.error(view.step, format!("agent {a}, candidate {c}: {what}"))
                })?;
                let mut offsets = Vec::with_capacity(horizon);
                for w in ids.windows(2).take(horizon) {
                    let ((i0, j0), (i1, j1)) = (lattice.ij(w[0]), lattice.ij(w[1]));
                    let (di, dj) = (i1 - i0, j1 - j0);
                    if di.abs() > 2 || dj.abs() > 2 {
                        return Err(self.error(
                            view.step,
                            format!("agent {a}, candidate {c}: a hop of ({di}, {dj}) lattice steps (at most 2 per axis)"),
                        ));
                    }
                    offsets.push((di, dj));
                }
                offsets.resize(horizon, (0, 0));
                candidates.push(offsets);
            }
            all.push(candidates);
        }
        Ok(all)
    }

    fn raised(&self, py: Python<'_>, step: usize, e: PyErr) -> PyErr {
        let what = e
            .value(py)
            .repr()
            .map_or_else(|_| "an exception".into(), |r| r.to_string());
        let wrapped = self.error(step, format!("propose() raised {what}"));
        wrapped.set_cause(py, Some(e));
        wrapped
    }
}

/// Runs `episode` to its end with `proposer`: at each decision its candidates, the team's
/// selection, every agent's first move; the proposing time counts as planning time.
pub fn run_proposer_to_end(
    py: Python<'_>,
    episode: &mut pcdp_sim::Episode,
    proposer: &PyProposer,
) -> PyResult<pcdp_sim::EpisodeMetrics> {
    while !episode.finished() {
        let started = std::time::Instant::now();
        let view = TeamView {
            world: &episode.world,
            agents: &episode.agents,
            step: episode.steps(),
        };
        let candidates = proposer.propose(py, &view)?;
        episode.add_plan_time(started.elapsed().as_secs_f64());
        (episode.step_with_candidates(&candidates, &proposer.config))
            .map_err(|e| proposer.error(episode.steps(), e.to_string()))?;
    }
    Ok(episode.metrics())
}
