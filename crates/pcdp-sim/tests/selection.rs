//! Candidate selection and move repair inside episodes.

use pcdp_graph::lattice::bit_of_offset;
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_rerank::Selector;
use pcdp_sim::moves::{Offset, first_move};
use pcdp_sim::selection::{SelectionConfig, select_candidates};
use pcdp_sim::{Episode, EpisodeConfig};

fn episode(agents: usize) -> Episode {
    let map = generate(&GeneratorParams::for_size(60.0).unwrap(), 2).unwrap();
    Episode::new(
        map,
        &EpisodeConfig {
            agents,
            seed: 1,
            ..EpisodeConfig::default()
        },
    )
    .unwrap()
}

#[test]
fn a_valid_first_move_is_taken_and_an_invalid_one_repaired_towards_the_plan() {
    let ep = episode(1);
    let g = &ep.world.graph;
    let at = ep.agents[0];
    let (i0, j0) = g.lattice().ij(at);
    for nb in g.neighbours(at).filter(|&n| n != at) {
        let (i, j) = g.lattice().ij(nb);
        let offsets: Vec<Offset> = vec![(i - i0, j - j0); 8];
        assert_eq!(first_move(g, at, &offsets), nb);
    }
    // A move that is not an edge goes to a neighbour pointing the same way.
    let missing = (-2..=2)
        .flat_map(|di| (-2..=2).map(move |dj| (di, dj)))
        .find(|&(di, dj)| {
            (di, dj) != (0, 0) && g.edge_mask(at) & (1 << bit_of_offset(di, dj)) == 0
        });
    if let Some((di, dj)) = missing {
        let to = first_move(g, at, &[(di, dj); 8]);
        let (i, j) = g.lattice().ij(to);
        assert!(g.neighbours(at).any(|n| n == to));
        if to != at {
            assert!(
                (i - i0) * di + (j - j0) * dj > 0,
                "repair went against ({di}, {dj})"
            );
        }
    }
    assert_eq!(first_move(g, at, &[]), at);
}

#[test]
fn reranking_avoids_overlap_that_independent_choice_takes() {
    let ep = episode(2);
    let g = &ep.world.graph;
    // Both agents: candidate 0 is the same short line through the same cells, candidate 1 a
    // slightly longer but disjoint one for agent 1.
    let (a, b) = (
        g.lattice().cell(ep.agents[0]),
        g.lattice().cell(ep.agents[1]),
    );
    let to_a: Offset = ((a.x - b.x) / 10, (a.y - b.y) / 10);
    let shared = vec![(0, 0); 8];
    let agent1 = vec![
        vec![to_a; 1]
            .into_iter()
            .chain(vec![(0, 0); 7])
            .collect::<Vec<_>>(),
        vec![(-to_a.0, -to_a.1); 8],
    ];
    let candidates = vec![vec![shared.clone()], agent1];
    let independent = SelectionConfig {
        selector: Selector::Independent,
        ..SelectionConfig::default()
    };
    let joint = SelectionConfig::default();
    let ind = select_candidates(&ep.world, &ep.agents, &candidates, &independent).unwrap();
    let rer = select_candidates(&ep.world, &ep.agents, &candidates, &joint).unwrap();
    // Agent 1 alone prefers the shorter candidate 0 (which runs onto agent 0's cell);
    // jointly it picks 1 unless the detour costs more than the shared cells.
    assert_eq!(ind[1], 0);
    assert_eq!(rer[1], 1);
}

