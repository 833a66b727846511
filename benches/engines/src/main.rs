//! One denoising pass of a shipped model (`Denoiser.forward_cached`: the candidates' noisy
//! actions, one timestep, the static memory's cross-attention cache) in four engines, on the
//! same inputs, single-threaded:
//!
//! - `pcdp-policy`: the runtime's own pass (hand-written kernels over matrixmultiply);
//! - `tract`: tract-onnx running `pcdp-export-onnx`'s `denoiser_step.onnx`, optimised for the
//!   benchmark's shapes;
//! - `candle`: candle-core/candle-nn reading the safetensors and building the same pass;
//! - `torch`: torch eager on one thread (`torch_pass.py`, a child process).
//!
//! Each engine's prediction is checked against pcdp-policy's (max abs difference) before it is
//! timed; the JSON printed holds the median and p95 of one pass and of ten chained passes (a
//! DDIM-10 decision's denoiser work, without the sampler's elementwise updates).
//! See README.md for the command.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail, ensure};
use candle_core::{DType, Device, Tensor};
use candle_nn::{Linear, Module};
use ndarray::Array2;
use pcdp_policy::checkpoint::Checkpoint;
use pcdp_policy::denoiser::{Denoiser, Scratch};
use serde_json::{Value, json};
mod candle_pass;

use candle_pass::CandleDenoiser;
use tract_onnx::prelude::{
    Datum, Framework, InferenceFact, InferenceModelExt, IntoRunnable, IntoTValue, TValue, tvec,
};

/// tract's tensor (`Tensor` is candle's here).
type TractTensor = tract_onnx::prelude::Tensor;

/// DDIM-10's timesteps over 1000 training steps (the values do not change the cost).
const DDIM10: [usize; 10] = [900, 800, 700, 600, 500, 400, 300, 200, 100, 0];

struct Args {
    model: PathBuf,
    onnx: PathBuf,
    python: Option<PathBuf>,
    agents: usize,
    k: usize,
    passes: usize,
    decisions: usize,
    rounds: usize,
}

fn args() -> Result<Args> {
    let mut a = Args {
        model: "models/pcdp-cpu.safetensors".into(),
        onnx: "target/engines/onnx/denoiser_step.onnx".into(),
        python: Some(".venv/bin/python".into()),
        agents: 4,
        k: 8,
        passes: 300,
        decisions: 40,
        rounds: 5,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().with_context(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--model" => a.model = value()?.into(),
            "--onnx" => a.onnx = value()?.into(),
            "--python" => a.python = Some(value()?.into()),
            "--no-torch" => a.python = None,
            "--agents" => a.agents = value()?.parse()?,
            "--k" => a.k = value()?.parse()?,
            "--passes" => a.passes = value()?.parse()?,
            "--decisions" => a.decisions = value()?.parse()?,
            "--rounds" => a.rounds = value()?.parse::<usize>()?.max(1),
            _ => bail!(
                "unknown argument {flag}; flags: --model, --onnx, --python, --no-torch, \
                 --agents, --k, --passes, --decisions, --rounds"
            ),
        }
    }
    Ok(a)
}

/// Standard normal draws from a fixed xorshift stream (Box-Muller).
fn normals(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (u, v) = (uniform(), uniform());
            ((-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()) as f32
        })
        .collect()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "outputs of different sizes");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Median and p95 (nearest rank) in ms.
fn stats(mut ms: Vec<f64>) -> Value {
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((q * ms.len() as f64).ceil() as usize).clamp(1, ms.len()) - 1];
    json!({"median": at(0.5), "p95": at(0.95), "samples": ms.len()})
}

/// An engine: the prediction for noisy actions `[B * T_p * A]` at timestep `t`.
type Pass<'a> = Box<dyn FnMut(&[f32], usize) -> Result<Vec<f32>> + 'a>;

/// Samples (ms) of one engine: single passes and runs of ten chained passes.
#[derive(Default)]
struct Samples {
    one: Vec<f64>,
    ten: Vec<f64>,
}

