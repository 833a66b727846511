//! An evaluation in progress: its plan, the finished rows of its folder, and the appender.
//!
//! [`EvalSession`] is what `pcdp eval` ([`crate::run_eval`]) and `pcdp-eval` (Python, through
//! `pcdp._core.Evaluation`) share: the same maps and seeds, the same resumable CSV, the same
//! statistics and tables. Classical planners run here; methods the caller runs (the diffusion
//! policies) are recorded from their finished episodes with [`EvalSession::record`].

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::{Mutex, PoisonError};

use pcdp_map::MapFile;

use crate::atomic::{write_atomic, write_json};
use crate::compare::compare;
use crate::csv::{Appender, Columns, EpisodeRow, MethodIdentity, read_results, to_csv};
use crate::error::EvalError;
use crate::files::{MANIFEST_JSON, RESULTS_CSV, SUMMARY_JSON, TABLE_MD};
use crate::plan::{EvalConfig, EvalPlan};
use crate::report::EvalReport;
use crate::resume::{check_identities, check_learned, check_manifest, check_rows, drop_rows};
use crate::stats::summarize;
use crate::table::{EvalSummary, markdown};
use pcdp_run::out_lock::{LOCK_FILE, OutputLock};
use pcdp_sim::episode::{Episode, EpisodeConfig, EpisodeError};
use pcdp_sim::physics::PhysicsConfig;
use pcdp_sim::planners::{is_planner, planner_by_name};

/// An open evaluation folder.
pub struct EvalSession {
    /// The resolved plan.
    pub plan: EvalPlan,
    done: Mutex<HashSet<(usize, String)>>,
    /// The methods of the folder's table before this run (its `eval.json`).
    earlier_methods: Vec<String>,
    /// Opened (and `eval.json` written) with the first recorded episode, so arguments that fail
    /// before any episode leave the folder untouched.
    appender: Mutex<Option<Appender>>,
    /// Bytes of the results CSV up to its last complete line.
    valid_len: u64,
    /// The columns of the folder's results CSV: this version's, or those of an older file
    /// (without the identity columns), which keeps its format.
    columns: Columns,
    /// The identity of each learned method of this run (see [`MethodIdentity`]).
    learned: BTreeMap<String, MethodIdentity>,
    /// The identity of each method's rows in the folder: from the CSV (with its line) or
    /// recorded by this session (no line). Empty for a file without the identity columns.
    identities: Mutex<HashMap<String, (MethodIdentity, Option<u64>)>>,
    reused: usize,
    ran: Mutex<usize>,
    /// The output folder's lock, held while the session lives (one writer per folder).
    _lock: OutputLock,
}

impl EvalSession {
    /// Resolves `config` and checks the folder's earlier results against it (`eval.json`);
    /// the results CSV is opened for appending with the first recorded episode.
    pub fn open(config: &EvalConfig) -> Result<Self, EvalError> {
        let plan = EvalPlan::resolve(config)?;
        let out = config.out.as_path();
        std::fs::create_dir_all(out).map_err(|source| EvalError::Io {
            path: out.into(),
            source,
        })?;
        let lock = OutputLock::acquire(out, LOCK_FILE)?;
        let csv_path = out.join(RESULTS_CSV);
        let manifest_path = out.join(MANIFEST_JSON);
        if let Some(m) = config.rerun.iter().find(|m| !plan.methods.contains(m)) {
            return Err(EvalError::RerunNotInMethods(m.clone()));
        }
        let mut existing = match read_results(&csv_path, plan.columns()) {
            Ok(e) => e,
            // A CSV of other arguments (e.g. another agent count) fails to parse: say why.
            Err(e) => {
                return Err(check_manifest(&manifest_path, &csv_path, &plan.manifest)
                    .err()
                    .unwrap_or(e));
            }
        };
        let learned: BTreeMap<String, MethodIdentity> = (config.learned.iter())
            .map(|(name, m)| {
                let id = MethodIdentity {
                    spec: m.spec.to_string(),
                    model_sha256: m.model_sha256.clone(),
                };
                (name.clone(), id)
            })
            .collect();
        let mut earlier_methods = Vec::new();
        let mut plan = plan;
        if !existing.rows.is_empty() {
            let saved = check_manifest(&manifest_path, &csv_path, &plan.manifest)?;
            check_learned(
                &saved,
                &mut plan.manifest,
                &existing.rows,
                &config.rerun,
                &manifest_path,
            )?;
            earlier_methods = saved.methods;
            check_rows(&existing.rows, &plan, &csv_path)?;
        }
        let columns = existing.columns.unwrap_or_else(|| plan.columns());
        let identities = if columns.identity {
            let expected = |m: &str| -> Option<MethodIdentity> {
                if config.rerun.iter().any(|r| r == m) || !plan.methods.iter().any(|p| p == m) {
                    None
                } else if let Some(id) = learned.get(m) {
                    Some(id.clone())
                } else if config.external_methods.iter().any(|e| e == m) {
                    None
                } else {
                    Some(MethodIdentity::default())
                }
            };
            check_identities(&existing.rows, expected, &csv_path)?
        } else {
            HashMap::new()
        };
        let mut identities = identities;
        if existing
            .rows
            .iter()
            .any(|r| config.rerun.contains(&r.method))
        {
            existing = drop_rows(out, &existing, &config.rerun, columns)?;
            identities.retain(|m, _| !config.rerun.contains(m));
        }
        let done: HashSet<(usize, String)> = existing
            .rows
            .iter()
            .map(|r| (r.map_index, r.method.clone()))
            .collect();
        let reused = plan
            .episodes()
            .filter(|&(m, k)| done.contains(&(m, plan.methods[k].clone())))
            .count();
        Ok(Self {
            _lock: lock,
            plan,
            done: Mutex::new(done),
            earlier_methods,
            appender: Mutex::new(None),
            valid_len: existing.valid_len,
            columns,
            learned,
            identities: Mutex::new(identities),
            reused,
            ran: Mutex::new(0),
        })
    }

