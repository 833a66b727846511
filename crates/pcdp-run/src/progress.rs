//! Progress of a long run (demonstration generation, an evaluation), reported to whoever drives
//! it: the command line draws a bar, the bindings and tests report nothing.

use std::fmt;
use std::sync::Arc;

/// Receives the progress of a run: the number of units of work, then one call per finished
/// unit, then the end.
pub trait ProgressSink: Send + Sync {
    /// The run has `total` units of work to do.
    fn begin(&self, total: u64);
    /// `n` more units are done.
    fn advance(&self, n: u64);
    /// The run ended (successfully or not).
    fn end(&self);
}

/// A run's progress reporter: nothing by default, or a shared [`ProgressSink`].
#[derive(Clone, Default)]
pub struct Progress(Option<Arc<dyn ProgressSink>>);

impl Progress {
    /// No reporting.
    pub fn none() -> Self {
        Self(None)
    }

    /// Reports to `sink`.
    pub fn to(sink: impl ProgressSink + 'static) -> Self {
        Self(Some(Arc::new(sink)))
    }

    /// Whether anything receives the reports.
    pub fn is_on(&self) -> bool {
        self.0.is_some()
    }

    /// See [`ProgressSink::begin`].
    pub fn begin(&self, total: u64) {
        if let Some(s) = &self.0 {
            s.begin(total);
        }
    }

    /// See [`ProgressSink::advance`].
    pub fn advance(&self, n: u64) {
        if let Some(s) = &self.0 {
            s.advance(n);
        }
    }

    /// See [`ProgressSink::end`].
    pub fn end(&self) {
        if let Some(s) = &self.0 {
            s.end();
        }
    }
}

impl fmt::Debug for Progress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(if self.is_on() {
            "Progress(on)"
        } else {
            "Progress(none)"
        })
    }
}
