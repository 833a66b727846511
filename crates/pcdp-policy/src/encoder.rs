//! The graph encoder (DARE's, `pcdp.model.encoder.GraphEncoder`): node features (and Fourier
//! positions) embedded, blocks of neighbour mixing and feed-forward, a final norm; then a
//! cross-attention from the current node (plus a planner's query bias) over every node gives
//! the frame's latent.

use std::collections::HashMap;
use std::sync::OnceLock;

use ndarray::{Array2, ArrayView2, Axis, Slice};

use crate::checkpoint::Checkpoint;
use crate::config::{Mixing, ModelConfig};
use crate::error::PolicyError;
use crate::kernel::Activation;
use crate::nn::{LayerNorm, Linear, Mlp, flat, softmax};

/// Graph neighbours per node slot (the 5 x 5 neighbourhood, the node itself included).
pub const NEIGHBOURHOOD: usize = pcdp_graph::lattice::NEIGHBOURHOOD;

/// One observation frame without padding: node features, each node's neighbours (indices of
/// nodes of the frame, -1 after the last) and the agent's node.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameInput {
    /// `[n][5]`.
    pub features: Vec<[f32; 5]>,
    /// `[n][25]`, -1 padded.
    pub neighbours: Vec<[i32; NEIGHBOURHOOD]>,
    /// The agent's node.
    pub current: usize,
}

impl FrameInput {
    /// The frame of a live graph or dataset (`pcdp_sim::frames::Frame`), its neighbours filled
    /// in edge order as `pcdp_sim::frames::PaddedBatch` fills them.
    pub fn from_frame(f: &pcdp_sim::frames::Frame<'_>) -> Self {
        let n = f.features.len();
        let mut neighbours = vec![[-1i32; NEIGHBOURHOOD]; n];
        let mut fill = vec![0usize; n];
        for &[from, to] in f.edges {
            let from = from as usize;
            if from < n && fill[from] < NEIGHBOURHOOD {
                neighbours[from][fill[from]] = to as i32;
                fill[from] += 1;
            }
        }
        Self {
            features: f.features.to_vec(),
            neighbours,
            current: f.current as usize,
        }
    }
}

/// Node states of one encoded frame: `[n, encoder_dim]` and the agent's node, with the pooling
/// attention's keys and values of its nodes (the same under every query, so projected once a
/// frame, though a frame is pooled at two decisions).
#[derive(Clone, Debug)]
pub struct EncodedFrame {
    /// After the final norm.
    pub nodes: Array2<f32>,
    /// The agent's node.
    pub current: usize,
    /// The pooling keys, transposed: `[encoder_dim, n]`.
    keys_t: Array2<f32>,
    /// The pooling values, `[n, encoder_dim]`.
    values: Array2<f32>,
    /// The latents pooled under the first planner ids the frame was pooled under (a frame is
    /// pooled at two decisions, as the current frame and then as the previous one, under the
    /// same ids): see [`GraphEncoder::pool_for`].
    pooled: OnceLock<(Vec<usize>, Array2<f32>)>,
}

/// Each node's valid neighbour rows (the `valid` / `index` of the torch encoder), every
/// node's list one after the other.
struct Neighbours {
    /// Node `r`'s rows are `rows[ends[r - 1]..ends[r]]`.
    ends: Vec<usize>,
    rows: Vec<usize>,
}

impl Neighbours {
    fn iter(&self) -> impl Iterator<Item = &[usize]> {
        let starts = std::iter::once(0).chain(self.ends.iter().copied());
        starts.zip(&self.ends).map(|(a, &b)| &self.rows[a..b])
    }
}

/// How a block mixes neighbours (the attention variant holds four layers, the mean two).
#[allow(clippy::large_enum_variant)]
enum NeighbourMix {
    Mean {
        own: Linear,
        neighbour: Linear,
    },
    Attention {
        q: Linear,
        k: Linear,
        v: Linear,
        out: Linear,
        heads: usize,
    },
}

struct Block {
    norm1: LayerNorm,
    mix: NeighbourMix,
    norm2: LayerNorm,
    ff: Mlp,
}

/// The encoder's weights.
pub struct GraphEncoder {
    octaves: usize,
    embed: Linear,
    blocks: Vec<Block>,
    norm: LayerNorm,
    pool_q: Linear,
    pool_k: Linear,
    pool_v: Linear,
    pool_out: Linear,
    proj: Linear,
    heads: usize,
}

