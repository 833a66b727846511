//! Episode logs that Foxglove opens: MCAP files with the foxglove crate's schemas.
//!
//! One message per decision step on each topic, stamped with the run's wall-clock start plus
//! the step's simulated time (the makespan under physics, else one second per step from 0; see
//! [`crate::clock`], the start is the `clock` metadata record):
//!
//! - `/belief` (`foxglove.Grid`): the shared belief, one uint8 per 0.4 m cell in field
//!   `occupancy`, in percent: 0 free, 50 unknown, 100 occupied (so a white-to-black gradient
//!   draws free light, unknown mid grey, walls dark), frame `map`;
//! - `/scene` (`foxglove.SceneUpdate`): robots (their footprints, one colour each), frontier
//!   points, the graph's edges and, for policies that propose them, every robot's candidate
//!   trajectories of the step (thin) and the chosen one (thick), in the robot's colour;
//! - `/tf` (`foxglove.FrameTransforms`): `world` -> `map` (the identity) and `map` ->
//!   `agent_<i>` (each robot's position), so a 3D panel can follow a robot;
//! - `/robot_<i>/pose` (`foxglove.PoseInFrame`): each robot's pose (its lattice node, or under
//!   physics its body);
//! - `/metrics` (JSON, [`TeamMetrics`]): explored fraction, each agent's travel so far and the
//!   team's totals, for a Plot panel.
//!
//! The episode's final metrics are the file's `metrics` metadata record (`json`: the
//! `EpisodeMetrics` as JSON, without the wall-clock timings). Logs are deterministic apart from
//! the start: the same episode gives the same messages, and with the same [`LogStart`] the same
//! bytes.
//! `docs/foxglove_layout.json` is a Foxglove layout showing these topics.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::schemas::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, Grid, LinePrimitive, PackedElementField,
    Point3, Pose, PoseInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    Vector2, Vector3, line_primitive, packed_element_field,
};
use foxglove::{Channel, ChannelBuilder, Context, McapWriteOptions, McapWriter, McapWriterHandle};
use pcdp_map::{CELL_SIZE_M, Cell, OccupancyGrid};

use pcdp_graph::lattice::NODE_SPACING_CELLS;
use pcdp_sim::Episode;
use pcdp_sim::metrics::EpisodeMetrics;
use pcdp_sim::moves::Offset;

use crate::clock::{LogStart, timestamp};
use crate::team_metrics::TeamMetrics;

/// Robot colours (RGB), repeated for larger teams.
const COLOURS: [[f64; 3]; 6] = [
    [0.86, 0.20, 0.18],
    [0.15, 0.55, 0.82],
    [0.52, 0.60, 0.0],
    [0.83, 0.21, 0.51],
    [0.71, 0.54, 0.0],
    [0.16, 0.63, 0.60],
];

/// Why a log cannot be written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot write the episode log: {message}")]
pub struct LogError {
    /// The log file.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

/// The candidates of one decision: per agent, the cell it decided from, its trajectories
/// (lattice offsets) and the index it chose.
#[derive(Clone, Copy, Debug)]
pub struct StepCandidates<'a> {
    /// Every agent's cell before the step.
    pub from_cells: &'a [(i32, i32)],
    /// `offsets[a][k]`: agent `a`'s `k`-th trajectory.
    pub offsets: &'a [Vec<Vec<Offset>>],
    /// The chosen index per agent.
    pub chosen: &'a [usize],
}

/// An open episode log.
pub struct EpisodeLog {
    path: PathBuf,
    /// The file being written, beside `path`; renamed to it by [`EpisodeLog::finish`], removed
    /// if the log is dropped unfinished (an interrupted run leaves `path` as it was).
    partial: tempfile::TempPath,
    _context: Arc<Context>,
    writer: McapWriterHandle<BufWriter<File>>,
    belief: Channel<Grid>,
    scene: Channel<SceneUpdate>,
    poses: Vec<Channel<PoseInFrame>>,
    tf: Channel<FrameTransforms>,
    metrics: Channel<TeamMetrics>,
    footprint_m: [f64; 2],
    start: LogStart,
}