#[test]
fn steps_with_candidates_run_an_episode_without_shared_nodes() {
    let mut ep = episode(3);
    let config = SelectionConfig::default();
    for _ in 0..10 {
        let g = &ep.world.graph;
        // Each agent proposes its nearest-frontier path twice (a stay would always win: the
        // paper's score has no gain term, so proposals must come from a policy that moves).
        let proposals: Vec<Vec<Vec<Offset>>> = ep
            .agents
            .iter()
            .map(|&at| {
                let path = pcdp_graph::paths::nearest_useful(g, at)
                    .map(|(_, p)| p)
                    .unwrap_or(vec![at]);
                let mut offs: Vec<Offset> = path
                    .windows(2)
                    .map(|w| {
                        let (a, b) = (g.lattice().ij(w[0]), g.lattice().ij(w[1]));
                        (b.0 - a.0, b.1 - a.1)
                    })
                    .collect();
                offs.resize(8, (0, 0));
                vec![offs.clone(), offs]
            })
            .collect();
        let choice = ep.step_with_candidates(&proposals, &config).unwrap();
        assert_eq!(choice.len(), 3);
        let mut nodes = ep.agents.clone();
        nodes.sort_unstable();
        nodes.dedup();
        assert_eq!(nodes.len(), 3);
    }
    assert!(ep.metrics().d_sum > 0.0);
    assert!(ep.step_with_candidates(&[], &config).is_err());
}

/// Offsets from `from` to `to` (lattice units).
fn offset(ep: &Episode, from: pcdp_graph::LatticeId, to: pcdp_graph::LatticeId) -> Offset {
    let l = ep.world.graph.lattice();
    let ((i0, j0), (i1, j1)) = (l.ij(from), l.ij(to));
    (i1 - i0, j1 - j0)
}

#[test]
fn frontier_gain_prefers_the_candidate_that_sees_frontiers_over_standing_still() {
    use pcdp_sim::selection::Score;
    let ep = episode(1);
    let g = &ep.world.graph;
    let at = ep.agents[0];
    // The neighbour with the highest utility, and staying.
    let best = g
        .neighbours(at)
        .filter(|&n| n != at)
        .max_by_key(|&n| (g.utility(n), std::cmp::Reverse(n)))
        .unwrap();
    assert!(g.utility(best) > 0, "the start sees frontiers");
    let go = vec![offset(&ep, at, best); 1]
        .into_iter()
        .chain(vec![(0, 0); 7])
        .collect::<Vec<_>>();
    let stay = vec![(0, 0); 8];
    let candidates = vec![vec![stay.clone(), go.clone()]];
    for selector in [Selector::Independent, Selector::Exhaustive] {
        let paper = SelectionConfig {
            selector,
            ..SelectionConfig::default()
        };
        let gain = SelectionConfig {
            selector,
            ..SelectionConfig::with_score(Score::FrontierGain)
        };
        // The paper's score takes the free standing candidate; the gain score moves.
        assert_eq!(
            select_candidates(&ep.world, &ep.agents, &candidates, &paper).unwrap(),
            vec![0]
        );
        assert_eq!(
            select_candidates(&ep.world, &ep.agents, &candidates, &gain).unwrap(),
            vec![1]
        );
    }
}

#[test]
fn reached_paths_stop_where_the_offsets_leave_the_graph() {
    use pcdp_sim::moves::reached_path;
    let ep = episode(1);
    let g = &ep.world.graph;
    let at = ep.agents[0];
    let nb = g.neighbours(at).find(|&n| n != at).unwrap();
    let step = offset(&ep, at, nb);
    // Repeating one step eventually leaves the known graph (the map is finite).
    let path = reached_path(g, at, &[step; 8]);
    assert_eq!(path[0], at);
    assert_eq!(path[1], nb);
    for w in path.windows(2) {
        assert!(
            g.neighbours(w[0]).any(|n| n == w[1]),
            "every hop is an edge"
        );
    }
    // Offsets outside the neighbourhood end the path after the first (repaired) move.
    assert_eq!(reached_path(g, at, &[step, (7, 0), step]).len(), 2);
}

#[test]
fn distance_to_useful_is_zero_at_useful_nodes_and_a_graph_distance_elsewhere() {
    use pcdp_graph::paths::{dijkstra, distance_to_useful};
    let ep = episode(1);
    let g = &ep.world.graph;
    let d = distance_to_useful(g);
    let useful: Vec<_> = g
        .nodes()
        .iter()
        .copied()
        .filter(|&n| g.utility(n) > 0)
        .collect();
    assert!(!useful.is_empty());
    for &n in g.nodes().iter().take(40) {
        let sp = dijkstra(g, n);
        let want = useful
            .iter()
            .filter_map(|&u| sp.distance(u))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (d[n as usize] - want).abs() < 1e-9,
            "node {n}: {} vs {want}",
            d[n as usize]
        );
    }
}