    /// Episodes not finished yet, as (map index, method index), map-major.
    pub fn pending(&self) -> Vec<(usize, usize)> {
        let done = self.done.lock().unwrap_or_else(PoisonError::into_inner);
        self.plan
            .episodes()
            .filter(|&(m, k)| !done.contains(&(m, self.plan.methods[k].clone())))
            .collect()
    }

    /// The episode configuration of map `map_index` (the same for every method).
    pub fn episode_config(&self, map_index: usize) -> EpisodeConfig {
        EpisodeConfig {
            agents: self.plan.agents,
            seed: self.plan.episode_seed(map_index),
            max_steps: self.plan.max_steps,
            physics: self.plan.physics.then(PhysicsConfig::default),
            recovery: self.plan.recovery,
            ..EpisodeConfig::default()
        }
    }

    /// Loads map `map_index` and checks that its episode can start.
    pub fn load_map(&self, map_index: usize) -> Result<MapFile, EvalError> {
        let planned = self
            .plan
            .maps
            .get(map_index)
            .ok_or_else(|| EvalError::BadRecord {
                method: String::new(),
                map_index,
                reason: format!("the evaluation has {} maps", self.plan.maps.len()),
            })?;
        let map = planned.load()?;
        Episode::new(map.clone(), &self.episode_config(map_index))
            .map_err(|source| self.episode_error(map_index, source))?;
        Ok(map)
    }

    /// A new episode of map `map_index` (its map already loaded by [`Self::load_map`]).
    pub fn episode(&self, map: MapFile, map_index: usize) -> Result<Episode, EvalError> {
        Episode::new(map, &self.episode_config(map_index))
            .map_err(|source| self.episode_error(map_index, source))
    }

    /// Runs classical method `k` on map `m` and records it.
    pub fn run_classical(&self, map: MapFile, m: usize, k: usize) -> Result<EpisodeRow, EvalError> {
        let method = &self.plan.methods[k];
        let config = self.episode_config(m);
        let mut planner = planner_by_name(method, config.seed)
            .ok_or_else(|| EvalError::ExternalMethod(method.clone()))?;
        if !is_planner(method) {
            return Err(EvalError::ExternalMethod(method.clone()));
        }
        if let Some(reason) = pcdp_sim::planners::map_problem(method, &map) {
            return Err(EvalError::BadRecord {
                method: method.clone(),
                map_index: m,
                reason,
            });
        }
        let metrics = self.episode(map, m)?.run(planner.as_mut());
        self.record(m, method, metrics)
    }