/// The `/belief` value of a cell: its occupancy in percent (unknown is even odds).
fn occupancy_percent(c: Cell) -> u8 {
    match c {
        Cell::Free => 0,
        Cell::Unknown => 50,
        Cell::Occupied => 100,
    }
}

fn identity() -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    }
}

fn transform(stamp: Timestamp, parent: &str, child: String, x: f64, y: f64) -> FrameTransform {
    FrameTransform {
        timestamp: Some(stamp),
        parent_frame_id: parent.into(),
        child_frame_id: child,
        translation: Some(Vector3 { x, y, z: 0.0 }),
        rotation: Some(identity()),
    }
}

fn point(x: f64, y: f64) -> Point3 {
    Point3 { x, y, z: 0.0 }
}

fn colour(rgb: [f64; 3], a: f64) -> Color {
    Color {
        r: rgb[0],
        g: rgb[1],
        b: rgb[2],
        a,
    }
}

fn pose(x: f64, y: f64) -> Pose {
    Pose {
        position: Some(Vector3 { x, y, z: 0.0 }),
        orientation: Some(identity()),
    }
}

impl EpisodeLog {
    /// Starts the log `path` for an episode of `agents` robots; `footprint_m` is the robots'
    /// drawn size (length, width); message times count from `start` (the wall clock at the
    /// start of the run: [`LogStart::now`]). The log is written to a temporary file beside
    /// `path` (created exclusively) and replaces `path` only when [`EpisodeLog::finish`]
    /// completes it.
    pub fn create(
        path: &Path,
        agents: usize,
        footprint_m: [f64; 2],
        start: LogStart,
    ) -> Result<Self, LogError> {
        let err = |message: String| LogError {
            path: path.to_path_buf(),
            message,
        };
        let context = Context::new();
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let partial = tempfile::Builder::new()
            .prefix(".pcdp-log-")
            .suffix(".partial")
            .tempfile_in(dir)
            .map_err(|e| err(e.to_string()))?;
        let file = partial
            .as_file()
            .try_clone()
            .map_err(|e| err(e.to_string()))?;
        let partial = partial.into_temp_path();
        let writer = McapWriter::with_options(McapWriteOptions::default())
            .context(&context)
            .create(BufWriter::new(file))
            .map_err(|e| err(e.to_string()))?;
        writer
            .write_metadata("clock", start.metadata())
            .map_err(|e| err(e.to_string()))?;
        let belief = ChannelBuilder::new("/belief").context(&context).build();
        let scene = ChannelBuilder::new("/scene").context(&context).build();
        let poses = (0..agents)
            .map(|i| {
                ChannelBuilder::new(format!("/robot_{i}/pose"))
                    .context(&context)
                    .build()
            })
            .collect();
        let tf = ChannelBuilder::new("/tf").context(&context).build();
        let metrics = ChannelBuilder::new("/metrics").context(&context).build();
        Ok(Self {
            path: path.to_path_buf(),
            partial,
            _context: context,
            writer,
            belief,
            scene,
            poses,
            tf,
            metrics,
            footprint_m,
            start,
        })
    }

    /// Logs the episode's state after a step, `time_s` of simulated time after the start
    /// (its [`crate::episode_time_s`]).
    pub fn record(&self, ep: &Episode, time_s: f64) {
        self.record_step(ep, time_s, None);
    }