#[test]
fn stand_still_and_return_steps_are_counted() {
    let mut ep = episode(1);
    let at = ep.agents[0];
    let nb = ep.world.graph.neighbours(at).find(|&n| n != at).unwrap();
    ep.execute(&[at]); // stands still with useful nodes left
    ep.execute(&[nb]);
    ep.execute(&[at]); // back to the node it just left
    let m = ep.metrics();
    assert_eq!((m.stand_still_steps, m.return_steps), (1, 1));
    assert!((m.stand_still_rate() - 1.0 / 3.0).abs() < 1e-12);
}

#[test]
fn under_frontier_gain_a_leading_stay_is_skipped() {
    use pcdp_sim::moves::first_step;
    let ep = episode(1);
    let g = &ep.world.graph;
    let at = ep.agents[0];
    let nb = g.neighbours(at).find(|&n| n != at).unwrap();
    let step = offset(&ep, at, nb);
    assert_eq!(first_step(g, at, &[(0, 0), step, (0, 0)]), nb);
    assert_eq!(first_move(g, at, &[(0, 0), step, (0, 0)]), at);
    assert_eq!(first_step(g, at, &[(0, 0); 8]), at);
}

/// The first 8 hops of a lattice path as offsets, padded with stays.
fn path_offsets(ep: &Episode, path: &[pcdp_graph::LatticeId]) -> Vec<Offset> {
    let mut out: Vec<Offset> = path.windows(2).map(|w| offset(ep, w[0], w[1])).collect();
    out.resize(8, (0, 0));
    out.truncate(8);
    out
}

#[test]
fn coverage_tour_follows_tares_route_over_a_detour_and_moves_when_a_candidate_moves() {
    use pcdp_sim::planners::tare::Tare;
    use pcdp_sim::planners::{Planner, TeamView};
    use pcdp_sim::selection::Score;
    let mut ep = episode(2);
    let mut tare = Tare::new(1);
    for _ in 0..4 {
        ep.step(&mut tare);
    }
    let paths = tare.plan(&TeamView {
        world: &ep.world,
        agents: &ep.agents,
        step: ep.steps(),
    });
    let g = &ep.world.graph;
    let tour = SelectionConfig::with_score(Score::CoverageTour);
    let mut candidates = Vec::new();
    for (a, path) in paths.iter().enumerate() {
        let at = ep.agents[a];
        assert!(path.len() > 1, "agent {a} has a route to follow");
        // A detour: to a neighbour and back, seven hops that end next to where they began.
        let nb = g.neighbours(at).find(|&n| n != at).unwrap();
        let (there, back) = (offset(&ep, at, nb), offset(&ep, nb, at));
        let detour: Vec<Offset> = (0..8)
            .map(|i| if i % 2 == 0 { there } else { back })
            .collect();
        candidates.push(vec![vec![(0, 0); 8], detour, path_offsets(&ep, path)]);
    }
    let choice = select_candidates(&ep.world, &ep.agents, &candidates, &tour).unwrap();
    assert_eq!(
        choice,
        vec![2, 2],
        "TARE's own route beats standing and the detour"
    );
    // Standing still is taken only when nothing moves.
    let two: Vec<Vec<Vec<Offset>>> = candidates.iter().map(|c| c[..2].to_vec()).collect();
    assert_eq!(
        select_candidates(&ep.world, &ep.agents, &two, &tour).unwrap(),
        vec![1, 1]
    );
    let still: Vec<Vec<Vec<Offset>>> = candidates.iter().map(|c| c[..1].to_vec()).collect();
    assert_eq!(
        select_candidates(&ep.world, &ep.agents, &still, &tour).unwrap(),
        vec![0, 0]
    );
}

