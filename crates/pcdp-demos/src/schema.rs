//! The versioned record types of demonstration files and their byte layout.
//!
//! Messages are hand-packed little-endian (message encoding [`MESSAGE_ENCODING`]); the chunk
//! compression (zstd) removes the redundancy. Version 1 layouts, in order:
//!
//! [`EpisodeHeader`] on [`EPISODE_TOPIC`]:
//! `u64 index, u64 seed, u8 map kind` then for kind 0 (map file) `u16 len, len bytes of UTF-8
//! file name`, for kind 1 (generated) `u64 generator seed, f32 size_m`; then `u8 planner class,
//! u16 agents, agents x (i32 x, i32 y) start cells, u32 step limit, u8 success, u32 steps,
//! f64 explored rate, agents x f64 travel in metres`.
//!
//! [`StepRecord`] on [`STEP_TOPIC`]:
//! `u64 episode index, u32 step t, u16 agent, u8 planner class, i8 di, i8 dj, u8 plan length
//! k, k x (i8 di, i8 dj), i32 cell x, i32 cell y` (the agent's cell before the step), `u32 node
//! count n, u32 edge count e, u32 current node index, n x 5 f32 features, e x (from, to)` with
//! the node indices as `u16` when `n <= 65536`, else `u32`. The plan (version 2; `k = 255`:
//! none, as every step of a version 1 file, which has no such field) is the demonstrator's own
//! continuation after the executed move, planned on the belief of the step
//! ([`StepRecord::plan`]).
//!
//! MCAP log time is the episode index and publish time the step, so generic tools can order
//! messages.

use pcdp_graph::observation::{NODE_FEATURES, Observation};

/// The schema version this code writes and reads.
pub const SCHEMA_VERSION: u32 = 2;
/// The plan length byte of a step without a plan (executed labels).
pub const NO_PLAN: u8 = u8::MAX;
/// The schema versions this code reads (version 1: no plan field).
pub const READABLE_VERSIONS: [u32; 2] = [1, 2];
/// Message encoding of both channels.
pub const MESSAGE_ENCODING: &str = "pcdp-demos-le";
/// Schema encoding (the schema data is a text description of the layout).
pub const SCHEMA_ENCODING: &str = "pcdp-demos-layout";
/// Topic of episode headers.
pub const EPISODE_TOPIC: &str = "/pcdp/demos/episode";
/// Topic of agent steps.
pub const STEP_TOPIC: &str = "/pcdp/demos/step";
/// Schema name of episode headers.
pub const EPISODE_SCHEMA: &str = "pcdp.demos.EpisodeHeader";
/// Schema name of agent steps.
pub const STEP_SCHEMA: &str = "pcdp.demos.StepRecord";
/// Name of the file-level metadata record.
pub const METADATA_NAME: &str = "pcdp.demos";
/// Key of the schema version in channel and file metadata.
pub const VERSION_KEY: &str = "schema_version";

/// The demonstrator classes; a class id is the position in this list.
pub const PLANNER_CLASSES: [&str; 8] = pcdp_sim::planners::DEMONSTRATOR_CLASSES;

/// The class id of a planner name, if it is a demonstrator class.
pub fn class_id(name: &str) -> Option<u8> {
    PLANNER_CLASSES
        .iter()
        .position(|&n| n == name)
        .map(|i| i as u8)
}

/// The name of a class id (`"?"` for an unknown id).
pub fn class_name(id: u8) -> &'static str {
    PLANNER_CLASSES.get(id as usize).copied().unwrap_or("?")
}

/// Where an episode's map came from.
#[derive(Clone, Debug, PartialEq)]
pub enum MapRef {
    /// A map file, by file name inside the map folder.
    File(String),
    /// A generated map.
    Generated {
        /// Generator seed.
        seed: u64,
        /// Map side in metres.
        size_m: f32,
    },
}

