//! Evaluations (`pcdp eval`): every method on the same maps, per-episode CSV, resumable,
//! Markdown table. Two studies built on the same simulator live apart in [`studies`]
//! ([`studies::safety`], collision-aware selection; [`studies::scenario`], the paper's two-robot
//! scenario).
//!
//! [`run_eval`] is the whole evaluation; the command line only builds its [`EvalConfig`].
//! The output folder holds `results.csv` (one row per episode, see [`csv`]), `eval.json` (the
//! resolved configuration, which a resumed run must match), `table.md` and `summary.json`
//! (their names: [`files`]).

pub mod atomic;
pub mod compare;
pub mod csv;
pub mod error;
pub mod files;
pub mod plan;
pub mod report;
mod resume;
pub mod run;
pub mod session;
pub mod stats;
pub mod studies;
pub mod table;

pub use self::csv::{Columns, EpisodeRow, MethodIdentity, read_results};
pub use compare::{Comparison, PairCount, RankCount, compare};
pub use error::EvalError;
pub use files::{MANIFEST_JSON, RESULTS_CSV, SUMMARY_JSON, TABLE_MD};
pub use plan::{EvalConfig, EvalPlan, Manifest, MapSource, episode_seed};
pub use report::EvalReport;
pub use run::{run_eval, run_pending, runnable_pending};
pub use session::EvalSession;
pub use stats::{MethodSummary, PRIVILEGED_METHODS, Stat, summarize};
pub use table::{EvalSummary, TIMING_HEADING, markdown};
