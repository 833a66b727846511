//! Reading demonstration files: complete episodes, filtered, in index order.
//!
//! A file is read as a stream of MCAP records; reading stops at the first damaged or missing
//! record (a file cut by a crash) and keeps every episode completed before it. An episode is
//! complete when its header and all `steps x agents` step messages were read. A file that is
//! not MCAP, or whose channels carry an unknown schema version, is an error naming the file.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use mcap::read::RawMessageStream;
use rayon::prelude::*;

use super::DemoError;
use super::schema::{
    EPISODE_TOPIC, EpisodeHeader, SCHEMA_VERSION, STEP_TOPIC, StepRecord, VERSION_KEY,
};
use super::writer::PARTIAL_SUFFIX;

/// How much of each step to decode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Detail {
    /// Step metadata and actions only (fast; observations are skipped).
    Actions,
    /// Everything, observations included.
    Full,
}

/// Which episodes to keep.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Filter {
    /// Keep only these planner class ids (`None`: all).
    pub planners: Option<Vec<u8>>,
    /// Keep only episodes with this outcome (`None`: both).
    pub success: Option<bool>,
    /// Keep only episodes with a global index below this (a prefix of a run: `None`: all).
    pub below_index: Option<u64>,
    /// Keep only the validation episodes (`Some(true)`) or only the others (`Some(false)`)
    /// of [`Holdout`] `holdout`.
    pub holdout: Option<(Holdout, bool)>,
}

/// A validation split by episode: episode `i` is held out when a hash of `i` is divisible by
/// `every`, so the split is the same however the episodes are spread over files, and every
/// planner of an interleaved run is held out about equally.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Holdout {
    /// One episode in `every` (at least 1) is held out.
    pub every: u64,
}

impl Holdout {
    /// Whether episode `index` is held out.
    pub fn holds_out(self, index: u64) -> bool {
        let mut z = index.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)).is_multiple_of(self.every.max(1))
    }
}

impl Filter {
    /// Whether an episode passes.
    pub fn accepts(&self, h: &EpisodeHeader) -> bool {
        self.planners
            .as_ref()
            .is_none_or(|p| p.contains(&h.planner))
            && self.success.is_none_or(|s| s == h.success)
            && self.below_index.is_none_or(|n| h.index < n)
            && self
                .holdout
                .is_none_or(|(split, held)| split.holds_out(h.index) == held)
    }
}

/// One complete episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRecord {
    /// The header.
    pub header: EpisodeHeader,
    /// Every agent's steps, sorted by (step, agent).
    pub steps: Vec<StepRecord>,
}

impl EpisodeRecord {
    /// The step of `agent` at decision `t`.
    pub fn step(&self, t: u32, agent: u16) -> Option<&StepRecord> {
        let a = self.header.agents();
        self.steps.get(t as usize * a + agent as usize)
    }

    /// The episode as its messages encode it: the header, then every step in (step, agent)
    /// order. Two runs made the same episode exactly when these bytes are equal, whatever
    /// files, shards or machines it was written by.
    pub fn encoded(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.header.encode(&mut out);
        for s in &self.steps {
            s.encode(&mut out);
        }
        out
    }
}

/// What reading one file found.
#[derive(Clone, Debug, PartialEq)]
pub struct FileReport {
    /// The file.
    pub path: PathBuf,
    /// Complete episodes in the file (filtered or not).
    pub episodes: usize,
    /// Episode indices of the complete episodes.
    pub indices: Vec<u64>,
    /// Messages of episodes left incomplete at the end of the readable part.
    pub incomplete_messages: usize,
    /// Why reading stopped before a clean end (a cut or damaged file), if it did.
    pub stopped: Option<String>,
}

struct Pending {
    header: EpisodeHeader,
    keep: bool,
    seen: usize,
    steps: Vec<StepRecord>,
}

#[derive(Clone, Copy)]
enum Kind {
    Episode,
    Step,
    Other,
}