    /// Runs learned method `k` on map `m` (its noise stream: the episode seed plus the
    /// sampling seed) and records it.
    pub fn run_learned(
        &self,
        map: MapFile,
        m: usize,
        k: usize,
        method: &pcdp_policy::ResolvedMethod,
        sampler: pcdp_policy::Sampler,
        sampling_seed: u64,
    ) -> Result<EpisodeRow, EvalError> {
        let name = &self.plan.methods[k];
        let seed = self.plan.episode_seed(m).wrapping_add(sampling_seed);
        let metrics = pcdp_policy::run_episode(self.episode(map, m)?, method, sampler, seed)
            .map_err(|e| EvalError::BadRecord {
                method: name.clone(),
                map_index: m,
                reason: e.to_string(),
            })?;
        self.record(m, name, metrics)
    }

    /// Records the finished episode of `method` on map `map_index` (appended and flushed); a
    /// learned method's row gets the run's spec and model hash, a classical planner's none, an
    /// external method's none (see [`Self::record_as`]).
    pub fn record(
        &self,
        map_index: usize,
        method: &str,
        metrics: pcdp_sim::EpisodeMetrics,
    ) -> Result<EpisodeRow, EvalError> {
        self.record_as(map_index, method, metrics, None)
    }

    /// [`Self::record`] with the identity the caller knows: for an external method its spec
    /// and model hash (`None`: none); for a learned or classical method it must be the run's.
    /// Every row of a method in the folder has one identity: an episode whose identity differs
    /// from the folder's earlier rows of its method is refused.
    pub fn record_as(
        &self,
        map_index: usize,
        method: &str,
        metrics: pcdp_sim::EpisodeMetrics,
        identity: Option<MethodIdentity>,
    ) -> Result<EpisodeRow, EvalError> {
        let bad = |reason: String| EvalError::BadRecord {
            method: method.into(),
            map_index,
            reason,
        };
        let map = self
            .check_episode(map_index, method, &metrics)
            .map_err(&bad)?;
        if let Some(id) = &identity {
            id.check().map_err(&bad)?;
        }
        let identity = self.resolve_identity(method, identity).map_err(&bad)?;
        self.check_folder_identity(method, &identity)
            .map_err(&bad)?;
        let key = (map_index, method.to_string());
        if !self
            .done
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(key)
        {
            return Err(bad("already recorded".into()));
        }
        let row = EpisodeRow {
            map,
            map_index,
            method: method.into(),
            identity,
            agents: self.plan.agents,
            seed: self.plan.episode_seed(map_index),
            metrics,
        };
        self.append_row(&row)?;
        *self.ran.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        Ok(row)
    }

    /// Whether an episode fits the evaluation: its map and method are in the plan, it ran
    /// under the plan's physics and stall recovery, with the plan's agents; returns the map's
    /// name, or why not.
    fn check_episode(
        &self,
        map_index: usize,
        method: &str,
        metrics: &pcdp_sim::EpisodeMetrics,
    ) -> Result<String, String> {
        let planned = self
            .plan
            .maps
            .get(map_index)
            .ok_or_else(|| format!("the evaluation has {} maps", self.plan.maps.len()))?;
        if !self.plan.methods.iter().any(|m| m == method) {
            return Err("the method is not in the evaluation".into());
        }
        if metrics.physics.is_some() != self.plan.physics {
            return Err(if self.plan.physics {
                "the evaluation runs under physics, the episode did not".into()
            } else {
                "the episode ran under physics, the evaluation does not".into()
            });
        }
        if metrics.recovery_steps.is_some() != self.plan.recovery.is_some() {
            return Err(if self.plan.recovery.is_some() {
                "the evaluation runs with stall recovery, the episode did not".into()
            } else {
                "the episode ran with stall recovery, the evaluation does not".into()
            });
        }
        if metrics.travel_m.len() != self.plan.agents {
            return Err(format!(
                "{} agents, the evaluation has {}",
                metrics.travel_m.len(),
                self.plan.agents
            ));
        }
        Ok(planned.name.clone())
    }

    /// The identity an episode of `method` is recorded with: the caller's `given` one (which
    /// for a learned or classical method must be the run's), else the run's (none for an
    /// external method); or why not.
    fn resolve_identity(
        &self,
        method: &str,
        given: Option<MethodIdentity>,
    ) -> Result<MethodIdentity, String> {
        let classical = is_planner(method) && planner_by_name(method, 0).is_some();
        let external = !(classical || self.learned.contains_key(method));
        let run_identity = self.learned.get(method).cloned().unwrap_or_default();
        Ok(match given {
            Some(given) if !external && given != run_identity => {
                return Err(format!(
                    "the episode was made with {given}; this run's {method} is {run_identity}"
                ));
            }
            Some(given) => given,
            None if external => MethodIdentity::default(),
            None => run_identity,
        })
    }

