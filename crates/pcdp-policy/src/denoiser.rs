//! The noise-prediction network (`pcdp.model.denoiser.Denoiser`): DARE's causal transformer
//! decoder over the `T_p` action tokens, whose memory is `[time token, z_{t-1}, z_t]` plus, for
//! PCDP, the planner token. Only inference is written here, and only its cached form
//! (`Denoiser.forward_cached`): the static memory rows' cross-attention keys and values are
//! projected once per decision ([`Denoiser::cache`]), the time token once per step.

use ndarray::{Array1, Array2, ArrayView2, Axis, Slice};

use crate::checkpoint::Checkpoint;
use crate::config::ModelConfig;
use crate::error::PolicyError;
use crate::nn::{LayerNorm, Linear, Mlp, axpy, dot, flat, gelu, mish, softmax};

struct DecoderLayer {
    norm1: LayerNorm,
    self_q: Linear,
    self_k: Linear,
    self_v: Linear,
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

impl MemoryCache {
    /// The cache of candidates `from..to` only.
    pub fn rows(&self, from: usize, to: usize, memory_rows: usize) -> MemoryCache {
        let r = Slice::from(from * memory_rows..to * memory_rows);
        MemoryCache {
            keys: self
                .keys
                .iter()
                .map(|k| k.slice_axis(Axis(0), r).to_owned())
                .collect(),
            values: (self.values.iter())
                .map(|v| v.slice_axis(Axis(0), r).to_owned())
                .collect(),
        }
    }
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
            let [self_q, self_k, self_v] = ck.in_proj(&format!("{p}.self_attn"), d)?;
            let [cross_q, cross_k, cross_v] = ck.in_proj(&format!("{p}.multihead_attn"), d)?;
            layers.push(DecoderLayer {
                norm1: ck.layer_norm(&format!("{p}.norm1"), d)?,
                self_q,
                self_k,
                self_v,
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
                    activation: gelu,
                },
            });
        }
        let half = d / 2;
        let step = -(10000f64.ln()) / (half.max(2) - 1) as f64;
        let freqs = Array1::from_iter((0..half).map(|i| (i as f32 * step as f32).exp()));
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
                activation: mish,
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
        self.cond_encoder.forward(cond.view())
    }

    /// The cross-attention keys and values of static memory rows, per layer.
    pub fn cache(&self, memory: ArrayView2<'_, f32>) -> MemoryCache {
        MemoryCache {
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
        }
    }

    /// The time token of diffusion step `t` (`[1, dim]`, through the condition encoder).
    pub fn time_token(&self, t: usize) -> Array2<f32> {
        let half = self.freqs.len();
        let mut e = Array2::<f32>::zeros((1, self.dim));
        for (i, &f) in self.freqs.iter().enumerate() {
            let arg = t as f32 * f;
            e[[0, i]] = arg.sin() + self.cond_pos[[0, i]];
            e[[0, half + i]] = arg.cos() + self.cond_pos[[0, half + i]];
        }
        self.cond_encoder.forward(e.view())
    }

    /// The prediction `[rows * T_p, action_dim]` for noisy actions `sample` (same shape) of
    /// `rows` candidates at the step whose [`Self::time_token`] is `t_tok`, with their memory's
    /// `cache`.
    pub fn forward_cached(
        &self,
        sample: ArrayView2<'_, f32>,
        t_tok: ArrayView2<'_, f32>,
        cache: &MemoryCache,
    ) -> Array2<f32> {
        let (d, heads, t) = (self.dim, self.heads, self.horizon);
        let rows = sample.nrows() / t;
        let hd = d / heads;
        let scale = (hd as f32).powf(-0.5);
        let mut x = self.input_emb.forward(sample);
        for (i, mut row) in x.axis_iter_mut(Axis(0)).enumerate() {
            row += &self.pos_emb.row(i % t);
        }
        let m = self.memory_rows;
        let mut scores = vec![0.0f32; t.max(m + 1)];
        for (l, layer) in self.layers.iter().enumerate() {
            // causal self-attention
            let h = layer.norm1.forward(x.view());
            let mut q = layer.self_q.forward(h.view());
            q *= scale;
            let k = layer.self_k.forward(h.view());
            let v = layer.self_v.forward(h.view());
            let mut y = Array2::<f32>::zeros((rows * t, d));
            let (qs, ks, vs) = (flat(&q), flat(&k), flat(&v));
            let ys = y.as_slice_mut().expect("standard layout");
            for b in 0..rows {
                for hh in 0..heads {
                    let c = hh * hd;
                    for i in 0..t {
                        let qi = &qs[(b * t + i) * d + c..][..hd];
                        let sc = &mut scores[..=i];
                        for (j, s) in sc.iter_mut().enumerate() {
                            *s = dot(qi, &ks[(b * t + j) * d + c..][..hd]);
                        }
                        softmax(sc);
                        let yi = &mut ys[(b * t + i) * d + c..][..hd];
                        for (j, &p) in sc.iter().enumerate() {
                            axpy(p, &vs[(b * t + j) * d + c..][..hd], yi);
                        }
                    }
                }
            }
            x += &layer.self_out.forward(y.view());
            // cross-attention over [time token, static rows]
            let h = layer.norm2.forward(x.view());
            let mut q = layer.cross_q.forward(h.view());
            q *= scale;
            let k_time = layer.cross_k.forward(t_tok);
            let v_time = layer.cross_v.forward(t_tok);
            let (kt, vt) = (flat(&k_time), flat(&v_time));
            let (ks, vs) = (flat(&cache.keys[l]), flat(&cache.values[l]));
            let qs = flat(&q);
            let mut y = Array2::<f32>::zeros((rows * t, d));
            let ys = y.as_slice_mut().expect("standard layout");
            for b in 0..rows {
                for hh in 0..heads {
                    let c = hh * hd;
                    for i in 0..t {
                        let qi = &qs[(b * t + i) * d + c..][..hd];
                        let sc = &mut scores[..=m];
                        sc[0] = dot(qi, &kt[c..c + hd]);
                        for j in 0..m {
                            sc[1 + j] = dot(qi, &ks[(b * m + j) * d + c..][..hd]);
                        }
                        softmax(sc);
                        let yi = &mut ys[(b * t + i) * d + c..][..hd];
                        axpy(sc[0], &vt[c..c + hd], yi);
                        for j in 0..m {
                            axpy(sc[1 + j], &vs[(b * m + j) * d + c..][..hd], yi);
                        }
                    }
                }
            }
            x += &layer.cross_out.forward(y.view());
            // feed-forward
            let h = layer.norm3.forward(x.view());
            x += &layer.ff.forward(h.view());
        }
        self.head.forward(self.ln_f.forward(x.view()).view())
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
