//! The incremental graph equals a rebuild from scratch at every step of whole episodes.

use std::path::PathBuf;

use pcdp_graph::paths::nearest_useful;
use pcdp_graph::{Clearance, GraphConfig, LatticeGraph, observe};
use pcdp_map::{Cell, CellXY, FrontierSet, MapFile, OccupancyGrid, Sensor};
use proptest::prelude::*;

/// Walks one agent along the guidepost until no node has utility, checking every step.
fn explore_and_check(
    truth: &OccupancyGrid,
    start: CellXY,
    config: GraphConfig,
    max_steps: usize,
) -> usize {
    let sensor = Sensor::default();
    let mut belief = OccupancyGrid::filled(truth.width(), truth.height(), Cell::Unknown);
    let scan = sensor.sense(truth, &mut belief, start);
    let mut frontiers = FrontierSet::new(&belief, start);
    let mut graph = LatticeGraph::build(&belief, &frontiers, start, config, &[]);
    let mut at = graph.node_at(start).expect("start is a node");
    graph.mark_visited(at);
    let mut visited = vec![at];
    assert!(!scan.revealed.is_empty());
    let mut steps = 0;
    // Nodes with utility may be unreachable by graph edges (no lattice segment through a gap).
    while let Some((_, path)) = nearest_useful(&graph, at) {
        if steps == max_steps {
            break;
        }
        at = path[1];
        steps += 1;
        let scan = sensor.sense(truth, &mut belief, graph.lattice().cell(at));
        frontiers.update(&belief, &scan.revealed);
        graph.update(&belief, &frontiers, &scan.revealed);
        graph.mark_visited(at);
        visited.push(at);
        let rebuilt = LatticeGraph::build(
            &belief,
            &FrontierSet::new(&belief, start),
            start,
            config,
            &visited,
        );
        assert!(
            graph.same_as(&rebuilt),
            "step {steps}: incremental graph differs from rebuild"
        );
        assert_eq!(
            observe(&graph, at, &[]),
            observe(&rebuilt, at, &[]),
            "step {steps}"
        );
    }
    steps
}

#[test]
fn dare_maps_whole_episodes() {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/maps/dare-train"
    ));
    for name in ["3901.png", "3905.png"] {
        let map = MapFile::read(&dir.join(name)).unwrap();
        let steps = explore_and_check(&map.truth, map.start, GraphConfig::default(), 400);
        assert!(steps > 20, "{name}: {steps} steps");
    }
}

#[test]
fn footprint_clearance_episode() {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/maps/dare-train"
    ));
    let map = MapFile::read(&dir.join("3902.png")).unwrap();
    let config = GraphConfig {
        clearance: Clearance { radius_m: 0.5 },
    };
    explore_and_check(&map.truth, map.start, config, 60);
}

/// A random map of rectangular rooms carved out of a solid block, start in the first room.
fn random_map(seed: u64) -> (OccupancyGrid, CellXY) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (rng.random_range(60..140), rng.random_range(60..140));
    let mut g = OccupancyGrid::filled(w, h, Cell::Occupied);
    let mut centre = CellXY::new(w as i32 / 2, h as i32 / 2);
    let first = centre;
    for _ in 0..rng.random_range(3..9) {
        let (rw, rh) = (rng.random_range(3..30), rng.random_range(3..30));
        let next = CellXY::new(
            rng.random_range(2..w as i32 - 2),
            rng.random_range(2..h as i32 - 2),
        );
        for y in (next.y - rh / 2).max(1)..(next.y + rh / 2 + 1).min(h as i32 - 1) {
            for x in (next.x - rw / 2).max(1)..(next.x + rw / 2 + 1).min(w as i32 - 1) {
                g.set(CellXY::new(x, y), Cell::Free);
            }
        }
        // A corridor from the previous room, so all rooms connect.
        for x in centre.x.min(next.x)..=centre.x.max(next.x) {
            g.set(CellXY::new(x, centre.y), Cell::Free);
        }
        for y in centre.y.min(next.y)..=centre.y.max(next.y) {
            g.set(CellXY::new(next.x, y), Cell::Free);
        }
        centre = next;
    }
    // Sprinkle single obstacles, including diagonal pairs.
    for _ in 0..rng.random_range(0..60) {
        let c = CellXY::new(
            rng.random_range(1..w as i32 - 1),
            rng.random_range(1..h as i32 - 1),
        );
        if c != first {
            g.set(c, Cell::Occupied);
        }
    }
    g.set(first, Cell::Free);
    (g, first)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
    #[test]
    fn random_maps_whole_episodes(seed in any::<u64>()) {
        let (truth, start) = random_map(seed);
        explore_and_check(&truth, start, GraphConfig::default(), 300);
    }
}
