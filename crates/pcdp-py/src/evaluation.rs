//! `pcdp._core.Evaluation`: the Rust evaluation (plan, resumable CSV, statistics, tables) for
//! methods run from Python.

use std::path::PathBuf;

use pcdp_eval::{EvalConfig, EvalSession, MapSource, markdown};
use pcdp_sim::EpisodeMetrics;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::episode::PyEpisode;
use crate::errors::{EvalError, eval_error, model_error};

/// Runs one episode of `method` (a planner, a learned preset or a spec) from the `spec` of
/// `Evaluation.spec` (in any process: a Ray task) and returns its metrics as JSON; learned
/// methods sample with `sampler` from the noise of the episode seed plus `sampling_seed`.
/// With `model_sha256`, a learned method's model must have that hash here (a node whose model
/// file differs from the driver's is an error, not rows of another model).
#[pyfunction]
#[pyo3(signature = (spec, method, sampler = "ddim:10", sampling_seed = 0, models = None,
    model_sha256 = None))]
pub fn run_episode(
    py: Python<'_>,
    spec: &Bound<'_, PyDict>,
    method: &str,
    sampler: &str,
    sampling_seed: u64,
    models: Option<PathBuf>,
    model_sha256: Option<String>,
) -> PyResult<String> {
    let sampler: pcdp_policy::Sampler = sampler.parse().map_err(model_error)?;
    let parsed = pcdp_policy::Method::parse(method).map_err(model_error)?;
    let dir = models.unwrap_or_else(pcdp_policy::learned::models_dir);
    let (map, config) = episode_spec(spec)?;
    let metrics = py.detach(|| -> PyResult<EpisodeMetrics> {
        let ep = new_episode(map, &config)?;
        match parsed {
            pcdp_policy::Method::Classical(name) => {
                let mut p = pcdp_sim::planners::planner_by_name(&name, config.seed)
                    .ok_or_else(|| EvalError::new_err(format!("unknown planner {name:?}")))?;
                Ok(ep.run(p.as_mut()))
            }
            pcdp_policy::Method::Learned(spec) => {
                let m = pcdp_policy::ResolvedMethod::resolve(spec, &dir).map_err(model_error)?;
                if let Some(want) = model_sha256.as_ref().filter(|w| **w != m.model_sha256) {
                    return Err(crate::errors::ModelError::new_err(format!(
                        "{}: sha256 {} here, the run's model is {want}",
                        m.network.path.display(),
                        m.model_sha256
                    )));
                }
                let seed = config.seed.wrapping_add(sampling_seed);
                pcdp_policy::run_episode(ep, &m, sampler, seed).map_err(model_error)
            }
        }
    })?;
    serde_json::to_string(&metrics).map_err(|e| EvalError::new_err(e.to_string()))
}

/// The map source and episode settings of an `Evaluation.spec` dict.
fn episode_spec(spec: &Bound<'_, PyDict>) -> PyResult<(SpecMap, pcdp_sim::EpisodeConfig)> {
    let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        spec.get_item(k)?
            .ok_or_else(|| EvalError::new_err(format!("the episode spec has no {k:?}")))
    };
    let map_file: Option<PathBuf> = get("map_file")?.extract()?;
    let size_m: Option<f64> = get("size_m")?.extract()?;
    let map_seed: Option<u64> = get("map_seed")?.extract()?;
    let map = match (map_file, size_m, map_seed) {
        (Some(f), _, _) => SpecMap::File(f),
        (None, Some(size), Some(seed)) => SpecMap::Generated(size, seed),
        _ => return Err(EvalError::new_err("the episode spec names no map")),
    };
    let config = pcdp_sim::EpisodeConfig {
        agents: get("agents")?.extract()?,
        seed: get("seed")?.extract()?,
        max_steps: get("max_steps")?.extract()?,
        physics: get("physics")?
            .extract::<bool>()?
            .then(pcdp_sim::physics::PhysicsConfig::default),
        recovery: get("recovery")?.extract()?,
        ..pcdp_sim::EpisodeConfig::default()
    };
    Ok((map, config))
}

/// The map of an episode spec: a file, or generated (side in metres, seed).
enum SpecMap {
    File(PathBuf),
    Generated(f64, u64),
}

/// The episode of a spec (reads or generates its map).
fn new_episode(map: SpecMap, config: &pcdp_sim::EpisodeConfig) -> PyResult<pcdp_sim::Episode> {
    let map = match map {
        SpecMap::File(f) => pcdp_map::MapFile::read(&f).map_err(crate::errors::map_error)?,
        SpecMap::Generated(size, seed) => {
            let params = pcdp_map::generator::GeneratorParams::for_size(size)
                .map_err(|e| crate::errors::MapError::new_err(e.to_string()))?;
            pcdp_map::generator::generate(&params, seed)
                .map_err(|e| crate::errors::MapError::new_err(e.to_string()))?
        }
    };
    pcdp_sim::Episode::new(map, config).map_err(crate::errors::episode_error)
}

