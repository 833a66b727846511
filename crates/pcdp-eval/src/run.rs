//! Running an evaluation: resume from the output folder, run the rest in parallel, summarise.

use std::collections::HashSet;
use std::path::PathBuf;

use pcdp_map::MapFile;
use rayon::prelude::*;

use crate::csv::EpisodeRow;
use crate::error::EvalError;
use crate::plan::EvalConfig;
use crate::session::EvalSession;
use crate::table::EvalSummary;

/// Per-episode results, appended as episodes finish and rewritten sorted at the end.
pub const RESULTS_CSV: &str = "results.csv";
/// The resolved configuration the results belong to.
pub const MANIFEST_JSON: &str = "eval.json";
/// The Markdown table.
pub const TABLE_MD: &str = "table.md";
/// The aggregates as JSON.
pub const SUMMARY_JSON: &str = "summary.json";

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

/// Runs every method of `config` on every map, resuming from the results already in
/// `config.out`, and writes `results.csv`, `eval.json`, `table.md` and `summary.json` there.
///
/// Episodes run in parallel; each finished one is appended to the CSV and flushed, so an
/// interrupted evaluation re-run with the same arguments runs only the missing episodes. At the
/// end the CSV is rewritten sorted by (map index, method) and the table is computed from it.
/// Every output except the timing columns is independent of the thread count.
pub fn run_eval(config: &EvalConfig) -> Result<EvalReport, EvalError> {
    if let Some(m) = config.external_methods.first() {
        return Err(EvalError::ExternalMethod(m.clone()));
    }
    let session = EvalSession::open(config)?;
    let pending = session.pending();
    run_pending(&session, config, &pending)?;
    session.finish()
}

/// Runs the episodes `pending` (map index, method index) of `session` in parallel (on
/// `config.threads` threads, else rayon's global pool) and records each as it finishes:
/// classical planners and the learned methods of `config`.
pub fn run_pending(
    session: &EvalSession,
    config: &EvalConfig,
    pending: &[(usize, usize)],
) -> Result<(), EvalError> {
    let work = || -> Result<(), EvalError> {
        let maps = load_maps(session, pending)?;
        let bar = &config.progress;
        bar.begin(pending.len() as u64);
        let result = pending.par_iter().try_for_each(|&(m, k)| {
            let map = maps[m].clone().expect("pending maps are loaded");
            match config.learned(&session.plan.methods[k]) {
                Some(method) => {
                    session.run_learned(map, m, k, method, config.sampler, config.sampling_seed)?
                }
                None => session.run_classical(map, m, k)?,
            };
            bar.advance(1);
            Ok(())
        });
        bar.end();
        result
    };
    match config.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(work),
        None => work(),
    }
}

/// Loads (in parallel) the maps of pending episodes and checks that each has enough start
/// nodes, so bad arguments fail before any episode runs.
fn load_maps(
    session: &EvalSession,
    pending: &[(usize, usize)],
) -> Result<Vec<Option<MapFile>>, EvalError> {
    let needed: HashSet<usize> = pending.iter().map(|&(m, _)| m).collect();
    (0..session.plan.maps.len())
        .into_par_iter()
        .map(|m| {
            if needed.contains(&m) {
                session.load_map(m).map(Some)
            } else {
                Ok(None)
            }
        })
        .collect()
}
