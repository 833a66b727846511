//! Running an evaluation: resume from the output folder, run the rest in parallel, summarise.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pcdp_map::MapFile;
use rayon::prelude::*;

use super::compare::compare;
use super::csv::{Appender, EpisodeRow, read_results, to_csv, write_atomic};
use super::error::EvalError;
use super::plan::{EvalConfig, EvalPlan, Manifest};
use super::stats::summarize;
use super::table::{EvalSummary, markdown};
use crate::episode::{Episode, EpisodeConfig};
use crate::planners::{PLANNER_NAMES, planner_by_name};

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
    let plan = EvalPlan::resolve(config)?;
    let out = config.out.as_path();
    std::fs::create_dir_all(out).map_err(|source| EvalError::Io {
        path: out.into(),
        source,
    })?;
    let csv_path = out.join(RESULTS_CSV);
    let manifest_path = out.join(MANIFEST_JSON);
    let existing = match read_results(&csv_path, plan.agents) {
        Ok(e) => e,
        // A CSV of other arguments (e.g. another agent count) fails to parse: say why.
        Err(e) => {
            return Err(check_manifest(&manifest_path, &csv_path, &plan.manifest)
                .err()
                .unwrap_or(e));
        }
    };
    if !existing.rows.is_empty() {
        check_manifest(&manifest_path, &csv_path, &plan.manifest)?;
        check_rows(&existing.rows, &plan, &csv_path)?;
    }
    let done: HashSet<(usize, &str)> = existing
        .rows
        .iter()
        .map(|r| (r.map_index, r.method.as_str()))
        .collect();
    let pending: Vec<(usize, usize)> = plan
        .episodes()
        .filter(|&(m, k)| !done.contains(&(m, plan.methods[k].as_str())))
        .collect();
    let reused = plan.maps.len() * plan.methods.len() - pending.len();

    let work = || -> Result<(), EvalError> {
        let maps = load_maps(&plan, &pending)?;
        write_json(&manifest_path, &plan.manifest)?;
        let appender = Mutex::new(Appender::open(&csv_path, existing.valid_len, plan.agents)?);
        let bar = progress_bar(pending.len(), config.progress);
        let result = pending.par_iter().try_for_each(|&(m, k)| {
            let map = maps[m].clone().expect("pending maps are loaded");
            let row = run_episode(&plan, map, m, k)?;
            appender
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .append(&row)?;
            bar.inc(1);
            Ok(())
        });
        bar.finish_and_clear();
        result
    };
    match config.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(work)?,
        None => work()?,
    }

    let mut all = read_results(&csv_path, plan.agents)?.rows;
    check_rows(&all, &plan, &csv_path)?;
    let mut seen = HashSet::new();
    all.retain(|r| seen.insert((r.map_index, r.method.clone())));
    all.sort_by(|a, b| (a.map_index, &a.method).cmp(&(b.map_index, &b.method)));
    let csv_bytes = to_csv(&all, plan.agents).map_err(|source| EvalError::Csv {
        path: csv_path.clone(),
        source,
    })?;
    write_atomic(&csv_path, &csv_bytes)?;

    let order = |r: &EpisodeRow| plan.methods.iter().position(|m| *m == r.method);
    let mut rows: Vec<EpisodeRow> = all.into_iter().filter(|r| order(r).is_some()).collect();
    rows.sort_by_key(|r| (r.map_index, order(r)));
    let summary = EvalSummary {
        config: plan.manifest.clone(),
        maps: plan.maps.len(),
        methods: summarize(&rows, &plan.methods),
        comparison: compare(&rows, &plan.methods),
    };
    write_json(&out.join(SUMMARY_JSON), &summary)?;
    write_atomic(&out.join(TABLE_MD), markdown(&summary).as_bytes())?;
    Ok(EvalReport {
        rows,
        summary,
        ran: pending.len(),
        reused,
        out: out.into(),
    })
}

