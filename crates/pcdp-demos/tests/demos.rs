//! Demonstration datasets: round trip, cut files, resume, shards, planner styles, bad files.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pcdp_demos::reader::demo_files;
use pcdp_demos::schema::{StepObservation, class_id};
use pcdp_demos::writer::{DemoWriter, EncodedEpisode};
use pcdp_demos::{
    Dataset, DemoError, Detail, EpisodeHeader, EpisodeRecord, Filter, GenerateConfig, MapRef,
    MapSet, Shard, StepRecord, build_windows, generate, read_file,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A fresh, empty folder for one test, removed when the returned guard drops (also when the
/// test fails).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("pcdp-demos-{name}-"))
        .tempdir()
        .unwrap()
}

fn small_maps(count: u64) -> MapSet {
    MapSet::Generated {
        count,
        size_m: 40.0,
        first_seed: 7,
    }
}

fn config(out: &Path, planners: &[&str], per_planner: u64) -> GenerateConfig {
    let ids = planners.iter().map(|p| class_id(p).unwrap()).collect();
    GenerateConfig::new(small_maps(5), ids, per_planner, 11, out)
}

fn full(dir: &Path) -> Vec<EpisodeRecord> {
    Dataset::load(dir, Detail::Full, &Filter::default())
        .unwrap()
        .episodes
}

fn header(index: u64, planner: u8, success: bool, steps: u32, map: MapRef) -> EpisodeHeader {
    EpisodeHeader {
        index,
        seed: 0xdead_beef_0000 + index,
        map,
        planner,
        start_cells: vec![[13, -4], [101, 2]],
        step_limit: 128,
        success,
        steps,
        explored_rate: 0.987_654_321,
        travel_m: vec![123.456, 7.25],
    }
}

fn step(episode: u64, t: u32, agent: u16, planner: u8, nodes: usize) -> StepRecord {
    let features = (0..nodes)
        .map(|k| {
            let k = k as f32;
            [k / 48.0, -k / 96.0, 0.25, (k as u32 % 2) as f32, -1.0]
        })
        .collect();
    let edges = (0..nodes as u32)
        .flat_map(|k| [[k, k], [k, (k + 1) % nodes as u32]])
        .collect();
    StepRecord {
        episode,
        t,
        agent,
        planner,
        action: [(t % 5) as i8 - 2, 2 - (agent as i8 % 5)],
        plan: None,
        cell: [t as i32 * 10 + 3, -(agent as i32)],
        nodes: nodes as u32,
        observation: Some(StepObservation {
            features,
            edges,
            current: t % nodes as u32,
        }),
    }
}

fn synthetic_episode(index: u64, planner: u8, steps: u32, nodes: usize) -> EpisodeRecord {
    let map = if index.is_multiple_of(2) {
        MapRef::File("123.png".into())
    } else {
        MapRef::Generated {
            seed: 99,
            size_m: 40.0,
        }
    };
    EpisodeRecord {
        header: header(index, planner, !index.is_multiple_of(3), steps, map),
        steps: (0..steps)
            .flat_map(|t| (0..2).map(move |a| step(index, t, a, planner, nodes)))
            .collect(),
    }
}

fn write_all(dir: &Path, episodes: &[EpisodeRecord], rotate_bytes: u64) -> Vec<PathBuf> {
    let mut w = DemoWriter::new(dir, "test", rotate_bytes, BTreeMap::new()).unwrap();
    for e in episodes {
        w.write(&EncodedEpisode::new(e.header.clone(), &e.steps))
            .unwrap();
    }
    w.finish().unwrap()
}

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
fn resume_after_an_interruption_gives_the_same_episodes() {
    let whole_guard = scratch("resume-whole");
    let whole = whole_guard.path();
    let cut_guard = scratch("resume-cut");
    let cut = cut_guard.path();
    let planners = ["nearest", "directional_+x", "directional_-y"];
    generate(&config(whole, &planners, 3)).unwrap();
    let mut cfg = config(cut, &planners, 3);
    cfg.rotate_bytes = 20_000;
    cfg.threads = Some(1);
    generate(&cfg).unwrap();
    let files = demo_files(cut).unwrap();
    assert!(files.len() >= 2, "rotation gave {} files", files.len());
    // The run is "killed" while writing its last file: that file is still .partial and cut.
    let last = files.last().unwrap();
    let bytes = std::fs::read(last).unwrap();
    let partial = PathBuf::from(format!("{}.partial", last.display()));
    std::fs::write(&partial, &bytes[..bytes.len() * 3 / 5]).unwrap();
    std::fs::remove_file(last).unwrap();
    let before = Dataset::load(cut, Detail::Actions, &Filter::default())
        .unwrap()
        .episodes
        .len();
    assert!(before < 9);
    cfg.resume = true;
    cfg.threads = None;
    let report = generate(&cfg).unwrap();
    assert_eq!(report.already_done as usize, before);
    assert_eq!(report.generated as usize, 9 - before);
    assert_eq!(report.stats.total.episodes, 9);
    assert!(
        demo_files(cut)
            .unwrap()
            .iter()
            .all(|f| f.extension().unwrap() == "mcap")
    );
    assert_eq!(full(cut), full(whole));
    // Resuming with other settings is refused.
    let mut other = config(cut, &planners, 3);
    other.seed = 12;
    other.resume = true;
    assert!(matches!(generate(&other), Err(DemoError::Config(_))));
    // Without resume a folder holding demonstrations is refused.
    let again = config(cut, &planners, 3);
    assert!(matches!(
        generate(&again),
        Err(DemoError::OutputNotEmpty { .. })
    ));
}

#[test]
fn three_shards_together_equal_the_unsharded_run() {
    let whole_guard = scratch("shards-whole");
    let whole = whole_guard.path();
    let planners = ["nearest", "info_gain"];
    let mut cfg = config(whole, &planners, 4);
    cfg.threads = Some(1);
    generate(&cfg).unwrap();
    let mut files = Vec::new();
    let mut guards = Vec::new();
    for k in 1..=3 {
        let dir_guard = scratch(&format!("shard-{k}"));
        let dir = dir_guard.path().to_path_buf();
        let mut cfg = config(&dir, &planners, 4);
        cfg.shard = Shard::parse(&format!("{k}/3")).unwrap();
        let r = generate(&cfg).unwrap();
        let mine: Vec<u64> = (0..8).filter(|i| i % 3 == k - 1).collect();
        assert_eq!(r.generated as usize, mine.len());
        files.extend(demo_files(&dir).unwrap());
        guards.push(dir_guard); // the files are read after the loop
    }
    let sharded = Dataset::load_files(&files, Detail::Full, &Filter::default()).unwrap();
    assert_eq!(sharded.episodes, full(whole));
    assert!(Shard::parse("0/3").is_err() && Shard::parse("4/3").is_err());
}

#[test]
fn directional_planners_move_their_way() {
    let dir_guard = scratch("styles");
    let dir = dir_guard.path();
    let planners = [
        "directional_+x",
        "directional_-x",
        "directional_+y",
        "directional_-y",
    ];
    let mut cfg = config(dir, &planners, 10);
    cfg.maps = MapSet::Generated {
        count: 10,
        size_m: 50.0,
        first_seed: 3,
    };
    generate(&cfg).unwrap();
    let data = Dataset::load(dir, Detail::Actions, &Filter::default()).unwrap();
    let mean = |name: &str| {
        let id = class_id(name).unwrap();
        let (mut sum, mut n) = ([0f64; 2], 0f64);
        for e in data.episodes.iter().filter(|e| e.header.planner == id) {
            // The style shows while the choice is free: over a whole episode that explores
            // everything the mean displacement is near zero.
            for s in e.steps.iter().take(4) {
                sum[0] += f64::from(s.action[0]);
                sum[1] += f64::from(s.action[1]);
                n += 1.0;
            }
        }
        [sum[0] / n, sum[1] / n]
    };
    let (px, mx, py, my) = (
        mean("directional_+x"),
        mean("directional_-x"),
        mean("directional_+y"),
        mean("directional_-y"),
    );
    assert!(px[0] > 0.0 && mx[0] < 0.0, "+x {px:?}, -x {mx:?}");
    assert!(py[1] > 0.0 && my[1] < 0.0, "+y {py:?}, -y {my:?}");
    assert!(px[0] > mx[0] + 0.3 && py[1] > my[1] + 0.3);
}

#[test]
fn windows_pad_the_start_and_the_end() {
    let mut e = synthetic_episode(0, 3, 3, 4);
    e.header.success = true;
    e.header.start_cells.truncate(1);
    e.header.travel_m.truncate(1);
    e.steps.retain(|s| s.agent == 0);
    let a: Vec<[i8; 2]> = e.steps.iter().map(|s| s.action).collect();
    let mut failed = synthetic_episode(1, 3, 2, 4);
    failed.header.success = false;
    let episodes = [e, failed];
    let w = build_windows(&episodes, false);
    assert_eq!(w.len(), 3);
    assert_eq!(w[0].obs_steps, [0, 0]);
    assert_eq!(
        w[0].actions,
        [[0, 0], a[0], a[1], a[2], [0, 0], [0, 0], [0, 0], [0, 0]]
    );
    assert_eq!(w[2].obs_steps, [1, 2]);
    assert_eq!(w[2].actions[..3], [a[1], a[2], [0, 0]]);
    assert_eq!(w[1].planner, 3);
    let obs = w[0].observations(&episodes[0]);
    assert_eq!(obs[0], obs[1]);
    assert!(obs[0].is_some());
    assert_eq!(build_windows(&episodes, true).len(), 3 + 4);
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

#[test]
fn map_count_keeps_the_first_files_in_numeric_order_and_uses_them_in_string_order() {
    let dir = std::env::temp_dir().join(format!("pcdp-demos-mapcount-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["1.png", "2.png", "10.png", "11.png", "100.png", "notes.png"] {
        std::fs::write(dir.join(name), b"x").unwrap();
    }
    match pcdp_demos::MapSet::from_dir(&dir, Some(4)).unwrap() {
        pcdp_demos::MapSet::Files { names, .. } => {
            assert_eq!(names, ["1.png", "10.png", "11.png", "2.png"])
        }
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A take-over (DAgger) records the demonstrator's run from the state it starts in, numbered
/// from there: start cells, step limit and travel are the recording's, the moves are those the
/// episode itself makes with that demonstrator, and it reads back as training windows from t = 0.
#[test]
fn a_take_over_records_the_demonstrators_run_from_the_state_it_starts_in() {
    use pcdp_demos::config::Labels;
    use pcdp_demos::run::{EpisodeId, record_episode};
    use pcdp_sim::planners::planner_by_name;
    use pcdp_sim::{Episode, EpisodeConfig, StartRule};

    let (map, map_ref) = small_maps(1).load(0).unwrap();
    let config = EpisodeConfig {
        agents: 2,
        seed: 3,
        start: StartRule::NearStart,
        ..EpisodeConfig::default()
    };
    let mut ep = Episode::new(map, &config).unwrap();
    let mut driver = planner_by_name("info_gain", 3).unwrap();
    for _ in 0..5 {
        ep.step(driver.as_mut());
    }
    assert!(!ep.finished(), "the map must take more than 5 steps");
    let lattice = *ep.world.graph.lattice();
    let cells_at_take_over: Vec<[i32; 2]> = ep
        .agents
        .iter()
        .map(|&n| [lattice.cell(n).x, lattice.cell(n).y])
        .collect();
    let travel_at_take_over = ep.travel_m().to_vec();

    // The episode itself, driven on by the demonstrator.
    let mut twin = ep.clone();
    let mut own = planner_by_name("nearest", 9).unwrap();
    let mut moves = Vec::new();
    while !twin.finished() {
        let from = twin.step(own.as_mut());
        for (a, &f) in from.iter().enumerate() {
            let ((i0, j0), (i1, j1)) = (lattice.ij(f), lattice.ij(twin.agents[a]));
            moves.push([(i1 - i0) as i8, (j1 - j0) as i8]);
        }
    }

    let mut expert = planner_by_name("nearest", 9).unwrap();
    let id = EpisodeId {
        index: 1_000_042,
        seed: 9,
        map: map_ref.clone(),
        planner: class_id("nearest").unwrap(),
    };
    let encoded = record_episode(&mut ep, expert.as_mut(), id, Labels::Executed);
    let dir = scratch("take-over");
    let path = dir.path().join("dagger-000000.mcap");
    let mut writer = DemoWriter::single(&path, ".mcap.writing", BTreeMap::new()).unwrap();
    writer.write(&encoded).unwrap();
    assert_eq!(writer.finish().unwrap(), vec![path.clone()]);

    let episodes = full(dir.path());
    assert_eq!(episodes.len(), 1);
    let h = &episodes[0].header;
    assert_eq!(h.index, 1_000_042);
    assert_eq!(h.map, map_ref);
    assert_eq!(h.start_cells, cells_at_take_over);
    assert_eq!(h.steps as usize, twin.steps() - 5);
    assert_eq!(h.step_limit as usize, twin.max_steps() - 5);
    assert_eq!(h.success, twin.metrics().success);
    for (a, t) in h.travel_m.iter().enumerate() {
        assert!((t - (twin.travel_m()[a] - travel_at_take_over[a])).abs() < 1e-9);
    }
    let recorded: Vec<[i8; 2]> = episodes[0].steps.iter().map(|s| s.action).collect();
    assert_eq!(recorded, moves);
    assert_eq!(episodes[0].steps[0].cell, cells_at_take_over[0]);
    let windows = build_windows(&episodes, true);
    assert_eq!(windows.len(), moves.len());
    assert_eq!((windows[0].t, windows[0].obs_steps), (0, [0, 0]));
}

/// Plan labels: every step records the demonstrator's own next moves made on that step's
/// belief (a replay of the episode to the step, not sensing from then on, driven by the planner
/// as it stood after its move); the episode itself is the one executed labels record, and the
/// windows take the plan after the current move where the executed moves differ.
#[test]
fn plan_labels_are_the_demonstrators_moves_on_the_steps_belief() {
    use pcdp_demos::config::{Labels, PLAN_MOVES};
    use pcdp_demos::run::{EpisodeId, record_episode};
    use pcdp_sim::planners::planner_by_name;
    use pcdp_sim::{Episode, EpisodeConfig, StartRule};

    let (map, map_ref) = small_maps(1).load(0).unwrap();
    let config = EpisodeConfig {
        agents: 1,
        seed: 4,
        start: StartRule::RandomNode,
        ..EpisodeConfig::default()
    };
    let fresh = || Episode::new(map.clone(), &config).unwrap();
    let id = EpisodeId {
        index: 7,
        seed: 4,
        map: map_ref,
        planner: class_id("nearest").unwrap(),
    };
    let record = |labels| {
        let mut expert = planner_by_name("nearest", 4).unwrap();
        let encoded = record_episode(&mut fresh(), expert.as_mut(), id.clone(), labels);
        let dir = scratch("plan-labels");
        let path = dir.path().join("demos-000000.mcap");
        let mut writer = DemoWriter::single(&path, ".mcap.writing", BTreeMap::new()).unwrap();
        writer.write(&encoded).unwrap();
        writer.finish().unwrap();
        full(dir.path())
    };
    let (executed, planned) = (record(Labels::Executed), record(Labels::Plan));
    assert_eq!(executed[0].header, planned[0].header);
    let steps = &planned[0].steps;
    assert!(steps.len() > PLAN_MOVES, "the map must take a few steps");
    for (e, p) in executed[0].steps.iter().zip(steps) {
        assert_eq!((e.action, &e.observation), (p.action, &p.observation));
        assert!(e.plan.is_none() && p.plan.as_ref().unwrap().len() <= PLAN_MOVES);
    }

    // Each step's plan, recomputed: replay the executed moves to the step, stop sensing, make
    // the step's move, and let the planner that made it (itself replayed) go on.
    let lattice = *fresh().world.graph.lattice();
    let offset = |from: u32, to: u32| {
        let ((i0, j0), (i1, j1)) = (lattice.ij(from), lattice.ij(to));
        [(i1 - i0) as i8, (j1 - j0) as i8]
    };
    let mut ep = fresh();
    let mut expert = planner_by_name("nearest", 4).unwrap();
    for s in steps {
        let before = ep.clone();
        let from = ep.step(expert.as_mut());
        assert_eq!(offset(from[0], ep.agents[0]), s.action);
        let mut sim = before.without_sensing();
        let mut planner = expert.clone();
        sim.execute(&ep.agents);
        let mut plan = Vec::new();
        while plan.len() < PLAN_MOVES && !sim.finished() {
            let from = sim.step(planner.as_mut());
            plan.push(offset(from[0], sim.agents[0]));
        }
        assert_eq!(Some(plan), s.plan, "step {}", s.t);
    }

    let (we, wp) = (
        build_windows(&executed, true),
        build_windows(&planned, true),
    );
    let mut differ = 0;
    for ((we, wp), s) in we.iter().zip(&wp).zip(steps) {
        assert_eq!(we.actions[..2], wp.actions[..2]);
        let mut want = s.plan.clone().unwrap();
        want.resize(PLAN_MOVES, [0, 0]);
        assert_eq!(wp.actions[2..], want[..]);
        differ += usize::from(we.actions != wp.actions);
    }
    assert!(
        differ > 0,
        "on a map with unknown space the plans must differ from the moves made"
    );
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

#[test]
fn the_same_plan_writes_the_same_bytes_on_any_thread_count() {
    let files = |threads: usize| {
        let dir_guard = scratch(&format!("threads{threads}"));
        let mut cfg = config(dir_guard.path(), &["nearest", "tare", "info_gain"], 3);
        cfg.threads = Some(threads);
        cfg.rotate_bytes = 20_000;
        let report = generate(&cfg).unwrap();
        let indices: Vec<u64> = full(dir_guard.path())
            .iter()
            .map(|e| e.header.index)
            .collect();
        assert_eq!(indices, (0..9).collect::<Vec<u64>>(), "{threads} threads");
        let mut bytes: Vec<(String, Vec<u8>)> = report
            .files
            .iter()
            .map(|f| {
                let name = f.file_name().unwrap().to_string_lossy().into_owned();
                (name, std::fs::read(f).unwrap())
            })
            .collect();
        bytes.sort();
        bytes
    };
    let one = files(1);
    assert!(one.len() > 1, "the run should rotate files");
    assert!(
        one == files(3),
        "1 and 3 worker threads wrote different files"
    );
}