/// One episode: what was run and its outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeHeader {
    /// Global episode index.
    pub index: u64,
    /// Seed of the episode (random start and planner).
    pub seed: u64,
    /// The map.
    pub map: MapRef,
    /// Planner class id (see [`PLANNER_CLASSES`]).
    pub planner: u8,
    /// Start cell of each agent.
    pub start_cells: Vec<[i32; 2]>,
    /// Decision limit.
    pub step_limit: u32,
    /// Fully explored within the step limit.
    pub success: bool,
    /// Decision steps taken.
    pub steps: u32,
    /// Explored rate at the end.
    pub explored_rate: f64,
    /// Travel of each agent in metres.
    pub travel_m: Vec<f64>,
}

impl EpisodeHeader {
    /// Number of agents.
    pub fn agents(&self) -> usize {
        self.start_cells.len()
    }

    /// Appends the encoded header to `out`.
    pub fn encode(&self, out: &mut Vec<u8>) {
        put(out, &self.index.to_le_bytes());
        put(out, &self.seed.to_le_bytes());
        match &self.map {
            MapRef::File(name) => {
                out.push(0);
                let bytes = &name.as_bytes()[..name.len().min(u16::MAX as usize)];
                put(out, &(bytes.len() as u16).to_le_bytes());
                put(out, bytes);
            }
            MapRef::Generated { seed, size_m } => {
                out.push(1);
                put(out, &seed.to_le_bytes());
                put(out, &size_m.to_le_bytes());
            }
        }
        out.push(self.planner);
        put(out, &(self.start_cells.len() as u16).to_le_bytes());
        for c in &self.start_cells {
            put(out, &c[0].to_le_bytes());
            put(out, &c[1].to_le_bytes());
        }
        put(out, &self.step_limit.to_le_bytes());
        out.push(u8::from(self.success));
        put(out, &self.steps.to_le_bytes());
        put(out, &self.explored_rate.to_le_bytes());
        for t in &self.travel_m {
            put(out, &t.to_le_bytes());
        }
    }

    /// Decodes a header; the error says what is wrong.
    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        let mut r = Bytes::new(bytes, "episode header");
        let index = r.u64()?;
        let seed = r.u64()?;
        let map = match r.u8()? {
            0 => {
                let len = r.u16()? as usize;
                let name = std::str::from_utf8(r.take(len)?)
                    .map_err(|_| "episode header: map name is not UTF-8".to_string())?;
                MapRef::File(name.to_string())
            }
            1 => MapRef::Generated {
                seed: r.u64()?,
                size_m: r.f32()?,
            },
            k => return Err(format!("episode header: unknown map kind {k}")),
        };
        let planner = r.u8()?;
        let agents = r.u16()? as usize;
        // Start cells and travel (16 bytes per agent) and 17 fixed bytes must follow.
        if r.rest() < agents * 16 + 17 {
            return Err(format!(
                "episode header: claims {agents} agents but only {} bytes remain",
                r.rest()
            ));
        }
        let mut start_cells = Vec::with_capacity(agents);
        for _ in 0..agents {
            start_cells.push([r.i32()?, r.i32()?]);
        }
        let step_limit = r.u32()?;
        let success = r.u8()? != 0;
        let steps = r.u32()?;
        let explored_rate = r.f64()?;
        let mut travel_m = Vec::with_capacity(agents);
        for _ in 0..agents {
            travel_m.push(r.f64()?);
        }
        r.finish()?;
        Ok(Self {
            index,
            seed,
            map,
            planner,
            start_cells,
            step_limit,
            success,
            steps,
            explored_rate,
            travel_m,
        })
    }

    /// Mean travel over agents in metres.
    pub fn mean_travel_m(&self) -> f64 {
        if self.travel_m.is_empty() {
            0.0
        } else {
            self.travel_m.iter().sum::<f64>() / self.travel_m.len() as f64
        }
    }
}

/// An agent's observation as stored: node features, sparse edges, current node.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct StepObservation {
    /// Per node: dx/192 m, dy/192 m, utility/39, guidepost, occupancy.
    pub features: Vec<[f32; NODE_FEATURES]>,
    /// Directed edges `(from, to)` between node indices, self loops included, sorted.
    pub edges: Vec<[u32; 2]>,
    /// Index of the agent's node.
    pub current: u32,
}

