//! The parallel generation driver: workers run episodes, one writer thread writes them.
//!
//! Worker threads (rayon, all cores by default) take the episodes to run in index order from a
//! shared counter, run them whole and send them, encoded, through a bounded channel to a single
//! writer thread ([`DemoWriter`]), which writes them in index order (holding the few that finish
//! early): the same plan gives the same files, byte for byte, on any thread count. With
//! `resume`, the folder's files are scanned first (cut `.partial` files up to their last
//! complete episode), every episode found is checked against the plan, cut files are rewritten
//! as closed files, and only the missing indices of the shard are run.

use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use rayon::prelude::*;

use crate::DemoError;
use crate::config::{GenerateConfig, Labels, PLAN_MOVES};
use crate::plan::{EpisodePlan, EpisodeSpec};
use crate::reader::{Detail, Filter, demo_files, read_file};
use crate::resume::{
    check_against_plan, check_settings, remove_leftovers, repair_partial, run_metadata,
};
use crate::schema::{EpisodeHeader, MapRef, StepObservation, StepRecord};
use crate::stats::DatasetStats;
use crate::writer::{DemoWriter, EncodedEpisode, PARTIAL_SUFFIX};
use pcdp_graph::{Lattice, LatticeId};
use pcdp_run::Progress;
use pcdp_run::out_lock::OutputLock;
use pcdp_sim::planners::Planner;
use pcdp_sim::{Episode, EpisodeConfig, StartRule};

/// What a generation run did.
#[derive(Clone, Debug)]
pub struct GenerateReport {
    /// Episodes run now.
    pub generated: u64,
    /// Episodes of the shard found already done (resume).
    pub already_done: u64,
    /// Cut files rewritten as closed files (resume).
    pub repaired: Vec<PathBuf>,
    /// Files written and closed by this run.
    pub files: Vec<PathBuf>,
    /// Every episode of the shard now in the folder.
    pub stats: DatasetStats,
    /// Episodes run now, with the bytes of the files written now.
    pub new_stats: DatasetStats,
    /// Wall time in seconds.
    pub wall_s: f64,
}

impl GenerateReport {
    /// Episodes run per second.
    pub fn episodes_per_s(&self) -> f64 {
        self.generated as f64 / self.wall_s.max(1e-9)
    }
}

