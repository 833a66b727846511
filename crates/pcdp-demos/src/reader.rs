//! Reading demonstration files: complete episodes, filtered, in index order.
//!
//! A file is read as a stream of MCAP records ([`crate::mcap_scan`]). A `.partial` file (one
//! being written, or cut by a kill) is read up to its first damaged or missing record and keeps
//! every episode completed before it; a finished file that is damaged is an error naming the
//! file and the byte offset, unless [`OnDamage::Skip`] asks for the cut-file behaviour. An
//! episode is complete when its header and all `steps x agents` step messages were read. A file
//! that is not MCAP, an MCAP file without demonstration channels, or one whose channels carry
//! an unknown schema version, is an error naming the file. Two files holding different episodes
//! under one index are refused by [`Dataset::load_files`].

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use crate::DemoError;
pub use crate::dataset::{Dataset, check_collisions, demo_files};
use crate::mcap_scan::{Event, MAGIC, Walk, walk};
use crate::schema::{
    EPISODE_TOPIC, EpisodeHeader, METADATA_NAME, READABLE_VERSIONS, SCHEMA_VERSION, STEP_TOPIC,
    StepRecord, VERSION_KEY,
};
use crate::writer::PARTIAL_SUFFIX;
use pcdp_map::hash::fnv1a64;
use pcdp_map::hash::splitmix64;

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
        splitmix64(index).is_multiple_of(self.every.max(1))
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

/// What to do with a finished (not `.partial`) file that is damaged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnDamage {
    /// Refuse it: an error naming the file and the byte offset.
    #[default]
    Fail,
    /// Keep the episodes before the damage and report what was skipped (as a cut file).
    Skip,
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
    /// A fingerprint of each complete episode's content (header and step metadata), beside
    /// `indices`: equal episodes have equal fingerprints whatever file holds them.
    pub fingerprints: Vec<u64>,
    /// Messages of episodes left incomplete at the end of the readable part.
    pub incomplete_messages: usize,
    /// Why reading stopped before a clean end (a cut or damaged file), if it did.
    pub stopped: Option<String>,
    /// Bytes of the file not read because of a cut or damage.
    pub skipped_bytes: u64,
    /// The file's `pcdp.demos` metadata record (the settings it was written with).
    pub metadata: BTreeMap<String, String>,
}

/// Smallest step message in decompressed bytes: record frame (9), message header (22) and the
/// step's fixed fields (37).
const MIN_STEP_RECORD: u64 = 9 + 22 + 37;
/// Bytes of a step's fixed fields (everything before the features), hashed for fingerprints.
const STEP_FIXED: usize = 37;

struct Pending {
    header: EpisodeHeader,
    keep: bool,
    seen: usize,
    offset: u64,
    fingerprint: u64,
    steps: Vec<StepRecord>,
}

#[derive(Clone, Copy)]
enum Kind {
    Episode,
    /// Steps of this schema version.
    Step(u32),
    Other,
}

/// Reads one file, calling `visit` for each complete episode that passes `filter`, in file
/// order. A cut `.partial` file is read up to its last complete episode; a finished file that
/// is damaged is an error (see [`read_file_with`] to skip the damage instead).
pub fn read_file(
    path: &Path,
    detail: Detail,
    filter: &Filter,
    visit: impl FnMut(EpisodeRecord),
) -> Result<FileReport, DemoError> {
    read_file_with(path, detail, filter, OnDamage::Fail, visit)
}

/// [`read_file`], with `on_damage` saying what to do with a finished file that is damaged.
/// Every count in the file (steps, agents, nodes, edges, lengths) is checked against the bytes
/// the file can still hold before anything is allocated for it.
pub fn read_file_with(
    path: &Path,
    detail: Detail,
    filter: &Filter,
    on_damage: OnDamage,
    mut visit: impl FnMut(EpisodeRecord),
) -> Result<FileReport, DemoError> {
    let bytes = std::fs::read(path).map_err(|e| DemoError::io(path, e))?;
    let partial = path.to_string_lossy().ends_with(PARTIAL_SUFFIX);
    let strict = !partial && on_damage == OnDamage::Fail;
    let report = FileReport {
        path: path.into(),
        episodes: 0,
        indices: Vec::new(),
        fingerprints: Vec::new(),
        incomplete_messages: 0,
        stopped: None,
        skipped_bytes: 0,
        metadata: BTreeMap::new(),
    };
    if !bytes.starts_with(MAGIC) {
        return cut_in_magic(path, &bytes, strict, report);
    }
    let mut state = FileState {
        path,
        filter,
        on_damage,
        full: detail == Detail::Full,
        kinds: HashMap::new(),
        pending: HashMap::new(),
        demo_channels: false,
        report,
    };
    let walked = walk(&bytes, |event| state.on_event(event, &mut visit))?;
    state.finish(walked, strict)
}