impl GraphEncoder {
    /// The encoder of `config` from the checkpoint's `encoder.*` tensors.
    pub fn load(ck: &mut Checkpoint, config: &ModelConfig) -> Result<Self, PolicyError> {
        let d = config.encoder_dim;
        let inp = config.node_features + 4 * config.position_octaves;
        let mut blocks = Vec::new();
        for l in 0..config.encoder_layers {
            let p = format!("encoder.layers.{l}");
            let mix = match config.encoder_mixing {
                Mixing::Mean => NeighbourMix::Mean {
                    own: ck.linear(&format!("{p}.attn.own"), d, d, true)?,
                    neighbour: ck.linear(&format!("{p}.attn.neighbour"), d, d, false)?,
                },
                Mixing::Attention => NeighbourMix::Attention {
                    q: ck.linear(&format!("{p}.attn.query"), d, d, true)?,
                    k: ck.linear(&format!("{p}.attn.key"), d, d, true)?,
                    v: ck.linear(&format!("{p}.attn.value"), d, d, true)?,
                    out: ck.linear(&format!("{p}.attn.out"), d, d, true)?,
                    heads: config.encoder_heads,
                },
            };
            blocks.push(Block {
                norm1: ck.layer_norm(&format!("{p}.norm1"), d)?,
                mix,
                norm2: ck.layer_norm(&format!("{p}.norm2"), d)?,
                ff: Mlp {
                    first: ck.linear(&format!("{p}.ff.0"), d, config.encoder_ff, true)?,
                    second: ck.linear(&format!("{p}.ff.3"), config.encoder_ff, d, true)?,
                    activation: Activation::Gelu,
                },
            });
        }
        let [pool_q, pool_k, pool_v] = ck.in_proj("encoder.pool_attn", d)?;
        Ok(Self {
            octaves: config.position_octaves,
            embed: ck.linear("encoder.embed", inp, d, true)?,
            blocks,
            norm: ck.layer_norm("encoder.norm", d)?,
            pool_q,
            pool_k,
            pool_v,
            pool_out: ck.linear("encoder.pool_attn.out_proj", d, d, true)?,
            proj: ck.linear("encoder.proj", d, config.model_dim, true)?,
            heads: config.encoder_heads,
        })
    }

    /// Node states of every frame, encoded together (rows of all frames packed).
    pub fn encode(&self, frames: &[&FrameInput]) -> Vec<EncodedFrame> {
        let starts: Vec<usize> = frames
            .iter()
            .scan(0, |acc, f| {
                let s = *acc;
                *acc += f.features.len();
                Some(s)
            })
            .collect();
        let rows: usize = frames.iter().map(|f| f.features.len()).sum();
        let mut index = Neighbours {
            ends: Vec::with_capacity(rows),
            rows: Vec::with_capacity(rows * NEIGHBOURHOOD),
        };
        for (f, &start) in frames.iter().zip(&starts) {
            let n = f.features.len();
            for nb in &f.neighbours {
                let first = index.rows.len();
                let valid = nb.iter().filter(|&&j| j >= 0 && (j as usize) < n);
                index.rows.extend(valid.map(|&j| start + j as usize));
                if index.rows.len() == first {
                    // A node without edges reads its first slot, clamped (keeps the mean finite).
                    index.rows.push(start + (nb[0].max(0) as usize).min(n - 1));
                }
                index.ends.push(index.rows.len());
            }
        }
        let inp = 5 + 4 * self.octaves;
        let width = 2 * self.octaves;
        let mut x0 = Array2::<f32>::zeros((rows, inp));
        // A coordinate's sines and cosines, computed once per distinct value: positions lie
        // on the lattice, so a frame's nodes share a few dozen coordinates.
        let mut seen: HashMap<u32, usize> = HashMap::new();
        let mut table: Vec<f32> = Vec::new();
        for (row, feat) in frames.iter().flat_map(|f| &f.features).enumerate() {
            let r = x0.row_mut(row).into_slice().expect("row");
            r[..5].copy_from_slice(feat);
            for (c, &v) in feat[..2].iter().enumerate() {
                let at = *seen.entry(v.to_bits()).or_insert_with(|| {
                    table.resize(table.len() + width, 0.0);
                    let n = table.len();
                    fourier(v, self.octaves, &mut table[n - width..]);
                    n - width
                });
                r[5 + c * width..][..width].copy_from_slice(&table[at..at + width]);
            }
        }
        crate::stage!(flat(&x0), "enc_x0");
        let mut x = self.embed.forward(x0.view());
        crate::stage!(flat(&x), "enc_embed");
        for (i, b) in self.blocks.iter().enumerate() {
            let h = b.norm1.forward(x.view());
            crate::stage!(flat(&h), "enc{i}_norm1");
            let m = b.mix.forward(h.view(), &index);
            crate::stage!(flat(&m), "enc{i}_mix");
            x += &m;
            crate::stage!(flat(&x), "enc{i}_x1");
            let h = b.norm2.forward(x.view());
            crate::stage!(flat(&h), "enc{i}_norm2");
            x += &b.ff.forward(h.view());
            crate::stage!(flat(&x), "enc{i}_x2");
        }
        let x = self.norm.forward(x.view());
        crate::stage!(flat(&x), "enc_norm");
        let (keys, values) = (self.pool_k.forward(x.view()), self.pool_v.forward(x.view()));
        frames
            .iter()
            .zip(&starts)
            .map(|(f, &s)| {
                let rows = Slice::from(s..s + f.features.len());
                let own = |a: &Array2<f32>| a.slice_axis(Axis(0), rows).to_owned();
                EncodedFrame {
                    nodes: own(&x),
                    current: f.current,
                    keys_t: own(&keys).reversed_axes().as_standard_layout().into_owned(),
                    values: own(&values),
                    pooled: OnceLock::new(),
                }
            })
            .collect()
    }

