//! The denoiser pass (`Denoiser.forward_cached`) written with candle-core and candle-nn over the
//! checkpoint's safetensors, read by candle itself.

use std::collections::HashMap;

use anyhow::{Context, Result};
use candle_core::{Device, IndexOp, Tensor};
use candle_nn::{Linear, Module};

/// The denoiser pass in candle, from the checkpoint's tensors.
pub struct CandleDenoiser {
    dim: usize,
    heads: usize,
    freqs: Vec<f32>,
    cond_pos0: Vec<f32>,
    cond1: Linear,
    cond2: Linear,
    input_emb: Linear,
    pos_emb: Tensor,
    mask: Tensor,
    layers: Vec<CandleLayer>,
    ln_f: (Tensor, Tensor),
    head: Linear,
}

struct CandleLayer {
    norm1: (Tensor, Tensor),
    self_in: Linear,
    self_out: Linear,
    norm2: (Tensor, Tensor),
    cross_q: Linear,
    cross_k: Linear,
    cross_v: Linear,
    cross_out: Linear,
    norm3: (Tensor, Tensor),
    ff1: Linear,
    ff2: Linear,
}

fn mish(x: &Tensor) -> candle_core::Result<Tensor> {
    x * (x.exp()? + 1.0)?.log()?.tanh()?
}

impl CandleDenoiser {
    /// The denoiser of the checkpoint's `denoiser.*` tensors.
    pub fn load(
        w: &HashMap<String, Tensor>,
        dim: usize,
        heads: usize,
        layers: usize,
    ) -> Result<Self> {
        let get = |name: &str| -> Result<Tensor> {
            w.get(name)
                .cloned()
                .with_context(|| format!("no tensor {name}"))
        };
        let linear = |p: &str| -> Result<Linear> {
            Ok(Linear::new(
                get(&format!("{p}.weight"))?,
                Some(get(&format!("{p}.bias"))?),
            ))
        };
        let norm = |p: &str| -> Result<(Tensor, Tensor)> {
            Ok((get(&format!("{p}.weight"))?, get(&format!("{p}.bias"))?))
        };
        let mut out = Vec::new();
        for l in 0..layers {
            let p = format!("denoiser.decoder.layers.{l}");
            let ca_w = get(&format!("{p}.multihead_attn.in_proj_weight"))?;
            let ca_b = get(&format!("{p}.multihead_attn.in_proj_bias"))?;
            let part = |i: usize| -> Result<Linear> {
                Ok(Linear::new(
                    ca_w.narrow(0, i * dim, dim)?.contiguous()?,
                    Some(ca_b.narrow(0, i * dim, dim)?.contiguous()?),
                ))
            };
            out.push(CandleLayer {
                norm1: norm(&format!("{p}.norm1"))?,
                self_in: Linear::new(
                    get(&format!("{p}.self_attn.in_proj_weight"))?,
                    Some(get(&format!("{p}.self_attn.in_proj_bias"))?),
                ),
                self_out: linear(&format!("{p}.self_attn.out_proj"))?,
                norm2: norm(&format!("{p}.norm2"))?,
                cross_q: part(0)?,
                cross_k: part(1)?,
                cross_v: part(2)?,
                cross_out: linear(&format!("{p}.multihead_attn.out_proj"))?,
                norm3: norm(&format!("{p}.norm3"))?,
                ff1: linear(&format!("{p}.linear1"))?,
                ff2: linear(&format!("{p}.linear2"))?,
            });
        }
        let pos_emb = get("denoiser.pos_emb")?; // [1, T, D]
        let horizon = pos_emb.dim(1)?;
        let mask: Vec<f32> = (0..horizon * horizon)
            .map(|i| {
                if i % horizon > i / horizon {
                    f32::NEG_INFINITY
                } else {
                    0.0
                }
            })
            .collect();
        let half = dim / 2;
        let step = -(10000f64.ln()) / (half.max(2) - 1) as f64;
        Ok(Self {
            dim,
            heads,
            freqs: (0..half).map(|i| (i as f32 * step as f32).exp()).collect(),
            cond_pos0: get("denoiser.cond_pos_emb")?.i((0, 0))?.to_vec1()?,
            cond1: linear("denoiser.cond_encoder.0")?,
            cond2: linear("denoiser.cond_encoder.2")?,
            input_emb: linear("denoiser.input_emb")?,
            pos_emb,
            mask: Tensor::from_vec(mask, (horizon, horizon), &Device::Cpu)?,
            layers: out,
            ln_f: norm("denoiser.ln_f")?,
            head: linear("denoiser.head")?,
        })
    }

