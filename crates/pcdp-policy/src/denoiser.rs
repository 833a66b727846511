//! The noise-prediction network (`pcdp.model.denoiser.Denoiser`): DARE's causal transformer
//! decoder over the `T_p` action tokens, whose memory is `[time token, z_{t-1}, z_t]` plus, for
//! PCDP, the planner token. Only inference is written here, and only its cached form
//! (`Denoiser.forward_cached`): the static memory rows' cross-attention keys and values are
//! projected once per decision ([`Denoiser::cache`]), the time token once per step.

use ndarray::{Array1, Array2, ArrayView2, Axis};

use crate::attention::{self, Shape};
use crate::checkpoint::Checkpoint;
use crate::config::ModelConfig;
use crate::error::PolicyError;
use crate::kernel::{Activation, Epilogue};
use crate::nn::{LayerNorm, Linear, Mlp, flat};

struct DecoderLayer {
    norm1: LayerNorm,
    /// Query, key and value of the self-attention in one map (`d -> 3 d`).
    self_qkv: Linear,
    self_out: Linear,
    norm2: LayerNorm,
    cross_q: Linear,
    cross_k: Linear,
    cross_v: Linear,
    cross_out: Linear,
    norm3: LayerNorm,
    ff: Mlp,
}

/// The denoiser's weights.
pub struct Denoiser {
    dim: usize,
    heads: usize,
    horizon: usize,
    /// Static memory rows per candidate (`cond_tokens - 1`).
    pub memory_rows: usize,
    freqs: Array1<f32>,
    cond_pos: Array2<f32>,
    cond_encoder: Mlp,
    input_emb: Linear,
    pos_emb: Array2<f32>,
    layers: Vec<DecoderLayer>,
    ln_f: LayerNorm,
    head: Linear,
}

/// Per decoder layer, the cross-attention keys and values of the static memory rows of every
/// candidate, `[candidates * memory_rows, dim]` each.
pub struct MemoryCache {
    keys: Vec<Array2<f32>>,
    values: Vec<Array2<f32>>,
}

impl Denoiser {
    /// The denoiser of `config` from the checkpoint's `denoiser.*` tensors.
    pub fn load(ck: &mut Checkpoint, config: &ModelConfig) -> Result<Self, PolicyError> {
        let d = config.model_dim;
        let a = config.action_dim;
        let t = config.pred_horizon;
        let s_tokens = config.cond_tokens();
        let mut layers = Vec::new();
        for l in 0..config.denoiser_layers {
            let p = format!("denoiser.decoder.layers.{l}");
            let self_qkv = ck.in_proj_fused(&format!("{p}.self_attn"), d)?;
            let [cross_q, cross_k, cross_v] = ck.in_proj(&format!("{p}.multihead_attn"), d)?;
            layers.push(DecoderLayer {
                norm1: ck.layer_norm(&format!("{p}.norm1"), d)?,
                self_qkv,
                self_out: ck.linear(&format!("{p}.self_attn.out_proj"), d, d, true)?,
                norm2: ck.layer_norm(&format!("{p}.norm2"), d)?,
                cross_q,
                cross_k,
                cross_v,
                cross_out: ck.linear(&format!("{p}.multihead_attn.out_proj"), d, d, true)?,
                norm3: ck.layer_norm(&format!("{p}.norm3"), d)?,
                ff: Mlp {
                    first: ck.linear(&format!("{p}.linear1"), d, config.denoiser_ff, true)?,
                    second: ck.linear(&format!("{p}.linear2"), config.denoiser_ff, d, true)?,
                    activation: Activation::Gelu,
                },
            });
        }
        let half = d / 2;
        let step = -(10000f64.ln()) / (half.max(2) - 1) as f64;
        // In float64, rounded, as the torch module computes them.
        let freqs = Array1::from_iter((0..half).map(|i| (i as f64 * step).exp() as f32));
        Ok(Self {
            dim: d,
            heads: config.denoiser_heads,
            horizon: t,
            memory_rows: s_tokens - 1,
            freqs,
            cond_pos: ck.matrix("denoiser.cond_pos_emb", &[1, s_tokens, d], s_tokens, d)?,
            cond_encoder: Mlp {
                first: ck.linear("denoiser.cond_encoder.0", d, 4 * d, true)?,
                second: ck.linear("denoiser.cond_encoder.2", 4 * d, d, true)?,
                activation: Activation::Mish,
            },
            input_emb: ck.linear("denoiser.input_emb", a, d, true)?,
            pos_emb: ck.matrix("denoiser.pos_emb", &[1, t, d], t, d)?,
            layers,
            ln_f: ck.layer_norm("denoiser.ln_f", d)?,
            head: ck.linear("denoiser.head", d, a, true)?,
        })
    }

