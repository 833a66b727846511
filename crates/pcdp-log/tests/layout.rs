//! The shipped Foxglove layout (`docs/foxglove_layout.json`) shows what logs write: its topics,
//! the belief's field with free cells light, unknown mid grey and walls dark, an agent frame
//! to follow and metric series that exist.

use foxglove::Decode;
use foxglove::schemas::{FrameTransforms, Grid};
use pcdp_log::{EpisodeLog, LogStart, TeamMetrics};
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_sim::{Episode, EpisodeConfig};
use serde_json::Value;

fn layout() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/foxglove_layout.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Brightness (0 black to 1 white) of `#rrggbbaa`.
fn brightness(hex: &str) -> f64 {
    let channel = |i: usize| f64::from(u8::from_str_radix(&hex[1 + 2 * i..3 + 2 * i], 16).unwrap());
    (0.299 * channel(0) + 0.587 * channel(1) + 0.114 * channel(2)) / 255.0
}

/// The brightness the layout's gradient gives value `v`.
fn drawn(belief: &Value, v: u8) -> f64 {
    let (lo, hi) = (
        belief["minValue"].as_f64().unwrap(),
        belief["maxValue"].as_f64().unwrap(),
    );
    let t = ((f64::from(v) - lo) / (hi - lo)).clamp(0.0, 1.0);
    let stops = belief["gradient"].as_array().unwrap();
    let (a, b) = (
        brightness(stops[0].as_str().unwrap()),
        brightness(stops[1].as_str().unwrap()),
    );
    a + t * (b - a)
}

#[test]
fn the_shipped_layout_shows_what_logs_write() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let map = generate(&GeneratorParams::for_size(40.0).unwrap(), 2).unwrap();
    let config = EpisodeConfig {
        agents: 4,
        ..EpisodeConfig::default()
    };
    let ep = Episode::new(map, &config).unwrap();
    let log = EpisodeLog::create(&path, 4, [0.5, 0.4], LogStart::now()).unwrap();
    log.record(&ep, 0.0);
    log.finish(&ep.metrics()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let find = |topic: &str| {
        mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .find(|m| m.channel.topic == topic)
            .unwrap_or_else(|| panic!("the log has no {topic}"))
            .data
            .to_vec()
    };

    let layout = layout();
    let panels = layout["configById"].as_object().unwrap();
    let three_d = &panels["3D!pcdp"];
    for topic in three_d["topics"].as_object().unwrap().keys() {
        find(topic);
    }

    // The belief: the field the grid writes, free light, unknown mid grey, occupied dark.
    let belief = &three_d["topics"]["/belief"];
    let grid = Grid::decode(&find("/belief")[..]).unwrap();
    assert_eq!(belief["colorField"], grid.fields[0].name.as_str());
    let (free, unknown, occupied) = (drawn(belief, 0), drawn(belief, 50), drawn(belief, 100));
    assert!(free > 0.9, "free cells draw light ({free})");
    assert!(
        (0.35..0.65).contains(&unknown),
        "unknown cells draw mid grey ({unknown})"
    );
    assert!(occupied < 0.1, "occupied cells draw dark ({occupied})");

    // The camera follows a frame the log's transforms name.
    let tf = FrameTransforms::decode(&find("/tf")[..]).unwrap();
    let follow = three_d["followTf"].as_str().unwrap();
    assert!(follow.starts_with("agent_"), "{follow}");
    assert!(tf.transforms.iter().any(|t| t.child_frame_id == follow));
    assert_ne!(three_d["followMode"], "follow-none");

    // Every plotted series is a field of the log's `/metrics` messages.
    let metrics: Value = serde_json::from_slice(&find("/metrics")).unwrap();
    let _: TeamMetrics = serde_json::from_value(metrics.clone()).unwrap();
    let mut plotted = 0;
    for (id, panel) in panels.iter().filter(|(id, _)| id.starts_with("Plot!")) {
        for p in panel["paths"].as_array().unwrap() {
            let value = p["value"].as_str().unwrap();
            let field = value
                .strip_prefix("/metrics.")
                .unwrap_or_else(|| panic!("{id}: {value}"));
            let (name, index) = match field.split_once('[') {
                Some((name, i)) => (
                    name,
                    Some(i.trim_end_matches(']').parse::<usize>().unwrap()),
                ),
                None => (field, None),
            };
            let v = &metrics[name];
            if v.is_null() && name == "selection_score" {
                // Written only by methods that select among candidates (this log's planner
                // does not); a field of the series all the same.
                let mut full: TeamMetrics = serde_json::from_value(metrics.clone()).unwrap();
                full.selection_score = Some(0.0);
                let full = serde_json::to_value(&full).unwrap();
                assert!(full[name].is_number(), "{id}: {value}");
                continue;
            }
            let number = match index {
                Some(i) => &v[i],
                None => v,
            };
            assert!(number.is_number(), "{id}: {value} is {number}");
            plotted += 1;
        }
    }
    assert!(plotted >= 5, "explored fraction, four agents' travel");
}
