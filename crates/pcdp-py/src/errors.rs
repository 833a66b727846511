//! Rust errors as Python exceptions with the same message.

use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    _core,
    MapError,
    PyValueError,
    "A map file or map parameter is invalid."
);
create_exception!(
    _core,
    EpisodeError,
    PyValueError,
    "An episode cannot be created or stepped."
);
create_exception!(
    _core,
    RerankError,
    PyValueError,
    "Candidate selection got invalid input."
);
create_exception!(
    _core,
    DatasetError,
    PyValueError,
    "A demonstration dataset cannot be read."
);

create_exception!(
    _core,
    EvalError,
    PyValueError,
    "An evaluation cannot run, resume or record an episode."
);

/// A map error as a Python exception: missing files are `FileNotFoundError`, other I/O
/// `OSError`, everything else `MapError`.
pub fn map_error(e: pcdp_map::MapError) -> PyErr {
    match &e {
        pcdp_map::MapError::Io { error, .. } if error.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        pcdp_map::MapError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => MapError::new_err(e.to_string()),
    }
}

/// A demonstration-dataset error: `DatasetError` (its message names the file or folder).
pub fn demo_error(e: pcdp_demos::DemoError) -> PyErr {
    DatasetError::new_err(e.to_string())
}

/// An evaluation error: `EvalError`, whatever the variant (bad arguments, a folder that
/// belongs to another evaluation, unreadable results; the message says which).
pub fn eval_error(e: pcdp_eval::EvalError) -> PyErr {
    EvalError::new_err(e.to_string())
}

/// An episode that cannot start: `EpisodeError`.
pub fn episode_error(e: pcdp_sim::EpisodeError) -> PyErr {
    EpisodeError::new_err(e.to_string())
}

/// Invalid selection input (candidates, weights, a selector's name): `RerankError`.
pub fn rerank_error(e: pcdp_rerank::RerankError) -> PyErr {
    RerankError::new_err(e.to_string())
}

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("MapError", py.get_type::<MapError>())?;
    m.add("EpisodeError", py.get_type::<EpisodeError>())?;
    m.add("RerankError", py.get_type::<RerankError>())?;
    m.add("DatasetError", py.get_type::<DatasetError>())?;
    m.add("EvalError", py.get_type::<EvalError>())?;
    Ok(())
}
