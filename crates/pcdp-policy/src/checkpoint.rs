//! Reading a shipped checkpoint: one safetensors file holding the weights, the model's config
//! (`model_config`), the format (`pcdp_format`) and the observation/action contract, as
//! `pcdp.checkpoint.save_checkpoint` writes it. Nothing but the file is read: no pickle, no
//! Python. Every problem is an error naming the file.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use ndarray::{Array1, Array2, Axis, Slice};
use safetensors::{Dtype, SafeTensors};

use crate::config::{Contract, ModelConfig};
use crate::error::PolicyError;
use crate::nn::{LayerNorm, Linear};

/// The layout version this runtime reads.
pub const FORMAT: &str = "pcdp-policy/1";
/// The largest checkpoint file read (far above any model's; a bigger file is refused before
/// it is read).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// A checkpoint's tensors by name, handed out once each, and its config.
pub struct Checkpoint {
    /// The file.
    pub path: std::path::PathBuf,
    /// The model's config.
    pub config: ModelConfig,
    /// Training metadata (`extra`), as JSON.
    pub extra: serde_json::Value,
    tensors: BTreeMap<String, (Vec<usize>, Vec<f32>)>,
}

impl Checkpoint {
    /// Reads and checks `path` (a regular file, at most [`MAX_FILE_BYTES`], safetensors with
    /// this format, a config this runtime can run, this build's contract, float32 tensors).
    pub fn read(path: &Path) -> Result<Self, PolicyError> {
        Self::parse(path, &read_file(path)?)
    }