#[test]
fn team_tour_sends_agents_that_choose_in_turn_apart_where_alone_they_take_one_route() {
    use pcdp_sim::planners::tare::Tare;
    use pcdp_sim::planners::{Planner, TeamView};
    use pcdp_sim::selection::Score;
    let ep = episode(2);
    let paths = Tare::new(1).plan(&TeamView {
        world: &ep.world,
        agents: &ep.agents,
        step: ep.steps(),
    });
    // Both agents (on neighbouring start nodes) are offered TARE's two routes as offsets.
    let routes: Vec<Vec<Offset>> = paths.iter().map(|p| path_offsets(&ep, p)).collect();
    assert_ne!(routes[0], routes[1]);
    let pick = |candidates: &[Vec<Vec<Offset>>], score| {
        let config = SelectionConfig::with_score(score);
        select_candidates(&ep.world, &ep.agents, candidates, &config).unwrap()
    };
    let both = vec![routes.clone(), routes.clone()];
    let alone = pick(&both, Score::CoverageTour);
    let in_turn = pick(&both, Score::TeamTour);
    assert_eq!(alone[0], alone[1], "alone, both take the same route");
    assert_eq!(
        in_turn[0], alone[0],
        "the first agent keeps the better route"
    );
    assert_ne!(
        in_turn[1], in_turn[0],
        "the second takes the route the first left"
    );
    // A first agent that stands still leaves the second the choice it has alone.
    let after_stay = vec![vec![vec![(0, 0); 8]], routes];
    assert_eq!(
        pick(&after_stay, Score::TeamTour),
        pick(&after_stay, Score::CoverageTour)
    );
}

/// Runs `ep` with every agent proposing only trajectories that stay, to its end.
fn run_staying(ep: &mut Episode) {
    while !ep.finished() {
        let recovering = ep.recovering();
        let moved = step_staying(ep);
        assert!(recovering || !moved, "a staying proposal moved an agent");
    }
}

/// One decision in which every agent proposes only trajectories that stay; whether any moved.
fn step_staying(ep: &mut Episode) -> bool {
    let stay = vec![vec![vec![(0, 0); 7]; 2]; ep.agents.len()];
    let before = ep.agents.clone();
    ep.step_with_candidates(&stay, &SelectionConfig::default())
        .unwrap();
    ep.agents != before
}

#[test]
fn stall_recovery_finishes_an_episode_whose_proposals_stay_and_not_before_its_window() {
    let config = |recovery| EpisodeConfig {
        agents: 2,
        seed: 1,
        max_steps: Some(400),
        recovery,
        ..EpisodeConfig::default()
    };
    let map = generate(&GeneratorParams::for_size(60.0).unwrap(), 2).unwrap();
    // Without recovery the agents never move: the step limit ends the episode unexplored.
    let mut plain = Episode::new(map.clone(), &config(None)).unwrap();
    run_staying(&mut plain);
    let m = plain.metrics();
    assert!(!m.success);
    assert_eq!((m.steps, m.recovery_steps, m.d_max), (400, None, 0.0));

    let mut ep = Episode::new(map, &config(Some(3))).unwrap();
    for _ in 0..3 {
        assert!(!ep.recovering());
        assert!(!step_staying(&mut ep));
    }
    assert!(
        ep.recovering(),
        "three decisions without progress start the recovery"
    );
    let hops = ep.guidepost_hops();
    let g = &ep.world.graph;
    for (&at, &to) in ep.agents.iter().zip(&hops) {
        assert!(
            g.neighbours(at).any(|n| n == to) && to != at,
            "a guidepost hop is an edge"
        );
    }
    // Once started it holds for the window, whatever the guideposts use up.
    for _ in 0..3 {
        assert!(ep.recovering());
        assert!(
            step_staying(&mut ep),
            "the recovery moves the team by its guideposts"
        );
    }
    run_staying(&mut ep);
    let m = ep.metrics();
    assert!(m.success, "the guideposts explore the map");
    let recovered = m.recovery_steps.unwrap();
    // Every stall costs three staying decisions before the recovery moves the team.
    assert!(
        recovered > 0 && 3 + recovered < m.steps,
        "{recovered} of {}",
        m.steps
    );
    assert!(m.stand_still_steps >= 3 * ep.agents.len());
    assert_eq!(m.recovery_rate(), Some(recovered as f64 / m.steps as f64));
}
