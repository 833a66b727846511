//! What the episodes record: planner styles, training windows, take-overs (DAgger) and plan
//! labels.

mod common;

use std::collections::BTreeMap;

use pcdp_demos::schema::class_id;
use pcdp_demos::writer::DemoWriter;
use pcdp_demos::{Dataset, Detail, Filter, MapSet, build_windows, generate};

use common::*;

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
