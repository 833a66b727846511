//! `pcdp run --log` writes an MCAP file Foxglove opens: every topic with its foxglove schema,
//! one message per step (plus the start), the metrics as metadata, the same bytes for the same
//! seed.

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
        assert_eq!(counts.len(), 4);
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
