#![allow(missing_docs)]
//! Criterion benchmarks of the simulator's inner loop.
//!
//! - `step`: sense + frontier and graph update + observation of one agent, from recorded states
//!   of a guidepost-following episode on DARE map 3901 (250 x 250 cells);
//! - `full_knowledge_build`: the full-knowledge graph of a generated 350 x 350 map;
//! - `line_of_sight`: the same lattice segments through a mid-episode belief by supercover grid
//!   traversal and by parry2d's `Voxels` ray cast.

use std::path::PathBuf;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use parry2d::math::{IVector, Vector};
use parry2d::query::{Ray, RayCast};
use parry2d::shape::Voxels;
use pcdp_graph::paths::nearest_useful;
use pcdp_graph::{GraphConfig, LatticeGraph, LatticeId, line_of_sight, observe};
use pcdp_map::{Cell, CellXY, FrontierSet, MapFile, OccupancyGrid, Sensor};

#[derive(Clone)]
struct State {
    belief: OccupancyGrid,
    frontiers: FrontierSet,
    graph: LatticeGraph,
}

fn dare_map(name: &str) -> MapFile {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/maps/dare-train"
    ));
    MapFile::read(&dir.join(name)).expect("DARE map")
}

/// The states before each step of a guidepost walk, with the node each step arrives at.
fn recorded_walk(map: &MapFile, sensor: &Sensor) -> Vec<(State, LatticeId)> {
    let mut belief = OccupancyGrid::filled(map.truth.width(), map.truth.height(), Cell::Unknown);
    sensor.sense(&map.truth, &mut belief, map.start);
    let frontiers = FrontierSet::new(&belief, map.start);
    let graph = LatticeGraph::build(&belief, &frontiers, map.start, GraphConfig::default(), &[]);
    let mut s = State {
        belief,
        frontiers,
        graph,
    };
    let mut at = s.graph.node_at(map.start).unwrap();
    s.graph.mark_visited(at);
    let mut out = Vec::new();
    while let Some((_, path)) = nearest_useful(&s.graph, at) {
        at = path[1];
        out.push((s.clone(), at));
        step(&mut s, map, sensor, at);
    }
    out
}

fn step(s: &mut State, map: &MapFile, sensor: &Sensor, at: LatticeId) {
    let scan = sensor.sense(&map.truth, &mut s.belief, s.graph.lattice().cell(at));
    s.frontiers.update(&s.belief, &scan.revealed);
    s.graph.update(&s.belief, &s.frontiers, &scan.revealed);
    s.graph.mark_visited(at);
    std::hint::black_box(observe(&s.graph, at, &[]));
}

fn bench_step(c: &mut Criterion) {
    let map = dare_map("3901.png");
    let sensor = Sensor::default();
    let walk = recorded_walk(&map, &sensor);
    let mut k = 0;
    c.bench_function("step/sense_update_observe_3901", |b| {
        b.iter_batched(
            || {
                k = (k + 1) % walk.len();
                walk[k].clone()
            },
            |(mut s, at)| step(&mut s, &map, &sensor, at),
            BatchSize::SmallInput,
        )
    });
}

fn bench_full_build(c: &mut Criterion) {
    let params = pcdp_map::generator::GeneratorParams::for_size(140.0).unwrap();
    let map = pcdp_map::generator::generate(&params, 1).unwrap();
    assert_eq!(map.truth.width(), 350);
    let frontiers = FrontierSet::new(&map.truth, map.start);
    c.bench_function("full_knowledge_build/350x350", |b| {
        b.iter(|| {
            LatticeGraph::build(
                &map.truth,
                &frontiers,
                map.start,
                GraphConfig::default(),
                &[],
            )
        })
    });
}

fn bench_line_of_sight(c: &mut Criterion) {
    let map = dare_map("3901.png");
    let sensor = Sensor::default();
    let walk = recorded_walk(&map, &sensor);
    let (mid, _) = &walk[walk.len() / 2];
    let belief = &mid.belief;
    let lattice = mid.graph.lattice();
    // All candidate lattice segments between nodes of the mid-episode graph.
    let mut segments: Vec<(CellXY, CellXY)> = Vec::new();
    for &id in mid.graph.nodes() {
        for bit in 0..25 {
            if let Some(nb) = lattice.neighbour(id, bit)
                && nb != id
                && mid.graph.contains(nb)
            {
                segments.push((lattice.cell(id), lattice.cell(nb)));
            }
        }
    }
    let blocked: Vec<IVector> = (0..belief.width() * belief.height())
        .filter(|&i| belief.get_index(i) != Cell::Free)
        .map(|i| {
            let c = belief.cell_at(i);
            IVector::new(c.x, c.y)
        })
        .collect();
    let voxels = Voxels::new(Vector::new(1.0, 1.0), &blocked);
    let cast = |a: CellXY, b: CellXY| {
        let origin = Vector::new(a.x as f32 + 0.5, a.y as f32 + 0.5);
        let dir = Vector::new((b.x - a.x) as f32, (b.y - a.y) as f32);
        voxels
            .cast_local_ray(&Ray::new(origin, dir), 1.0, true)
            .is_none()
    };
    // Both must agree on most segments (parry treats exact corner touches as misses).
    let agree = segments
        .iter()
        .filter(|&&(a, b)| line_of_sight::clear(belief, a, b) == cast(a, b))
        .count();
    println!(
        "line of sight: {} segments, grid traversal and parry agree on {agree}",
        segments.len()
    );
    let mut group = c.benchmark_group("line_of_sight");
    group.bench_function("supercover_grid", |b| {
        b.iter(|| {
            segments
                .iter()
                .filter(|&&(a, b)| line_of_sight::clear(belief, a, b))
                .count()
        })
    });
    group.bench_function("parry_voxels", |b| {
        b.iter(|| segments.iter().filter(|&&(a, b)| cast(a, b)).count())
    });
    group.finish();
}

criterion_group!(benches, bench_step, bench_full_build, bench_line_of_sight);
criterion_main!(benches);
