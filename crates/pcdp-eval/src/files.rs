//! The evaluation folder's file names: what [`crate::run_eval`] and [`crate::EvalSession`]
//! read and write there.

/// Per-episode results, appended as episodes finish and rewritten sorted at the end.
pub const RESULTS_CSV: &str = "results.csv";
/// The resolved configuration the results belong to.
pub const MANIFEST_JSON: &str = "eval.json";
/// The Markdown table.
pub const TABLE_MD: &str = "table.md";
/// The aggregates as JSON.
pub const SUMMARY_JSON: &str = "summary.json";