/// Reads one file, calling `visit` for each complete episode that passes `filter`, in file
/// order. A cut file is read up to its last complete episode.
pub fn read_file(
    path: &Path,
    detail: Detail,
    filter: &Filter,
    mut visit: impl FnMut(EpisodeRecord),
) -> Result<FileReport, DemoError> {
    let bytes = std::fs::read(path).map_err(|e| DemoError::io(path, e))?;
    let mut report = FileReport {
        path: path.into(),
        episodes: 0,
        indices: Vec::new(),
        incomplete_messages: 0,
        stopped: None,
    };
    if !bytes.starts_with(mcap::MAGIC) {
        if mcap::MAGIC.starts_with(&bytes) && is_demo_name(path) {
            report.stopped = Some("cut before the MCAP header".into());
            return Ok(report);
        }
        return Err(DemoError::NotMcap { path: path.into() });
    }
    let mut stream = RawMessageStream::new(&bytes).map_err(|e| DemoError::mcap(path, e))?;
    let mut kinds: HashMap<u16, Kind> = HashMap::new();
    let mut pending: HashMap<u64, Pending> = HashMap::new();
    let full = detail == Detail::Full;
    loop {
        let msg = match stream.next() {
            None => break,
            Some(Ok(m)) => m,
            Some(Err(e)) => {
                report.stopped = Some(e.to_string());
                break;
            }
        };
        let id = msg.header.channel_id;
        let kind = match kinds.get(&id) {
            Some(&k) => k,
            None => {
                let channel = stream.get_channel(id).ok_or_else(|| {
                    DemoError::malformed(path, format!("message on unknown channel {id}"))
                })?;
                let k = match channel.topic.as_str() {
                    EPISODE_TOPIC => Kind::Episode,
                    STEP_TOPIC => Kind::Step,
                    _ => Kind::Other,
                };
                if !matches!(k, Kind::Other) {
                    match channel.metadata.get(VERSION_KEY) {
                        Some(v) if v == &SCHEMA_VERSION.to_string() => {}
                        Some(v) => {
                            return Err(DemoError::UnknownSchemaVersion {
                                path: path.into(),
                                found: v.clone(),
                                supported: SCHEMA_VERSION,
                            });
                        }
                        None => {
                            return Err(DemoError::malformed(
                                path,
                                format!("channel {} has no {VERSION_KEY}", channel.topic),
                            ));
                        }
                    }
                }
                kinds.insert(id, k);
                k
            }
        };
        match kind {
            Kind::Other => {}
            Kind::Episode => {
                let header =
                    EpisodeHeader::decode(&msg.data).map_err(|p| DemoError::malformed(path, p))?;
                let keep = filter.accepts(&header);
                let p = Pending {
                    keep,
                    seen: 0,
                    steps: Vec::with_capacity(if keep {
                        header.steps as usize * header.agents()
                    } else {
                        0
                    }),
                    header,
                };
                let index = p.header.index;
                if p.header.steps == 0 || p.header.agents() == 0 {
                    if let Some(done) = complete(path, p, &mut report)? {
                        visit(done);
                    }
                } else if let Some(old) = pending.insert(index, p) {
                    report.incomplete_messages += old.seen + 1;
                }
            }
            Kind::Step => {
                let episode = msg
                    .data
                    .get(..8)
                    .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
                    .ok_or_else(|| DemoError::malformed(path, "step: record too short"))?;
                let Some(p) = pending.get_mut(&episode) else {
                    return Err(DemoError::malformed(
                        path,
                        format!("step of episode {episode} before its header"),
                    ));
                };
                let step = StepRecord::decode(&msg.data, full && p.keep)
                    .map_err(|e| DemoError::malformed(path, e))?;
                p.seen += 1;
                if p.keep {
                    p.steps.push(step);
                }
                if p.seen == p.header.steps as usize * p.header.agents() {
                    let p = pending.remove(&episode).expect("present");
                    if let Some(done) = complete(path, p, &mut report)? {
                        visit(done);
                    }
                }
            }
        }
    }
    report.incomplete_messages += pending.values().map(|p| p.seen + 1).sum::<usize>();
    Ok(report)
}

/// Checks a pending episode; returns it when it is complete and kept.
fn complete(
    path: &Path,
    mut p: Pending,
    report: &mut FileReport,
) -> Result<Option<EpisodeRecord>, DemoError> {
    let agents = p.header.agents();
    let expected = p.header.steps as usize * agents;
    if p.seen != expected {
        return Ok(None);
    }
    if p.keep {
        p.steps.sort_by_key(|s| (s.t, s.agent));
        for (k, s) in p.steps.iter().enumerate() {
            let (t, a) = ((k / agents) as u32, (k % agents) as u16);
            if s.t != t || s.agent != a || s.episode != p.header.index {
                return Err(DemoError::malformed(
                    path,
                    format!(
                        "episode {}: steps do not cover every (step, agent) once",
                        p.header.index
                    ),
                ));
            }
        }
    }
    report.episodes += 1;
    report.indices.push(p.header.index);
    Ok(p.keep.then_some(EpisodeRecord {
        header: p.header,
        steps: p.steps,
    }))
}

fn is_demo_name(path: &Path) -> bool {
    path.to_string_lossy().ends_with(".mcap") || path.to_string_lossy().ends_with(PARTIAL_SUFFIX)
}

/// The demonstration files of a folder (`*.mcap` and `*.mcap.partial`), sorted by name.
pub fn demo_files(dir: &Path) -> Result<Vec<PathBuf>, DemoError> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| DemoError::io(dir, e))? {
        let path = entry.map_err(|e| DemoError::io(dir, e))?.path();
        let name = path.to_string_lossy();
        if path.is_file() && (name.ends_with(".mcap") || name.ends_with(".mcap.partial")) {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// Complete episodes of a set of files, deduplicated and sorted by episode index.
#[derive(Clone, Debug, Default)]
pub struct Dataset {
    /// The episodes, by index.
    pub episodes: Vec<EpisodeRecord>,
    /// What each file held.
    pub files: Vec<FileReport>,
}

impl Dataset {
    /// Reads every demonstration file of `dir` (files in parallel).
    pub fn load(dir: &Path, detail: Detail, filter: &Filter) -> Result<Self, DemoError> {
        Self::load_files(&demo_files(dir)?, detail, filter)
    }

    /// Reads the given files (in parallel); an episode in several files is kept once.
    pub fn load_files(
        files: &[PathBuf],
        detail: Detail,
        filter: &Filter,
    ) -> Result<Self, DemoError> {
        let parts: Vec<(FileReport, Vec<EpisodeRecord>)> = files
            .par_iter()
            .map(|path| {
                let mut episodes = Vec::new();
                let report = read_file(path, detail, filter, |e| episodes.push(e))?;
                Ok((report, episodes))
            })
            .collect::<Result<_, DemoError>>()?;
        let mut seen = HashSet::new();
        let mut out = Self::default();
        for (report, episodes) in parts {
            out.files.push(report);
            for e in episodes {
                if seen.insert(e.header.index) {
                    out.episodes.push(e);
                }
            }
        }
        out.episodes.sort_by_key(|e| e.header.index);
        Ok(out)
    }

    /// Total agent steps of the episodes.
    pub fn steps(&self) -> usize {
        self.episodes.iter().map(|e| e.steps.len()).sum()
    }
}
