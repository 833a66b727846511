//! A shipped model as a policy: K candidate trajectories per agent from one observation each.
//!
//! Each agent's two frames are encoded (the previous frame is the last decision's current frame,
//! reused from [`FrameCache`]); the node states are pooled once per candidate's planner id (with
//! `planner_pooling`, else once), and every denoising step runs the cached denoiser over all
//! `A x K` candidates in one chunk per thread, in parallel. Every row's arithmetic (GEMM rows,
//! norms, attention) is independent of the rows beside it, so the samples are the same on any
//! thread count (`tests/runtime.rs` checks 1, 2 and 3 threads).

use std::path::Path;
use std::sync::Arc;

use ndarray::{Array2, Axis, Slice, concatenate};
use rayon::prelude::*;

use crate::checkpoint::Checkpoint;
use crate::config::{CURRENT_STEP, MAX_OFFSET, ModelConfig, NUM_BINS};
use crate::denoiser::{Denoiser, MemoryCache, Scratch};
use crate::encoder::{EncodedFrame, FrameInput, GraphEncoder};
use crate::error::PolicyError;
use crate::nn::Linear;
use crate::noise::Noise;
use crate::schedule::{Sampler, Step, apply};

/// The fewest candidates of a parallel work unit of a denoising step.
pub const CHUNK: usize = 8;

/// The most candidates of a work unit: 16 candidates' activations (128 token rows) stay in a
/// core's L2 cache from layer to layer, where 32 candidates' do not (`pcdp bench decide`, 4
/// agents x 8 candidates, one thread, DDIM-10: 6% faster in two units of 16 than in one of
/// 32, and as fast as in four of 8, the same binary run in turn).
pub const CHUNK_MAX: usize = 16;

/// The network of a checkpoint: graph encoder, planner embedding, pooling query, denoiser.
pub struct Network {
    /// The model's config, as the checkpoint states it.
    pub config: ModelConfig,
    /// The file it was read from.
    pub path: std::path::PathBuf,
    encoder: GraphEncoder,
    planner: Option<Array2<f32>>,
    pool_query: Option<Linear>,
    denoiser: Denoiser,
}

impl Network {
    /// Reads the checkpoint at `path` (see [`Checkpoint::read`]); every tensor must be used.
    pub fn load(path: &Path) -> Result<Self, PolicyError> {
        Self::from_checkpoint(Checkpoint::read(path)?)
    }

    /// The network of a parsed checkpoint.
    pub fn from_checkpoint(mut ck: Checkpoint) -> Result<Self, PolicyError> {
        let path = ck.path.clone();
        let path = path.as_path();
        let config = ck.config.clone();
        let encoder = GraphEncoder::load(&mut ck, &config)?;
        let planner = if config.condition_on_planner {
            let rows = config.planners.len() + 1;
            let shape = [rows, config.model_dim];
            Some(ck.matrix("planner.embedding.weight", &shape, rows, config.model_dim)?)
        } else {
            None
        };
        let pool_query = if config.planner_pooling {
            Some(ck.linear("pool_query", config.model_dim, config.encoder_dim, false)?)
        } else {
            None
        };
        let denoiser = Denoiser::load(&mut ck, &config)?;
        if config.action_head {
            ck.skip("action_head.");
        }
        ck.finish()?;
        Ok(Self {
            config,
            path: path.to_path_buf(),
            encoder,
            planner,
            pool_query,
            denoiser,
        })
    }

    /// Floating-point operations of one denoising pass for one candidate: the denoiser's
    /// matrix products and attention, 2 per multiply-add (the static memory's keys and values,
    /// projected once per decision, are not counted).
    pub fn denoiser_flops_per_candidate(&self) -> f64 {
        let c = &self.config;
        let (d, ff, t) = (
            c.model_dim as f64,
            c.denoiser_ff as f64,
            c.pred_horizon as f64,
        );
        let per_token = 3.0 * d * d + d * d + d * d + d * d + 2.0 * d * ff;
        let attention = (t + 1.0) / 2.0 * 2.0 * d + (c.cond_tokens() as f64) * 2.0 * d;
        let io = 2.0 * d * c.action_dim as f64;
        2.0 * t * (c.denoiser_layers as f64 * (per_token + attention) + io)
    }
}

/// The node states of every agent's last current frame, reused when its next decision's
/// previous frame is the same observation (as a live episode hands frames on).
#[derive(Clone, Default)]
pub struct FrameCache {
    agents: Vec<Option<(FrameInput, Arc<EncodedFrame>)>>,
}

