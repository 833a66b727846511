//! Whole episodes: every planner finishes small maps, agents never share a node, runs are
//! deterministic, bad settings are clear errors.

use pcdp_map::MapFile;
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_sim::planners::{PLANNER_NAMES, Planner, planner_by_name};
use pcdp_sim::{Episode, EpisodeConfig, EpisodeError, StartRule};

fn small_map(seed: u64) -> MapFile {
    generate(&GeneratorParams::for_size(45.0).unwrap(), seed).unwrap()
}

fn planner(name: &str, seed: u64) -> Box<dyn Planner> {
    planner_by_name(name, seed).unwrap()
}

#[test]
fn every_planner_completes_small_maps_with_one_and_three_agents() {
    for &name in PLANNER_NAMES {
        for agents in [1, 3] {
            for seed in 0..2 {
                let config = EpisodeConfig {
                    agents,
                    seed,
                    max_steps: Some(300),
                    ..EpisodeConfig::default()
                };
                let m = Episode::new(small_map(seed), &config)
                    .unwrap()
                    .run(planner(name, seed).as_mut());
                assert!(
                    m.success,
                    "{name} with {agents} agents on map {seed}: {m:?}"
                );
                assert!(
                    m.explored_rate > 0.97,
                    "{name}: explored {}",
                    m.explored_rate
                );
                assert_eq!(m.travel_m.len(), agents);
            }
        }
    }
}

#[test]
fn agents_never_end_a_step_on_the_same_node() {
    for name in ["nearest", "nbvp", "directional_+x"] {
        let config = EpisodeConfig {
            agents: 6,
            seed: 3,
            ..EpisodeConfig::default()
        };
        let mut ep = Episode::new(
            generate(&GeneratorParams::for_size(60.0).unwrap(), 3).unwrap(),
            &config,
        )
        .unwrap();
        let mut p = planner(name, 3);
        let mut steps = 0;
        loop {
            let mut nodes = ep.agents.clone();
            nodes.sort_unstable();
            nodes.dedup();
            assert_eq!(
                nodes.len(),
                6,
                "{name}: two agents share a node at step {steps}"
            );
            if ep.finished() {
                break;
            }
            let from = ep.step(p.as_mut());
            // Every move is a graph edge of the node moved from.
            for (a, &f) in from.iter().enumerate() {
                assert!(ep.world.graph.neighbours(f).any(|n| n == ep.agents[a]));
            }
            steps += 1;
            // The explored rate, kept up to date from each scan, equals a recount of the belief.
            let w = &ep.world;
            let reachable = w
                .map
                .truth
                .free_component(w.map.start)
                .iter()
                .filter(|&&b| b)
                .count();
            let recount = w.belief.count(pcdp_map::Cell::Free) as f64 / reachable as f64;
            assert_eq!(w.explored_rate(), recount);
        }
        assert!(steps > 5);
    }
}

#[test]
fn the_same_seed_gives_the_same_episode() {
    for name in PLANNER_NAMES {
        let config = EpisodeConfig {
            agents: 2,
            seed: 11,
            ..EpisodeConfig::default()
        };
        let run = || {
            let mut m = Episode::new(small_map(5), &config)
                .unwrap()
                .run(planner(name, 11).as_mut());
            m.wall_s = 0.0;
            m.plan_ms_per_step = 0.0;
            m
        };
        assert_eq!(run(), run(), "{name}");
    }
}

#[test]
fn random_starts_are_single_agent_and_seeded() {
    let map = small_map(1);
    let starts: Vec<_> = (0..8)
        .map(|seed| {
            let config = EpisodeConfig {
                seed,
                start: StartRule::RandomNode,
                ..EpisodeConfig::default()
            };
            Episode::new(map.clone(), &config).unwrap().agents[0]
        })
        .collect();
    let mut distinct = starts.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() > 3, "random starts {starts:?}");
    let again = Episode::new(
        map.clone(),
        &EpisodeConfig {
            seed: 2,
            start: StartRule::RandomNode,
            ..EpisodeConfig::default()
        },
    );
    assert_eq!(again.unwrap().agents[0], starts[2]);
    let two = EpisodeConfig {
        agents: 2,
        start: StartRule::RandomNode,
        ..EpisodeConfig::default()
    };
    assert_eq!(
        Episode::new(map, &two).unwrap_err(),
        EpisodeError::RandomStartNeedsOneAgent(2)
    );
}

