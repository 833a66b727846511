//! Rust errors as Python exceptions with the same message.

use pyo3::create_exception;
use pyo3::exceptions::{
    PyFileNotFoundError, PyNotADirectoryError, PyOSError, PyPermissionError, PyValueError,
};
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
create_exception!(
    _core,
    ModelError,
    PyValueError,
    "A model file cannot be loaded, or a policy cannot sample from its input."
);

/// A policy-runtime error as `ModelError` (its message names the file or the value).
pub fn model_error(e: pcdp_policy::PolicyError) -> PyErr {
    ModelError::new_err(e.to_string())
}

/// An I/O error as Python's own class by its kind: `FileNotFoundError`, `NotADirectoryError`,
/// `PermissionError`, or `OSError`, with `message` (the library error's text, naming the path).
pub fn io_error(error: &std::io::Error, message: String) -> PyErr {
    use std::io::ErrorKind;
    match error.kind() {
        ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        ErrorKind::NotADirectory => PyNotADirectoryError::new_err(message),
        ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// A map error as a Python exception: I/O failures as Python's I/O classes ([`io_error`]),
/// everything else `MapError`.
pub fn map_error(e: pcdp_map::MapError) -> PyErr {
    match &e {
        pcdp_map::MapError::Io { error, .. } => io_error(error, e.to_string()),
        _ => MapError::new_err(e.to_string()),
    }
}

/// A demonstration-dataset error: I/O failures (a write that failed, a full disk, too) as
/// Python's I/O classes, everything else
/// (damaged, foreign or colliding files, bad settings) `DatasetError`; the message names the
/// file or folder.
pub fn demo_error(e: pcdp_demos::DemoError) -> PyErr {
    match &e {
        pcdp_demos::DemoError::Io { error, .. }
        | pcdp_demos::DemoError::WriteFailed { error, .. } => io_error(error, e.to_string()),
        _ => DatasetError::new_err(e.to_string()),
    }
}

/// An evaluation error: I/O failures as Python's I/O classes, a map folder that is not a folder
/// `NotADirectoryError`, map files as [`map_error`], everything else (bad arguments, a folder
/// that belongs to another evaluation, unreadable results) `EvalError`.
pub fn eval_error(e: pcdp_eval::EvalError) -> PyErr {
    use pcdp_eval::EvalError as E;
    match e {
        E::Io { ref source, .. } | E::MapFolder { ref source, .. } => {
            io_error(source, e.to_string())
        }
        E::NotAFolder(_) => PyNotADirectoryError::new_err(e.to_string()),
        E::Map(inner) => map_error(inner),
        _ => EvalError::new_err(e.to_string()),
    }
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
    m.add("ModelError", py.get_type::<ModelError>())?;
    Ok(())
}