    /// The latents `[K, model_dim]` of `frame` pooled under the `K` query biases `bias`
    /// `[K, encoder_dim]` of planner ids `ids` (or one latent without a bias: `None`), computed
    /// once for the first ids the frame is pooled under and kept in it.
    pub fn pool_for(
        &self,
        frame: &EncodedFrame,
        ids: &[usize],
        bias: Option<ArrayView2<'_, f32>>,
    ) -> Array2<f32> {
        match frame.pooled.get() {
            Some((kept, z)) if kept == ids => z.clone(),
            _ => {
                let z = self.pool(frame, bias);
                // Only the first ids are kept (a guided decision pools under the null ids next).
                let _ = frame.pooled.set((ids.to_vec(), z.clone()));
                z
            }
        }
    }

    /// [`Self::pool_for`] without keeping the result.
    fn pool(&self, frame: &EncodedFrame, bias: Option<ArrayView2<'_, f32>>) -> Array2<f32> {
        let cur = frame.nodes.row(frame.current);
        let k = bias.map_or(1, |b| b.nrows());
        let mut query = Array2::<f32>::zeros((k, cur.len()));
        for (i, mut row) in query.axis_iter_mut(Axis(0)).enumerate() {
            row.assign(&cur);
            if let Some(b) = bias {
                row += &b.row(i);
            }
        }
        let q = self.pool_q.forward(query.view());
        let y = attend(
            q.view(),
            frame.keys_t.view(),
            frame.values.view(),
            self.heads,
        );
        crate::stage!(flat(&y), "pool_y");
        let z = self.proj.forward(self.pool_out.forward(y.view()).view());
        crate::stage!(flat(&z), "pool_z");
        z
    }
}

impl NeighbourMix {
    fn forward(&self, h: ArrayView2<'_, f32>, index: &Neighbours) -> Array2<f32> {
        match self {
            NeighbourMix::Mean { own, neighbour } => {
                let mut y = own.forward(h);
                let nb = neighbour.forward(h);
                let (d, nb) = (nb.ncols(), flat(&nb));
                let ys = y.as_slice_mut().expect("standard layout");
                // As torch's sparse product: each node's neighbours in index order, one
                // multiply-add each from zero, the sum added to `own` once.
                let (mut sorted, mut sum) = (Vec::new(), vec![0.0f32; d]);
                for (row, idx) in ys.chunks_exact_mut(d).zip(index.iter()) {
                    let w = 1.0 / idx.len() as f32;
                    sorted.clear();
                    sorted.extend_from_slice(idx);
                    sorted.sort_unstable();
                    sum.fill(0.0);
                    for &j in &sorted {
                        for (s, v) in sum.iter_mut().zip(&nb[j * d..][..d]) {
                            *s = w.mul_add(*v, *s);
                        }
                    }
                    for (y, s) in row.iter_mut().zip(&sum) {
                        *y += s;
                    }
                }
                y
            }
            NeighbourMix::Attention {
                q,
                k,
                v,
                out,
                heads,
            } => {
                let (qs, ks, vs) = (q.forward(h), k.forward(h), v.forward(h));
                let d = qs.ncols();
                let hd = d / heads;
                let scale = (hd as f32).powf(-0.5);
                let mut y = Array2::<f32>::zeros(qs.raw_dim());
                let mut scores = Vec::new();
                for (r, idx) in index.iter().enumerate() {
                    for hh in 0..*heads {
                        let cols = hh * hd..(hh + 1) * hd;
                        scores.clear();
                        for &j in idx {
                            let dot: f32 = (cols.clone())
                                .map(|c| qs[[r, c]] * scale * ks[[j, c]])
                                .sum();
                            scores.push(dot);
                        }
                        softmax(&mut scores);
                        for (&j, &p) in idx.iter().zip(&scores) {
                            for c in cols.clone() {
                                y[[r, c]] += p * vs[[j, c]];
                            }
                        }
                    }
                }
                out.forward(y.view())
            }
        }
    }
}

