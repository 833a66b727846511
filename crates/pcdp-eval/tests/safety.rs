//! Planner-style proposals and the collision-aware selection study.

use pcdp_eval::studies::safety::{SafetyConfig, run_safety_study};
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_rerank::Selector;
use pcdp_sim::frames::PRED_HORIZON;
use pcdp_sim::planners::{DEMONSTRATOR_CLASSES, planner_by_name};
use pcdp_sim::proposals::PlannerProposals;
use pcdp_sim::selection::{Score, SelectionConfig};
use pcdp_sim::{Episode, EpisodeConfig};

fn episode(agents: usize) -> Episode {
    let map = generate(&GeneratorParams::for_size(60.0).unwrap(), 3).unwrap();
    Episode::new(
        map,
        &EpisodeConfig {
            agents,
            seed: 5,
            ..EpisodeConfig::default()
        },
    )
    .unwrap()
}

#[test]
fn every_demonstrator_proposes_one_trajectory_whose_first_move_is_its_own() {
    let mut ep = episode(3);
    let mut proposals = PlannerProposals::demonstrators(5);
    // The same planners beside it, called in the same order (some keep a route between steps).
    let mut planners: Vec<_> = DEMONSTRATOR_CLASSES
        .iter()
        .map(|n| planner_by_name(n, 5).unwrap())
        .collect();
    for _ in 0..4 {
        let cands = proposals.propose(&mut ep);
        assert_eq!(cands.len(), 3);
        for (k, name) in DEMONSTRATOR_CLASSES.iter().enumerate() {
            let wanted = ep.plan(planners[k].as_mut());
            for (a, list) in cands.iter().enumerate() {
                assert_eq!(list.len(), DEMONSTRATOR_CLASSES.len());
                let c = &list[k];
                assert_eq!(c.len(), PRED_HORIZON);
                assert!(c.iter().all(|&(di, dj)| di.abs() <= 2 && dj.abs() <= 2));
                // The candidate's first offset leads to the node the planner itself would take.
                let lattice = ep.world.graph.lattice();
                let (i, j) = lattice.ij(ep.agents[a]);
                let (ti, tj) = lattice.ij(wanted[a]);
                assert_eq!(c[0], (ti - i, tj - j), "{name}, agent {a}");
            }
        }
        let choice = SelectionConfig {
            selector: Selector::Exhaustive,
            ..SelectionConfig::with_score(Score::FrontierGain)
        };
        ep.step_with_candidates(&cands, &choice).unwrap();
    }
}

#[test]
fn the_study_runs_both_variants_under_physics_and_repeats_exactly() {
    let config = SafetyConfig {
        maps: 1,
        size_m: 40.0,
        agents: vec![2],
        seed: 1,
        conflict_weight: 5.0,
        safety_m: 1.5,
        max_steps: Some(12),
    };
    let rows = run_safety_study(&config).unwrap();
    assert_eq!(rows.len(), 2);
    assert!(!rows[0].conflict_term && rows[1].conflict_term);
    for r in &rows {
        assert_eq!((r.agents, r.episodes, r.makespan_s.n), (2, 1, 1));
        assert!(r.makespan_s.mean > 0.0 && r.d_sum.mean > 0.0);
    }
    assert_eq!(run_safety_study(&config).unwrap(), rows);
}

#[test]
fn the_two_robot_scenario_starts_the_pair_apart_and_tracks_its_separation() {
    use pcdp_eval::studies::scenario::two_robot_run;
    use pcdp_sim::StartRule;

    let map = generate(&GeneratorParams::for_size(60.0).unwrap(), 3).unwrap();
    let three = EpisodeConfig {
        agents: 3,
        start: StartRule::Apart { apart_m: 8.0 },
        ..EpisodeConfig::default()
    };
    assert!(Episode::new(map.clone(), &three).is_err());
    for coordinated in [true, false] {
        let run = two_robot_run(&map, 8.0, coordinated, 10, 1).unwrap();
        assert_eq!(run.separation_m.len(), 11);
        assert!(
            (run.separation_m[0] - 8.0).abs() < 2.0,
            "{:?}",
            run.separation_m
        );
        assert!(run.steps_in_range <= 10 && run.explored_rate > 0.0);
        assert_eq!(two_robot_run(&map, 8.0, coordinated, 10, 1).unwrap(), run);
    }
}