impl FrameCache {
    /// Forgets every frame (a new episode).
    pub fn clear(&mut self) {
        self.agents.clear();
    }
}

/// A network and a sampler: what `pcdp run --method pcdp-rerank` samples from.
#[derive(Clone)]
pub struct Policy {
    net: Arc<Network>,
    sampler: Sampler,
    steps: Vec<Step>,
    cache: FrameCache,
}

/// Sampled actions `[agents, k, T_p, action_dim]`, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Actions {
    /// Agents.
    pub agents: usize,
    /// Candidates per agent.
    pub k: usize,
    /// Predicted steps per candidate.
    pub horizon: usize,
    /// The values, in [-1, 1].
    pub values: Vec<f32>,
}

impl Actions {
    /// Candidate `(a, k)`'s lattice offsets from the current action on (`T_p - 1` of them):
    /// the argmax of each 5-way group, first maximum on ties, minus 2 (`decode_actions`).
    pub fn offsets(&self, a: usize, k: usize) -> Vec<(i32, i32)> {
        let dim = 2 * NUM_BINS;
        let at = (a * self.k + k) * self.horizon * dim;
        (CURRENT_STEP..self.horizon)
            .map(|t| {
                let step = &self.values[at + t * dim..at + (t + 1) * dim];
                let arg = |g: &[f32]| {
                    let mut best = 0;
                    for (i, &v) in g.iter().enumerate() {
                        if v > g[best] {
                            best = i;
                        }
                    }
                    best as i32 - MAX_OFFSET
                };
                (arg(&step[..NUM_BINS]), arg(&step[NUM_BINS..]))
            })
            .collect()
    }

    /// Every candidate's offsets, `[agent][candidate][step]`.
    pub fn all_offsets(&self) -> Vec<Vec<Vec<(i32, i32)>>> {
        (0..self.agents)
            .map(|a| (0..self.k).map(|k| self.offsets(a, k)).collect())
            .collect()
    }
}

impl Policy {
    /// The policy of `network` sampled with `sampler`.
    pub fn new(network: Arc<Network>, sampler: Sampler) -> Self {
        Self {
            steps: sampler.steps(),
            net: network,
            sampler,
            cache: FrameCache::default(),
        }
    }

    /// The model's config.
    pub fn config(&self) -> &ModelConfig {
        &self.net.config
    }

    /// The network.
    pub fn network(&self) -> &Arc<Network> {
        &self.net
    }

    /// The sampler.
    pub fn sampler(&self) -> Sampler {
        self.sampler
    }

    /// Forgets the cached frames (call between episodes).
    pub fn reset(&mut self) {
        self.cache.clear();
    }

    /// Continuous samples for every agent's frames `[previous, current]` and its planner ids
    /// (`ids[a]`, K per agent, the null id allowed). `guidance` `w` (classifier-free guidance,
    /// planner-conditioned models only): each step predicts under the id and the null id and
    /// takes `null + w (id - null)`; None or 1 is plain conditioning. Noise is drawn from
    /// `noise`: the initial sample `[A * K, T_p, action_dim]`, then one such tensor per DDPM
    /// step with `t > 0`.
    pub fn sample_actions(
        &mut self,
        frames: &[[FrameInput; 2]],
        ids: &[Vec<usize>],
        guidance: Option<f32>,
        noise: &mut dyn Noise,
    ) -> Result<Actions, PolicyError> {
        let net = self.net.clone();
        let cfg = &net.config;
        let k = check_request(cfg, frames, ids, guidance)?;
        let a = frames.len();
        let guided = guidance.is_some_and(|w| w != 1.0);
        let encoded = self.encode(frames);
        let memory = self.candidate_memory(&encoded, ids);
        let den = &net.denoiser;
        let null_memory = guided.then(|| {
            let null = vec![vec![cfg.null_id(); k]; a];
            self.candidate_memory(&encoded, &null)
        });
        let rows = a * k;
        let mut x = vec![0.0f32; rows * cfg.pred_horizon * cfg.action_dim];
        noise.fill(&mut x)?;
        let m = den.memory_rows;
        // Chunks of CHUNK to CHUNK_MAX candidates, one per thread where they fit: a row's
        // arithmetic does not depend on the rows beside it, so the samples do not depend on
        // the chunks.
        let chunk = rows
            .div_ceil(rayon::current_num_threads())
            .clamp(CHUNK, CHUNK_MAX);
        let starts: Vec<usize> = (0..rows).step_by(chunk).collect();
        let chunks: Vec<Chunk> = starts
            .into_par_iter()
            .map(|c0| {
                let c1 = (c0 + chunk).min(rows);
                let own = |mem: &Array2<f32>| {
                    den.cache(mem.slice_axis(Axis(0), Slice::from(c0 * m..c1 * m)))
                };
                let cache = match &null_memory {
                    None => own(&memory),
                    Some(null) => own(&memory).stacked(&own(null)),
                };
                Chunk {
                    candidates: c0..c1,
                    cache,
                    scratch: Scratch::default(),
                    input: Vec::new(),
                    out: Vec::new(),
                }
            })
            .collect();
        self.denoise(&mut x, chunks, guidance.filter(|_| guided), noise)?;
        Ok(Actions {
            agents: a,
            k,
            horizon: cfg.pred_horizon,
            values: x,
        })
    }

