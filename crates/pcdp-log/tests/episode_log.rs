//! A written episode log reads back with the mcap crate as Foxglove will read it: real times
//! counted from the run's start, a frame per agent, metric series a Plot panel can draw, and
//! an interrupted log leaves the file it would have replaced alone.

use std::collections::BTreeMap;
use std::path::Path;

use foxglove::schemas::{FrameTransforms, Grid, PoseInFrame, SceneUpdate};
use foxglove::{Decode, Encode};
use pcdp_log::{EpisodeLog, LogStart, TeamMetrics, episode_time_s};
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_sim::physics::PhysicsConfig;
use pcdp_sim::planners::planner_by_name;
use pcdp_sim::{Episode, EpisodeConfig};

/// 2020-01-01T00:00:00Z in nanoseconds since the Unix epoch.
const YEAR_2020_NS: u64 = 1_577_836_800_000_000_000;

fn episode(physics: bool) -> Episode {
    let map = generate(&GeneratorParams::for_size(40.0).unwrap(), 2).unwrap();
    let config = EpisodeConfig {
        agents: 2,
        max_steps: Some(if physics { 12 } else { 40 }),
        physics: physics.then(PhysicsConfig::default),
        ..EpisodeConfig::default()
    };
    Episode::new(map, &config).unwrap()
}

/// Runs an episode with `nearest` into the log `path`; its final metrics.
fn write_log(path: &Path, physics: bool, start: LogStart) -> pcdp_sim::metrics::EpisodeMetrics {
    let mut ep = episode(physics);
    let mut planner = planner_by_name("nearest", 0).unwrap();
    let log = EpisodeLog::create(path, 2, [0.5, 0.4], start).unwrap();
    log.record(&ep, episode_time_s(&ep));
    while !ep.finished() {
        ep.step(planner.as_mut());
        log.record(&ep, episode_time_s(&ep));
    }
    let m = ep.metrics();
    log.finish(&m).unwrap();
    m
}

/// Every message: (topic, log time, data), in file order.
fn messages(bytes: &[u8]) -> Vec<(String, u64, Vec<u8>)> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(Result::unwrap)
        .map(|m| (m.channel.topic.clone(), m.log_time, m.data.to_vec()))
        .collect()
}

fn metadata(bytes: &[u8], name: &str) -> BTreeMap<String, String> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no {name} metadata"));
    mcap::read::metadata(bytes, index).unwrap().metadata
}

fn on<'a>(all: &'a [(String, u64, Vec<u8>)], topic: &str) -> Vec<(u64, &'a [u8])> {
    all.iter()
        .filter(|m| m.0 == topic)
        .map(|m| (m.1, &m.2[..]))
        .collect()
}

#[test]
fn a_log_reads_back_with_real_times_agent_frames_and_metric_series() {
    let dir = tempfile::tempdir().unwrap();
    for physics in [false, true] {
        let path = dir.path().join("run.mcap");
        let start = LogStart::now();
        let metrics = write_log(&path, physics, start);
        let bytes = std::fs::read(&path).unwrap();
        let all = messages(&bytes);
        let steps = metrics.steps;

        // Times: the run's start (in the `clock` record) plus the simulated time.
        let clock = metadata(&bytes, "clock");
        assert_eq!(clock["start_unix_ns"], start.unix_ns().to_string());
        assert_eq!(clock["start_utc"], start.utc());
        assert!(start.unix_ns() > YEAR_2020_NS);
        for topic in ["/belief", "/scene", "/tf", "/metrics", "/robot_1/pose"] {
            let times: Vec<u64> = on(&all, topic).iter().map(|m| m.0).collect();
            assert_eq!(times.len(), steps + 1, "{topic}");
            assert_eq!(times[0], start.unix_ns(), "{topic} starts at the start");
            assert!(times.iter().all(|&t| t > YEAR_2020_NS), "{topic}");
            assert!(times.windows(2).all(|w| w[0] <= w[1]), "{topic}: {times:?}");
            if physics {
                assert!(times[steps] > times[0], "{topic}: the makespan adds time");
            } else {
                let expect: Vec<u64> = (0..=steps as u64)
                    .map(|k| start.unix_ns() + k * 1_000_000_000)
                    .collect();
                assert_eq!(times, expect, "{topic}: one second per step");
            }
        }
        // The header stamps agree with the log times.
        for (t, data) in on(&all, "/belief") {
            let grid = Grid::decode(data).unwrap();
            let stamp = grid.timestamp.unwrap();
            assert_eq!(
                u64::from(stamp.sec()) * 1_000_000_000 + u64::from(stamp.nsec()),
                t
            );
            assert_eq!(grid.fields[0].name, "occupancy");
            assert!(grid.data.iter().all(|v| [0, 50, 100].contains(v)));
        }
        let first = Grid::decode(on(&all, "/belief")[0].1).unwrap();
        assert!(
            first.data.contains(&0) && first.data.contains(&50),
            "free and unknown"
        );

        // A frame per agent, where its pose is.
        let tfs = on(&all, "/tf");
        let poses: Vec<Vec<(u64, &[u8])>> = (0..2)
            .map(|i| on(&all, &format!("/robot_{i}/pose")))
            .collect();
        for (k, (_, data)) in tfs.iter().enumerate() {
            let tf = FrameTransforms::decode(*data).unwrap();
            let pairs: Vec<(&str, &str)> = (tf.transforms.iter())
                .map(|t| (t.parent_frame_id.as_str(), t.child_frame_id.as_str()))
                .collect();
            assert_eq!(
                pairs,
                [("world", "map"), ("map", "agent_0"), ("map", "agent_1")]
            );
            for (i, agent) in poses.iter().enumerate() {
                let pose = PoseInFrame::decode(agent[k].1).unwrap();
                let at = pose.pose.unwrap().position.unwrap();
                let moved = tf.transforms[i + 1].translation.unwrap();
                assert_eq!((moved.x, moved.y), (at.x, at.y), "step {k}, agent {i}");
            }
        }

        // Metric series: JSON a Plot panel reads, with sensible values.
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let channel = (summary.channels.values())
            .find(|c| c.topic == "/metrics")
            .unwrap();
        assert_eq!(channel.message_encoding, "json");
        assert_eq!(channel.schema.as_ref().unwrap().encoding, "jsonschema");
        let series: Vec<TeamMetrics> = on(&all, "/metrics")
            .iter()
            .map(|m| serde_json::from_slice(m.1).unwrap())
            .collect();
        assert!(
            series
                .iter()
                .all(|m| (0.0..=1.0).contains(&m.explored_fraction))
        );
        for w in series.windows(2) {
            assert!(w[0].explored_fraction <= w[1].explored_fraction);
            assert_eq!(w[1].steps, w[0].steps + 1);
            for a in 0..2 {
                assert!(w[0].travel_m[a] <= w[1].travel_m[a]);
            }
        }
        let last = series.last().unwrap();
        assert!(last.explored_fraction > series[0].explored_fraction);
        assert_eq!(last.explored_fraction, metrics.explored_rate);
        assert_eq!(last.travel_m, metrics.travel_m);
        assert_eq!(last.d_max_m, metrics.d_max);
        assert_eq!(last.driven_m.is_some(), physics);
        let finished: serde_json::Value =
            serde_json::from_str(&metadata(&bytes, "metrics")["json"]).unwrap();
        assert_eq!(finished["steps"].as_u64(), Some(steps as u64));
    }
}

