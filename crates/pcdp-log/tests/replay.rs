//! A demonstration episode replays into a Foxglove log, step for step.

use std::path::{Path, PathBuf};

use pcdp_demos::schema::class_id;
use pcdp_demos::{Dataset, Detail, EpisodeRecord, Filter, GenerateConfig, MapSet, generate};
use pcdp_log::{LogStart, replay_to_log};

/// A fresh, empty folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pcdp-log-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn config(out: &Path, planners: &[&str], per_planner: u64) -> GenerateConfig {
    let ids = planners.iter().map(|p| class_id(p).unwrap()).collect();
    let maps = MapSet::Generated {
        count: 5,
        size_m: 40.0,
        first_seed: 7,
    };
    GenerateConfig::new(maps, ids, per_planner, 11, out)
}

fn full(dir: &Path) -> Vec<EpisodeRecord> {
    Dataset::load(dir, Detail::Full, &Filter::default())
        .unwrap()
        .episodes
}

#[test]
fn an_episode_replays_into_a_foxglove_log_step_for_step() {
    let dir = scratch("replay");
    let mut cfg = config(&dir, &["nearest", "tare"], 1);
    cfg.agents = 2;
    generate(&cfg).unwrap();
    let episodes = full(&dir);
    let e = &episodes[1];
    let logs = scratch("replay-logs");
    let out = logs.join("run.mcap");
    let r = replay_to_log(&dir, e.header.index, None, &out, LogStart::now()).unwrap();
    assert_eq!(r.steps, e.header.steps as usize);
    assert_eq!(r.planner, "tare");
    let bytes = std::fs::read(&out).unwrap();
    let scenes = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/scene")
        .count();
    assert_eq!(scenes, r.steps + 1);
    let err = replay_to_log(&dir, 99, None, &logs.join("x.mcap"), LogStart::now())
        .unwrap_err()
        .to_string();
    assert!(err.contains("no complete episode 99"), "{err}");
}