/// Multi-head attention of queries `q` `[k, d]` (projected, not yet scaled) over keys given
/// transposed, `keys_t` `[d, n]`, and values `[n, d]`: `[k, d]`. As the torch module's
/// `pool_candidates` computes it: each score and each weighted value is a sum taken in float64
/// (exact products), then rounded, the correctly rounded sum but in the rarest cases (a float32
/// rounding boundary within float64's error of the sum); the softmax is torch's ([`softmax`]).
pub fn attend(
    q: ArrayView2<'_, f32>,
    keys_t: ArrayView2<'_, f32>,
    values: ArrayView2<'_, f32>,
    heads: usize,
) -> Array2<f32> {
    let (k, d) = q.dim();
    let n = keys_t.ncols();
    let hd = d / heads;
    let scale = (hd as f32).powf(-0.5);
    let kt = keys_t.as_standard_layout();
    let kt = kt.as_slice().expect("standard layout");
    let values = values.as_standard_layout();
    let vs = values.as_slice().expect("standard layout");
    let mut y = vec![0.0f32; k * d];
    let mut acc = vec![0.0f64; n.max(hd)];
    let mut p = vec![0.0f32; n];
    for c in (0..d).step_by(hd) {
        for i in 0..k {
            let scores = &mut acc[..n];
            scores.fill(0.0);
            for f in c..c + hd {
                let qf = q[[i, f]] * scale;
                for (s, &kv) in scores.iter_mut().zip(&kt[f * n..][..n]) {
                    *s += qf as f64 * kv as f64;
                }
            }
            for (p, s) in p.iter_mut().zip(scores.iter()) {
                *p = *s as f32;
            }
            softmax(&mut p);
            let sums = &mut acc[..hd];
            sums.fill(0.0);
            for (j, &w) in p.iter().enumerate() {
                for (s, &v) in sums.iter_mut().zip(&vs[j * d + c..][..hd]) {
                    *s += w as f64 * v as f64;
                }
            }
            for (y, s) in y[i * d + c..][..hd].iter_mut().zip(sums.iter()) {
                *y = *s as f32;
            }
        }
    }
    Array2::from_shape_vec((k, d), y).expect("output shape")
}

/// Sines and cosines of one coordinate `v` of a node's position (feature units) at
/// wavelengths `16 m * 2^k`, `k < octaves`, into `out` `[2 * octaves]`: the sines, then the
/// cosines; a node's features hold x's, then y's (`pcdp.model.encoder.fourier_positions`).
fn fourier(v: f32, octaves: usize, out: &mut [f32]) {
    let scale = pcdp_graph::observation::POSITION_SCALE_M as f32;
    for o in 0..octaves {
        let wavelength = 16.0 * (1u32 << o) as f32;
        let angle = (v * scale) * (std::f32::consts::TAU / wavelength);
        // In float64, rounded (as the torch module takes them): the same bits everywhere.
        out[o] = (angle as f64).sin() as f32;
        out[octaves + o] = (angle as f64).cos() as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attend_is_multi_head_softmax_attention() {
        let (k, n, d, heads) = (3, 37, 8, 2);
        let value = |i: usize| ((i * 7919) % 103) as f32 / 51.0 - 1.0;
        let q = Array2::from_shape_fn((k, d), |(i, f)| value(i * d + f));
        let keys = Array2::from_shape_fn((n, d), |(j, f)| value(500 + j * d + f));
        let values = Array2::from_shape_fn((n, d), |(j, f)| value(900 + j * d + f));
        let y = attend(q.view(), keys.t(), values.view(), heads);
        let hd = d / heads;
        for i in 0..k {
            for h in 0..heads {
                let cols = h * hd..(h + 1) * hd;
                let s: Vec<f64> = (0..n)
                    .map(|j| {
                        cols.clone()
                            .map(|f| q[[i, f]] as f64 * keys[[j, f]] as f64)
                            .sum::<f64>()
                            / (hd as f64).sqrt()
                    })
                    .collect();
                let max = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let e: Vec<f64> = s.iter().map(|v| (v - max).exp()).collect();
                let total: f64 = e.iter().sum();
                for f in cols.clone() {
                    let want: f64 =
                        (0..n).map(|j| e[j] * values[[j, f]] as f64).sum::<f64>() / total;
                    assert!(
                        (y[[i, f]] as f64 - want).abs() < 1e-5,
                        "query {i} feature {f}"
                    );
                }
            }
        }
    }
}
