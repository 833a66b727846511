//! The coverage-routing experts `tare` and `ground_truth`: completion, determinism, routing.
//!
//! The DARE comparison is an ignored test (release build):
//! `cargo test --release -p pcdp-sim --test expert_planners -- --ignored --nocapture`.

use std::path::Path;
use std::time::Instant;

use pcdp_graph::LatticeId;
use pcdp_map::MapFile;
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_sim::planners::ground_truth::GroundTruth;
use pcdp_sim::planners::routing::{
    DistanceMatrix, objective, route_length, solve_open_tsp, solve_open_vrp, two_opt,
};
use pcdp_sim::planners::{Planner, TeamView, planner_by_name};
use pcdp_sim::{Episode, EpisodeConfig, EpisodeMetrics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn map(size_m: f64, seed: u64) -> MapFile {
    generate(&GeneratorParams::for_size(size_m).unwrap(), seed).unwrap()
}

fn run(map: MapFile, planner: &str, agents: usize, seed: u64) -> EpisodeMetrics {
    let mut p = planner_by_name(planner, seed).unwrap();
    let config = EpisodeConfig {
        agents,
        seed,
        ..Default::default()
    };
    Episode::new(map, &config).unwrap().run(p.as_mut())
}

#[test]
fn experts_complete_small_maps_with_one_and_three_agents() {
    for planner in ["tare", "ground_truth"] {
        for (size, seed) in [(40.0, 1), (60.0, 2)] {
            for agents in [1, 3] {
                let m = run(map(size, seed), planner, agents, seed);
                assert!(
                    m.success,
                    "{planner} {size} m seed {seed} {agents} agents: {m:?}"
                );
            }
        }
    }
}

#[test]
fn experts_are_deterministic() {
    for planner in ["tare", "ground_truth"] {
        let a = run(map(50.0, 7), planner, 2, 3);
        let b = run(map(50.0, 7), planner, 2, 3);
        assert_eq!(
            (a.steps, &a.travel_m, a.success),
            (b.steps, &b.travel_m, b.success)
        );
    }
}

fn random_points(rng: &mut ChaCha8Rng, n: usize) -> DistanceMatrix {
    let pts: Vec<(f64, f64)> = (0..n)
        .map(|_| (rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)))
        .collect();
    DistanceMatrix::from_fn(n, |i, j| {
        ((pts[i].0 - pts[j].0).powi(2) + (pts[i].1 - pts[j].1).powi(2)).sqrt()
    })
}

#[test]
fn two_opt_never_worsens_a_tour() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..50 {
        let n = rng.random_range(2..30);
        let m = random_points(&mut rng, n);
        let mut route: Vec<usize> = (1..n).collect();
        for i in (1..route.len()).rev() {
            route.swap(i, rng.random_range(0..=i));
        }
        let before = route_length(&m, 0, &route);
        two_opt(&m, 0, &mut route);
        assert!(route_length(&m, 0, &route) <= before + 1e-9);
        let mut sorted = route.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (1..n).collect::<Vec<_>>());
    }
}

#[test]
fn open_path_starts_at_the_depot_and_visits_everything_once() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let m = random_points(&mut rng, 25);
    let customers: Vec<usize> = (0..25).filter(|&c| c != 7).collect();
    let route = solve_open_tsp(&m, 7, &customers);
    assert!(!route.contains(&7));
    let mut sorted = route.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, customers);
    // The length counts the leg from the depot and no return leg.
    let mut expect = m.get(7, route[0]);
    for w in route.windows(2) {
        expect += m.get(w[0], w[1]);
    }
    assert!((route_length(&m, 7, &route) - expect).abs() < 1e-9);
}

#[test]
fn vrp_longest_route_is_at_most_the_single_vehicle_tour() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..20 {
        let n = rng.random_range(6..40);
        let m = random_points(&mut rng, n);
        let depots = [0, 1, 2];
        let customers: Vec<usize> = (3..n).collect();
        let routes = solve_open_vrp(&m, &depots, &customers);
        let tsp = solve_open_tsp(&m, 0, &customers);
        let (max, _) = objective(&m, &depots, &routes);
        assert!(max <= route_length(&m, 0, &tsp) + 1e-9, "{max}");
        let mut all: Vec<usize> = routes.concat();
        all.sort_unstable();
        assert_eq!(all, customers);
    }
}

/// Times each decision of a planner.
#[derive(Clone)]
struct Timed {
    inner: GroundTruth,
    ms: Vec<f64>,
}