    /// Condition tokens `[candidates * memory_rows, dim]` (frame latents, then the planner
    /// embedding, per candidate) -> their static memory rows (`Denoiser.static_memory`).
    pub fn static_memory(&self, mut cond: Array2<f32>) -> Array2<f32> {
        for (i, mut row) in cond.axis_iter_mut(Axis(0)).enumerate() {
            row += &self.cond_pos.row(1 + i % self.memory_rows);
        }
        let m = self.cond_encoder.forward(cond.view());
        crate::stage!(flat(&m), "static_memory");
        m
    }

    /// The cross-attention keys and values of static memory rows, per layer.
    pub fn cache(&self, memory: ArrayView2<'_, f32>) -> MemoryCache {
        let cache = MemoryCache {
            keys: self
                .layers
                .iter()
                .map(|l| l.cross_k.forward(memory))
                .collect(),
            values: self
                .layers
                .iter()
                .map(|l| l.cross_v.forward(memory))
                .collect(),
        };
        for (l, (k, v)) in cache.keys.iter().zip(&cache.values).enumerate() {
            crate::stage!(flat(k), "cache_k{l}");
            crate::stage!(flat(v), "cache_v{l}");
        }
        cache
    }

    /// The time token of diffusion step `t` through the condition encoder, and its
    /// cross-attention key and value in every layer.
    pub fn time_token(&self, t: usize) -> TimeToken {
        let half = self.freqs.len();
        let mut e = Array2::<f32>::zeros((1, self.dim));
        for (i, &f) in self.freqs.iter().enumerate() {
            let arg = t as f32 * f;
            // The sines in float64, rounded, as the torch module takes them.
            e[[0, i]] = (arg as f64).sin() as f32 + self.cond_pos[[0, i]];
            e[[0, half + i]] = (arg as f64).cos() as f32 + self.cond_pos[[0, half + i]];
        }
        // One row through each product, as torch's `forward_cached` computes the token.
        let token = self.cond_encoder.forward_row(flat(&e));
        crate::stage!(flat(&e), "time_e");
        crate::stage!(&token, "time_token");
        TimeToken {
            keys: (self.layers.iter())
                .map(|l| l.cross_k.forward_row(&token, Epilogue::Store))
                .collect(),
            values: (self.layers.iter())
                .map(|l| l.cross_v.forward_row(&token, Epilogue::Store))
                .collect(),
        }
    }

