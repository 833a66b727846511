//! `pcdp._core.Evaluation`: the Rust evaluation (plan, resumable CSV, statistics, tables) for
//! methods run from Python.

use std::path::PathBuf;

use pcdp_eval::{EvalConfig, EvalSession, MapSource, markdown};
use pcdp_sim::EpisodeMetrics;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::episode::PyEpisode;
use crate::errors::{EvalError, eval_error};

/// An evaluation folder: the same maps, start nodes and seeds for every method, results
/// appended per episode (resumable), and the table of `pcdp eval`.
#[pyclass(name = "Evaluation", module = "pcdp._core")]
pub struct PyEvaluation {
    session: Option<EvalSession>,
}

impl PyEvaluation {
    fn session(&self) -> PyResult<&EvalSession> {
        self.session
            .as_ref()
            .ok_or_else(|| EvalError::new_err("the evaluation has been finished"))
    }
}

#[pymethods]
impl PyEvaluation {
    /// Opens (or resumes) the evaluation in `out`: the PNG maps of `maps_dir` in string order
    /// (`first`, `count` select a range) or `generate` generated maps of `size_m` metres (seeds
    /// `seed ..`); `methods` in table order, of which `external` are run by the caller; with
    /// `physics` every hop runs under rapier and the results gain the physics columns; the
    /// folder's rows of `rerun` are dropped first (kept as `results.rerun-N.csv`); with
    /// `recovery` the caller's episodes run with that stall recovery and the results gain the
    /// `recovery_steps` column.
    #[new]
    #[pyo3(signature = (out, methods, external, maps_dir = None, generate = None, size_m = 140.0,
        first = 0, count = None, agents = 4, seed = 0, max_steps = None, physics = false,
        rerun = Vec::new(), recovery = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        out: PathBuf,
        methods: Vec<String>,
        external: Vec<String>,
        maps_dir: Option<PathBuf>,
        generate: Option<usize>,
        size_m: f64,
        first: usize,
        count: Option<usize>,
        agents: usize,
        seed: u64,
        max_steps: Option<usize>,
        physics: bool,
        rerun: Vec<String>,
        recovery: Option<usize>,
    ) -> PyResult<Self> {
        let maps = match (maps_dir, generate) {
            (Some(dir), None) => MapSource::Folder(dir),
            (None, Some(count)) => MapSource::Generated { count, size_m },
            _ => return Err(EvalError::new_err("give maps_dir or generate, not both")),
        };
        let config = EvalConfig {
            max_steps,
            first_map: first,
            map_count: count,
            external_methods: external,
            physics,
            recovery,
            rerun,
            ..EvalConfig::new(maps, methods, agents, seed, out)
        };
        let session = py
            .detach(|| EvalSession::open(&config))
            .map_err(eval_error)?;
        Ok(Self {
            session: Some(session),
        })
    }

    /// Episodes still to run, as `(map_index, method)` pairs, map-major.
    fn pending(&self) -> PyResult<Vec<(usize, String)>> {
        let s = self.session()?;
        Ok(s.pending()
            .into_iter()
            .map(|(m, k)| (m, s.plan.methods[k].clone()))
            .collect())
    }

    /// Number of maps.
    #[getter]
    fn maps(&self) -> PyResult<usize> {
        Ok(self.session()?.plan.maps.len())
    }

    /// Name of map `map_index` in the results.
    fn map_name(&self, map_index: usize) -> PyResult<String> {
        let s = self.session()?;
        s.plan
            .maps
            .get(map_index)
            .map(|m| m.name.clone())
            .ok_or_else(|| EvalError::new_err(format!("no map index {map_index}")))
    }

    /// How to rebuild the episode of map `map_index` elsewhere (another process): `map_file`
    /// (a folder map) or `size_m` and `map_seed` (a generated one), and the episode's `seed`,
    /// `agents`, `max_steps`, `physics` and `recovery`, as `Episode(map, agents, seed,
    /// max_steps, physics=physics, recovery=recovery)` takes them.
    fn spec<'py>(&self, py: Python<'py>, map_index: usize) -> PyResult<Bound<'py, PyDict>> {
        let s = self.session()?;
        let m = s
            .plan
            .maps
            .get(map_index)
            .ok_or_else(|| EvalError::new_err(format!("no map index {map_index}")))?;
        let d = PyDict::new(py);
        d.set_item("map_file", m.file())?;
        let (size_m, map_seed) = m.generated().unzip();
        d.set_item("size_m", size_m)?;
        d.set_item("map_seed", map_seed)?;
        d.set_item("seed", s.plan.episode_seed(map_index))?;
        d.set_item("agents", s.plan.agents)?;
        d.set_item("max_steps", s.plan.max_steps)?;
        d.set_item("physics", s.plan.physics)?;
        d.set_item("recovery", s.plan.recovery)?;
        Ok(d)
    }

    /// The episode of map `map_index`: its map, agents' start nodes and seed, the same for
    /// every method.
    fn episode(&self, py: Python<'_>, map_index: usize) -> PyResult<PyEpisode> {
        let s = self.session()?;
        let ep = py
            .detach(|| {
                let map = s.load_map(map_index)?;
                s.episode(map, map_index)
            })
            .map_err(eval_error)?;
        Ok(PyEpisode::from_episode(ep, s.plan.episode_seed(map_index)))
    }

    /// Runs classical planner `method` on map `map_index` in Rust and records it.
    fn run_classical(&self, py: Python<'_>, map_index: usize, method: &str) -> PyResult<()> {
        let s = self.session()?;
        let k = s
            .plan
            .methods
            .iter()
            .position(|m| m == method)
            .ok_or_else(|| EvalError::new_err(format!("{method:?} is not in the evaluation")))?;
        py.detach(|| {
            let map = s.load_map(map_index)?;
            s.run_classical(map, map_index, k)
        })
        .map(|_| ())
        .map_err(eval_error)
    }

    /// Records `method`'s result on map `map_index`: the metrics of its finished episode as
    /// JSON (`json.dumps(episode.metrics())`, which may come from another process).
    fn record(&self, map_index: usize, method: &str, metrics_json: &str) -> PyResult<()> {
        let metrics: EpisodeMetrics = serde_json::from_str(metrics_json).map_err(|e| {
            EvalError::new_err(format!(
                "{method} on map index {map_index}: bad metrics JSON ({e})"
            ))
        })?;
        self.session()?
            .record(map_index, method, metrics)
            .map(|_| ())
            .map_err(eval_error)
    }

    /// Writes the sorted CSV, `table.md` and `summary.json`; returns the table (Markdown).
    fn finish(&mut self, py: Python<'_>) -> PyResult<String> {
        let s = self
            .session
            .take()
            .ok_or_else(|| EvalError::new_err("the evaluation has been finished"))?;
        let report = py.detach(|| s.finish()).map_err(eval_error)?;
        Ok(markdown(&report.summary))
    }
}