    fn time_token(&self, t: usize) -> candle_core::Result<Tensor> {
        let half = self.freqs.len();
        let mut e = vec![0.0f32; self.dim];
        for (i, &f) in self.freqs.iter().enumerate() {
            let arg = t as f32 * f;
            e[i] = arg.sin() + self.cond_pos0[i];
            e[half + i] = arg.cos() + self.cond_pos0[half + i];
        }
        let e = Tensor::from_vec(e, (1, self.dim), &Device::Cpu)?;
        self.cond2.forward(&mish(&self.cond1.forward(&e)?)?)
    }

    /// `sample` [B, T, A], the cache `keys`/`values` [B, L, S-1, D] -> prediction [B, T, A].
    pub fn forward(
        &self,
        sample: &Tensor,
        t: usize,
        keys: &Tensor,
        values: &Tensor,
    ) -> candle_core::Result<Tensor> {
        let (b, horizon, _) = sample.dims3()?;
        let (d, h) = (self.dim, self.heads);
        let hd = d / h;
        let scale = (hd as f64).powf(-0.5);
        let heads = |x: Tensor, len: usize| -> candle_core::Result<Tensor> {
            x.reshape((b, len, h, hd))?.transpose(1, 2)?.contiguous()
        };
        let merge = |y: Tensor| -> candle_core::Result<Tensor> {
            y.transpose(1, 2)?.reshape((b, horizon, d))
        };
        let ln = |x: &Tensor, n: &(Tensor, Tensor)| candle_nn::ops::layer_norm(x, &n.0, &n.1, 1e-5);
        let t_tok = self.time_token(t)?; // [1, D]
        let m = keys.dim(2)?;
        let mut x = self
            .input_emb
            .forward(sample)?
            .broadcast_add(&self.pos_emb)?;
        for (l, layer) in self.layers.iter().enumerate() {
            // causal self-attention
            let qkv = layer.self_in.forward(&ln(&x, &layer.norm1)?)?;
            let q = (heads(qkv.narrow(2, 0, d)?, horizon)? * scale)?;
            let k = heads(qkv.narrow(2, d, d)?, horizon)?;
            let v = heads(qkv.narrow(2, 2 * d, d)?, horizon)?;
            let att = q.matmul(&k.t()?)?.broadcast_add(&self.mask)?;
            let y = candle_nn::ops::softmax_last_dim(&att)?.matmul(&v)?;
            x = (x + layer.self_out.forward(&merge(y)?)?)?;
            // cross-attention over [time token, static rows]
            let q = (heads(layer.cross_q.forward(&ln(&x, &layer.norm2)?)?, horizon)? * scale)?;
            let kt = layer
                .cross_k
                .forward(&t_tok)?
                .unsqueeze(0)?
                .broadcast_as((b, 1, d))?;
            let vt = layer
                .cross_v
                .forward(&t_tok)?
                .unsqueeze(0)?
                .broadcast_as((b, 1, d))?;
            let k = heads(Tensor::cat(&[&kt, &keys.i((.., l))?], 1)?, m + 1)?;
            let v = heads(Tensor::cat(&[&vt, &values.i((.., l))?], 1)?, m + 1)?;
            let att = candle_nn::ops::softmax_last_dim(&q.matmul(&k.t()?)?)?;
            x = (x + layer.cross_out.forward(&merge(att.matmul(&v)?)?)?)?;
            // feed-forward
            let f = layer.ff1.forward(&ln(&x, &layer.norm3)?)?.gelu_erf()?;
            x = (x + layer.ff2.forward(&f)?)?;
        }
        self.head.forward(&ln(&x, &self.ln_f)?)
    }
}
