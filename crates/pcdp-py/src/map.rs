//! `pcdp._core.Map`: load, generate, save and describe ground-truth maps.

use std::path::PathBuf;

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pcdp_map::MapFile;
use pcdp_map::generator::{GeneratorParams, generate};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{MapError, map_error};
use pythonize::pythonize;

/// A ground-truth map in DARE's format.
#[pyclass(name = "Map", module = "pcdp._core", frozen)]
#[derive(Clone)]
pub struct PyMap {
    pub inner: MapFile,
}

#[pymethods]
impl PyMap {
    /// Reads a DARE-format PNG map.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py.detach(|| MapFile::read(&path)).map_err(map_error)?;
        Ok(Self { inner })
    }

    /// Generates a DARE-style map of `size_m` metres from `seed`.
    #[staticmethod]
    fn generate(py: Python<'_>, size_m: f64, seed: u64) -> PyResult<Self> {
        let params =
            GeneratorParams::for_size(size_m).map_err(|e| MapError::new_err(e.to_string()))?;
        let inner = py
            .detach(|| generate(&params, seed))
            .map_err(|e| MapError::new_err(e.to_string()))?;
        Ok(Self { inner })
    }

    /// Writes the map as a DARE-format PNG.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.write(&path).map_err(map_error)
    }

    /// Width in cells.
    #[getter]
    fn width(&self) -> usize {
        self.inner.truth.width()
    }

    /// Height in cells.
    #[getter]
    fn height(&self) -> usize {
        self.inner.truth.height()
    }

    /// The start cell `(x, y)`.
    #[getter]
    fn start(&self) -> (i32, i32) {
        (self.inner.start.x, self.inner.start.y)
    }

    /// The ground truth as uint8 [height, width]: 0 unknown, 1 free, 2 occupied.
    fn truth<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<u8>> {
        let t = &self.inner.truth;
        let cells: Vec<u8> = t.cells().iter().map(|&c| c as u8).collect();
        Array2::from_shape_vec((t.height(), t.width()), cells)
            .expect("grid shape")
            .into_pyarray(py)
    }

    /// Size, start, free space and full-knowledge graph, as `pcdp maps info --json`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let i = py.detach(|| pcdp_run::map_info::map_info(&self.inner));
        Ok(pythonize(py, &i)?.cast_into::<PyDict>()?)
    }
}

/// The map files (`*.png`, any case) of `folder` at positions `first..first + count` in numeric
/// order of their names, returned in string order: the selection of `pcdp-eval --maps --first
/// --count` (`pcdp_map::source::numeric_range`).
#[pyfunction]
#[pyo3(signature = (folder, first = 0, count = None))]
pub fn map_files(folder: PathBuf, first: usize, count: Option<usize>) -> PyResult<Vec<PathBuf>> {
    let paths = pcdp_map::source::png_files(&folder)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", folder.display())))?;
    Ok(pcdp_map::source::numeric_range(paths, first, count))
}
