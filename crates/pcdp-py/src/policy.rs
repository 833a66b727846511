//! `pcdp._core.Policy`: a shipped model sampled by the Rust runtime (`pcdp-policy`), no torch.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::{Array4, ArrayView4};
use numpy::{IntoPyArray, PyArray4, PyReadonlyArray1, PyReadonlyArray2};
use pcdp_policy::{FrameInput, Network, Noise, Policy, PolicyError, RecordedNoise, SeededNoise};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pythonize::pythonize;

use crate::errors::{ModelError, model_error};

/// A model file and a sampler: candidate trajectories for every agent's observation.
#[pyclass(name = "Policy", module = "pcdp._core")]
pub struct PyPolicy {
    policy: Policy,
}

#[pymethods]
impl PyPolicy {
    /// Loads the checkpoint at `path` (a `pcdp-train` safetensors file) with `sampler`
    /// (`ddim:N` or `ddpm:N`).
    #[new]
    #[pyo3(signature = (path, sampler = "ddim:10"))]
    fn new(py: Python<'_>, path: PathBuf, sampler: &str) -> PyResult<Self> {
        let sampler = sampler.parse().map_err(model_error)?;
        let net = py.detach(|| Network::load(&path)).map_err(model_error)?;
        Ok(Self {
            policy: Policy::new(Arc::new(net), sampler),
        })
    }

    /// The model's config (the checkpoint's `model_config`) as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(pythonize(py, self.policy.config())?)
    }

    /// The sampler, e.g. `"ddim:10"`.
    #[getter]
    fn sampler(&self) -> String {
        self.policy.sampler().to_string()
    }

    /// Forgets the cached frames (call between episodes).
    fn reset(&mut self) {
        self.policy.reset();
    }

    /// Continuous samples float32 `[A, K, T_p, 10]` for an observation dict of
    /// `Episode.observe()` (A agents, two frames) and planner ids int64 `[A, K]` (the null id
    /// allowed). Noise: `noise` (float32, flat, consumed in order: the initial sample, then one
    /// per DDPM step with t > 0) or the stream of `seed`.
    #[pyo3(signature = (obs, planner, guidance = None, noise = None, seed = 0))]
    fn sample_actions<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyDict>,
        planner: PyReadonlyArray2<'py, i64>,
        guidance: Option<f32>,
        noise: Option<PyReadonlyArray1<'py, f32>>,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray4<f32>>> {
        let frames = frames_of(obs)?;
        let ids = planner_ids(&planner)?;
        let mut source: Box<dyn Noise + Send> = match noise {
            Some(n) => Box::new(RecordedNoise::new(n.as_slice()?.to_vec())),
            None => Box::new(SeededNoise::new(seed)),
        };
        let policy = &mut self.policy;
        let actions = py
            .detach(|| policy.sample_actions(&frames, &ids, guidance, source.as_mut()))
            .map_err(model_error)?;
        let dim = self.policy.config().action_dim;
        let shape = (actions.agents, actions.k, actions.horizon, dim);
        Ok(Array4::from_shape_vec(shape, actions.values)
            .map_err(|e| ModelError::new_err(e.to_string()))?
            .into_pyarray(py))
    }
}

/// The frames `[agent][previous, current]` of an observation dict (padding nodes after the
/// real ones, as `Episode.observe` and the datasets pad).
fn frames_of(obs: &Bound<'_, PyDict>) -> PyResult<Vec<[FrameInput; 2]>> {
    let get = |k: &str| {
        obs.get_item(k)?
            .ok_or_else(|| ModelError::new_err(format!("the observation has no {k:?}")))
    };
    let features: numpy::PyReadonlyArray4<'_, f32> = get("features")?.extract()?;
    let mask: numpy::PyReadonlyArray3<'_, bool> = get("node_mask")?.extract()?;
    let neighbours: numpy::PyReadonlyArray4<'_, i64> = get("neighbours")?.extract()?;
    let current: PyReadonlyArray2<'_, i64> = get("current")?.extract()?;
    let (f, m, nb, c) = (
        features.as_array(),
        mask.as_array(),
        neighbours.as_array(),
        current.as_array(),
    );
    let sh = f.shape();
    let (agents, t, n) = (sh[0], sh[1], sh[2]);
    if t != 2
        || m.shape() != [agents, t, n]
        || nb.shape()[..3] != [agents, t, n]
        || c.shape() != [agents, t]
    {
        return Err(ModelError::new_err(format!(
            "observation shapes features {:?}, node_mask {:?}, neighbours {:?}, current {:?} do \
             not describe [A, 2, N, ...] frames",
            f.shape(),
            m.shape(),
            nb.shape(),
            c.shape()
        )));
    }
    (0..agents)
        .map(|a| Ok([frame(&f, &m, &nb, &c, a, 0)?, frame(&f, &m, &nb, &c, a, 1)?]))
        .collect()
}

