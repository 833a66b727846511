//! Padded observation batches ([`pcdp_sim::frames::PaddedBatch`]) as numpy arrays.
//!
//! Keys: `features` f32 [B, T, N, 5], `node_mask` bool [B, T, N], `neighbours` i64
//! [B, T, N, 25] (graph neighbours, self included, padded with -1), `current` i64 [B, T]. N is
//! the largest node count in the batch.

use numpy::IntoPyArray;
use numpy::ndarray::Array;
use pcdp_graph::lattice::NEIGHBOURHOOD;
use pcdp_graph::observation::NODE_FEATURES;
use pcdp_sim::frames::PaddedBatch;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The arrays of `p` as a Python dict.
pub fn padded_dict(py: Python<'_>, p: PaddedBatch) -> PyResult<Bound<'_, PyDict>> {
    let (b, t, n) = (p.batch, p.frames, p.nodes);
    let shape = |rest: &[usize]| -> Vec<usize> { [&[b, t][..], rest].concat() };
    let err =
        |e: numpy::ndarray::ShapeError| pyo3::exceptions::PyRuntimeError::new_err(e.to_string());
    let d = PyDict::new(py);
    d.set_item(
        "features",
        Array::from_shape_vec(shape(&[n, NODE_FEATURES]), p.features)
            .map_err(err)?
            .into_pyarray(py),
    )?;
    d.set_item(
        "node_mask",
        Array::from_shape_vec(shape(&[n]), p.node_mask)
            .map_err(err)?
            .into_pyarray(py),
    )?;
    d.set_item(
        "neighbours",
        Array::from_shape_vec(shape(&[n, NEIGHBOURHOOD]), p.neighbours)
            .map_err(err)?
            .into_pyarray(py),
    )?;
    d.set_item(
        "current",
        Array::from_shape_vec(shape(&[]), p.current)
            .map_err(err)?
            .into_pyarray(py),
    )?;
    Ok(d)
}
