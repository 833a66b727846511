//! Resuming an evaluation folder: what its earlier results must agree with before a run adds to
//! them (`eval.json`, each row's map, agents and seed, each method's identity, the learned
//! methods' settings), and `--rerun`'s dropping of a method's rows (the old CSV kept as
//! `results.rerun-N.csv`). [`crate::EvalSession::open`] and its `finish` call these.

use std::collections::HashMap;
use std::path::Path;

use crate::atomic::write_atomic;
use crate::csv::{Columns, EpisodeRow, MethodIdentity, ResultsFile, to_csv};
use crate::error::EvalError;
use crate::files::{MANIFEST_JSON, RESULTS_CSV};
use crate::plan::{EvalPlan, Manifest};

/// Errors unless `eval.json` exists and describes the same evaluation as `current`; returns the
/// methods it lists (the order of the folder's table so far).
pub(crate) fn check_manifest(
    path: &Path,
    csv: &Path,
    current: &Manifest,
) -> Result<Manifest, EvalError> {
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
        None => Ok(saved),
    }
}

/// Checks that the folder's rows of every learned method of this run were made with the same
/// spec, model, sampler and sampling seed (methods in `rerun` excepted, their rows are
/// dropped); rows of a learned method with no entry (another harness, or no `eval.json`
/// entry) are refused too. The saved entries of the folder's other methods are kept in
/// `current`, so `eval.json` keeps describing every row.
pub(crate) fn check_learned(
    saved: &Manifest,
    current: &mut Manifest,
    rows: &[EpisodeRow],
    rerun: &[String],
    path: &Path,
) -> Result<(), EvalError> {
    for (name, entry) in &current.learned {
        if rerun.contains(name) || !rows.iter().any(|r| &r.method == name) {
            continue;
        }
        let what = match saved.learned.get(name) {
            Some(old) if old == entry => continue,
            Some(old) => format!(
                "{name} was {} (model sha256 {}..., {}, sampling seed {}), now {} (model \
                 sha256 {}..., {}, sampling seed {}); --rerun {name} or use another --out",
                old.spec,
                &old.model_sha256[..old.model_sha256.len().min(12)],
                old.sampler,
                old.sampling_seed,
                entry.spec,
                &entry.model_sha256[..entry.model_sha256.len().min(12)],
                entry.sampler,
                entry.sampling_seed
            ),
            None => format!(
                "the folder has rows of {name} but no record of how they were made (another \
                 harness or an older version); --rerun {name} or use another --out"
            ),
        };
        return Err(EvalError::ConfigMismatch {
            path: path.into(),
            what,
        });
    }
    for (name, entry) in &saved.learned {
        current
            .learned
            .entry(name.clone())
            .or_insert_with(|| entry.clone());
    }
    Ok(())
}

/// Keeps the results CSV of `out` as the first free `results.rerun-N.csv`, then rewrites it
/// without the rows of `methods`; returns what is left.
pub(crate) fn drop_rows(
    out: &Path,
    existing: &ResultsFile,
    methods: &[String],
    columns: Columns,
) -> Result<ResultsFile, EvalError> {
    let csv_path = out.join(RESULTS_CSV);
    let backup = (1..)
        .map(|n| out.join(format!("results.rerun-{n}.csv")))
        .find(|p| !p.exists())
        .expect("a free backup name");
    std::fs::copy(&csv_path, &backup).map_err(|source| EvalError::Io {
        path: backup.clone(),
        source,
    })?;
    let rows: Vec<EpisodeRow> = existing
        .rows
        .iter()
        .filter(|r| !methods.contains(&r.method))
        .cloned()
        .collect();
    let bytes = to_csv(&rows, columns).map_err(|source| EvalError::Csv {
        path: csv_path.clone(),
        source,
    })?;
    write_atomic(&csv_path, &bytes)?;
    Ok(ResultsFile {
        rows,
        valid_len: bytes.len() as u64,
        columns: Some(columns),
    })
}

/// The identity of each method's rows in `rows` (with the line of its first row), checking
/// that every row of a method has the same identity and, where `expected` gives this run's
/// identity of a method, that its rows have it.
pub(crate) fn check_identities(
    rows: &[EpisodeRow],
    expected: impl Fn(&str) -> Option<MethodIdentity>,
    csv: &Path,
) -> Result<HashMap<String, (MethodIdentity, Option<u64>)>, EvalError> {
    let mut ids: HashMap<String, (MethodIdentity, Option<u64>)> = HashMap::new();
    for (i, r) in rows.iter().enumerate() {
        let line = i as u64 + 2;
        let refuse = |reason: String| EvalError::BadRow {
            path: csv.into(),
            line,
            reason,
        };
        let m = &r.method;
        if let Some((first, first_line)) = ids.get(m) {
            if *first != r.identity {
                return Err(refuse(format!(
                    "{m} on map {} was made with {}, but line {} has {m} made with {first}; \
                     the folder mixes two versions of {m}: --rerun {m} or use another --out",
                    r.map,
                    r.identity,
                    first_line.unwrap_or(0)
                )));
            }
            continue;
        }
        if let Some(want) = expected(m).filter(|w| *w != r.identity) {
            return Err(refuse(format!(
                "{m} on map {} was made with {}; this run's {m} is {want}: --rerun {m} or \
                 use another --out",
                r.map, r.identity
            )));
        }
        ids.insert(m.clone(), (r.identity.clone(), Some(line)));
    }
    Ok(ids)
}

/// Errors on a row whose map, agents or seed disagree with the plan.
pub(crate) fn check_rows(
    rows: &[EpisodeRow],
    plan: &EvalPlan,
    csv: &Path,
) -> Result<(), EvalError> {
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
