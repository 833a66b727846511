//! The policy runtime on the shipped models: malformed files are clear errors naming the file,
//! sampling is the same on any thread count, and learned episodes run to their end.

use std::path::{Path, PathBuf};

use pcdp_policy::learned::ResolvedMethod;
use pcdp_policy::{FrameInput, LearnedMethod, Network, Policy, Sampler, SeededNoise, run_episode};
use pcdp_sim::{Episode, EpisodeConfig};

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

/// The shipped PCDP checkpoint split into its header (JSON) and data.
fn parts() -> (serde_json::Map<String, serde_json::Value>, Vec<u8>) {
    let bytes = std::fs::read(models().join("pcdp-cpu.safetensors")).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    (header.as_object().unwrap().clone(), bytes[8 + n..].to_vec())
}

fn write(dir: &Path, header: &serde_json::Map<String, serde_json::Value>, data: &[u8]) -> PathBuf {
    let text = serde_json::to_vec(header).unwrap();
    let mut out = (text.len() as u64).to_le_bytes().to_vec();
    out.extend(text);
    out.extend(data);
    let path = dir.join("model.safetensors");
    std::fs::write(&path, out).unwrap();
    path
}

fn load_error(path: &Path) -> String {
    match Network::load(path) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_checkpoints_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (header, data) = parts();
    // the untouched file loads
    assert!(Network::load(&write(dir.path(), &header, &data)).is_ok());

    let mut wrong_shape = header.clone();
    wrong_shape["denoiser.head.bias"]["shape"] = serde_json::json!([5, 2]);
    let e = load_error(&write(dir.path(), &wrong_shape, &data));
    assert!(
        e.contains("model.safetensors") && e.contains("denoiser.head.bias"),
        "{e}"
    );

    let mut missing = header.clone();
    let entry = missing.remove("encoder.proj.weight").unwrap();
    missing.insert("encoder.projection.weight".into(), entry);
    let e = load_error(&write(dir.path(), &missing, &data));
    assert!(e.contains("missing tensor encoder.proj.weight"), "{e}");

    let mut unknown = header.clone();
    let meta = unknown["__metadata__"].as_object_mut().unwrap();
    let config = meta["model_config"]
        .as_str()
        .unwrap()
        .replace("\"mean\"", "\"conv\"");
    meta.insert("model_config".into(), config.into());
    let e = load_error(&write(dir.path(), &unknown, &data));
    assert!(e.contains("bad model config") && e.contains("conv"), "{e}");

    let mut extra = header.clone();
    let copy = extra["denoiser.head.bias"].clone();
    extra.insert("denoiser.extra.weight".into(), copy);
    let e = load_error(&write(dir.path(), &extra, &data));
    assert!(e.contains("model.safetensors"), "{e}");

    // a header that says it is longer than the file
    let path = write(dir.path(), &header, &data);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[..8].copy_from_slice(&(u64::MAX / 2).to_le_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let e = load_error(&path);
    assert!(
        e.contains("model.safetensors") && e.contains("safetensors"),
        "{e}"
    );

    let e = load_error(dir.path());
    assert!(e.contains("not a regular file"), "{e}");
    let e = load_error(&dir.path().join("absent.safetensors"));
    assert!(e.contains("absent.safetensors"), "{e}");
}

#[cfg(unix)]
#[test]
fn a_fifo_is_refused_without_waiting_for_a_writer() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.safetensors");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        return; // no mkfifo here
    }
    assert!(load_error(&fifo).contains("not a regular file"));
}

fn pcdp_rerank() -> ResolvedMethod {
    let spec: LearnedMethod = "pcdp/per-planner:1/joint/paper".parse().unwrap();
    ResolvedMethod::resolve(spec, &models()).unwrap()
}

fn episode() -> Episode {
    let map = pcdp_map::generator::generate(
        &pcdp_map::generator::GeneratorParams::for_size(40.0).unwrap(),
        2,
    )
    .unwrap();
    let config = EpisodeConfig {
        agents: 3,
        seed: 4,
        max_steps: Some(24),
        ..EpisodeConfig::default()
    };
    Episode::new(map, &config).unwrap()
}