    /// The reverse process from the initial sample `x` (`[candidates, T_p, action_dim]`,
    /// updated in place): every step predicts each chunk's candidates in parallel, under
    /// classifier-free guidance `w` if given (each chunk's cache then holds the null id's rows
    /// after its own), and takes the sampler's step with fresh noise where it has one.
    fn denoise(
        &self,
        x: &mut [f32],
        mut chunks: Vec<Chunk>,
        guidance: Option<f32>,
        noise: &mut dyn Noise,
    ) -> Result<(), PolicyError> {
        let cfg = &self.net.config;
        let den = &self.net.denoiser;
        let width = cfg.pred_horizon * cfg.action_dim;
        let mut step_noise = vec![0.0f32; x.len()];
        let mut prediction = vec![0.0f32; x.len()];
        for step in &self.steps {
            let time = den.time_token(step.t);
            let xs: &[f32] = x;
            chunks.par_iter_mut().for_each(|c| {
                let own = &xs[c.candidates.start * width..c.candidates.end * width];
                c.input.clear();
                c.input.extend_from_slice(own);
                if guidance.is_some() {
                    c.input.extend_from_slice(own);
                }
                c.out.resize(c.input.len(), 0.0);
                den.forward_cached(&c.input, &time, &c.cache, &mut c.scratch, &mut c.out);
                if let Some(w) = guidance {
                    let (cond, uncond) = c.out.split_at_mut(own.len());
                    for (with_id, null) in cond.iter_mut().zip(uncond.iter()) {
                        *with_id = null + w * (*with_id - null);
                    }
                }
            });
            for c in &chunks {
                let n = c.candidates.len() * width;
                prediction[c.candidates.start * width..][..n].copy_from_slice(&c.out[..n]);
            }
            let noise_now = if step.sigma.is_some() {
                noise.fill(&mut step_noise)?;
                Some(step_noise.as_slice())
            } else {
                None
            };
            let kind = self.sampler.kind;
            apply(step, cfg.prediction, kind, x, &prediction, noise_now);
        }
        Ok(())
    }

    /// Every agent's two frames encoded, the previous one from the cache when it is the
    /// agent's last current frame; each agent is encoded on its own (in parallel).
    fn encode(&mut self, frames: &[[FrameInput; 2]]) -> Vec<[Arc<EncodedFrame>; 2]> {
        let cache = &mut self.cache.agents;
        cache.resize(frames.len(), None);
        let enc = &self.net.encoder;
        let out: Vec<[Arc<EncodedFrame>; 2]> = frames
            .par_iter()
            .zip(cache.par_iter())
            .map(|([prev, now], kept)| match kept {
                Some((input, e)) if input == prev => {
                    let n = enc.encode(&[now]).pop().expect("one frame");
                    [e.clone(), Arc::new(n)]
                }
                _ if prev == now => {
                    let n = Arc::new(enc.encode(&[now]).pop().expect("one frame"));
                    [n.clone(), n]
                }
                _ => {
                    let mut both = enc.encode(&[prev, now]).into_iter().map(Arc::new);
                    [both.next().expect("two"), both.next().expect("two")]
                }
            })
            .collect();
        for ((slot, [_, now]), e) in cache.iter_mut().zip(frames).zip(&out) {
            *slot = Some((now.clone(), e[1].clone()));
        }
        out
    }