    /// The prediction `out` `[rows * T_p, action_dim]` for noisy actions `sample` (same shape,
    /// row-major) of `rows` candidates at the step of `time`, with their memory's `cache`;
    /// `scratch` holds the activations (kept from call to call, so a decision allocates once).
    pub fn forward_cached(
        &self,
        sample: &[f32],
        time: &TimeToken,
        cache: &MemoryCache,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        let (d, t) = (self.dim, self.horizon);
        let tokens = sample.len() / self.input_emb.in_dim();
        let ff = self.layers.first().map_or(0, |l| l.ff.first.out_dim());
        scratch.fit(tokens, d, ff);
        let shape = self.shape();
        let Scratch {
            x,
            h,
            qkv,
            y,
            hidden,
            attention,
        } = scratch;
        // `input_emb(sample) + pos_emb`: each row starts as its position's embedding and the
        // product is added to it (one addition either way, so the same sums).
        crate::stage!(sample, "sample");
        let pos = flat(&self.pos_emb);
        for (i, row) in x.chunks_exact_mut(d).enumerate() {
            row.copy_from_slice(&pos[(i % t) * d..][..d]);
        }
        self.input_emb.apply(sample, tokens, x, Epilogue::Add);
        for (l, layer) in self.layers.iter().enumerate() {
            crate::stage!(x, "dec{l}_x0");
            layer.norm1.forward_into(x, h);
            crate::stage!(h, "dec{l}_norm1");
            layer.self_qkv.apply(h, tokens, qkv, Epilogue::Store);
            attention::self_attention(qkv, y, shape, attention);
            crate::stage!(qkv, "dec{l}_qkv");
            crate::stage!(y, "dec{l}_sa_y");
            layer.self_out.apply(y, tokens, x, Epilogue::Add);
            crate::stage!(x, "dec{l}_x1");
            layer.norm2.forward_into(x, h);
            crate::stage!(h, "dec{l}_norm2");
            let q = &mut qkv[..tokens * d];
            layer.cross_q.apply(h, tokens, q, Epilogue::Store);
            let time_kv = (&time.keys[l][..], &time.values[l][..]);
            let memory = (flat(&cache.keys[l]), flat(&cache.values[l]));
            let m = self.memory_rows;
            attention::cross_attention(q, time_kv, memory, m, y, shape, attention);
            crate::stage!(&qkv[..tokens * d], "dec{l}_ca_q");
            crate::stage!(y, "dec{l}_ca_y");
            layer.cross_out.apply(y, tokens, x, Epilogue::Add);
            crate::stage!(x, "dec{l}_x2");
            layer.norm3.forward_into(x, h);
            crate::stage!(h, "dec{l}_norm3");
            layer.ff.add_into(h, tokens, hidden, x);
            crate::stage!(hidden, "dec{l}_hidden");
        }
        crate::stage!(x, "dec_x");
        self.ln_f.forward_into(x, h);
        crate::stage!(h, "dec_lnf");
        self.head.apply(h, tokens, out, Epilogue::Store);
        crate::stage!(out, "dec_out");
    }

    fn shape(&self) -> Shape {
        Shape {
            dim: self.dim,
            heads: self.heads,
            tokens: self.horizon,
        }
    }
}

/// The time token's cross-attention key and value in every decoder layer (`[d]` each), for
/// one diffusion step.
pub struct TimeToken {
    keys: Vec<Vec<f32>>,
    values: Vec<Vec<f32>>,
}

/// The activations of a denoising pass, reused from step to step.
#[derive(Default)]
pub struct Scratch {
    x: Vec<f32>,
    h: Vec<f32>,
    qkv: Vec<f32>,
    y: Vec<f32>,
    hidden: Vec<f32>,
    attention: attention::Buffers,
}

impl Scratch {
    /// Sized for `tokens` rows of width `d` and feed-forward width `ff`.
    fn fit(&mut self, tokens: usize, d: usize, ff: usize) {
        self.x.resize(tokens * d, 0.0);
        self.h.resize(tokens * d, 0.0);
        self.qkv.resize(tokens * 3 * d, 0.0);
        self.y.resize(tokens * d, 0.0);
        self.hidden.resize(tokens * ff, 0.0);
    }
}

impl MemoryCache {
    /// This cache's rows, then `other`'s.
    pub fn stacked(&self, other: &MemoryCache) -> MemoryCache {
        let cat = |a: &[Array2<f32>], b: &[Array2<f32>]| -> Vec<Array2<f32>> {
            a.iter()
                .zip(b)
                .map(|(x, y)| {
                    ndarray::concatenate(Axis(0), &[x.view(), y.view()]).expect("same width")
                })
                .collect()
        };
        MemoryCache {
            keys: cat(&self.keys, &other.keys),
            values: cat(&self.values, &other.values),
        }
    }
}