    /// Refuses an identity of `method` other than the one of the folder's earlier rows of it
    /// (when the results carry identities); the first one seen becomes the method's.
    fn check_folder_identity(&self, method: &str, identity: &MethodIdentity) -> Result<(), String> {
        if !self.columns.identity {
            return Ok(());
        }
        let mut ids = self
            .identities
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        match ids.get(method) {
            Some((folder, line)) if folder != identity => {
                let csv = self.plan.out.join(RESULTS_CSV);
                let at = line.map_or_else(
                    || "an earlier episode of this run".to_string(),
                    |l| format!("{}, line {l},", csv.display()),
                );
                return Err(format!(
                    "{at} has {method} made with {folder}; this episode was made with \
                     {identity}"
                ));
            }
            Some(_) => {}
            None => {
                ids.insert(method.to_string(), (identity.clone(), None));
            }
        }
        Ok(())
    }

    /// Appends `row` to the results, opening them (and writing the manifest) first if this
    /// session has not yet.
    fn append_row(&self, row: &EpisodeRow) -> Result<(), EvalError> {
        let mut appender = self.appender.lock().unwrap_or_else(PoisonError::into_inner);
        if appender.is_none() {
            let out = &self.plan.out;
            write_json(&out.join(MANIFEST_JSON), &self.plan.manifest)?;
            *appender = Some(Appender::open(
                &out.join(RESULTS_CSV),
                self.valid_len,
                self.columns,
            )?);
        }
        appender.as_mut().expect("opened above").append(row)?;
        Ok(())
    }

    /// Rewrites the CSV sorted by (map index, method) and writes `table.md` and `summary.json`
    /// over every recorded episode of the folder, one row per method ([`table_methods`]).
    pub fn finish(self) -> Result<EvalReport, EvalError> {
        let out = self.plan.out.clone();
        drop(self.appender);
        let mut plan = self.plan;
        let csv_path = out.join(RESULTS_CSV);
        let file = read_results(&csv_path, plan.columns())?;
        let columns = file.columns.unwrap_or(self.columns);
        let mut all = file.rows;
        check_rows(&all, &plan, &csv_path)?;
        let mut seen = HashSet::new();
        all.retain(|r| seen.insert((r.map_index, r.method.clone())));
        all.sort_by(|a, b| (a.map_index, &a.method).cmp(&(b.map_index, &b.method)));
        plan.methods = table_methods(&plan.methods, &self.earlier_methods, &all);
        plan.manifest.methods = plan.methods.clone();
        write_json(&out.join(MANIFEST_JSON), &plan.manifest)?;
        let csv_bytes = to_csv(&all, columns).map_err(|source| EvalError::Csv {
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
            ran: self
                .ran
                .into_inner()
                .unwrap_or_else(PoisonError::into_inner),
            reused: self.reused,
            out,
        })
    }

    fn episode_error(&self, m: usize, source: EpisodeError) -> EvalError {
        EvalError::Episode {
            map: self.plan.maps[m].name.clone(),
            map_index: m,
            source,
        }
    }
}

/// The rows of a folder's table: every method with results in `rows`, in the order of
/// `invoked` (this run's methods) when it names them all, else in the `earlier` order of the
/// folder's table with this run's new methods after them (and any other method by name).
pub fn table_methods(invoked: &[String], earlier: &[String], rows: &[EpisodeRow]) -> Vec<String> {
    let mut with_rows: Vec<&String> = rows.iter().map(|r| &r.method).collect();
    with_rows.sort();
    with_rows.dedup();
    if with_rows.iter().all(|m| invoked.contains(m)) {
        return invoked.to_vec();
    }
    let mut order: Vec<String> = Vec::new();
    let known = earlier
        .iter()
        .chain(invoked)
        .chain(with_rows.iter().copied());
    for m in known {
        let listed = invoked.contains(m) || with_rows.contains(&m);
        if listed && !order.contains(m) {
            order.push(m.clone());
        }
    }
    order
}