/// A message's data with its stamps cleared: what does not depend on the log's start.
fn without_stamps(topic: &str, data: &[u8]) -> Vec<u8> {
    fn bytes(m: &impl Encode) -> Vec<u8> {
        let mut buf = Vec::new();
        m.encode(&mut buf).unwrap();
        buf
    }
    match topic {
        "/belief" => bytes(&Grid {
            timestamp: None,
            ..Grid::decode(data).unwrap()
        }),
        "/scene" => {
            let mut s = SceneUpdate::decode(data).unwrap();
            s.entities.iter_mut().for_each(|e| e.timestamp = None);
            bytes(&s)
        }
        "/tf" => {
            let mut tf = FrameTransforms::decode(data).unwrap();
            tf.transforms.iter_mut().for_each(|t| t.timestamp = None);
            bytes(&tf)
        }
        "/metrics" => data.to_vec(),
        _ => bytes(&PoseInFrame {
            timestamp: None,
            ..PoseInFrame::decode(data).unwrap()
        }),
    }
}

#[test]
fn the_same_episode_gives_the_same_messages_apart_from_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    let early = LogStart::from_unix_s(1_700_000_000);
    let late = LogStart::from_unix_s(1_800_000_000);
    write_log(&a, false, early);
    write_log(&b, false, late);
    let (ma, mb) = (
        messages(&std::fs::read(&a).unwrap()),
        messages(&std::fs::read(&b).unwrap()),
    );
    assert_eq!(ma.len(), mb.len());
    for (x, y) in ma.iter().zip(&mb) {
        assert_eq!(x.0, y.0);
        assert_eq!(y.1 - x.1, late.unix_ns() - early.unix_ns(), "{}", x.0);
        assert_eq!(
            without_stamps(&x.0, &x.2),
            without_stamps(&y.0, &y.2),
            "{}",
            x.0
        );
    }
    // With one start, the same bytes.
    let again = dir.path().join("c.mcap");
    write_log(&again, false, early);
    assert!(std::fs::read(&again).unwrap() == std::fs::read(&a).unwrap());
}

#[test]
fn an_interrupted_log_leaves_the_file_it_would_replace_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    std::fs::write(&path, b"an earlier log").unwrap();
    let mut ep = episode(false);
    let mut planner = planner_by_name("nearest", 0).unwrap();
    let log = EpisodeLog::create(&path, 2, [0.5, 0.4], LogStart::now()).unwrap();
    log.record(&ep, episode_time_s(&ep));
    ep.step(planner.as_mut());
    log.record(&ep, episode_time_s(&ep));
    drop(log); // the run stops here: no finish
    assert_eq!(std::fs::read(&path).unwrap(), b"an earlier log");
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["run.mcap"], "no temporary file is left");
}

#[test]
fn a_selection_among_candidates_puts_its_team_score_in_the_series() {
    use pcdp_sim::selection::{Score, SelectionConfig};
    let mut ep = episode(false);
    assert_eq!(TeamMetrics::of(&ep).selection_score, None);
    // Two candidates per agent: stay, or two hops east.
    let candidates = vec![
        vec![
            vec![(0, 0); 8],
            vec![
                (1, 0),
                (1, 0),
                (0, 0),
                (0, 0),
                (0, 0),
                (0, 0),
                (0, 0),
                (0, 0)
            ]
        ];
        2
    ];
    for score in [Score::Paper, Score::FrontierGain] {
        ep.step_with_candidates(&candidates, &SelectionConfig::with_score(score))
            .unwrap();
        let s = TeamMetrics::of(&ep).selection_score;
        assert!(s.is_some_and(f64::is_finite), "{score:?}: {s:?}");
    }
    ep.step_with_candidates(&candidates, &SelectionConfig::with_score(Score::TeamTour))
        .unwrap();
    assert_eq!(
        TeamMetrics::of(&ep).selection_score,
        None,
        "a tour score gives none"
    );
}