#[test]
fn bad_settings_are_clear_errors() {
    let zero = EpisodeConfig {
        agents: 0,
        ..EpisodeConfig::default()
    };
    let e = Episode::new(small_map(0), &zero).unwrap_err();
    assert_eq!(e, EpisodeError::NoAgents);
    let many = EpisodeConfig {
        agents: 5000,
        ..EpisodeConfig::default()
    };
    let e = Episode::new(small_map(0), &many).unwrap_err();
    assert!(
        matches!(e, EpisodeError::TooManyAgents { agents: 5000, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("5000 agents"));
    assert!(planner_by_name("no_such_planner", 0).is_none());
}

#[test]
fn directional_planners_sweep_their_way() {
    // Mean displacement over the first steps, from several random starts, points their way.
    let map = generate(&GeneratorParams::for_size(100.0).unwrap(), 7).unwrap();
    for (name, ux, uy) in [
        ("directional_+x", 1, 0),
        ("directional_-x", -1, 0),
        ("directional_+y", 0, 1),
        ("directional_-y", 0, -1),
    ] {
        let mut progress = 0;
        for seed in 0..8 {
            let config = EpisodeConfig {
                seed,
                start: StartRule::RandomNode,
                ..EpisodeConfig::default()
            };
            let mut ep = Episode::new(map.clone(), &config).unwrap();
            let mut p = planner(name, seed);
            let start = ep.world.graph.lattice().cell(ep.agents[0]);
            for _ in 0..15 {
                if ep.finished() {
                    break;
                }
                ep.step(p.as_mut());
            }
            let end = ep.world.graph.lattice().cell(ep.agents[0]);
            progress += (end.x - start.x) * ux + (end.y - start.y) * uy;
        }
        assert!(progress > 0, "{name}: mean progress {} cells", progress / 8);
    }
}

#[test]
fn solo_planning_of_one_agent_is_the_planners_own_move() {
    // Stateful planners (tare, ground_truth) included: each solo instance keeps its own state.
    for &name in &["nearest", "info_gain", "tare", "ground_truth"] {
        let config = EpisodeConfig {
            agents: 1,
            seed: 4,
            max_steps: Some(40),
            ..EpisodeConfig::default()
        };
        let mut team = Episode::new(small_map(4), &config).unwrap();
        let mut solo = team.clone();
        let (mut p, mut solo_p) = (planner(name, 4), vec![planner(name, 4)]);
        while !team.finished() {
            let wanted = team.plan(p.as_mut());
            assert_eq!(
                solo.plan_solo(&mut solo_p),
                wanted,
                "{name} at step {}",
                team.steps()
            );
            team.execute(&wanted);
            solo.execute(&wanted);
        }
    }
}

#[test]
fn solo_planning_ignores_the_other_agents_claims() {
    // In the team form of nearest, agent 0 chooses first (no claims yet), later agents skip
    // targets it claimed; planned alone, no agent skips anything.
    let config = EpisodeConfig {
        agents: 3,
        seed: 1,
        max_steps: Some(60),
        ..EpisodeConfig::default()
    };
    let mut ep = Episode::new(small_map(1), &config).unwrap();
    let mut team = planner("nearest", 1);
    let mut solo: Vec<_> = (0..3).map(|_| planner("nearest", 1)).collect();
    let mut differ = 0;
    while !ep.finished() {
        let wanted = ep.plan(team.as_mut());
        let alone = ep.plan_solo(&mut solo);
        assert_eq!(alone[0], wanted[0], "agent 0 at step {}", ep.steps());
        differ += usize::from(alone != wanted);
        ep.execute(&wanted);
    }
    assert!(differ > 0, "solo and team planning never differed");
}

#[test]
fn a_roll_out_without_sensing_plans_on_the_belief_as_it_stands() {
    let config = EpisodeConfig {
        agents: 2,
        seed: 2,
        max_steps: Some(200),
        ..EpisodeConfig::default()
    };
    let mut ep = Episode::new(small_map(2), &config).unwrap();
    let mut p = planner("nearest", 2);
    for _ in 0..3 {
        let wanted = ep.plan(p.as_mut());
        ep.execute(&wanted);
    }
    let (mut blind, mut sensing) = (ep.clone().without_sensing(), ep.clone());
    let belief = ep.world.belief.cells().to_vec();
    let mut revealed = 0;
    while !blind.finished() {
        let wanted = blind.plan(p.as_mut());
        blind.execute(&wanted);
        if !sensing.finished() {
            sensing.execute(&wanted);
        }
        revealed = revealed.max(sensing.world.known_free() - ep.world.known_free());
        assert_eq!(
            blind.world.belief.cells(),
            &belief[..],
            "step {}",
            blind.steps()
        );
        assert_eq!(blind.world.known_free(), ep.world.known_free());
        for &a in &blind.agents {
            assert!(blind.world.graph.visited(a) && blind.world.graph.utility(a) == 0);
        }
    }
    // The same moves with sensing reveal the map; without it the useful nodes run out.
    assert!(revealed > 0, "the sensing twin revealed nothing");
    assert!(
        blind.exploration_done(),
        "stopped at the step limit: {}",
        blind.steps()
    );
}
