//! Learned methods in the episode loop: at every decision the agents' frames are sampled into
//! candidates ([`crate::Policy`]), a classical plan is added where the method says so, and the
//! team selects and moves (`pcdp_sim::Episode::step_with_candidates`). Everything but the
//! timing metrics depends only on the episode, the method and the sampling seed.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use pcdp_rerank::Selector;
use pcdp_sim::frames::{Frame, FrameHistory};
use pcdp_sim::moves::Offset;
use pcdp_sim::planners::{Planner, planner_by_name};
use pcdp_sim::selection::SelectionConfig;
use pcdp_sim::{Episode, EpisodeMetrics};

use crate::encoder::FrameInput;
use crate::error::PolicyError;
use crate::method::{LearnedMethod, Proposer, Selection};
use crate::noise::SeededNoise;
use crate::policy::{Network, Policy};

/// The models index: `index.json` of a models folder, a list of `{name, file, ...}`.
pub const MODELS_INDEX: &str = "index.json";

/// The models folder: `$PCDP_MODELS`, else `./models`, else the `models` folder two levels
/// above the running executable (a repository's `target/release/pcdp`).
pub fn models_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("PCDP_MODELS") {
        return PathBuf::from(d);
    }
    let here = PathBuf::from("models");
    if here.join(MODELS_INDEX).is_file() {
        return here;
    }
    std::env::current_exe()
        .ok()
        .and_then(|e| Some(e.parent()?.parent()?.parent()?.join("models")))
        .filter(|d| d.join(MODELS_INDEX).is_file())
        .unwrap_or(here)
}