/// A file that does not start with the MCAP magic: an error, unless it is a demonstration file
/// cut inside the magic and `strict` is off (then an empty report saying so).
fn cut_in_magic(
    path: &Path,
    bytes: &[u8],
    strict: bool,
    mut report: FileReport,
) -> Result<FileReport, DemoError> {
    if !(MAGIC.starts_with(bytes) && is_demo_name(path)) {
        return Err(DemoError::NotMcap { path: path.into() });
    }
    let problem = "cut before the end of the MCAP magic".to_string();
    if strict {
        return Err(DemoError::Damaged {
            path: path.into(),
            offset: 0,
            problem,
        });
    }
    report.stopped = Some(problem);
    report.skipped_bytes = bytes.len() as u64;
    Ok(report)
}

/// A problem of the record at byte `offset` of `path`, as the error naming both.
fn record_problem(path: &Path, offset: u64) -> impl Fn(String) -> DemoError + '_ {
    move |p| DemoError::malformed(path, format!("byte {offset}: {p}"))
}

/// What [`read_file_with`] knows while it walks a file's records.
struct FileState<'a> {
    path: &'a Path,
    filter: &'a Filter,
    on_damage: OnDamage,
    /// Whether steps are decoded in full ([`Detail::Full`]).
    full: bool,
    /// The kind of each channel seen so far.
    kinds: HashMap<u16, Kind>,
    /// The episodes whose header was read and whose steps are not all in, by index.
    pending: HashMap<u64, Pending>,
    /// Whether a channel of the demonstration topics was seen.
    demo_channels: bool,
    report: FileReport,
}