fn frame(
    f: &ArrayView4<'_, f32>,
    m: &numpy::ndarray::ArrayView3<'_, bool>,
    nb: &ArrayView4<'_, i64>,
    c: &numpy::ndarray::ArrayView2<'_, i64>,
    a: usize,
    t: usize,
) -> PyResult<FrameInput> {
    let n = m.shape()[2];
    let real = (0..n).take_while(|&i| m[[a, t, i]]).count();
    if (real..n).any(|i| m[[a, t, i]]) {
        return Err(ModelError::new_err(format!(
            "agent {a}, frame {t}: real nodes must come before the padding"
        )));
    }
    let slots = nb.shape()[3];
    if slots != pcdp_policy::encoder::NEIGHBOURHOOD {
        return Err(ModelError::new_err(format!(
            "{slots} neighbour slots, expected {}",
            pcdp_policy::encoder::NEIGHBOURHOOD
        )));
    }
    let mut frame = FrameInput {
        features: (0..real)
            .map(|i| std::array::from_fn(|k| f[[a, t, i, k]]))
            .collect(),
        neighbours: Vec::with_capacity(real),
        current: usize::try_from(c[[a, t]]).unwrap_or(usize::MAX),
    };
    for i in 0..real {
        let mut row = [-1i32; pcdp_policy::encoder::NEIGHBOURHOOD];
        for (k, slot) in row.iter_mut().enumerate() {
            let j = nb[[a, t, i, k]];
            *slot = if (0..real as i64).contains(&j) {
                j as i32
            } else {
                -1
            };
        }
        frame.neighbours.push(row);
    }
    Ok(frame)
}

/// Planner ids int64 `[A, K]` as rows of usize (negative ids are an error).
fn planner_ids(p: &PyReadonlyArray2<'_, i64>) -> PyResult<Vec<Vec<usize>>> {
    let a = p.as_array();
    if let Some(v) = a.iter().find(|v| **v < 0) {
        return Err(model_error(PolicyError::Input(format!(
            "planner id {v} is negative"
        ))));
    }
    Ok(a.outer_iter()
        .map(|row| row.iter().map(|&v| v as usize).collect())
        .collect())
}

/// A learned method (a preset or a spec, `pcdp methods`) driving an episode decision by
/// decision, in Rust: what `pcdp-explore` steps to draw every candidate.
#[pyclass(name = "Driver", module = "pcdp._core")]
pub struct PyDriver {
    driver: pcdp_policy::LearnedDriver,
    agents: usize,
    /// The method's spec, its model resolved (`MODEL/PROPOSER/SELECTION/SCORE...`).
    #[pyo3(get)]
    spec: String,
    /// The model file the method samples.
    #[pyo3(get)]
    model: PathBuf,
    /// Hex SHA-256 of the model file's bytes as loaded.
    #[pyo3(get)]
    model_sha256: String,
}

#[pymethods]
impl PyDriver {
    /// The driver of `method` for episodes of `agents` agents, sampling with `sampler` from
    /// the noise stream of `seed`; model names refer to the models index of `models`
    /// (default: `$PCDP_MODELS`, else `./models`); `checkpoint`, if given, takes the place of
    /// the method's model.
    #[new]
    #[pyo3(signature = (method, agents, sampler = "ddim:10", seed = 0, models = None, checkpoint = None))]
    fn new(
        py: Python<'_>,
        method: &str,
        agents: usize,
        sampler: &str,
        seed: u64,
        models: Option<PathBuf>,
        checkpoint: Option<String>,
    ) -> PyResult<Self> {
        let sampler = sampler.parse().map_err(model_error)?;
        let spec = match pcdp_policy::Method::parse(method).map_err(model_error)? {
            pcdp_policy::Method::Learned(spec) => pcdp_policy::LearnedMethod {
                model: checkpoint.unwrap_or(spec.model),
                ..spec
            },
            pcdp_policy::Method::Classical(name) => {
                return Err(ModelError::new_err(format!(
                    "{name} is a planner, not a learned method (Episode.step_planner runs it)"
                )));
            }
        };
        let dir = models.unwrap_or_else(pcdp_policy::learned::models_dir);
        let resolved = py
            .detach(|| pcdp_policy::ResolvedMethod::resolve(spec, &dir))
            .map_err(model_error)?;
        let driver = pcdp_policy::LearnedDriver::new(&resolved, agents, sampler, seed)
            .map_err(model_error)?;
        Ok(Self {
            driver,
            agents,
            spec: resolved.spec.to_string(),
            model: resolved.network.path.clone(),
            model_sha256: resolved.model_sha256.clone(),
        })
    }

    /// One decision of `episode`: sample, select, move. Returns every agent's candidates as
    /// int64 `[A, K, T, 2]` offsets and the chosen index per agent.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        episode: &mut crate::episode::PyEpisode,
    ) -> PyResult<(Bound<'py, PyArray4<i64>>, Vec<usize>)> {
        if episode.ep.agents.len() != self.agents {
            return Err(ModelError::new_err(format!(
                "the driver is for {} agents, the episode has {}",
                self.agents,
                episode.ep.agents.len()
            )));
        }
        if episode.ep.finished() {
            return Err(crate::errors::EpisodeError::new_err(
                "the episode has finished; no further steps",
            ));
        }
        let driver = &mut self.driver;
        let ep = &mut episode.ep;
        let (candidates, chosen) = py.detach(|| driver.step(ep)).map_err(model_error)?;
        let (a, k) = (candidates.len(), candidates[0].len());
        let t = candidates[0][0].len();
        let flat: Vec<i64> = candidates
            .iter()
            .flatten()
            .flatten()
            .flat_map(|&(di, dj)| [i64::from(di), i64::from(dj)])
            .collect();
        let array = Array4::from_shape_vec((a, k, t, 2), flat)
            .map_err(|e| ModelError::new_err(e.to_string()))?;
        Ok((array.into_pyarray(py), chosen))
    }
}
