//! Demonstration files: round trips of every field, cut files, bad files, plans in steps and
//! version 1 steps.

mod common;

use std::collections::BTreeMap;

use pcdp_demos::{
    Dataset, DemoError, Detail, EpisodeRecord, Filter, StepRecord, generate, read_file,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use common::*;

#[test]
fn round_trip_keeps_every_field() {
    let dir_guard = scratch("round-trip");
    let dir = dir_guard.path();
    let mut episodes: Vec<EpisodeRecord> = (0..6)
        .map(|i| synthetic_episode(i, (i % 8) as u8, 3 + i as u32, 5 + i as usize))
        .collect();
    // One observation too large for u16 node indices, and an empty episode.
    episodes.push(synthetic_episode(6, 7, 1, 70_000));
    episodes.push(synthetic_episode(7, 0, 0, 1));
    let files = write_all(dir, &episodes, u64::MAX);
    assert_eq!(files.len(), 1);
    assert!(files[0].to_string_lossy().ends_with(".mcap"));
    let back = full(dir);
    assert_eq!(back, episodes);
    // Actions-only reading keeps everything but the observations.
    let light = Dataset::load(dir, Detail::Actions, &Filter::default()).unwrap();
    for (a, b) in light.episodes.iter().zip(&episodes) {
        assert_eq!(a.header, b.header);
        for (s, t) in a.steps.iter().zip(&b.steps) {
            assert_eq!(s.observation, None);
            assert_eq!(
                (s.action, s.cell, s.t, s.agent),
                (t.action, t.cell, t.t, t.agent)
            );
            assert_eq!(s.nodes, t.nodes);
        }
    }
    // Filters: by planner and by outcome.
    let f = Filter {
        planners: Some(vec![1, 2]),
        success: Some(true),
        ..Filter::default()
    };
    let kept = Dataset::load(dir, Detail::Actions, &f).unwrap();
    let want: Vec<u64> = episodes
        .iter()
        .filter(|e| [1, 2].contains(&e.header.planner) && e.header.success)
        .map(|e| e.header.index)
        .collect();
    let got: Vec<u64> = kept.episodes.iter().map(|e| e.header.index).collect();
    assert_eq!(got, want);
}

#[test]
fn generated_episodes_round_trip_through_files() {
    let dir_guard = scratch("generated");
    let dir = dir_guard.path();
    let cfg = config(dir, &["nearest", "info_gain"], 2);
    let report = generate(&cfg).unwrap();
    assert_eq!(report.generated, 4);
    let plan = cfg.plan();
    let back = full(dir);
    assert_eq!(back.len(), 4);
    for e in &back {
        let spec = plan.spec(e.header.index);
        let fresh = pcdp_demos::run::run_episode(&spec, &cfg).unwrap();
        assert_eq!(fresh.header, e.header);
        let mut encoded = Vec::new();
        for s in &e.steps {
            let mut b = Vec::new();
            s.encode(&mut b);
            encoded.push((s.t, b));
        }
        assert_eq!(fresh.steps, encoded, "episode {}", e.header.index);
        // Observations are DARE's: self loops, occupancy -1 at the current node.
        for s in &e.steps {
            let o = s.observation.as_ref().unwrap();
            assert_eq!(o.features[o.current as usize][4], -1.0);
            assert!(o.edges.contains(&[o.current, o.current]));
            assert!(s.action.iter().all(|a| (-2..=2).contains(a)));
        }
        assert_eq!(e.steps.len(), e.header.steps as usize);
        assert_eq!(e.header.start_cells[0], e.steps[0].cell);
    }
}

#[test]
fn a_cut_file_reads_up_to_its_last_complete_episode() {
    let dir_guard = scratch("cut");
    let dir = dir_guard.path();
    let episodes: Vec<EpisodeRecord> = (0..12).map(|i| synthetic_episode(i, 0, 4, 30)).collect();
    let files = write_all(dir, &episodes, u64::MAX);
    let bytes = std::fs::read(&files[0]).unwrap();
    let cut_path = dir.join("cut.mcap.partial");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut cuts: Vec<usize> = (0..40).map(|_| rng.random_range(0..bytes.len())).collect();
    cuts.extend([0, 3, 8, bytes.len() - 1]);
    cuts.sort_unstable();
    let mut last = 0;
    for cut in cuts {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let mut got = Vec::new();
        let report = read_file(&cut_path, Detail::Full, &Filter::default(), |e| got.push(e))
            .unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        assert!(report.stopped.is_some(), "cut at {cut} not noticed");
        assert_eq!(got[..], episodes[..got.len()], "cut at {cut}");
        assert!(got.len() >= last, "more bytes, fewer episodes at {cut}");
        last = got.len();
    }
    // Everything but the footer's last byte still holds every episode.
    assert_eq!(last, episodes.len());
}

#[test]
fn bad_files_give_clear_errors_naming_the_file() {
    let dir_guard = scratch("bad");
    let dir = dir_guard.path();
    let not_mcap = dir.join("notes.mcap");
    std::fs::write(&not_mcap, b"this is not an MCAP file at all").unwrap();
    let e = read_file(&not_mcap, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    assert!(matches!(e, DemoError::NotMcap { .. }));
    assert!(e.to_string().contains("notes.mcap"), "{e}");

    let future = dir.join("future.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&future).unwrap());
        let mut w = mcap::Writer::new(file).unwrap();
        let schema = w
            .add_schema("pcdp.demos.EpisodeHeader", "pcdp-demos-layout", b"v99")
            .unwrap();
        let meta = BTreeMap::from([("schema_version".to_string(), "99".to_string())]);
        let ch = w
            .add_channel(schema, "/pcdp/demos/episode", "pcdp-demos-le", &meta)
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            &[0; 40],
        )
        .unwrap();
        w.finish().unwrap();
    }
    let e = read_file(&future, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    assert!(
        matches!(&e, DemoError::UnknownSchemaVersion { found, .. } if found == "99"),
        "{e}"
    );
    let text = e.to_string();
    assert!(
        text.contains("future.mcap") && text.contains("99"),
        "{text}"
    );
    // A folder holding such a file fails as a whole with the same error.
    assert!(Dataset::load(dir, Detail::Actions, &Filter::default()).is_err());
}

/// A step with a plan round-trips; version 1 records (no plan field) still read, as steps
/// without a plan; a planned move outside the lattice's reach is refused.
#[test]
fn steps_carry_their_plan_and_version_1_steps_still_read() {
    let mut s = step(3, 4, 1, 2, 5);
    s.plan = Some(vec![[1, 0], [-2, 2], [0, 0]]);
    let mut bytes = Vec::new();
    s.encode(&mut bytes);
    assert_eq!(StepRecord::decode(&bytes, true, 2).unwrap(), s);

    s.plan = None;
    let mut v2 = Vec::new();
    s.encode(&mut v2);
    let mut v1 = v2.clone();
    v1.remove(8 + 4 + 2 + 1 + 2); // the plan length byte, after episode, t, agent, class, move
    assert_eq!(StepRecord::decode(&v1, true, 1).unwrap(), s);
    assert_eq!(StepRecord::decode(&v2, true, 2).unwrap(), s);

    let bad = 8 + 4 + 2 + 1 + 2 + 1; // the first planned move
    bytes[bad] = 3;
    let err = StepRecord::decode(&bytes, true, 2).unwrap_err();
    assert!(err.contains("planned move [3, 0] outside -2..=2"), "{err}");
}