/// The checkpoint file of `model`: a path ending in `.safetensors`, or a name of the models
/// index of `dir`.
pub fn model_file(model: &str, dir: &Path) -> Result<PathBuf, PolicyError> {
    if model.ends_with(".safetensors") {
        return Ok(PathBuf::from(model));
    }
    let index = dir.join(MODELS_INDEX);
    let text = std::fs::read_to_string(&index).map_err(|e| {
        PolicyError::checkpoint(&index, format!("cannot read the models index ({e})"))
    })?;
    #[derive(serde::Deserialize)]
    struct Entry {
        name: String,
        file: String,
    }
    let entries: Vec<Entry> = serde_json::from_str(&text)
        .map_err(|e| PolicyError::checkpoint(&index, format!("not a models index ({e})")))?;
    match entries.iter().find(|e| e.name == model) {
        Some(e) if !e.file.contains("..") && !Path::new(&e.file).is_absolute() => {
            Ok(dir.join(&e.file))
        }
        Some(e) => Err(PolicyError::checkpoint(
            &index,
            format!("model file {:?} leaves the folder", e.file),
        )),
        None => Err(PolicyError::Invalid(format!(
            "unknown model {model:?}; {} names {}",
            index.display(),
            entries
                .iter()
                .map(|e| e.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// Loaded networks and their hashes by file.
type ModelCache = std::collections::HashMap<PathBuf, (Arc<Network>, String)>;

/// The learned methods among `names` (presets, planners or specs), parsed once and with their
/// models loaded, each model file once however many methods use it; planners are skipped.
pub fn resolve_methods(
    names: &[String],
    dir: &Path,
) -> Result<Vec<(String, ResolvedMethod)>, PolicyError> {
    let mut cache = ModelCache::new();
    let mut out = Vec::new();
    for name in names {
        if let crate::Method::Learned(spec) = crate::Method::parse(name)? {
            let method = ResolvedMethod::resolve_with(spec, dir, &mut cache)
                .map_err(|e| PolicyError::Invalid(format!("method {name}: {e}")))?;
            out.push((name.clone(), method));
        }
    }
    Ok(out)
}

/// A learned method ready to run: its spec, network and the network file's SHA-256.
#[derive(Clone)]
pub struct ResolvedMethod {
    /// The spec.
    pub spec: LearnedMethod,
    /// The network (shared by every episode).
    pub network: Arc<Network>,
    /// Hex SHA-256 of the checkpoint's bytes as loaded.
    pub model_sha256: String,
}

impl std::fmt::Debug for ResolvedMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ResolvedMethod")
            .field("spec", &self.spec.to_string())
            .field("model", &self.network.path)
            .field("model_sha256", &self.model_sha256)
            .finish()
    }
}

impl ResolvedMethod {
    /// Loads the model of `spec` (from `dir`'s index or its path) and checks that the spec
    /// fits it (planner ids need a planner-conditioned model; so does guidance).
    pub fn resolve(spec: LearnedMethod, dir: &Path) -> Result<Self, PolicyError> {
        Self::resolve_with(spec, dir, &mut ModelCache::new())
    }

    /// [`Self::resolve`] with the models already loaded in `cache` (each file read once).
    fn resolve_with(
        spec: LearnedMethod,
        dir: &Path,
        cache: &mut ModelCache,
    ) -> Result<Self, PolicyError> {
        let path = model_file(&spec.model, dir)?;
        let (network, model_sha256) = match cache.get(&path) {
            Some(loaded) => loaded.clone(),
            None => {
                // One read: the hash is of the very bytes the network is built from, so a file
                // replaced while a run starts cannot give rows of one model under the hash of
                // another.
                let bytes = crate::checkpoint::read_file(&path)?;
                let ck = crate::checkpoint::Checkpoint::parse(&path, &bytes)?;
                let loaded = (Arc::new(Network::from_checkpoint(ck)?), sha256_hex(&bytes));
                cache.insert(path.clone(), loaded.clone());
                loaded
            }
        };
        let c = &network.config;
        if matches!(spec.proposer, Proposer::PerPlanner(_) | Proposer::Null(_))
            && !c.condition_on_planner
        {
            return Err(PolicyError::checkpoint(
                &path,
                format!("not planner-conditioned, but {spec} proposes by planner id"),
            ));
        }
        Ok(Self {
            spec,
            network,
            model_sha256,
        })
    }

    /// The planner ids of every agent's candidates.
    fn ids(&self, agents: usize) -> Vec<Vec<usize>> {
        let c = &self.network.config;
        let row: Vec<usize> = match self.spec.proposer {
            Proposer::PerPlanner(n) => (0..n).flat_map(|_| 0..c.planners.len()).collect(),
            Proposer::Null(k) | Proposer::Samples(k) => vec![c.null_id(); k],
        };
        vec![row; agents]
    }

    /// The selection configuration of the spec.
    pub fn selection(&self) -> SelectionConfig {
        let mut config = SelectionConfig::with_score(self.spec.score);
        config.selector = match self.spec.selection {
            Selection::Independent => Selector::Independent,
            Selection::Joint => Selector::Exhaustive,
        };
        if let Some(w) = self.spec.travel {
            config.weights.travel = w;
        }
        config
    }
}

/// A learned method driving one episode, decision by decision: its policy (with the frame
/// cache), noise stream, frame history and kept classical planner.
pub struct LearnedDriver {
    method: ResolvedMethod,
    policy: Policy,
    noise: SeededNoise,
    history: FrameHistory,
    extra: Option<Box<dyn Planner>>,
    config: SelectionConfig,
    ids: Vec<Vec<usize>>,
}

impl LearnedDriver {
    /// A driver of `method` for an episode of `agents` agents, sampling with `sampler` from
    /// the noise stream of `sampling_seed`.
    pub fn new(
        method: &ResolvedMethod,
        agents: usize,
        sampler: crate::Sampler,
        sampling_seed: u64,
    ) -> Result<Self, PolicyError> {
        let extra = match &method.spec.extra {
            Some(name) => Some(
                planner_by_name(name, sampling_seed)
                    .ok_or_else(|| PolicyError::Invalid(format!("unknown planner {name:?}")))?,
            ),
            None => None,
        };
        let config = method.selection();
        config
            .weights
            .validate()
            .map_err(|e| PolicyError::Invalid(e.to_string()))?;
        Ok(Self {
            policy: Policy::new(method.network.clone(), sampler),
            noise: SeededNoise::new(sampling_seed),
            history: FrameHistory::new(),
            extra,
            config,
            ids: method.ids(agents),
            method: method.clone(),
        })
    }

    /// One decision of `ep`: sample, add the classical plan, select and move. Returns every
    /// agent's candidates and the chosen index per agent.
    #[allow(clippy::type_complexity)]
    pub fn step(
        &mut self,
        ep: &mut Episode,
    ) -> Result<(Vec<Vec<Vec<Offset>>>, Vec<usize>), PolicyError> {
        if let Some(problem) = (self.method.spec.extra.as_deref())
            .and_then(|p| pcdp_sim::planners::map_problem(p, &ep.world.map))
        {
            return Err(PolicyError::Invalid(problem));
        }
        let t = Instant::now();
        let frames = live_frames(ep, &mut self.history);
        let actions = self.policy.sample_actions(
            &frames,
            &self.ids,
            self.method.spec.guidance,
            &mut self.noise,
        )?;
        let mut candidates = actions.all_offsets();
        ep.add_plan_time(t.elapsed().as_secs_f64());
        if let Some(planner) = self.extra.as_mut() {
            let horizon = self.method.network.config.pred_horizon - crate::config::CURRENT_STEP;
            for (list, plan) in candidates
                .iter_mut()
                .zip(planner_plan(ep, planner, horizon))
            {
                list.push(plan);
            }
        }
        let chosen = ep
            .step_with_candidates(&candidates, &self.config)
            .map_err(|e| PolicyError::Invalid(e.to_string()))?;
        Ok((candidates, chosen))
    }
}

/// Every agent's frames `[previous, current]` at the episode's current step, the previous one
/// kept by `history` from the last call (the rule of `pcdp_sim::frames::FrameHistory`).
pub fn live_frames(ep: &Episode, history: &mut FrameHistory) -> Vec<[FrameInput; 2]> {
    let now = (0..ep.agents.len()).map(|a| ep.observe(a)).collect();
    let [prev, now] = history.frames(ep.steps(), now);
    prev.iter()
        .zip(now)
        .map(|(p, n)| {
            [
                FrameInput::from_frame(&Frame::from(p)),
                FrameInput::from_frame(&Frame::from(n)),
            ]
        })
        .collect()
}

/// Runs `ep` to its end with `method`, sampling with `sampler` from the noise stream of
/// `sampling_seed`; returns its metrics. Sampling time counts as planning time.
pub fn run_episode(
    mut ep: Episode,
    method: &ResolvedMethod,
    sampler: crate::Sampler,
    sampling_seed: u64,
) -> Result<EpisodeMetrics, PolicyError> {
    let mut driver = LearnedDriver::new(method, ep.agents.len(), sampler, sampling_seed)?;
    while !ep.finished() {
        driver.step(&mut ep)?;
    }
    Ok(ep.metrics())
}

/// The offsets `[agent][step]` that `planner` would move every agent by in the next `steps`
/// decisions (staying once the episode would be finished): its first move on `ep` (the kept
/// planner, whose state carries across decisions), the rest rolled out on a copy of the
/// episode with a copy of the planner; the roll-out's time counts as `ep`'s planning time.
pub fn planner_plan(
    ep: &mut Episode,
    planner: &mut Box<dyn Planner>,
    steps: usize,
) -> Vec<Vec<Offset>> {
    let agents = ep.agents.len();
    let mut plan = vec![vec![(0, 0); steps]; agents];
    if ep.finished() || steps == 0 {
        return plan;
    }
    let offsets = |ep: &Episode, wanted: &[pcdp_graph::LatticeId]| -> Vec<Offset> {
        let l = ep.world.graph.lattice();
        ep.agents
            .iter()
            .zip(wanted)
            .map(|(&at, &to)| {
                let ((i0, j0), (i1, j1)) = (l.ij(at), l.ij(to));
                (i1 - i0, j1 - j0)
            })
            .collect()
    };
    let wanted = ep.plan(planner.as_mut());
    for (agent, o) in plan.iter_mut().zip(offsets(ep, &wanted)) {
        agent[0] = o;
    }
    let t = Instant::now();
    let mut sim = ep.clone();
    let mut copy = planner.clone();
    sim.execute(&wanted);
    for k in 1..steps {
        if sim.finished() {
            break;
        }
        let wanted = sim.plan(copy.as_mut());
        for (agent, o) in plan.iter_mut().zip(offsets(&sim, &wanted)) {
            agent[k] = o;
        }
        sim.execute(&wanted);
    }
    ep.add_plan_time(t.elapsed().as_secs_f64());
    plan
}

/// Hex SHA-256 of `bytes` (a model's identity in `eval.json`).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}
