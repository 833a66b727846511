//! Running an evaluation: resume from the output folder, run the rest in parallel, summarise.

use std::collections::HashSet;

use pcdp_map::MapFile;
use rayon::prelude::*;

use crate::error::EvalError;
use crate::plan::EvalConfig;
use crate::report::EvalReport;
use crate::session::EvalSession;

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

/// The pending episodes of `session` (map index, method index) that [`run_pending`] runs for
/// `config`: those of maps below `until_map` (every map with `None`), without `config`'s
/// external methods (their caller runs them).
pub fn runnable_pending(
    session: &EvalSession,
    config: &EvalConfig,
    until_map: Option<usize>,
) -> Vec<(usize, usize)> {
    session
        .pending()
        .into_iter()
        .filter(|&(m, _)| until_map.is_none_or(|u| m < u))
        .filter(|&(_, k)| !config.external_methods.contains(&session.plan.methods[k]))
        .collect()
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