#[test]
fn learned_episodes_are_the_same_on_any_thread_count() {
    let method = pcdp_rerank();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut m = pool
            .install(|| run_episode(episode(), &method, Sampler::DEFAULT, 9))
            .unwrap();
        (m.wall_s, m.plan_ms_per_step) = (0.0, 0.0);
        serde_json::to_string(&m).unwrap()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    let other_seed = {
        let mut m = run_episode(episode(), &method, Sampler::DEFAULT, 10).unwrap();
        (m.wall_s, m.plan_ms_per_step) = (0.0, 0.0);
        serde_json::to_string(&m).unwrap()
    };
    assert_ne!(one, other_seed, "the sampling seed changes the candidates");
}

#[test]
fn a_hybrid_with_a_classical_plan_and_ddpm_runs_to_its_end() {
    let spec: LearnedMethod = "dare/samples:4/joint/frontier_gain/extra:tare"
        .parse()
        .unwrap();
    let method = ResolvedMethod::resolve(spec, &models()).unwrap();
    let m = run_episode(episode(), &method, "ddpm:20".parse().unwrap(), 1).unwrap();
    assert!(m.steps > 0 && m.steps <= 24);
    assert!(m.d_max > 0.0);
}

#[test]
fn a_model_without_planner_ids_refuses_per_planner_candidates() {
    let spec: LearnedMethod = "dare/per-planner:1/joint/paper".parse().unwrap();
    let e = ResolvedMethod::resolve(spec, &models())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("dare-cpu.safetensors") && e.contains("not planner-conditioned"),
        "{e}"
    );
}

#[test]
fn methods_on_one_model_share_one_load_and_planners_are_skipped() {
    let names: Vec<String> = ["nearest", "pcdp-rerank", "pcdp-gain", "dare-rerank"]
        .map(String::from)
        .into();
    let resolved = pcdp_policy::learned::resolve_methods(&names, &models()).unwrap();
    let got: Vec<&str> = resolved.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(got, ["pcdp-rerank", "pcdp-gain", "dare-rerank"]);
    assert!(std::sync::Arc::ptr_eq(
        &resolved[0].1.network,
        &resolved[1].1.network
    ));
    assert!(!std::sync::Arc::ptr_eq(
        &resolved[0].1.network,
        &resolved[2].1.network
    ));
    assert_eq!(resolved[0].1.model_sha256, resolved[1].1.model_sha256);
    let e = pcdp_policy::learned::resolve_methods(&["dare/null:4/joint/paper".into()], &models())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("method dare/null:4/joint/paper: ") && e.contains("not planner-conditioned"),
        "{e}"
    );
}

#[test]
fn a_frame_pooled_at_the_last_decision_gives_what_a_fresh_policy_computes() {
    // The previous frame's pooled latents are kept from the decision that pooled it as the
    // current frame: a warm policy must sample what a policy without any cache samples, under
    // the same planner ids and under others.
    let net = std::sync::Arc::new(Network::load(&models().join("pcdp-cpu.safetensors")).unwrap());
    let mut ep = episode();
    let mut history = pcdp_sim::frames::FrameHistory::new();
    let mut nearest = pcdp_sim::planners::planner_by_name("nearest", 0).unwrap();
    let first = pcdp_policy::learned::live_frames(&ep, &mut history);
    ep.step(nearest.as_mut());
    let second = pcdp_policy::learned::live_frames(&ep, &mut history);
    assert_ne!(first[0][1], second[0][1], "the episode moved on");
    let ids_a = vec![vec![0, 1, 2, 3]; 3];
    let ids_b = vec![vec![4, 5, 6, 7]; 3];
    let sample = |policy: &mut Policy, frames: &[[FrameInput; 2]], ids: &[Vec<usize>]| {
        let mut noise = SeededNoise::new(3);
        policy
            .sample_actions(frames, ids, None, &mut noise)
            .unwrap()
    };
    for ids in [&ids_a, &ids_b] {
        let mut warm = Policy::new(net.clone(), Sampler::DEFAULT);
        sample(&mut warm, &first, &ids_a);
        let mut fresh = Policy::new(net.clone(), Sampler::DEFAULT);
        assert_eq!(
            sample(&mut warm, &second, ids),
            sample(&mut fresh, &second, ids)
        );
    }
}