impl<'a> From<&'a StepObservation> for pcdp_sim::frames::Frame<'a> {
    fn from(o: &'a StepObservation) -> Self {
        Self {
            features: &o.features,
            edges: &o.edges,
            current: o.current,
        }
    }
}

impl From<&Observation> for StepObservation {
    fn from(o: &Observation) -> Self {
        Self {
            features: o.features.clone(),
            edges: o.edges.clone(),
            current: o.current,
        }
    }
}

/// One agent's decision step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// Global episode index.
    pub episode: u64,
    /// Decision step.
    pub t: u32,
    /// Agent index.
    pub agent: u16,
    /// Planner class id.
    pub planner: u8,
    /// Executed lattice action `(di, dj)`, each in `-2..=2` (4 m per unit, x then y).
    pub action: [i8; 2],
    /// The demonstrator's own next moves after `action`, planned on this step's belief without
    /// sensing on the way (`pcdp demos --labels plan`; at most `T_p - T_o` = 6, fewer where that
    /// plan explores the belief to its end); `None` when the windows take the executed moves.
    pub plan: Option<Vec<[i8; 2]>>,
    /// The agent's cell before the step.
    pub cell: [i32; 2],
    /// Node count of the observation (kept when the observation is not decoded).
    pub nodes: u32,
    /// The observation before the step; `None` when read with [`crate::Detail::Actions`].
    pub observation: Option<StepObservation>,
}

impl StepRecord {
    /// Appends the encoded step to `out`; `nodes` is taken from the observation.
    pub fn encode(&self, out: &mut Vec<u8>) {
        let empty = StepObservation::default();
        let o = self.observation.as_ref().unwrap_or(&empty);
        let n = o.features.len();
        out.reserve(40 + n * 20 + o.edges.len() * 4);
        put(out, &self.episode.to_le_bytes());
        put(out, &self.t.to_le_bytes());
        put(out, &self.agent.to_le_bytes());
        out.push(self.planner);
        out.push(self.action[0] as u8);
        out.push(self.action[1] as u8);
        match &self.plan {
            None => out.push(NO_PLAN),
            Some(plan) => {
                let k = plan.len().min(NO_PLAN as usize - 1);
                out.push(k as u8);
                for m in &plan[..k] {
                    out.extend(m.map(|v| v as u8));
                }
            }
        }
        put(out, &self.cell[0].to_le_bytes());
        put(out, &self.cell[1].to_le_bytes());
        put(out, &(n as u32).to_le_bytes());
        put(out, &(o.edges.len() as u32).to_le_bytes());
        put(out, &o.current.to_le_bytes());
        for f in &o.features {
            for v in f {
                put(out, &v.to_le_bytes());
            }
        }
        let narrow = n <= 1 << 16;
        for e in &o.edges {
            for &v in e {
                if narrow {
                    put(out, &(v as u16).to_le_bytes());
                } else {
                    put(out, &v.to_le_bytes());
                }
            }
        }
    }

