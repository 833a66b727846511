//! `OutputLock`: the Rust output lock (`pcdp_run::out_lock`, the one `pcdp demos` and `pcdp eval`
//! take) for Python writers (`pcdp-train`), so Rust and Python writers exclude each other with one
//! implementation. A lock taken with `remove` deletes its file when released
//! ([`OnRelease::Remove`]).

use std::path::PathBuf;

use pcdp_run::out_lock::{LockError, OnRelease, OutputLock};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    _core,
    OutputLocked,
    PyValueError,
    "Another process holds the output lock."
);

fn lock_error(e: LockError) -> PyErr {
    match e {
        LockError::Held { .. } => OutputLocked::new_err(e.to_string()),
        LockError::Io { ref error, .. } => crate::errors::io_error(error, e.to_string()),
    }
}

/// A held lock on a folder's output; `release()` (or the end of the process) lets go of it.
#[pyclass(name = "OutputLock", module = "pcdp._core")]
pub struct PyOutputLock {
    lock: Option<OutputLock>,
    path: PathBuf,
}

#[pymethods]
impl PyOutputLock {
    /// Takes the exclusive lock on `folder/name` without waiting and writes this process's id
    /// into it; `OutputLocked` (a `ValueError`) names the folder and the holder's pid. With
    /// `remove` the file is deleted when the lock is released.
    #[new]
    #[pyo3(signature = (folder, name = pcdp_run::out_lock::LOCK_FILE, remove = false))]
    fn new(folder: PathBuf, name: &str, remove: bool) -> PyResult<Self> {
        let on_release = if remove {
            OnRelease::Remove
        } else {
            OnRelease::Keep
        };
        let lock = OutputLock::acquire_with(&folder, name, on_release).map_err(lock_error)?;
        Ok(Self {
            path: lock.path().to_path_buf(),
            lock: Some(lock),
        })
    }

    /// The lock file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Releases the lock; a lock taken with `remove` deletes its file first (while still
    /// holding it, so a waiting writer re-checks the file it locked).
    fn release(&mut self) {
        drop(self.lock.take());
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_exc))]
    fn __exit__(&mut self, _exc: &Bound<'_, pyo3::types::PyTuple>) {
        self.release();
    }
}

/// Registers `OutputLock`, `OutputLocked` and `LOCK_FILE` on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyOutputLock>()?;
    m.add("OutputLocked", m.py().get_type::<OutputLocked>())?;
    m.add("LOCK_FILE", pcdp_run::out_lock::LOCK_FILE)?;
    Ok(())
}