/// Errors unless `eval.json` exists and describes the same evaluation as `current`.
fn check_manifest(path: &Path, csv: &Path, current: &Manifest) -> Result<(), EvalError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(EvalError::MissingManifest {
                csv: csv.into(),
                manifest: path.into(),
            });
        }
        Err(source) => {
            return Err(EvalError::Io {
                path: path.into(),
                source,
            });
        }
    };
    let saved: Manifest = serde_json::from_str(&text).map_err(|source| EvalError::Json {
        path: path.into(),
        source,
    })?;
    match current.mismatch(&saved) {
        Some(what) => Err(EvalError::ConfigMismatch {
            path: path.into(),
            what,
        }),
        None => Ok(()),
    }
}

/// Errors on a row whose map, agents or seed disagree with the plan.
fn check_rows(rows: &[EpisodeRow], plan: &EvalPlan, csv: &Path) -> Result<(), EvalError> {
    for (i, r) in rows.iter().enumerate() {
        let reason = match plan.maps.get(r.map_index) {
            None => Some(format!("map index {} is out of range", r.map_index)),
            Some(m) if m.name != r.map => Some(format!("map {} should be {}", r.map, m.name)),
            Some(_) if r.agents != plan.agents => Some(format!("{} agents", r.agents)),
            Some(_) if r.seed != plan.episode_seed(r.map_index) => Some(format!(
                "seed {} should be {}",
                r.seed,
                plan.episode_seed(r.map_index)
            )),
            Some(_) => None,
        };
        if let Some(reason) = reason {
            return Err(EvalError::BadRow {
                path: csv.into(),
                line: i as u64 + 2,
                reason: format!("{reason}, which does not match {MANIFEST_JSON}"),
            });
        }
    }
    Ok(())
}

/// Loads (in parallel) the maps of pending episodes and checks that each has enough start
/// nodes, so bad arguments fail before any episode runs.
fn load_maps(
    plan: &EvalPlan,
    pending: &[(usize, usize)],
) -> Result<Vec<Option<MapFile>>, EvalError> {
    let needed: HashSet<usize> = pending.iter().map(|&(m, _)| m).collect();
    (0..plan.maps.len())
        .into_par_iter()
        .map(|m| {
            if !needed.contains(&m) {
                return Ok(None);
            }
            let map = plan.maps[m].load()?;
            Episode::new(map.clone(), &episode_config(plan, m))
                .map_err(|source| episode_error(plan, m, source))?;
            Ok(Some(map))
        })
        .collect()
}

fn episode_config(plan: &EvalPlan, map_index: usize) -> EpisodeConfig {
    EpisodeConfig {
        agents: plan.agents,
        seed: plan.episode_seed(map_index),
        max_steps: plan.max_steps,
        ..EpisodeConfig::default()
    }
}

fn episode_error(plan: &EvalPlan, m: usize, source: crate::EpisodeError) -> EvalError {
    EvalError::Episode {
        map: plan.maps[m].name.clone(),
        map_index: m,
        source,
    }
}

/// Runs method `k` on map `m`.
fn run_episode(plan: &EvalPlan, map: MapFile, m: usize, k: usize) -> Result<EpisodeRow, EvalError> {
    let method = &plan.methods[k];
    let config = episode_config(plan, m);
    let mut planner =
        planner_by_name(method, config.seed).ok_or_else(|| EvalError::UnknownMethod {
            name: method.clone(),
            known: PLANNER_NAMES.join(", "),
        })?;
    let metrics = Episode::new(map, &config)
        .map_err(|source| episode_error(plan, m, source))?
        .run(planner.as_mut());
    Ok(EpisodeRow {
        map: plan.maps[m].name.clone(),
        map_index: m,
        method: method.clone(),
        agents: plan.agents,
        seed: config.seed,
        metrics,
    })
}

fn progress_bar(len: usize, visible: bool) -> ProgressBar {
    let target = if visible {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(len as u64), target);
    let style = ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {pos}/{len} episodes, ETA {eta_precise}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), EvalError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|source| EvalError::Json {
        path: path.into(),
        source,
    })?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
