//! Run infrastructure shared by the tools that run episodes (demonstration generation,
//! evaluations, the `pcdp` binary and the bindings): one writer per output folder, progress
//! reports, sane size bounds, checking a run's map files before its first episode and the
//! summary of a map file.
//!
//! Depends on `pcdp-sim` (a map check tries an episode start), `pcdp-graph` and `pcdp-map`;
//! `pcdp-sim` itself is the simulation and uses nothing of this crate.

pub mod bounds;
pub mod map_check;
pub mod map_info;
pub mod out_lock;
pub mod progress;

pub use progress::{Progress, ProgressSink};

/// Side in metres of a generated map when a tool is given none (the paper's evaluation maps):
/// the default of `pcdp eval`, `pcdp maps`, the map options of the other commands and the
/// bindings (Python's `pcdp.constants.DEFAULT_SIZE_M`).
pub const DEFAULT_SIZE_M: f64 = 140.0;