/// Runs (or resumes) a generation.
pub fn generate(config: &GenerateConfig) -> Result<GenerateReport, DemoError> {
    let started = Instant::now();
    check_request(config)?;
    let plan = config.plan();
    std::fs::create_dir_all(&config.out).map_err(|e| DemoError::io(&config.out, e))?;
    let prefix = format!("shard{}of{}", config.shard.index, config.shard.count);
    // One writer per shard and folder (the shards of one run may share the folder).
    let _lock = OutputLock::acquire(&config.out, &format!(".pcdp-{prefix}.lock"))?;
    let existing = demo_files(&config.out)?;
    if !config.resume && !existing.is_empty() {
        return Err(DemoError::OutputNotEmpty {
            path: config.out.clone(),
        });
    }
    // Every map is checked before the first episode; its fingerprint goes into the files.
    let map_set = config.maps.check(&episode_config(config, 0))?;
    let metadata = run_metadata(config, &plan, &map_set);
    let mut found = if config.resume {
        resume_scan(config, &plan, &prefix, &metadata)?
    } else {
        Found::default()
    };
    let todo: Vec<u64> = (0..plan.len())
        .filter(|&i| config.shard.holds(i) && !found.done.contains(&i))
        .collect();
    let already_done = found.done.len() as u64;

    let bar = config.progress.clone();
    bar.begin(todo.len() as u64);

    let writer = DemoWriter::new(&config.out, &prefix, config.rotate_bytes, metadata)?;
    let (tx, rx) = mpsc::sync_channel::<(usize, EncodedEpisode)>(16);
    let writer_thread = spawn_writer(writer, rx, bar.clone());
    let work = run_workers(config, &plan, &todo, tx);
    let (written_files, written) = writer_thread.join().expect("the writer thread panicked");
    bar.end();
    let files = written_files?;
    work?;

    let classes: Vec<String> = (config.classes.names().into_iter())
        .map(String::from)
        .collect();
    let mut new_stats = DatasetStats::from_headers(&written, &classes);
    new_stats.bytes = Some(
        files
            .iter()
            .map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0))
            .sum(),
    );
    let generated = written.len() as u64;
    found.headers.extend(written);
    found.headers.sort_by_key(|h| h.index);
    Ok(GenerateReport {
        generated,
        already_done,
        repaired: found.repaired,
        files,
        stats: DatasetStats::from_headers(&found.headers, &classes),
        new_stats,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Refuses a generation without a planner, an agent or a map, with an unknown planner class,
/// or with sizes beyond the bounds.
fn check_request(config: &GenerateConfig) -> Result<(), DemoError> {
    if config.planners.is_empty() || config.agents == 0 || config.maps.is_empty() {
        return Err(DemoError::Config(
            "need at least one planner, one agent and one map".into(),
        ));
    }
    let known = config.classes.names().len();
    if let Some(&c) = config.planners.iter().find(|&&c| usize::from(c) >= known) {
        return Err(DemoError::Config(format!("no planner class has id {c}")));
    }
    config.check_sizes()
}

/// What a resume found in the output folder.
#[derive(Default)]
struct Found {
    /// The indices of the shard's episodes already done.
    done: HashSet<u64>,
    /// Their headers.
    headers: Vec<EpisodeHeader>,
    /// This shard's cut files, rewritten as closed files.
    repaired: Vec<PathBuf>,
}

/// Scans the folder's files for a resume: removes this shard's leftovers, checks every file's
/// settings and every episode against the plan, rewrites this shard's cut files, and collects
/// the shard's episodes already done.
fn resume_scan(
    config: &GenerateConfig,
    plan: &EpisodePlan,
    prefix: &str,
    metadata: &BTreeMap<String, String>,
) -> Result<Found, DemoError> {
    let mut out = Found::default();
    remove_leftovers(&config.out, prefix)?;
    for path in demo_files(&config.out)? {
        // Only this shard's cut files are rewritten: another shard may still be writing
        // its own into a shared folder.
        let own = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(&format!("{prefix}-")));
        let Some((report, found)) = scan_file(&path, own)? else {
            continue;
        };
        check_settings(&path, &report.metadata, metadata)?;
        for h in &found {
            check_against_plan(&path, h, plan, config)?;
        }
        if own
            && path.to_string_lossy().ends_with(PARTIAL_SUFFIX)
            && repair_partial(&path, &report.metadata)?
        {
            out.repaired.push(path.clone());
        }
        for h in found {
            if config.shard.holds(h.index) && h.index < plan.len() && out.done.insert(h.index) {
                out.headers.push(h);
            }
        }
    }
    Ok(out)
}

/// A file of the folder and its episodes' headers; None for another shard's file that is gone
/// since the folder was listed (that shard closed its `.partial` by renaming it, or repaired
/// it: its episodes are in the file it became, and none of them is this shard's).
fn scan_file(
    path: &std::path::Path,
    own: bool,
) -> Result<Option<(crate::reader::FileReport, Vec<EpisodeHeader>)>, DemoError> {
    let mut found = Vec::new();
    match read_file(path, Detail::Actions, &Filter::default(), |e| {
        found.push(e.header)
    }) {
        Err(DemoError::Io { error, .. })
            if !own && error.kind() == std::io::ErrorKind::NotFound =>
        {
            Ok(None)
        }
        report => Ok(Some((report?, found))),
    }
}

/// What the writer thread returns: the files written and closed (or the first error), and the
/// headers of the episodes written.
type Written = (Result<Vec<PathBuf>, DemoError>, Vec<EpisodeHeader>);

/// Starts the writer thread: the episodes of `rx` (position in the run's to-do list, episode)
/// are written in position order, each one advancing `bar`, until the channel closes.
fn spawn_writer(
    mut writer: DemoWriter,
    rx: mpsc::Receiver<(usize, EncodedEpisode)>,
    bar: Progress,
) -> std::thread::JoinHandle<Written> {
    std::thread::spawn(move || {
        let mut written = Vec::new();
        let result = (|| {
            // Episodes arrive in completion order; position `next` of `todo` is written next.
            let mut early = BTreeMap::new();
            let mut next = 0;
            for (position, episode) in rx {
                early.insert(position, episode);
                while let Some(episode) = early.remove(&next) {
                    writer.write(&episode)?;
                    written.push(episode.header);
                    bar.advance(1);
                    next += 1;
                }
            }
            writer.finish()
        })();
        (result, written)
    })
}

/// Runs the episodes `todo` of `plan` on the worker threads, taken in order from a shared
/// counter, and sends each one, encoded, to the writer through `tx`; the first failure stops
/// the workers.
fn run_workers(
    config: &GenerateConfig,
    plan: &EpisodePlan,
    todo: &[u64],
    tx: mpsc::SyncSender<(usize, EncodedEpisode)>,
) -> Result<(), DemoError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(config.threads.unwrap_or(0))
        .build()
        .map_err(|e| DemoError::Config(format!("cannot start worker threads: {e}")))?;
    let taken = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    pool.install(|| {
        (0..rayon::current_num_threads())
            .into_par_iter()
            .try_for_each_with(tx, |tx, _| {
                while !failed.load(Ordering::Relaxed) {
                    let position = taken.fetch_add(1, Ordering::Relaxed);
                    let Some(&i) = todo.get(position) else {
                        break;
                    };
                    let sent = run_episode(&plan.spec(i), config).and_then(|episode| {
                        tx.send((position, episode))
                            .map_err(|_| DemoError::WriterGone)
                    });
                    if sent.is_err() {
                        failed.store(true, Ordering::Relaxed);
                        return sent;
                    }
                }
                Ok(())
            })
    })
}