/// One round of `pass`: warm-up, `passes` single passes (timesteps cycling through DDIM-10's),
/// `decisions` runs of ten chained passes.
fn time_round(
    pass: &mut Pass<'_>,
    sample: &[f32],
    passes: usize,
    decisions: usize,
    into: &mut Samples,
) -> Result<()> {
    for _ in 0..10 {
        pass(sample, DDIM10[0])?;
    }
    for i in 0..passes {
        let t0 = Instant::now();
        std::hint::black_box(pass(sample, DDIM10[i % 10])?);
        into.one.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    for _ in 0..decisions {
        let t0 = Instant::now();
        let mut x = sample.to_vec();
        for &t in &DDIM10 {
            x = pass(&x, t)?;
        }
        std::hint::black_box(x);
        into.ten.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    Ok(())
}

fn write_f32(path: &Path, v: &[f32]) -> Result<()> {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

fn read_f32(path: &Path) -> Result<Vec<f32>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

fn main() -> Result<()> {
    let args = args()?;
    for var in ["RAYON_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"] {
        ensure!(
            std::env::var(var).as_deref() == Ok("1"),
            "set {var}=1: every engine is measured on one thread (see README.md)"
        );
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .ok();
    let mut ck = Checkpoint::read(&args.model)?;
    let config = ck.config.clone();
    let den = Denoiser::load(&mut ck, &config)?;
    let (d, t, a, layers) = (
        config.model_dim,
        config.pred_horizon,
        config.action_dim,
        config.denoiser_layers,
    );
    let m = den.memory_rows;
    let b = args.agents * args.k;

    // The same inputs for every engine: noisy actions, and the cache of static memory rows
    // computed from random condition tokens (the values do not change the cost).
    let sample = normals(b * t * a, 1);
    let cond = Array2::from_shape_vec((b * m, d), normals(b * m * d, 2))?;
    let memory = den.static_memory(cond);
    let cache = den.cache(memory.view());
    let weights = candle_core::safetensors::load(&args.model, &Device::Cpu)?;
    let mem = Tensor::from_vec(
        memory.iter().copied().collect::<Vec<f32>>(),
        (b, m, d),
        &Device::Cpu,
    )?;
    let (mut ks, mut vs) = (Vec::new(), Vec::new());
    for l in 0..layers {
        let w = &weights[&format!("denoiser.decoder.layers.{l}.multihead_attn.in_proj_weight")];
        let bias = &weights[&format!("denoiser.decoder.layers.{l}.multihead_attn.in_proj_bias")];
        for (i, out) in [(1, &mut ks), (2, &mut vs)] {
            let lin = Linear::new(w.narrow(0, i * d, d)?, Some(bias.narrow(0, i * d, d)?));
            out.push(lin.forward(&mem)?);
        }
    }
    let keys = Tensor::stack(&ks, 1)?.to_dtype(DType::F32)?.contiguous()?; // [B, L, m, D]
    let values = Tensor::stack(&vs, 1)?.contiguous()?;
    let keys_v: Vec<f32> = keys.flatten_all()?.to_vec1()?;
    let values_v: Vec<f32> = values.flatten_all()?.to_vec1()?;

    // pcdp-policy: the time token (its cross-attention keys and values), then the cached pass
    let mut scratch = Scratch::default();
    let mut pcdp: Pass = Box::new(move |x: &[f32], step: usize| {
        let tok = den.time_token(step);
        let mut out = vec![0.0f32; x.len()];
        den.forward_cached(x, &tok, &cache, &mut scratch, &mut out);
        Ok(out)
    });
    let reference = pcdp(&sample, DDIM10[0])?;

    // tract, optimised for these shapes
    let onnx_err = || {
        format!(
            "{}: run `pcdp-export-onnx pcdp --out DIR` first (README.md)",
            args.onnx.display()
        )
    };
    let plan = tract_onnx::onnx()
        .model_for_path(&args.onnx)
        .with_context(onnx_err)?
        .with_input_fact(
            0,
            InferenceFact::dt_shape(f32::datum_type(), tvec!(b, t, a)),
        )?
        .with_input_fact(1, InferenceFact::dt_shape(i64::datum_type(), tvec!(1)))?
        .with_input_fact(
            2,
            InferenceFact::dt_shape(f32::datum_type(), tvec!(b, layers, m, d)),
        )?
        .with_input_fact(
            3,
            InferenceFact::dt_shape(f32::datum_type(), tvec!(b, layers, m, d)),
        )?
        .into_optimized()?
        .into_runnable()?;
    let tk: TValue = TractTensor::from_shape(&[b, layers, m, d], &keys_v)?.into_tvalue();
    let tv: TValue = TractTensor::from_shape(&[b, layers, m, d], &values_v)?.into_tvalue();
    let mut tract: Pass = Box::new(move |x: &[f32], step: usize| {
        let s = TractTensor::from_shape(&[b, t, a], x)?.into_tvalue();
        let ts = TractTensor::from_shape(&[1], &[step as i64])?.into_tvalue();
        let out = plan.run(tvec![s, ts, tk.clone(), tv.clone()])?;
        Ok(out[0]
            .to_plain_array_view::<f32>()?
            .iter()
            .copied()
            .collect())
    });

    // candle
    let cd = CandleDenoiser::load(&weights, d, config.denoiser_heads, layers)?;
    let mut candle: Pass = Box::new(move |x: &[f32], step: usize| {
        let s = Tensor::from_slice(x, (b, t, a), &Device::Cpu)?;
        let out = cd.forward(&s, step, &keys, &values)?;
        Ok(out.flatten_all()?.to_vec1()?)
    });

    // torch eager, one thread, in a child process on the same inputs (once per round)
    let dir = std::env::temp_dir().join(format!("pcdp-engines-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    write_f32(&dir.join("sample.f32"), &sample)?;
    write_f32(&dir.join("keys.f32"), &keys_v)?;
    write_f32(&dir.join("values.f32"), &values_v)?;
    let (per_round, dec_round) = (
        args.passes.div_ceil(args.rounds),
        args.decisions.div_ceil(args.rounds),
    );
    let torch_round = |python: &Path, into: &mut Samples| -> Result<(Value, f32)> {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("torch_pass.py");
        let out = Command::new(python)
            .arg(&script)
            .args(["--model".as_ref(), args.model.as_os_str()])
            .args(["--dir".as_ref(), dir.as_os_str()])
            .args(["--candidates", &b.to_string()])
            .args(["--passes", &per_round.to_string()])
            .args(["--decisions", &dec_round.to_string()])
            .args(["--timesteps", &DDIM10.map(|x| x.to_string()).join(",")])
            .output()
            .with_context(|| format!("running {}", python.display()))?;
        ensure!(
            out.status.success(),
            "torch_pass.py failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r: Value = serde_json::from_slice(&out.stdout).context("torch_pass.py's JSON")?;
        let floats = |k: &str| -> Vec<f64> {
            r[k].as_array()
                .map(|v| v.iter().filter_map(Value::as_f64).collect())
                .unwrap_or_default()
        };
        into.one.extend(floats("pass_samples"));
        into.ten.extend(floats("ddim10_samples"));
        let diff = max_abs_diff(&read_f32(&dir.join("prediction.f32"))?, &reference);
        Ok((json!({"torch": r["torch"], "threads": r["threads"]}), diff))
    };

    // Rounds: every engine in turn, so that the machine's load falls on all of them alike.
    let names = ["pcdp-policy", "tract", "candle"];
    let mut passes_of: [&mut Pass; 3] = [&mut pcdp, &mut tract, &mut candle];
    let mut diffs = Vec::new();
    for pass in passes_of.iter_mut() {
        diffs.push(max_abs_diff(&pass(&sample, DDIM10[0])?, &reference));
    }
    let mut samples: Vec<Samples> = (0..4).map(|_| Samples::default()).collect();
    let mut torch_info = None;
    for round in 0..args.rounds {
        for (i, pass) in passes_of.iter_mut().enumerate() {
            time_round(pass, &sample, per_round, dec_round, &mut samples[i])?;
        }
        if let Some(python) = &args.python {
            torch_info = Some(torch_round(python, &mut samples[3])?);
        }
        eprintln!("round {} of {} done", round + 1, args.rounds);
    }
    std::fs::remove_dir_all(&dir).ok();
    let mut engines = serde_json::Map::new();
    for (i, s) in samples.into_iter().enumerate() {
        let (name, diff, extra) = match (i, &torch_info) {
            (3, Some((info, diff))) => ("torch", *diff, info.clone()),
            (3, None) => continue,
            _ => (names[i], diffs[i], json!({})),
        };
        let mut r = json!({
            "pass_ms": stats(s.one),
            "ddim10_ms": stats(s.ten),
            "max_abs_diff_vs_pcdp_policy": diff,
        });
        if let (Some(r), Some(extra)) = (r.as_object_mut(), extra.as_object()) {
            r.extend(extra.clone());
        }
        eprintln!("{name}: {r}");
        engines.insert(name.into(), r);
    }

    let med = |e: &Value, k: &str| e[k]["median"].as_f64().unwrap_or(f64::NAN);
    let (p1, p10) = (
        med(&engines["pcdp-policy"], "pass_ms"),
        med(&engines["pcdp-policy"], "ddim10_ms"),
    );
    for e in engines.values_mut() {
        let (e1, e10) = (med(e, "pass_ms"), med(e, "ddim10_ms"));
        e["median_vs_pcdp_policy"] = json!({"pass": e1 / p1, "ddim10": e10 / p10});
    }
    let report = json!({
        "pcdp_policy_build": {
            "commit": env!("PCDP_POLICY_COMMIT"),
            "changes": env!("PCDP_POLICY_CHANGES"),
        },
        "model": args.model,
        "onnx": args.onnx,
        "candidates": b,
        "action_rows": b * t,
        "model_dim": d,
        "decoder_layers": layers,
        "threads": 1,
        "engines": engines,
    });
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
