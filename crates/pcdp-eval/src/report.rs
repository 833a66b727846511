//! What an evaluation did: [`EvalReport`], returned by [`crate::EvalSession::finish`] and so by
//! [`crate::run_eval`].

use std::path::PathBuf;

use crate::csv::EpisodeRow;
use crate::table::EvalSummary;

/// What an evaluation did.
#[derive(Clone, Debug)]
pub struct EvalReport {
    /// This evaluation's rows, sorted by (map index, method order).
    pub rows: Vec<EpisodeRow>,
    /// The aggregates written to `table.md` and `summary.json`.
    pub summary: EvalSummary,
    /// Episodes run by this call.
    pub ran: usize,
    /// Episodes found finished in the results CSV and not run again.
    pub reused: usize,
    /// The output folder.
    pub out: PathBuf,
}