    /// The denoiser's static memory of every (agent, candidate), `[A * K * rows, dim]`; each
    /// agent's rows are pooled and encoded on their own (in parallel).
    fn candidate_memory(
        &self,
        encoded: &[[Arc<EncodedFrame>; 2]],
        ids: &[Vec<usize>],
    ) -> Array2<f32> {
        let blocks: Vec<Array2<f32>> = (encoded.par_iter().zip(ids))
            .map(|(frames, ids)| self.agent_memory(frames, ids))
            .collect();
        let views: Vec<_> = blocks.iter().map(|b| b.view()).collect();
        concatenate(Axis(0), &views).expect("same width")
    }

    /// One agent's static memory rows, `[K * rows, dim]`: per candidate, its two frames pooled
    /// (under its planner's query bias, with `planner_pooling`) and its planner embedding.
    fn agent_memory(&self, frames: &[Arc<EncodedFrame>; 2], ids: &[usize]) -> Array2<f32> {
        let net = &self.net;
        let d = net.config.model_dim;
        let m = net.denoiser.memory_rows;
        let k = ids.len();
        let mut cond = Array2::<f32>::zeros((k * m, d));
        let emb = net.planner.as_ref().map(|e| e.select(Axis(0), ids));
        let bias = match (&net.pool_query, &emb) {
            (Some(q), Some(e)) => Some(q.forward(e.view())),
            _ => None,
        };
        for (f, frame) in frames.iter().enumerate() {
            let z = net
                .encoder
                .pool_for(frame, ids, bias.as_ref().map(|b| b.view()));
            for c in 0..k {
                cond.row_mut(c * m + f)
                    .assign(&z.row(if bias.is_some() { c } else { 0 }));
            }
        }
        if let Some(e) = &emb {
            for c in 0..k {
                cond.row_mut(c * m + frames.len()).assign(&e.row(c));
            }
        }
        net.denoiser.static_memory(cond)
    }
}

/// The candidates one thread denoises, their memory cache and their buffers.
struct Chunk {
    candidates: std::ops::Range<usize>,
    cache: MemoryCache,
    scratch: Scratch,
    input: Vec<f32>,
    out: Vec<f32>,
}

/// The candidates per agent of a request, or an error if its frames, planner ids or guidance
/// do not fit the model `cfg`.
fn check_request(
    cfg: &ModelConfig,
    frames: &[[FrameInput; 2]],
    ids: &[Vec<usize>],
    guidance: Option<f32>,
) -> Result<usize, PolicyError> {
    let a = frames.len();
    if ids.len() != a {
        return Err(PolicyError::Input(format!(
            "planner ids are for {} agents but the observation has {a}",
            ids.len()
        )));
    }
    let k = ids.first().map_or(0, Vec::len);
    if k == 0 || ids.iter().any(|v| v.len() != k) {
        return Err(PolicyError::Input(
            "every agent needs the same number (>= 1) of planner ids".into(),
        ));
    }
    if let Some(bad) = ids.iter().flatten().find(|&&i| i > cfg.null_id()) {
        return Err(PolicyError::Input(format!(
            "planner id {bad} is outside 0..={} (null = {})",
            cfg.null_id(),
            cfg.null_id()
        )));
    }
    if guidance.is_some() && !cfg.condition_on_planner {
        return Err(PolicyError::Input(
            "guidance needs a planner-conditioned model".into(),
        ));
    }
    for (i, pair) in frames.iter().enumerate() {
        for f in pair {
            check_frame(f, i)?;
        }
    }
    Ok(k)
}

/// An error if frame `f` of agent `agent` is malformed (no nodes, a current node or neighbour
/// index outside the frame, a non-finite feature).
fn check_frame(f: &FrameInput, agent: usize) -> Result<(), PolicyError> {
    let n = f.features.len();
    let bad = |what: String| PolicyError::Input(format!("agent {agent}'s frame: {what}"));
    if n == 0 || f.neighbours.len() != n {
        return Err(bad(format!(
            "{n} nodes and {} neighbour rows",
            f.neighbours.len()
        )));
    }
    if f.current >= n {
        return Err(bad(format!("current node {} of {n}", f.current)));
    }
    if f.features.iter().flatten().any(|v| !v.is_finite()) {
        return Err(bad("a non-finite feature".into()));
    }
    if let Some(j) = f
        .neighbours
        .iter()
        .flatten()
        .find(|&&j| j < -1 || j >= n as i32)
    {
        return Err(bad(format!("neighbour index {j} of {n} nodes")));
    }
    Ok(())
}