    /// Logs the episode's state after a step, at `time_s`, with the step's candidates.
    pub fn record_step(&self, ep: &Episode, time_s: f64, candidates: Option<StepCandidates<'_>>) {
        let nanos = self.start.at(time_s);
        let stamp = timestamp(nanos);
        self.belief
            .log_with_time(&belief_grid(&ep.world.belief, stamp), nanos);
        let positions = robot_positions(ep);
        let entity = |id: &str| SceneEntity {
            timestamp: Some(stamp),
            frame_id: "map".into(),
            id: id.into(),
            ..SceneEntity::default()
        };
        self.scene.log_with_time(
            &SceneUpdate {
                deletions: Vec::new(),
                entities: vec![
                    SceneEntity {
                        cubes: robot_cubes(&positions, self.footprint_m),
                        ..entity("robots")
                    },
                    SceneEntity {
                        spheres: frontier_spheres(ep),
                        ..entity("frontiers")
                    },
                    SceneEntity {
                        lines: vec![graph_lines(ep)],
                        ..entity("graph")
                    },
                    SceneEntity {
                        lines: candidates.map_or_else(Vec::new, candidate_lines),
                        ..entity("candidates")
                    },
                ],
            },
            nanos,
        );
        for (channel, p) in self.poses.iter().zip(&positions) {
            channel.log_with_time(
                &PoseInFrame {
                    timestamp: Some(stamp),
                    frame_id: "map".into(),
                    pose: Some(pose(p[0], p[1])),
                },
                nanos,
            );
        }
        let mut transforms = vec![transform(stamp, "world", "map".into(), 0.0, 0.0)];
        transforms.extend(
            positions
                .iter()
                .enumerate()
                .map(|(i, p)| transform(stamp, "map", format!("agent_{i}"), p[0], p[1])),
        );
        self.tf
            .log_with_time(&FrameTransforms { transforms }, nanos);
        self.metrics.log_with_time(&TeamMetrics::of(ep), nanos);
    }

    /// Writes the final metrics as the `metrics` metadata record and closes the file.
    pub fn finish(self, metrics: &EpisodeMetrics) -> Result<(), LogError> {
        let err = |message: String| LogError {
            path: self.path.clone(),
            message,
        };
        // Timings vary between runs; the log keeps what the seed determines.
        let mut value = serde_json::to_value(metrics).map_err(|e| err(e.to_string()))?;
        if let serde_json::Value::Object(fields) = &mut value {
            fields.remove("wall_s");
            fields.remove("plan_ms_per_step");
        }
        let json = value.to_string();
        self.writer
            .write_metadata("metrics", BTreeMap::from([("json".to_string(), json)]))
            .map_err(|e| err(e.to_string()))?;
        self.writer.close().map_err(|e| err(e.to_string()))?;
        self.partial
            .persist(&self.path)
            .map_err(|e| err(e.error.to_string()))?;
        Ok(())
    }
}

/// An error if `out` is one of the files `inputs` names (a file, or a folder of them): a log
/// must never replace the map or the dataset it is made from.
pub fn refuse_inputs(out: &Path, inputs: &[&Path]) -> Result<(), LogError> {
    let Ok(target) = std::fs::canonicalize(out) else {
        return Ok(()); // nothing there yet
    };
    let same = |p: &Path| std::fs::canonicalize(p).is_ok_and(|c| c == target);
    for input in inputs {
        let hit = if input.is_dir() {
            std::fs::read_dir(input)
                .map(|entries| entries.flatten().any(|e| same(&e.path())))
                .unwrap_or(false)
        } else {
            same(input)
        };
        if hit {
            return Err(LogError {
                path: out.to_path_buf(),
                message: format!(
                    "is an input of this run ({}); write the log elsewhere",
                    input.display()
                ),
            });
        }
    }
    Ok(())
}

/// The belief as a `foxglove.Grid` in frame `map`: one uint8 per cell, field `occupancy`.
fn belief_grid(belief: &OccupancyGrid, stamp: Timestamp) -> Grid {
    let data: Vec<u8> = belief
        .cells()
        .iter()
        .map(|&c| occupancy_percent(c))
        .collect();
    Grid {
        timestamp: Some(stamp),
        frame_id: "map".into(),
        pose: Some(pose(0.0, 0.0)),
        column_count: belief.width() as u32,
        cell_size: Some(Vector2 {
            x: CELL_SIZE_M,
            y: CELL_SIZE_M,
        }),
        row_stride: belief.width() as u32,
        cell_stride: 1,
        fields: vec![PackedElementField {
            name: "occupancy".into(),
            offset: 0,
            r#type: packed_element_field::NumericType::Uint8 as i32,
        }],
        data: data.into(),
    }
}

