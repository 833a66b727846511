//! `pcdp._core.DemoFile`: demonstrations recorded from episodes driven in Python (DAgger).

use std::collections::BTreeMap;
use std::path::PathBuf;

use pcdp_demos::config::Labels;
use pcdp_demos::run::{EpisodeId, record_episode};
use pcdp_demos::schema::{MapRef, class_id};
use pcdp_demos::writer::DemoWriter;
use pcdp_sim::planners::planner_by_name;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::episode::PyEpisode;
use crate::errors::{DatasetError, demo_error};

/// One demonstration file, written as `NAME.mcap.writing` and renamed to `NAME.mcap` by
/// `close()`, so a folder never holds half a file under a readable name.
#[pyclass(name = "DemoFile", module = "pcdp._core", unsendable)]
pub struct PyDemoFile {
    writer: Option<DemoWriter>,
    path: PathBuf,
}

#[pymethods]
impl PyDemoFile {
    /// A file at `path` (`.mcap`); `metadata` goes into its `pcdp.demos` metadata record.
    #[new]
    #[pyo3(signature = (path, metadata = BTreeMap::new()))]
    fn new(path: PathBuf, metadata: BTreeMap<String, String>) -> PyResult<Self> {
        if path.extension().is_none_or(|e| e != "mcap") {
            return Err(DatasetError::new_err(format!(
                "{}: a demonstration file must end in .mcap",
                path.display()
            )));
        }
        let writer = DemoWriter::single(&path, ".mcap.writing", metadata).map_err(demo_error)?;
        Ok(Self {
            writer: Some(writer),
            path,
        })
    }

    /// Records demonstrator `planner` (a demonstrator class) taking over a copy of `episode` in
    /// its current state and driving it to its end, as episode `index` of the file (`seed`
    /// seeds the planner; `map_file`, or else `generated = (seed, size_m)`, names the map in
    /// the header). `episode` itself does not move. Returns the recording's `steps`,
    /// `success` and `travel_m`. The GIL is released while the planner runs.
    #[pyo3(signature = (episode, planner, index, seed, map_file = None, generated = None))]
    #[allow(clippy::too_many_arguments)]
    fn record<'py>(
        &mut self,
        py: Python<'py>,
        episode: &PyEpisode,
        planner: &str,
        index: u64,
        seed: u64,
        map_file: Option<String>,
        generated: Option<(u64, f32)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let writer = self.writer.as_mut().ok_or_else(|| {
            DatasetError::new_err(format!("{}: the file is closed", self.path.display()))
        })?;
        let class = class_id(planner).ok_or_else(|| {
            DatasetError::new_err(format!("{planner:?} is not a demonstrator class"))
        })?;
        let map = match (map_file, generated) {
            (Some(name), _) => MapRef::File(name),
            (None, Some((seed, size_m))) => MapRef::Generated { seed, size_m },
            (None, None) => {
                return Err(DatasetError::new_err(
                    "record: name the map (map_file or generated)",
                ));
            }
        };
        let mut ep = episode.ep.clone();
        let mut expert = planner_by_name(planner, seed).ok_or_else(|| {
            DatasetError::new_err(format!(
                "planner class {planner} is not available in this build"
            ))
        })?;
        let id = EpisodeId {
            index,
            seed,
            map,
            planner: class,
        };
        let encoded = py.detach(|| record_episode(&mut ep, expert.as_mut(), id, Labels::Executed));
        writer.write(&encoded).map_err(demo_error)?;
        let d = PyDict::new(py);
        d.set_item("steps", encoded.header.steps)?;
        d.set_item("success", encoded.header.success)?;
        d.set_item("travel_m", encoded.header.travel_m.clone())?;
        Ok(d)
    }

    /// Finishes the file and gives it its final name; returns whether a file was written (a
    /// file with no recording is not).
    fn close(&mut self) -> PyResult<bool> {
        match self.writer.take() {
            Some(w) => Ok(!w.finish().map_err(demo_error)?.is_empty()),
            None => Ok(false),
        }
    }
}
