//! `pcdp._core.Dataset`: demonstration files as training windows, padded per batch.

use std::path::PathBuf;

use numpy::ndarray::{Array1, Array3};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pcdp_demos::config::{DEMO_MAX_STEPS, GenerateConfig};
use pcdp_demos::plan::{MapSet, Shard};
use pcdp_demos::reader::{
    Dataset, Detail, Filter, Holdout, OnDamage, demo_files as list_demo_files, read_file,
};
use pcdp_demos::run::generate as run_demos;
use pcdp_demos::schema::class_id;
use pcdp_demos::windows::{PRED_HORIZON, Window, build_windows};
use pcdp_map::MapSource;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::batch::padded_dict;
use crate::errors::{DatasetError, demo_error};
use pcdp_sim::frames::{Frame, PaddedBatch};

/// Generates demonstrations into `out` (as `pcdp demos`): on the PNG maps of `maps_dir` (the
/// first `map_count` in string order) or on `generate` generated maps of `size_m` metres.
/// `shard = (K, N)` runs only episodes `i` with `i mod N == K - 1` (files `shard{K}of{N}-*`, so
/// the shards of one run can write into one folder at the same time); `resume` continues what
/// the folder holds of this shard. `user_planners` are `(name, factory)` pairs of the user's
/// planner classes (ids from 8 on, named in `planners` like the built-in ones; `factory(seed)`
/// returns a `pcdp.user` planner); one that fails an episode stops the run with an error naming
/// it, the episode and the step. The GIL is released while it runs. Returns the run's report:
/// `generated`, `already_done` (episodes of the shard found done), `repaired` (cut files
/// rewritten), `files` (written now), `wall_s`.
#[pyfunction]
#[pyo3(signature = (out, maps_dir = None, map_count = None, generate = 20, size_m = pcdp_demos::config::DEMO_SIZE_M,
    planners = "all", episodes_per_planner = 10, seed = 0, resume = false, shard = (1, 1),
    agents = 1, threads = None, max_steps = DEMO_MAX_STEPS, rotate_mb = pcdp_demos::writer::DEFAULT_ROTATE_MB,
    user_planners = Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn generate_demos<'py>(
    py: Python<'py>,
    out: PathBuf,
    maps_dir: Option<PathBuf>,
    map_count: Option<usize>,
    generate: u64,
    size_m: f64,
    planners: &str,
    episodes_per_planner: u64,
    seed: u64,
    resume: bool,
    shard: (u64, u64),
    agents: usize,
    threads: Option<usize>,
    max_steps: usize,
    rotate_mb: u64,
    user_planners: Vec<(String, Py<PyAny>)>,
) -> PyResult<Bound<'py, PyDict>> {
    let classes = crate::user_planner::user_classes(user_planners).map_err(demo_error)?;
    let source = match maps_dir {
        Some(dir) => MapSource::Folder(dir),
        None => MapSource::Generated {
            count: usize::try_from(generate).unwrap_or(usize::MAX),
            size_m,
        },
    };
    let maps = MapSet::from_source(&source, map_count, seed).map_err(demo_error)?;
    let mut config = GenerateConfig::new(
        maps,
        classes.parse(planners).map_err(demo_error)?,
        episodes_per_planner,
        seed,
        &out,
    );
    config.shard = Shard::parse(&format!("{}/{}", shard.0, shard.1)).map_err(demo_error)?;
    config.resume = resume;
    config.agents = agents;
    config.threads = threads;
    config.max_steps = Some(max_steps);
    config.rotate_bytes = rotate_mb.clamp(1, 1 << 20) << 20;
    config.classes = classes;
    let r = py.detach(|| run_demos(&config)).map_err(demo_error)?;
    let d = PyDict::new(py);
    d.set_item("generated", r.generated)?;
    d.set_item("already_done", r.already_done)?;
    d.set_item("repaired", r.repaired.len())?;
    d.set_item("files", r.files)?;
    d.set_item("wall_s", r.wall_s)?;
    Ok(d)
}