impl FileState<'_> {
    /// Takes one record of the walk; a complete kept episode goes to `visit`.
    fn on_event(
        &mut self,
        event: Event<'_>,
        visit: &mut impl FnMut(EpisodeRecord),
    ) -> Result<(), DemoError> {
        match event {
            Event::Channel {
                id,
                topic,
                metadata,
            } => self.on_channel(id, &topic, &metadata)?,
            Event::Metadata { name, metadata } => {
                if name == METADATA_NAME {
                    self.report.metadata = metadata;
                }
            }
            Event::Message {
                channel,
                data,
                offset,
                capacity_after,
            } => {
                let kind = *self.kinds.get(&channel).ok_or_else(|| {
                    DemoError::malformed(
                        self.path,
                        format!("byte {offset}: message on unknown channel {channel}"),
                    )
                })?;
                match kind {
                    Kind::Other => {}
                    Kind::Episode => self.on_header(data, offset, capacity_after, visit)?,
                    Kind::Step(version) => self.on_step(data, offset, version, visit)?,
                }
            }
        }
        Ok(())
    }

    /// A channel record: its kind, and the schema version of a demonstration topic checked.
    fn on_channel(
        &mut self,
        id: u16,
        topic: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<(), DemoError> {
        let demo = topic == EPISODE_TOPIC || topic == STEP_TOPIC;
        let version = if demo {
            self.demo_channels = true;
            check_version(self.path, topic, metadata)?
        } else {
            0
        };
        let k = match topic {
            EPISODE_TOPIC => Kind::Episode,
            STEP_TOPIC => Kind::Step(version),
            _ => Kind::Other,
        };
        self.kinds.insert(id, k);
        Ok(())
    }

    /// An episode header at byte `offset`: pending until its steps are in (complete at once
    /// without steps).
    fn on_header(
        &mut self,
        data: &[u8],
        offset: u64,
        capacity_after: u64,
        visit: &mut impl FnMut(EpisodeRecord),
    ) -> Result<(), DemoError> {
        let at = record_problem(self.path, offset);
        let header = EpisodeHeader::decode(data).map_err(&at)?;
        let messages = u64::from(header.steps) * header.agents() as u64;
        if self.on_damage == OnDamage::Fail
            && messages.saturating_mul(MIN_STEP_RECORD) > capacity_after
        {
            return Err(at(format!(
                "episode {} claims {} steps of {} agents ({messages} step \
                 messages), more than the {capacity_after} bytes left in the file \
                 can hold",
                header.index,
                header.steps,
                header.agents()
            )));
        }
        let keep = self.filter.accepts(&header);
        let reserve = messages.min(capacity_after / MIN_STEP_RECORD).min(1 << 12) as usize;
        let p = Pending {
            keep,
            seen: 0,
            offset,
            fingerprint: fnv1a64(data),
            steps: Vec::with_capacity(if keep { reserve } else { 0 }),
            header,
        };
        let index = p.header.index;
        if messages == 0 {
            return self.complete(p, visit);
        }
        if let Some(old) = self.pending.insert(index, p) {
            self.report.incomplete_messages += old.seen + 1;
        }
        Ok(())
    }

    /// A step message of schema `version` at byte `offset`: added to its pending episode, which
    /// completes with its last step.
    fn on_step(
        &mut self,
        data: &[u8],
        offset: u64,
        version: u32,
        visit: &mut impl FnMut(EpisodeRecord),
    ) -> Result<(), DemoError> {
        let at = record_problem(self.path, offset);
        let episode = data
            .get(..8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
            .ok_or_else(|| at("step: record too short".into()))?;
        let Some(p) = self.pending.get_mut(&episode) else {
            return Err(at(format!("step of episode {episode} before its header")));
        };
        let step = StepRecord::decode(data, self.full && p.keep, version).map_err(&at)?;
        p.seen += 1;
        p.fingerprint = p
            .fingerprint
            .wrapping_add(splitmix64(fnv1a64(&data[..STEP_FIXED.min(data.len())])));
        if p.keep {
            p.steps.push(step);
        }
        if p.seen as u64 == u64::from(p.header.steps) * p.header.agents() as u64 {
            let p = self.pending.remove(&episode).expect("present");
            return self.complete(p, visit);
        }
        Ok(())
    }

    /// Counts a complete episode and hands it to `visit` if it is kept.
    fn complete(
        &mut self,
        p: Pending,
        visit: &mut impl FnMut(EpisodeRecord),
    ) -> Result<(), DemoError> {
        if let Some(done) = complete(self.path, p, &mut self.report)? {
            visit(done);
        }
        Ok(())
    }

    /// The report once the walk ended: damage is an error when `strict` (else noted), as is a
    /// file without demonstration channels, or (when `strict`) an episode left incomplete.
    fn finish(mut self, walked: Walk, strict: bool) -> Result<FileReport, DemoError> {
        let path = self.path;
        if let Some(damage) = walked.damage {
            if strict {
                return Err(DemoError::Damaged {
                    path: path.into(),
                    offset: damage.offset,
                    problem: damage.problem,
                });
            }
            self.report.stopped = Some(format!("byte {}: {}", damage.offset, damage.problem));
            self.report.skipped_bytes = walked.skipped_bytes;
        } else if !self.demo_channels {
            return Err(DemoError::Foreign { path: path.into() });
        }
        if strict && let Some(p) = self.pending.values().min_by_key(|p| p.offset) {
            return Err(DemoError::Damaged {
                path: path.into(),
                offset: p.offset,
                problem: format!(
                    "episode {} holds {} of its {} step messages",
                    p.header.index,
                    p.seen,
                    u64::from(p.header.steps) * p.header.agents() as u64
                ),
            });
        }
        self.report.incomplete_messages += self.pending.values().map(|p| p.seen + 1).sum::<usize>();
        Ok(self.report)
    }
}

/// A channel of the demonstration topics must carry a schema version this reader knows; returns
/// it.
fn check_version(
    path: &Path,
    topic: &str,
    metadata: &BTreeMap<String, String>,
) -> Result<u32, DemoError> {
    let known = |v: &String| READABLE_VERSIONS.into_iter().find(|r| v == &r.to_string());
    match metadata.get(VERSION_KEY) {
        Some(v) if known(v).is_some() => Ok(known(v).expect("checked")),
        Some(v) => Err(DemoError::UnknownSchemaVersion {
            path: path.into(),
            found: v.clone(),
            supported: SCHEMA_VERSION,
        }),
        None => Err(DemoError::malformed(
            path,
            format!("channel {topic} has no {VERSION_KEY}"),
        )),
    }
}

/// Checks a pending episode; returns it when it is complete and kept.
fn complete(
    path: &Path,
    mut p: Pending,
    report: &mut FileReport,
) -> Result<Option<EpisodeRecord>, DemoError> {
    let agents = p.header.agents();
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
    report.fingerprints.push(p.fingerprint);
    Ok(p.keep.then_some(EpisodeRecord {
        header: p.header,
        steps: p.steps,
    }))
}

fn is_demo_name(path: &Path) -> bool {
    path.to_string_lossy().ends_with(".mcap") || path.to_string_lossy().ends_with(PARTIAL_SUFFIX)
}