    /// The checkpoint in `bytes` (read from `path`, which names it in errors).
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<Self, PolicyError> {
        let bad = |problem: String| PolicyError::checkpoint(path, problem);
        let (_, meta) = SafeTensors::read_metadata(bytes)
            .map_err(|e| bad(format!("not a readable safetensors checkpoint ({e})")))?;
        let metadata = meta.metadata().clone().unwrap_or_default();
        let format = metadata.get("pcdp_format").map(String::as_str);
        if format != Some(FORMAT) {
            return Err(bad(format!("format {format:?}, expected {FORMAT:?}")));
        }
        let config_json = metadata
            .get("model_config")
            .ok_or_else(|| bad("no model_config in the metadata".into()))?;
        let config: ModelConfig = serde_json::from_str(config_json)
            .map_err(|e| bad(format!("bad model config in metadata ({e})")))?;
        if let Some(problem) = config.problem() {
            return Err(bad(format!("model config: {problem}")));
        }
        if let Some(c) = metadata.get("contract") {
            let contract: Contract = serde_json::from_str(c)
                .map_err(|e| bad(format!("bad contract in metadata ({e})")))?;
            if contract != Contract::this_build() {
                return Err(bad(format!(
                    "trained with another observation/action contract ({contract:?}; this build \
                     {:?})",
                    Contract::this_build()
                )));
            }
        }
        let extra = match metadata.get("extra") {
            Some(e) => serde_json::from_str(e).map_err(|e| bad(format!("bad extra ({e})")))?,
            None => serde_json::Value::Null,
        };
        let st = SafeTensors::deserialize(bytes)
            .map_err(|e| bad(format!("not a readable safetensors checkpoint ({e})")))?;
        let mut tensors = BTreeMap::new();
        for (name, view) in st.tensors() {
            if view.dtype() != Dtype::F32 {
                return Err(bad(format!(
                    "tensor {name} is {:?}, expected F32",
                    view.dtype()
                )));
            }
            let data: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if data.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("tensor {name} has NaN or infinite values")));
            }
            tensors.insert(name, (view.shape().to_vec(), data));
        }
        Ok(Self {
            path: path.to_path_buf(),
            config,
            extra,
            tensors,
        })
    }

    fn take(&mut self, name: &str, shape: &[usize]) -> Result<Vec<f32>, PolicyError> {
        let (found, data) = self
            .tensors
            .remove(name)
            .ok_or_else(|| PolicyError::checkpoint(&self.path, format!("missing tensor {name}")))?;
        if found != shape {
            return Err(PolicyError::checkpoint(
                &self.path,
                format!("tensor {name} has shape {found:?}, the model needs {shape:?}"),
            ));
        }
        Ok(data)
    }

    /// The tensor `name` of `shape` as a matrix `[rows, cols]` (`shape`'s product must be it).
    pub fn matrix(
        &mut self,
        name: &str,
        shape: &[usize],
        rows: usize,
        cols: usize,
    ) -> Result<Array2<f32>, PolicyError> {
        let data = self.take(name, shape)?;
        Ok(Array2::from_shape_vec((rows, cols), data).expect("shape checked"))
    }

    /// The vector `name` of length `n`.
    pub fn vector(&mut self, name: &str, n: usize) -> Result<Array1<f32>, PolicyError> {
        Ok(Array1::from_vec(self.take(name, &[n])?))
    }

    /// The linear layer `prefix` (`.weight` `[out, in]`, `.bias` `[out]` if `bias`).
    pub fn linear(
        &mut self,
        prefix: &str,
        inp: usize,
        out: usize,
        bias: bool,
    ) -> Result<Linear, PolicyError> {
        let weight = self.matrix(&format!("{prefix}.weight"), &[out, inp], out, inp)?;
        let bias = if bias {
            Some(self.vector(&format!("{prefix}.bias"), out)?)
        } else {
            None
        };
        Ok(Linear::new(weight, bias))
    }

    /// The layer norm `prefix` of width `dim`.
    pub fn layer_norm(&mut self, prefix: &str, dim: usize) -> Result<LayerNorm, PolicyError> {
        Ok(LayerNorm {
            weight: self.vector(&format!("{prefix}.weight"), dim)?,
            bias: self.vector(&format!("{prefix}.bias"), dim)?,
        })
    }

    /// The packed attention in-projection `prefix` (`in_proj_weight` `[3 d, d]`), split into
    /// its query, key and value maps.
    pub fn in_proj(&mut self, prefix: &str, d: usize) -> Result<[Linear; 3], PolicyError> {
        let (weight, bias) = self.in_proj_tensors(prefix, d)?;
        let part = |i: usize| {
            let rows = Slice::from(i * d..(i + 1) * d);
            Linear::new(
                weight.slice_axis(Axis(0), rows).to_owned(),
                Some(bias.slice_axis(Axis(0), rows).to_owned()),
            )
        };
        Ok([part(0), part(1), part(2)])
    }

    /// The packed attention in-projection `prefix` as one map `d -> 3 d` (query, key, value).
    pub fn in_proj_fused(&mut self, prefix: &str, d: usize) -> Result<Linear, PolicyError> {
        let (weight, bias) = self.in_proj_tensors(prefix, d)?;
        Ok(Linear::new(weight, Some(bias)))
    }

    fn in_proj_tensors(
        &mut self,
        prefix: &str,
        d: usize,
    ) -> Result<(Array2<f32>, Array1<f32>), PolicyError> {
        let weight = self.matrix(&format!("{prefix}.in_proj_weight"), &[3 * d, d], 3 * d, d)?;
        let bias = self.vector(&format!("{prefix}.in_proj_bias"), 3 * d)?;
        Ok((weight, bias))
    }

    /// Drops the tensors sampling never reads (those under `prefix`).
    pub fn skip(&mut self, prefix: &str) {
        self.tensors.retain(|k, _| !k.starts_with(prefix));
    }

    /// An error if a tensor was not used (the file is of another architecture).
    pub fn finish(self) -> Result<(), PolicyError> {
        match self.tensors.keys().next() {
            None => Ok(()),
            Some(_) => {
                let names: Vec<_> = self.tensors.keys().take(5).cloned().collect();
                Err(PolicyError::checkpoint(
                    &self.path,
                    format!("unexpected tensors {names:?} for its model config"),
                ))
            }
        }
    }
}

/// The file's bytes; a path that is no regular file (a folder, a FIFO, a device) or is larger
/// than [`MAX_FILE_BYTES`] is refused before anything is read.
pub fn read_file(path: &Path) -> Result<Vec<u8>, PolicyError> {
    let bad = |problem: String| PolicyError::checkpoint(path, problem);
    let meta = std::fs::metadata(path).map_err(|e| bad(format!("cannot read ({e})")))?;
    if !meta.is_file() {
        return Err(bad("not a regular file".into()));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(bad(format!(
            "{} bytes; a checkpoint is at most {MAX_FILE_BYTES}",
            meta.len()
        )));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| bad(format!("cannot read ({e})")))?;
    Ok(bytes)
}