/// The planner classes (in id order) that the demonstration files `files` name: the built-in
/// classes, then the user classes of `pcdp-demos --planners py:...`; read from each file's
/// metadata without reading its episodes. Files that give one id to different classes are an
/// error naming both.
#[pyfunction]
pub fn demo_planner_classes(py: Python<'_>, files: Vec<PathBuf>) -> PyResult<Vec<String>> {
    use pcdp_demos::classes::{merge_vocabularies, read_file_vocabulary};
    py.detach(|| {
        let found = (files.iter())
            .map(|f| Ok((f.as_path(), read_file_vocabulary(f)?)))
            .collect::<Result<Vec<_>, pcdp_demos::DemoError>>()?;
        merge_vocabularies(found)
    })
    .map_err(demo_error)
}

/// Every complete episode in the demonstration files of folder `path`, as `(index, bytes)`
/// sorted by index, an episode written twice (in two files) listed twice: the bytes its
/// messages encode (see `EpisodeRecord::encoded`), so two datasets hold the same episodes
/// exactly when these lists are equal, however they were sharded.
#[pyfunction]
pub fn demo_episode_bytes<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<Vec<(u64, Bound<'py, PyBytes>)>> {
    let episodes = py
        .detach(|| {
            let mut all: Vec<(u64, Vec<u8>)> = Vec::new();
            for file in list_demo_files(&path)? {
                read_file(&file, Detail::Full, &Filter::default(), |e| {
                    all.push((e.header.index, e.encoded()))
                })?;
            }
            all.sort();
            Ok::<_, pcdp_demos::DemoError>(all)
        })
        .map_err(demo_error)?;
    Ok(episodes
        .into_iter()
        .map(|(i, b)| (i, PyBytes::new(py, &b)))
        .collect())
}

/// The demonstration files of folder `path` (`*.mcap`, `*.mcap.partial`), sorted by name.
#[pyfunction]
pub fn demo_files(path: PathBuf) -> PyResult<Vec<PathBuf>> {
    list_demo_files(&path).map_err(demo_error)
}

/// A demonstration dataset held in memory, with its training windows.
#[pyclass(name = "Dataset", module = "pcdp._core", frozen)]
pub struct PyDataset {
    data: Dataset,
    windows: Vec<Window>,
}

