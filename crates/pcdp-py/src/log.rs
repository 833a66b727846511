//! `pcdp._core.EpisodeLog`: Foxglove episode logs (MCAP) written from Python, as `pcdp run
//! --log` writes them, with the candidates of policies that propose them.

use std::path::PathBuf;

use numpy::PyReadonlyArray4;
use pcdp_log::{EpisodeLog, LogStart, StepCandidates, episode_time_s};
use pcdp_sim::moves::Offset;
use pcdp_sim::physics::PhysicsConfig;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::episode::{PyEpisode, candidate_offsets};

fn log_err(e: pcdp_log::LogError) -> PyErr {
    pyo3::exceptions::PyOSError::new_err(e.to_string())
}

/// An MCAP log that Foxglove opens (`docs/foxglove_layout.json`): the belief, robots,
/// frontiers, graph, candidates and poses after every recorded step, the metrics at the end.
#[pyclass(name = "EpisodeLog", module = "pcdp._core", unsendable)]
pub struct PyEpisodeLog {
    log: Option<EpisodeLog>,
}

#[pymethods]
impl PyEpisodeLog {
    /// Creates `path` (replacing it) for an episode of `agents` robots; message times count
    /// from `start_unix_s` (whole seconds since the Unix epoch) if given, else from now.
    #[new]
    #[pyo3(signature = (path, agents, start_unix_s = None))]
    fn new(path: PathBuf, agents: usize, start_unix_s: Option<u32>) -> PyResult<Self> {
        let start = start_unix_s.map_or_else(LogStart::now, LogStart::from_unix_s);
        let log = EpisodeLog::create(&path, agents, PhysicsConfig::default().footprint_m, start)
            .map_err(log_err)?;
        Ok(Self { log: Some(log) })
    }

    /// Records `episode`'s state now (at the start plus its simulated time under physics, else
    /// its step count in seconds); with `candidates` int64 [A, K, T, 2] (lattice offsets in
    /// -2..=2), `chosen` (one index per agent) and `cells_before` (every agent's cell before
    /// the step) also the step's candidate trajectories.
    #[pyo3(signature = (episode, candidates = None, chosen = None, cells_before = None))]
    fn record(
        &self,
        episode: &PyEpisode,
        candidates: Option<PyReadonlyArray4<'_, i64>>,
        chosen: Option<Vec<usize>>,
        cells_before: Option<Vec<(i32, i32)>>,
    ) -> PyResult<()> {
        let log = self
            .log
            .as_ref()
            .ok_or_else(|| PyValueError::new_err("the log has been finished"))?;
        let ep = &episode.ep;
        let time = episode_time_s(ep);
        let offsets: Option<Vec<Vec<Vec<Offset>>>> = match (&candidates, &chosen, &cells_before) {
            (None, None, None) => None,
            (Some(c), Some(chosen), Some(cells)) => {
                let agents = ep.agents.len();
                let offsets = candidate_offsets(c, agents)?;
                if chosen.len() != agents || cells.len() != agents {
                    return Err(PyValueError::new_err(format!(
                        "{agents} chosen indices and cells are needed, got {} and {}",
                        chosen.len(),
                        cells.len()
                    )));
                }
                if let Some(a) = (0..agents).find(|&a| chosen[a] >= offsets[a].len()) {
                    return Err(PyValueError::new_err(format!(
                        "agent {a} chose candidate {} of {}",
                        chosen[a],
                        offsets[a].len()
                    )));
                }
                Some(offsets)
            }
            _ => {
                return Err(PyValueError::new_err(
                    "give candidates, chosen and cells_before together",
                ));
            }
        };
        let step = offsets.as_ref().map(|o| StepCandidates {
            from_cells: cells_before.as_deref().unwrap_or(&[]),
            offsets: o,
            chosen: chosen.as_deref().unwrap_or(&[]),
        });
        log.record_step(ep, time, step);
        Ok(())
    }

    /// Writes `episode`'s metrics into the log and closes it.
    fn finish(&mut self, episode: &PyEpisode) -> PyResult<()> {
        let log = self
            .log
            .take()
            .ok_or_else(|| PyValueError::new_err("the log has been finished"))?;
        log.finish(&episode.ep.metrics()).map_err(log_err)
    }
}
