//! `pcdp run --log` writes an MCAP file Foxglove opens: every topic with its foxglove schema,
//! one message per step (plus the start), the metrics as metadata, the same bytes for the same
//! seed and `--log-start`, and a learned method's candidates.

use std::collections::BTreeMap;
use std::process::Command;

fn run_with_log(dir: &std::path::Path, name: &str, physics: bool) -> (Vec<u8>, serde_json::Value) {
    let path = dir.join(name);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_pcdp"));
    cmd.args([
        "run",
        "--generate",
        "2",
        "--size-m",
        "40",
        "--agents",
        "2",
        "--json",
        "--log-start",
        "1800000000",
        "--log",
    ])
    .arg(&path);
    if physics {
        cmd.arg("--physics");
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        std::fs::read(&path).unwrap(),
        serde_json::from_slice(&out.stdout).unwrap(),
    )
}

#[test]
fn logs_have_every_topic_with_its_schema_one_message_per_step() {
    let dir = std::env::temp_dir().join(format!("pcdp-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for physics in [false, true] {
        let (bytes, metrics) = run_with_log(&dir, "a.mcap", physics);
        let steps = metrics["steps"].as_u64().unwrap() as usize;
        let mut counts: BTreeMap<String, (String, usize)> = BTreeMap::new();
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            let message = message.unwrap();
            let schema = message.channel.schema.as_ref().unwrap().name.clone();
            counts
                .entry(message.channel.topic.clone())
                .or_insert((schema, 0))
                .1 += 1;
        }
        let expect = |topic: &str, schema: &str| {
            assert_eq!(
                counts.get(topic),
                Some(&(schema.to_string(), steps + 1)),
                "{topic}: {counts:?}"
            );
        };
        expect("/belief", "foxglove.Grid");
        expect("/scene", "foxglove.SceneUpdate");
        expect("/robot_0/pose", "foxglove.PoseInFrame");
        expect("/robot_1/pose", "foxglove.PoseInFrame");
        expect("/tf", "foxglove.FrameTransforms");
        expect("/metrics", "pcdp.TeamMetrics");
        assert_eq!(counts.len(), 6);
        let first = mcap::MessageStream::new(&bytes)
            .unwrap()
            .next()
            .unwrap()
            .unwrap();
        assert_eq!(first.log_time, 1_800_000_000_000_000_000, "--log-start");
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(summary.metadata_indexes.iter().any(|m| m.name == "metrics"));
        let (again, _) = run_with_log(&dir, "b.mcap", physics);
        assert!(
            again == bytes,
            "same seed, same log bytes (physics {physics})"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_step_logged_with_candidates_draws_each_one_and_the_chosen_thick() {
    use foxglove::Decode;
    use foxglove::schemas::SceneUpdate;
    use pcdp_log::{EpisodeLog, LogStart, StepCandidates};
    use pcdp_map::generator::{GeneratorParams, generate};
    use pcdp_sim::{Episode, EpisodeConfig};

    let dir = std::env::temp_dir().join(format!("pcdp-log-cands-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("c.mcap");
    let map = generate(&GeneratorParams::for_size(40.0).unwrap(), 2).unwrap();
    let config = EpisodeConfig {
        agents: 2,
        ..EpisodeConfig::default()
    };
    let ep = Episode::new(map, &config).unwrap();
    let log = EpisodeLog::create(&path, 2, [0.5, 0.4], LogStart::now()).unwrap();
    let offsets = vec![vec![vec![(1, 0); 8], vec![(0, 1); 8], vec![(-1, 0); 8]]; 2];
    let cells: Vec<(i32, i32)> = ep
        .agents
        .iter()
        .map(|&a| {
            let c = ep.world.graph.lattice().cell(a);
            (c.x, c.y)
        })
        .collect();
    log.record(&ep, 0.0);
    log.record_step(
        &ep,
        1.0,
        Some(StepCandidates {
            from_cells: &cells,
            offsets: &offsets,
            chosen: &[2, 0],
        }),
    );
    log.finish(&ep.metrics()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let scenes: Vec<SceneUpdate> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/scene")
        .map(|m| SceneUpdate::decode(&m.data[..]).unwrap())
        .collect();
    let lines = |s: &SceneUpdate| {
        s.entities
            .iter()
            .find(|e| e.id == "candidates")
            .map(|e| e.lines.clone())
            .unwrap()
    };
    assert_eq!(scenes.len(), 2);
    assert!(lines(&scenes[0]).is_empty());
    let drawn = lines(&scenes[1]);
    assert_eq!(drawn.len(), 6);
    assert!(drawn.iter().all(|l| l.points.len() == 9));
    let thick: Vec<usize> = (0..6).filter(|&i| drawn[i].thickness > 0.2).collect();
    assert_eq!(thick, vec![2, 3], "agent 0 chose 2, agent 1 chose 0");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_log_naming_its_map_is_refused_and_the_map_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("map.png");
    let ok = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args([
            "maps", "generate", "--size-m", "40", "--count", "1", "--seed", "3", "--out",
        ])
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(ok.success());
    std::fs::rename(dir.path().join("3.png"), &map).unwrap();
    let before = std::fs::read(&map).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(["run", "--max-steps", "3", "--map"])
        .arg(&map)
        .arg("--log")
        .arg(&map)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("is an input of this run"),
        "{err}"
    );
    assert_eq!(std::fs::read(&map).unwrap(), before);
    // A finished log leaves no temporary file beside it.
    let log = dir.path().join("run.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(["run", "--max-steps", "3", "--map"])
        .arg(&map)
        .arg("--log")
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".partial")), "{names:?}");
}

#[test]
fn a_learned_run_logs_every_candidate_of_its_steps() {
    use foxglove::Decode;
    use foxglove::schemas::SceneUpdate;

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("learned.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args([
            "run",
            "--generate",
            "2",
            "--size-m",
            "40",
            "--agents",
            "2",
            "--method",
            "pcdp-gain",
            "--max-steps",
            "2",
            "--log",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&path).unwrap();
    let drawn: Vec<usize> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/scene")
        .map(|m| {
            let scene = SceneUpdate::decode(&m.data[..]).unwrap();
            let e = scene
                .entities
                .iter()
                .find(|e| e.id == "candidates")
                .unwrap();
            e.lines.len()
        })
        .collect();
    assert_eq!(drawn.len(), 3, "the start and two steps");
    assert_eq!(drawn[0], 0, "no candidates before the first decision");
    assert!(drawn[1..].iter().all(|&n| n >= 2), "{drawn:?}");
}
