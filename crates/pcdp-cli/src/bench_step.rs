//! `pcdp bench step`: one guidepost-following agent, timed per stage.

use std::time::Instant;

use pcdp_graph::paths::nearest_useful;
use pcdp_graph::{GraphConfig, observe};
use pcdp_map::MapFile;
use serde::Serialize;

use pcdp_sim::World;

/// Median and 95th percentile of one stage, in microseconds.
#[derive(Clone, Debug, Serialize)]
pub struct StageTimes {
    /// Median.
    pub median_us: f64,
    /// 95th percentile.
    pub p95_us: f64,
}

impl StageTimes {
    fn of(mut samples: Vec<f64>) -> Self {
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| {
            samples
                .get(((samples.len() as f64 - 1.0) * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        Self {
            median_us: at(0.5),
            p95_us: at(0.95),
        }
    }
}

/// What `pcdp bench step` reports.
#[derive(Clone, Debug, Serialize)]
pub struct StepBench {
    /// Sensing plus frontier update.
    pub sense: StageTimes,
    /// Incremental graph update.
    pub graph_update: StageTimes,
    /// Observation (with guidepost).
    pub observation: StageTimes,
    /// The three together.
    pub total: StageTimes,
    /// Decisions taken.
    pub steps: usize,
    /// Travel in metres.
    pub travel_m: f64,
    /// Explored rate at the end.
    pub explored_rate: f64,
    /// Whether exploration finished before the step limit.
    pub complete: bool,
    /// Nodes of the final graph.
    pub nodes: usize,
}

/// Runs one agent that hops along the guidepost (towards the nearest node with utility) until
/// no node has utility or `max_steps` decisions were taken.
pub fn bench_step(map: MapFile, max_steps: usize) -> StepBench {
    let mut world = World::new(map, GraphConfig::default());
    let mut at = world
        .graph
        .node_at(world.map.start)
        .expect("the start cell is a node");
    world.graph.mark_visited(at);
    let (mut sense, mut update, mut obs, mut total) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut travel_m = 0.0;
    let mut steps = 0;
    while !world.done(&[at]) && steps < max_steps {
        let Some((_, path)) = nearest_useful(&world.graph, at) else {
            break;
        };
        travel_m += world.graph.lattice().hop_m(at, path[1]);
        at = path[1];
        steps += 1;
        let t0 = Instant::now();
        let scan = world.sense_only(at);
        let t1 = Instant::now();
        world.update_graph(&scan);
        world.graph.mark_visited(at);
        let t2 = Instant::now();
        let o = observe(&world.graph, at, &[]);
        let t3 = Instant::now();
        std::hint::black_box(o);
        let us = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e6;
        sense.push(us(t0, t1));
        update.push(us(t1, t2));
        obs.push(us(t2, t3));
        total.push(us(t0, t3));
    }
    StepBench {
        sense: StageTimes::of(sense),
        graph_update: StageTimes::of(update),
        observation: StageTimes::of(obs),
        total: StageTimes::of(total),
        steps,
        travel_m,
        explored_rate: world.explored_rate(),
        complete: world.done(&[at]),
        nodes: world.graph.node_count(),
    }
}