/// Runs one planned episode and encodes it.
pub fn run_episode(
    spec: &EpisodeSpec,
    config: &GenerateConfig,
) -> Result<EncodedEpisode, DemoError> {
    let (map, map_ref) = config.maps.load(spec.map)?;
    let name = config.classes.name(spec.planner);
    if let Some(problem) = pcdp_sim::planners::map_problem(name, &map) {
        return Err(DemoError::Map {
            path: format!("{map_ref:?}").into(),
            problem,
        });
    }
    let mut planner = (config.classes.planner(spec.planner, spec.seed)).map_err(|message| {
        DemoError::Planner {
            index: spec.index,
            message,
        }
    })?;
    let mut ep = Episode::new(map, &episode_config(config, spec.seed)).map_err(|error| {
        DemoError::Episode {
            index: spec.index,
            error,
        }
    })?;
    let id = EpisodeId {
        index: spec.index,
        seed: spec.seed,
        map: map_ref,
        planner: spec.planner,
    };
    let encoded = record_episode(&mut ep, planner.as_mut(), id, config.labels);
    match planner.take_error() {
        Some(message) => Err(DemoError::Planner {
            index: spec.index,
            message,
        }),
        None => Ok(encoded),
    }
}

/// What names a recorded episode in its header.
#[derive(Clone, Debug)]
pub struct EpisodeId {
    /// Global episode index.
    pub index: u64,
    /// Episode seed.
    pub seed: u64,
    /// The map.
    pub map: MapRef,
    /// Planner class id of the demonstrator.
    pub planner: u8,
}