/// The robots at `positions` as footprints (`[length, width]` in metres), one colour each.
fn robot_cubes(positions: &[[f64; 2]], [len, width]: [f64; 2]) -> Vec<CubePrimitive> {
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| CubePrimitive {
            pose: Some(pose(p[0], p[1])),
            size: Some(Vector3 {
                x: len,
                y: width,
                z: 0.3,
            }),
            color: Some(colour(COLOURS[i % COLOURS.len()], 1.0)),
        })
        .collect()
}

/// The belief's frontier points as small orange spheres at their cells' centres.
fn frontier_spheres(ep: &Episode) -> Vec<SpherePrimitive> {
    let s = CELL_SIZE_M;
    ep.world
        .frontiers
        .points()
        .map(|f| SpherePrimitive {
            pose: Some(pose((f64::from(f.x) + 0.5) * s, (f64::from(f.y) + 0.5) * s)),
            size: Some(Vector3 {
                x: 0.3,
                y: 0.3,
                z: 0.3,
            }),
            color: Some(colour([1.0, 0.55, 0.0], 1.0)),
        })
        .collect()
}

/// The graph's edges, each once, as one grey line list between the nodes' cell centres.
fn graph_lines(ep: &Episode) -> LinePrimitive {
    let s = CELL_SIZE_M;
    let centre = |x: i32, y: i32| point((f64::from(x) + 0.5) * s, (f64::from(y) + 0.5) * s);
    let graph = &ep.world.graph;
    let lattice = graph.lattice();
    let mut edges = Vec::new();
    for &id in graph.nodes() {
        for nb in graph.neighbours(id).filter(|&n| n > id) {
            let (a, b) = (lattice.cell(id), lattice.cell(nb));
            edges.push(centre(a.x, a.y));
            edges.push(centre(b.x, b.y));
        }
    }
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: Some(pose(0.0, 0.0)),
        thickness: 0.05,
        scale_invariant: false,
        points: edges,
        color: Some(colour([0.3, 0.3, 0.3], 0.6)),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// One line strip per candidate from its agent's cell: thin and light, the chosen one thick.
fn candidate_lines(c: StepCandidates<'_>) -> Vec<LinePrimitive> {
    let s = CELL_SIZE_M;
    let mut lines = Vec::new();
    for (a, ((from, list), &chosen)) in c.from_cells.iter().zip(c.offsets).zip(c.chosen).enumerate()
    {
        let rgb = COLOURS[a % COLOURS.len()];
        for (k, offsets) in list.iter().enumerate() {
            let (mut x, mut y) = *from;
            let mut points = vec![point((f64::from(x) + 0.5) * s, (f64::from(y) + 0.5) * s)];
            for &(di, dj) in offsets {
                x += di * NODE_SPACING_CELLS;
                y += dj * NODE_SPACING_CELLS;
                points.push(point((f64::from(x) + 0.5) * s, (f64::from(y) + 0.5) * s));
            }
            let best = k == chosen;
            lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineStrip as i32,
                pose: Some(pose(0.0, 0.0)),
                thickness: if best { 0.25 } else { 0.08 },
                scale_invariant: false,
                points,
                color: Some(colour(rgb, if best { 1.0 } else { 0.45 })),
                colors: Vec::new(),
                indices: Vec::new(),
            });
        }
    }
    lines
}

/// Every robot's position (m): its body under physics, else its node's centre.
fn robot_positions(ep: &Episode) -> Vec<[f64; 2]> {
    match ep.robots() {
        Some(r) => (0..r.robots()).map(|i| r.position(i)).collect(),
        None => pcdp_sim::physics::node_centres_m(ep.world.graph.lattice(), &ep.agents),
    }
}
