//! Shortest paths agree with each other, and the guidepost marks the path to the nearest node
//! with utility (start excluded, destination included).

use std::path::PathBuf;

use pcdp_graph::paths::{astar, dijkstra, nearest_useful};
use pcdp_graph::{GraphConfig, LatticeGraph, observe};
use pcdp_map::{Cell, FrontierSet, MapFile, OccupancyGrid, Sensor};

fn dare(name: &str) -> MapFile {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/maps/dare-train"
    ));
    MapFile::read(&dir.join(name)).unwrap()
}

#[test]
fn astar_matches_dijkstra_and_paths_follow_edges() {
    let map = dare("3903.png");
    let g = LatticeGraph::full_knowledge(&map.truth, map.start, GraphConfig::default());
    let nodes = g.nodes();
    for (k, &a) in nodes.iter().enumerate().step_by(37) {
        let sp = dijkstra(&g, a);
        for &b in nodes.iter().skip(k % 11).step_by(23) {
            let d = sp
                .distance(b)
                .expect("the full-knowledge graph is connected here");
            let (len, path) = astar(&g, a, b).unwrap();
            assert!((len - d).abs() < 1e-9, "A* {len} vs Dijkstra {d}");
            assert_eq!((path[0], *path.last().unwrap()), (a, b));
            let hops: f64 = path.windows(2).map(|w| g.lattice().hop_m(w[0], w[1])).sum();
            assert!((hops - len).abs() < 1e-9);
            assert!(
                path.windows(2)
                    .all(|w| g.neighbours(w[0]).any(|n| n == w[1]))
            );
            assert_eq!(sp.path_to(b).unwrap().len() > 1, a != b);
        }
    }
}

#[test]
fn guidepost_marks_the_shortest_path_to_the_nearest_useful_node() {
    let map = dare("3901.png");
    let mut belief = OccupancyGrid::filled(map.truth.width(), map.truth.height(), Cell::Unknown);
    Sensor::default().sense(&map.truth, &mut belief, map.start);
    let frontiers = FrontierSet::new(&belief, map.start);
    let mut g = LatticeGraph::build(&belief, &frontiers, map.start, GraphConfig::default(), &[]);
    let at = g.node_at(map.start).unwrap();
    // Make the start useless so the guidepost has to lead somewhere else.
    g.mark_visited(at);
    let (dist, path) = nearest_useful(&g, at).unwrap();
    assert!(dist > 0.0 && path.len() >= 2 && g.utility(*path.last().unwrap()) > 0);
    // No useful node is nearer than the chosen one.
    let sp = dijkstra(&g, at);
    assert!(
        g.nodes()
            .iter()
            .filter(|&&n| g.utility(n) > 0)
            .all(|&n| sp.distance(n).unwrap() >= dist - 1e-9)
    );
    let obs = observe(&g, at, &[]).unwrap();
    let marked: Vec<u32> = obs
        .nodes
        .iter()
        .copied()
        .filter(|&id| obs.features[g.index_of(id).unwrap() as usize][3] == 1.0)
        .collect();
    let mut expect = path[1..].to_vec();
    expect.sort_unstable();
    assert_eq!(marked, expect);
    assert_eq!(obs.features[obs.current as usize][4], -1.0);
    assert_eq!(obs.features[obs.current as usize][0], 0.0);
}