/// Drives `ep` with `planner` from its current state to its end, recording every agent's
/// observation and move, and encodes the recording as one episode.
///
/// Steps are numbered from the state the recording starts in, so an episode taken over in the
/// middle (a state a learned policy reached, DAgger) reads back as an episode of its own: its
/// start cells are the agents' cells then, its step limit the steps left, its travel the
/// recording's. With [`Labels::Plan`] every step also records the planner's own continuation
/// ([`planned_moves`]).
pub fn record_episode(
    ep: &mut Episode,
    planner: &mut dyn Planner,
    id: EpisodeId,
    labels: Labels,
) -> EncodedEpisode {
    let lattice = *ep.world.graph.lattice();
    let cell = |node| {
        let c = lattice.cell(node);
        [c.x, c.y]
    };
    let start_cells: Vec<[i32; 2]> = ep.agents.iter().map(|&node| cell(node)).collect();
    let start_step = ep.steps();
    let start_travel = ep.travel_m().to_vec();
    let mut steps = Vec::new();
    while !ep.finished() {
        let t = (ep.steps() - start_step) as u32;
        let first = steps.len();
        for a in 0..ep.agents.len() {
            let o = ep.observe(a);
            steps.push(StepRecord {
                episode: id.index,
                t,
                agent: a as u16,
                planner: id.planner,
                action: [0, 0],
                plan: None,
                cell: cell(ep.agents[a]),
                nodes: o.features.len() as u32,
                observation: Some(StepObservation {
                    features: o.features,
                    edges: o.edges,
                    current: o.current,
                }),
            });
        }
        let before = (labels == Labels::Plan).then(|| ep.clone());
        let from = ep.step(planner);
        for (a, s) in steps[first..].iter_mut().enumerate() {
            s.action = lattice_move(&lattice, from[a], ep.agents[a]);
        }
        if let Some(before) = before {
            let plans = planned_moves(before, &ep.agents, planner);
            for (s, plan) in steps[first..].iter_mut().zip(plans) {
                s.plan = Some(plan);
            }
        }
    }
    let m = ep.metrics();
    let header = EpisodeHeader {
        index: id.index,
        seed: id.seed,
        map: id.map,
        planner: id.planner,
        start_cells,
        step_limit: (ep.max_steps() - start_step) as u32,
        success: m.success,
        steps: (m.steps - start_step) as u32,
        explored_rate: m.explored_rate,
        travel_m: m
            .travel_m
            .iter()
            .zip(&start_travel)
            .map(|(end, start)| end - start)
            .collect(),
    };
    EncodedEpisode::new(header, &steps)
}

/// Every agent's next [`PLAN_MOVES`] lattice moves under `planner` after the move to `arrived`,
/// planned on the belief of `before` (the episode before that move) without sensing on the way:
/// the demonstrator's plan as the step's observation allows it. `planner` is the state that
/// made the move; a clone of it plans the rest. A plan stops where it explores the belief to
/// its end (no reachable node with utility left) or at the step limit.
pub fn planned_moves(
    before: Episode,
    arrived: &[LatticeId],
    planner: &dyn Planner,
) -> Vec<Vec<[i8; 2]>> {
    let lattice = *before.world.graph.lattice();
    let mut sim = before.without_sensing();
    let mut planner = dyn_clone::clone_box(planner);
    sim.execute(arrived);
    let mut plans = vec![Vec::with_capacity(PLAN_MOVES); arrived.len()];
    while plans[0].len() < PLAN_MOVES && !sim.finished() {
        let from = sim.step(planner.as_mut());
        for (plan, (&f, &to)) in plans.iter_mut().zip(from.iter().zip(&sim.agents)) {
            plan.push(lattice_move(&lattice, f, to));
        }
    }
    plans
}

/// The recorded action of a hop from lattice point `from` to `to`: `(di, dj)` in lattice units.
pub fn lattice_move(lattice: &Lattice, from: LatticeId, to: LatticeId) -> [i8; 2] {
    let ((i0, j0), (i1, j1)) = (lattice.ij(from), lattice.ij(to));
    [(i1 - i0) as i8, (j1 - j0) as i8]
}

/// The episode settings of a run, with episode seed `seed`.
fn episode_config(config: &GenerateConfig, seed: u64) -> EpisodeConfig {
    EpisodeConfig {
        agents: config.agents,
        seed,
        max_steps: config.max_steps,
        start: if config.agents == 1 {
            StartRule::RandomNode
        } else {
            StartRule::NearStart
        },
        ..EpisodeConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_shards_file_gone_since_the_listing_is_skipped_and_an_own_one_is_an_error() {
        let dir = std::env::temp_dir().join(format!("pcdp-scan-{}", std::process::id()));
        let gone = dir.join("shard2of2-part0000.mcap.partial");
        assert!(scan_file(&gone, false).expect("skipped").is_none());
        let err = scan_file(&gone, true).expect_err("own file missing");
        assert!(
            err.to_string().contains("shard2of2-part0000.mcap.partial"),
            "{err}"
        );
    }
}
