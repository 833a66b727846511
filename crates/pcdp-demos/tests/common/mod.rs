//! Helpers of the demonstration tests: scratch folders, small generated maps, synthetic
//! episodes and writing them.
// Each test file uses some of the helpers only.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pcdp_demos::schema::{StepObservation, class_id};
use pcdp_demos::writer::{DemoWriter, EncodedEpisode};
use pcdp_demos::{
    Dataset, Detail, EpisodeHeader, EpisodeRecord, Filter, GenerateConfig, MapRef, MapSet,
    StepRecord,
};

/// A fresh, empty folder for one test, removed when the returned guard drops (also when the
/// test fails).
pub fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("pcdp-demos-{name}-"))
        .tempdir()
        .unwrap()
}

/// `count` generated 40 m maps from seed 7.
pub fn small_maps(count: u64) -> MapSet {
    MapSet::Generated {
        count,
        size_m: 40.0,
        first_seed: 7,
    }
}

/// A generation into `out`: `per_planner` episodes of each of `planners` on 5 small maps.
pub fn config(out: &Path, planners: &[&str], per_planner: u64) -> GenerateConfig {
    let ids = planners.iter().map(|p| class_id(p).unwrap()).collect();
    GenerateConfig::new(small_maps(5), ids, per_planner, 11, out)
}

/// Every episode of `dir`, read in full.
pub fn full(dir: &Path) -> Vec<EpisodeRecord> {
    Dataset::load(dir, Detail::Full, &Filter::default())
        .unwrap()
        .episodes
}

/// A synthetic episode header with every field set.
pub fn header(index: u64, planner: u8, success: bool, steps: u32, map: MapRef) -> EpisodeHeader {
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

/// A synthetic step of `nodes` nodes with every field set.
pub fn step(episode: u64, t: u32, agent: u16, planner: u8, nodes: usize) -> StepRecord {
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

/// A synthetic two-agent episode of `steps` steps (alternately on a file and a generated map).
pub fn synthetic_episode(index: u64, planner: u8, steps: u32, nodes: usize) -> EpisodeRecord {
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

/// Writes `episodes` into `dir` (prefix `test`) rotating at `rotate_bytes`; the files closed.
pub fn write_all(dir: &Path, episodes: &[EpisodeRecord], rotate_bytes: u64) -> Vec<PathBuf> {
    let mut w = DemoWriter::new(dir, "test", rotate_bytes, BTreeMap::new()).unwrap();
    for e in episodes {
        w.write(&EncodedEpisode::new(e.header.clone(), &e.steps))
            .unwrap();
    }
    w.finish().unwrap()
}