    /// Decodes a step of schema `version` (1 or 2); with `observation` false the features and
    /// edges are skipped.
    pub fn decode(bytes: &[u8], observation: bool, version: u32) -> Result<Self, String> {
        let mut r = Bytes::new(bytes, "step");
        let episode = r.u64()?;
        let t = r.u32()?;
        let agent = r.u16()?;
        let planner = r.u8()?;
        let action = [r.u8()? as i8, r.u8()? as i8];
        if action.iter().any(|a| !(-2..=2).contains(a)) {
            return Err(format!("step: action {action:?} outside -2..=2"));
        }
        let k = if version >= 2 { r.u8()? } else { NO_PLAN };
        let plan = if k == NO_PLAN {
            None
        } else {
            let mut plan = Vec::with_capacity(k as usize);
            for _ in 0..k {
                let m = [r.u8()? as i8, r.u8()? as i8];
                if m.iter().any(|a| !(-2..=2).contains(a)) {
                    return Err(format!("step: planned move {m:?} outside -2..=2"));
                }
                plan.push(m);
            }
            Some(plan)
        };
        let cell = [r.i32()?, r.i32()?];
        let n = r.u32()? as usize;
        let e = r.u32()? as usize;
        let current = r.u32()?;
        let narrow = n <= 1 << 16;
        let need = n
            .checked_mul(4 * NODE_FEATURES)
            .and_then(|f| e.checked_mul(if narrow { 4 } else { 8 }).map(|g| f + g))
            .ok_or_else(|| "step: sizes overflow".to_string())?;
        if r.rest() != need {
            return Err(format!(
                "step: {} bytes of features and edges, expected {need}",
                r.rest()
            ));
        }
        let observation = if observation {
            let mut features = Vec::with_capacity(n);
            for _ in 0..n {
                let mut f = [0f32; NODE_FEATURES];
                for v in &mut f {
                    *v = r.f32()?;
                }
                features.push(f);
            }
            let mut edges = Vec::with_capacity(e);
            for _ in 0..e {
                let edge = if narrow {
                    [u32::from(r.u16()?), u32::from(r.u16()?)]
                } else {
                    [r.u32()?, r.u32()?]
                };
                if edge[0] as usize >= n || edge[1] as usize >= n {
                    return Err(format!("step: edge {edge:?} outside {n} nodes"));
                }
                edges.push(edge);
            }
            r.finish()?;
            if n > 0 && current as usize >= n {
                return Err(format!("step: current node {current} outside {n} nodes"));
            }
            Some(StepObservation {
                features,
                edges,
                current,
            })
        } else {
            None
        };
        Ok(Self {
            episode,
            t,
            agent,
            planner,
            action,
            plan,
            cell,
            nodes: n as u32,
            observation,
        })
    }
}

/// The text stored as schema data: the layouts above, with the version.
pub fn schema_text(schema: &str) -> String {
    let layout = if schema == EPISODE_SCHEMA {
        "u64 index, u64 seed, u8 map kind, (kind 0: u16 len, utf8 name | kind 1: u64 generator \
         seed, f32 size_m), u8 planner class, u16 agents, agents x (i32 x, i32 y) start cells, \
         u32 step limit, u8 success, u32 steps, f64 explored rate, agents x f64 travel_m"
    } else {
        "u64 episode index, u32 t, u16 agent, u8 planner class, i8 di, i8 dj, u8 plan length k (255: \
         none), k x (i8 di, i8 dj) planned moves after this one, i32 cell x, i32 cell y, u32 nodes n, u32 edges e, u32 current, n x 5 f32 features (dx/192m, dy/192m, \
         utility/39, guidepost, occupancy), e x (from, to) as u16 if n <= 65536 else u32"
    };
    format!(
        "{schema} version {SCHEMA_VERSION}, little-endian: {layout}; planner classes: {}",
        PLANNER_CLASSES.join(", ")
    )
}

fn put(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend_from_slice(bytes);
}

/// A little-endian cursor whose errors name the record kind.
struct Bytes<'a> {
    buf: &'a [u8],
    what: &'static str,
}

impl<'a> Bytes<'a> {
    fn new(buf: &'a [u8], what: &'static str) -> Self {
        Self { buf, what }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.buf.len() < n {
            return Err(format!("{}: record too short", self.what));
        }
        let (head, tail) = self.buf.split_at(n);
        self.buf = tail;
        Ok(head)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        Ok(self.take(N)?.try_into().expect("took N bytes"))
    }

    fn rest(&self) -> usize {
        self.buf.len()
    }

    fn finish(&self) -> Result<(), String> {
        if self.buf.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "{}: {} unexpected trailing bytes",
                self.what,
                self.buf.len()
            ))
        }
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.array::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array()?))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn f32(&mut self) -> Result<f32, String> {
        Ok(f32::from_le_bytes(self.array()?))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.array()?))
    }
}