/// Runs one episode of the Python planner `planner` (an object with `plan(view) -> paths`, or
/// with `propose(view) -> candidates` for the built-in selection; see `pcdp.user`) from the
/// `spec` of `Evaluation.spec`, in the Rust episode loop of the built-in planners, and returns
/// its metrics as JSON. `label` names the method and episode
/// in errors: a `plan` call that raises or returns a bad path ends the episode with an
/// `EpisodeError` naming it, the step and the agent.
#[pyfunction]
pub fn run_user_episode(
    spec: &Bound<'_, PyDict>,
    planner: Py<PyAny>,
    label: String,
) -> PyResult<String> {
    let (map, config) = episode_spec(spec)?;
    let mut ep = new_episode(map, &config)?;
    let py = spec.py();
    let plans = planner.bind(py).hasattr("plan")?;
    let metrics = if !plans && planner.bind(py).hasattr("propose")? {
        let proposer = crate::user_planner::PyProposer::new(py, planner, label)?;
        crate::user_planner::run_proposer_to_end(py, &mut ep, &proposer)?
    } else {
        let mut planner = crate::user_planner::PyPlanner::new(planner, label);
        crate::user_planner::run_to_end(&mut ep, &mut planner)?
    };
    serde_json::to_string(&metrics).map_err(|e| EvalError::new_err(e.to_string()))
}

/// An evaluation folder: the same maps, start nodes and seeds for every method, results
/// appended per episode (resumable), and the table of `pcdp eval`.
#[pyclass(name = "Evaluation", module = "pcdp._core")]
pub struct PyEvaluation {
    session: Option<EvalSession>,
    config: EvalConfig,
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
    /// `recovery_steps` column. Methods that are learned presets or specs (`pcdp methods`)
    /// run in Rust ([`Self::run_pending`]) with `sampler` and `sampling_seed`, their models
    /// named in the models index of `models` (default: `$PCDP_MODELS`, else `./models`).
    #[new]
    #[pyo3(signature = (out, methods, external = Vec::new(), maps_dir = None, generate = None,
        size_m = pcdp_run::DEFAULT_SIZE_M, first = 0, count = None, agents = 4, seed = 0, max_steps = None,
        physics = false, rerun = Vec::new(), recovery = None, sampler = "ddim:10",
        sampling_seed = 0, models = None))]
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
        sampler: &str,
        sampling_seed: u64,
        models: Option<PathBuf>,
    ) -> PyResult<Self> {
        let sampler = sampler.parse().map_err(model_error)?;
        let dir = models.unwrap_or_else(pcdp_policy::learned::models_dir);
        let learned = py
            .detach(|| {
                let own: Vec<String> = (methods.iter())
                    .filter(|m| !external.contains(m))
                    .cloned()
                    .collect();
                pcdp_policy::learned::resolve_methods(&own, &dir)
            })
            .map_err(model_error)?;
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
            learned,
            sampler,
            sampling_seed,
            ..EvalConfig::new(maps, methods, agents, seed, out)
        };
        let session = py
            .detach(|| EvalSession::open(&config))
            .map_err(eval_error)?;
        Ok(Self {
            session: Some(session),
            config,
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

    /// The learned methods of this run: name -> (spec, model SHA-256), what `eval.json`
    /// records and a task elsewhere must find (`run_episode(model_sha256=...)`).
    #[getter]
    fn learned(&self) -> std::collections::BTreeMap<String, (String, String)> {
        (self.config.learned.iter())
            .map(|(name, m)| (name.clone(), (m.spec.to_string(), m.model_sha256.clone())))
            .collect()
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

    /// Runs the pending episodes (of maps below `until_map`, if given) in Rust, classical and
    /// learned (not the `external` methods, which the caller runs), in parallel on `threads` threads (default: one per core), recording each as it
    /// finishes; returns how many ran. With `progress`, a progress bar on stderr (the `pcdp
    /// eval` one; in builds with the `cli` feature, as the wheel is).
    #[pyo3(signature = (threads = None, until_map = None, progress = false))]
    fn run_pending(
        &mut self,
        py: Python<'_>,
        threads: Option<usize>,
        until_map: Option<usize>,
        progress: bool,
    ) -> PyResult<usize> {
        if threads == Some(0) {
            return Err(EvalError::new_err("threads must be at least 1"));
        }
        let s = self
            .session
            .as_ref()
            .ok_or_else(|| EvalError::new_err("the evaluation has been finished"))?;
        let mut config = self.config.clone();
        config.threads = threads;
        #[cfg(feature = "cli")]
        if progress {
            config.progress = pcdp_cli::progress::eval_bar();
        }
        #[cfg(not(feature = "cli"))]
        let _ = progress;
        let pending = pcdp_eval::runnable_pending(s, &config, until_map);
        py.detach(|| pcdp_eval::run_pending(s, &config, &pending))
            .map_err(eval_error)?;
        Ok(pending.len())
    }

    /// Records `method`'s result on map `map_index`: the metrics of its finished episode as
    /// JSON (`json.dumps(episode.metrics())`, which may come from another process). Its row in
    /// `results.csv` names its spec and model hash: a learned method's are the run's
    /// (`learned`), a planner has none, and an external method has the `spec` and
    /// `model_sha256` given here (none if not given); every row of a method in the folder must
    /// have the same.
    #[pyo3(signature = (map_index, method, metrics_json, spec = None, model_sha256 = None))]
    fn record(
        &self,
        map_index: usize,
        method: &str,
        metrics_json: &str,
        spec: Option<String>,
        model_sha256: Option<String>,
    ) -> PyResult<()> {
        let metrics: EpisodeMetrics = serde_json::from_str(metrics_json).map_err(|e| {
            EvalError::new_err(format!(
                "{method} on map index {map_index}: bad metrics JSON ({e})"
            ))
        })?;
        let identity =
            (spec.is_some() || model_sha256.is_some()).then(|| pcdp_eval::MethodIdentity {
                spec: spec.unwrap_or_default(),
                model_sha256: model_sha256.unwrap_or_default(),
            });
        self.session()?
            .record_as(map_index, method, metrics, identity)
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