#[pymethods]
impl PyDataset {
    /// Reads the demonstration files of `path` (a folder; or, with `files`, only those files),
    /// keeping `planners` (names; None: all), unless `include_failed` only successful episodes,
    /// with `below_index` only episodes of global index below it, and with `holdout_every = N`
    /// only the validation episodes (`holdout = True`: one in N by a hash of the index) or only
    /// the others (`holdout = False`). A damaged finished file is an error naming the file and
    /// the byte offset; with `skip_damaged` its episodes before the damage are kept instead
    /// (`skipped_bytes` says how much was left out).
    #[new]
    #[pyo3(signature = (path, planners = None, include_failed = false, files = None,
        below_index = None, holdout_every = None, holdout = false, skip_damaged = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        path: PathBuf,
        planners: Option<Vec<String>>,
        include_failed: bool,
        files: Option<Vec<PathBuf>>,
        below_index: Option<u64>,
        holdout_every: Option<u64>,
        holdout: bool,
        skip_damaged: bool,
    ) -> PyResult<Self> {
        if holdout_every == Some(0) {
            return Err(DatasetError::new_err("holdout_every must be at least 1"));
        }
        let ids = planners
            .map(|names| {
                names
                    .iter()
                    .map(|n| {
                        class_id(n).ok_or_else(|| {
                            DatasetError::new_err(format!("unknown planner class {n:?}"))
                        })
                    })
                    .collect::<PyResult<Vec<u8>>>()
            })
            .transpose()?;
        let filter = Filter {
            planners: ids,
            success: (!include_failed).then_some(true),
            below_index,
            holdout: holdout_every.map(|every| (Holdout { every }, holdout)),
        };
        let on_damage = if skip_damaged {
            OnDamage::Skip
        } else {
            OnDamage::Fail
        };
        let data = py
            .detach(|| {
                let list = match files {
                    Some(list) => list,
                    None => list_demo_files(&path)?,
                };
                Dataset::load_files_with(&list, Detail::Full, &filter, on_damage)
            })
            .map_err(demo_error)?;
        let windows = build_windows(&data.episodes, include_failed);
        Ok(Self { data, windows })
    }

    /// Number of training windows.
    fn __len__(&self) -> usize {
        self.windows.len()
    }

    /// Bytes of damaged or cut files left unread.
    #[getter]
    fn skipped_bytes(&self) -> u64 {
        self.data.files.iter().map(|f| f.skipped_bytes).sum()
    }

    /// The planner classes in id order (`planner_index` values): the built-in classes, then
    /// the user's classes that the files name (`pcdp-demos --planners py:...`).
    #[getter]
    fn planner_classes(&self) -> Vec<String> {
        self.data.classes.clone()
    }

    /// Number of episodes.
    #[getter]
    fn episodes(&self) -> usize {
        self.data.episodes.len()
    }

    /// Global episode index of every window (for train/validation splits by episode).
    fn episode_index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        Array1::from_iter(self.windows.iter().map(|w| w.episode as i64)).into_pyarray(py)
    }

    /// Planner class id of every window.
    fn planner_index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        Array1::from_iter(self.windows.iter().map(|w| i64::from(w.planner))).into_pyarray(py)
    }

    /// The windows at `indices` as one padded batch: `features`, `node_mask`, `neighbours`,
    /// `current` (two frames each), `actions` int64 [B, 8, 2] and `planner` int64 [B].
    fn batch<'py>(
        &self,
        py: Python<'py>,
        indices: PyReadonlyArray1<'_, i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let idx = indices.as_array();
        let mut picked = Vec::with_capacity(idx.len());
        for &i in idx {
            let w = usize::try_from(i)
                .ok()
                .and_then(|i| self.windows.get(i))
                .ok_or_else(|| {
                    DatasetError::new_err(format!(
                        "window index {i} out of range 0..{}",
                        self.windows.len()
                    ))
                })?;
            picked.push(w);
        }
        // Padding and gathering are pure Rust: done with the GIL released, so a Python thread
        // can build the next batch while torch trains on this one.
        let episodes = &self.data.episodes;
        let (padded, actions) = py
            .detach(|| {
                let mut frames = Vec::with_capacity(picked.len());
                for w in &picked {
                    let episode = &episodes[w.position as usize];
                    let obs = w.observations(episode);
                    let f: Vec<Frame<'_>> = obs
                        .iter()
                        .map(|o| o.map(Frame::from).ok_or(w.episode))
                        .collect::<Result<_, u64>>()?;
                    frames.push(f);
                }
                let actions: Vec<i64> = picked
                    .iter()
                    .flat_map(|w| {
                        w.actions
                            .iter()
                            .flat_map(|a| [i64::from(a[0]), i64::from(a[1])])
                    })
                    .collect();
                Ok::<_, u64>((PaddedBatch::new(&frames), actions))
            })
            .map_err(|e| DatasetError::new_err(format!("episode {e} lacks an observation")))?;
        let dict = padded_dict(py, padded)?;
        let actions =
            Array3::from_shape_vec((picked.len(), PRED_HORIZON, 2), actions).expect("window shape");
        dict.set_item("actions", actions.into_pyarray(py))?;
        dict.set_item(
            "planner",
            Array1::from_iter(picked.iter().map(|w| i64::from(w.planner))).into_pyarray(py),
        )?;
        Ok(dict)
    }
}