impl Planner for Timed {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn plan(&mut self, view: &TeamView) -> Vec<Vec<LatticeId>> {
        let t = Instant::now();
        let p = self.inner.plan(view);
        self.ms.push(t.elapsed().as_secs_f64() * 1e3);
        p
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { 0.0 } else { v[v.len() / 2] }
}

/// DARE's expert travel (m) on dare-train 3901..3910.
const DARE_EXPERT_M: [f64; 10] = [
    487.0, 497.8, 498.5, 490.3, 489.3, 476.6, 490.3, 492.2, 518.5, 487.2,
];

#[test]
#[ignore = "DARE comparison: run in release with --ignored --nocapture"]
fn ground_truth_matches_dare_expert_on_dare_train_3901_3910() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/maps/dare-train");
    let seeds: Vec<u64> = std::env::var("PCDP_SEEDS")
        .ok()
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|| vec![0, 1, 2]);
    let mut step_ms = Vec::new();
    let mut setup_ms = Vec::new();
    let mut means = Vec::new();
    let mut per_map = [(0.0, 0usize, 0usize); 10];
    for &seed in &seeds {
        let mut total = 0.0;
        let mut ok = 0;
        for (k, dare) in DARE_EXPERT_M.iter().enumerate() {
            let file = dir.join(format!("{}.png", 3901 + k));
            let mf = MapFile::read(&file).unwrap();
            let mut timed = Timed {
                inner: GroundTruth::new(seed),
                ms: Vec::new(),
            };
            let config = EpisodeConfig {
                agents: 1,
                seed,
                ..Default::default()
            };
            let m = Episode::new(mf, &config).unwrap().run(&mut timed);
            let ms = std::mem::take(&mut timed.ms);
            setup_ms.push(timed.inner.setup_ms);
            step_ms.extend(ms.iter().skip(1));
            println!(
                "seed {seed} map {} travel {:.1} (DARE {dare:.1}) steps {} success {} first {:.1} ms",
                3901 + k,
                m.d_max,
                m.steps,
                m.success,
                ms[0]
            );
            per_map[k].0 += m.d_max;
            per_map[k].1 += m.steps;
            per_map[k].2 += usize::from(m.success);
            total += m.d_max;
            ok += usize::from(m.success);
        }
        println!(
            "seed {seed}: mean {:.1} m (DARE 492.8) success {ok}/10",
            total / 10.0
        );
        means.push(total / 10.0);
    }
    let n = seeds.len() as f64;
    for (k, (t, steps, ok)) in per_map.iter().enumerate() {
        println!(
            "map {}: mean travel {:.1} m (DARE {:.1}) mean steps {:.1} success {ok}/{}",
            3901 + k,
            t / n,
            DARE_EXPERT_M[k],
            *steps as f64 / n,
            seeds.len()
        );
    }
    println!(
        "mean over seeds {:.1} m; step median {:.2} ms; setup median {:.1} ms max {:.1} ms",
        means.iter().sum::<f64>() / means.len() as f64,
        median(step_ms),
        median(setup_ms.clone()),
        setup_ms.iter().copied().fold(0.0, f64::max)
    );
}

#[test]
#[ignore = "140 m maps, 4 agents: run in release with --ignored --nocapture"]
fn tare_and_ground_truth_complete_140_m_maps_with_four_agents() {
    let maps: u64 = std::env::var("PCDP_MAPS")
        .ok()
        .map_or(10, |s| s.parse().unwrap());
    for planner in ["tare", "ground_truth"] {
        let (mut ok, mut d_max, mut ms) = (0, 0.0, 0.0);
        for seed in 0..maps {
            let (m, extra) = if planner == "ground_truth" {
                let mut timed = Timed {
                    inner: GroundTruth::new(seed),
                    ms: Vec::new(),
                };
                let config = EpisodeConfig {
                    agents: 4,
                    seed,
                    ..Default::default()
                };
                let m = Episode::new(map(140.0, seed), &config)
                    .unwrap()
                    .run(&mut timed);
                let steps = std::mem::take(&mut timed.ms);
                let extra = format!(
                    " (setup {:.1} ms, step median {:.2} ms)",
                    timed.inner.setup_ms,
                    median(steps[1..].to_vec())
                );
                (m, extra)
            } else {
                (run(map(140.0, seed), planner, 4, seed), String::new())
            };
            println!(
                "{planner} map {seed}: success {} steps {} D_max {:.1} D_sum {:.1} explored {:.4} {:.2} ms/step{extra}",
                m.success, m.steps, m.d_max, m.d_sum, m.explored_rate, m.plan_ms_per_step
            );
            ok += usize::from(m.success);
            d_max += m.d_max;
            ms += m.plan_ms_per_step;
        }
        println!(
            "{planner}: success {ok}/{maps} mean D_max {:.1} m, {:.2} ms/step",
            d_max / maps as f64,
            ms / maps as f64
        );
    }
}

#[test]
fn the_privileged_planner_refuses_a_map_whose_table_would_not_fit_and_takes_the_papers() {
    use pcdp_map::{Cell, CellXY, OccupancyGrid};
    use pcdp_sim::planners::{GROUND_TRUTH_MAX_LATTICE, map_problem};
    let side = 1000; // 400 m: about 10,000 lattice points
    let mut g = OccupancyGrid::filled(side, side, Cell::Occupied);
    for y in 1..side - 1 {
        for x in 1..side - 1 {
            g.set(CellXY::new(x as i32, y as i32), Cell::Free);
        }
    }
    let block: Vec<u32> = (10..14)
        .flat_map(|y| (10..14).map(move |x| (y * side + x) as u32))
        .collect();
    let big = MapFile::new(g, block).unwrap();
    let problem = map_problem("ground_truth", &big).expect("refused");
    assert!(
        problem.contains(&GROUND_TRUTH_MAX_LATTICE.to_string()),
        "{problem}"
    );
    assert_eq!(map_problem("nearest", &big), None);
    assert_eq!(map_problem("ground_truth", &map(140.0, 0)), None);
}
