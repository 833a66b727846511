//! The per-episode results CSV: one row per finished episode, appended as episodes finish.
//!
//! Columns: `map, map_index, method, spec, model_sha256, agents, seed, success, explored_rate,
//! steps, d_max, d_sum, d_imbalance, travel_m_0 .. travel_m_{agents-1}, d_max_at_90,
//! overlap_ratio, wall_s, plan_ms_per_step, stand_still_steps, return_steps`, and under physics
//! (`--physics`) also `makespan_s, driven_m_0 .. driven_m_{agents-1}, collisions, wall_contacts,
//! near_misses, blocked_hops`, and with stall recovery (`--recovery`) last `recovery_steps`.
//! Floats are written in Rust's shortest round-trip form, so a row read back and written again
//! is byte-identical; `d_max_at_90` is empty when 90% was never reached. `wall_s` and
//! `plan_ms_per_step` are timings and vary between runs; every other column is a function of
//! the arguments alone.
//!
//! `spec` and `model_sha256` name what made the row ([`MethodIdentity`]): a learned method's
//! spec and the hex SHA-256 of its model file, both empty for a classical planner (and for an
//! externally run method whose caller gave none). Files written before these two columns
//! existed (`Columns::identity` false) are read, resumed and rewritten in their own format.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use csv::StringRecord;

use crate::error::EvalError;
use pcdp_sim::metrics::{EpisodeMetrics, PhysicsMetrics};

/// Which columns a results CSV has: the agents' travel columns, the physics columns, the
/// stall recovery's and the rows' identity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Columns {
    /// Agents per episode (one `travel_m_*` column each).
    pub agents: usize,
    /// Hops under physics (`makespan_s`, `driven_m_*`, ...).
    pub physics: bool,
    /// Stall recovery on (`recovery_steps`).
    pub recovery: bool,
    /// The `spec` and `model_sha256` columns (every file written now; absent in older ones).
    pub identity: bool,
}

impl Columns {
    /// Plain columns for `agents` agents (with the identity columns).
    pub fn plain(agents: usize) -> Self {
        Self {
            agents,
            physics: false,
            recovery: false,
            identity: true,
        }
    }
}

/// What made a row: a learned method's spec and its model's hex SHA-256; both empty for a
/// classical planner, and unknown (empty) in files older than these columns.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct MethodIdentity {
    /// The method spec (`pcdp methods`), or empty.
    pub spec: String,
    /// Hex SHA-256 of the model file, or empty.
    pub model_sha256: String,
}

impl MethodIdentity {
    /// Whether both fields are empty (a classical planner, or no identity given).
    pub fn is_empty(&self) -> bool {
        self.spec.is_empty() && self.model_sha256.is_empty()
    }

    /// Errors unless the hash is empty or 64 lowercase hex digits, and the spec is empty
    /// exactly when the hash is.
    pub fn check(&self) -> Result<(), String> {
        let hex = |s: &str| {
            s.len() == 64
                && s.bytes()
                    .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
        };
        if !self.model_sha256.is_empty() && !hex(&self.model_sha256) {
            return Err(format!(
                "model_sha256 {:?} is not 64 lowercase hex digits",
                self.model_sha256
            ));
        }
        if self.spec.is_empty() != self.model_sha256.is_empty() {
            return Err(format!(
                "spec {:?} and model_sha256 {:?}: give both or neither",
                self.spec, self.model_sha256
            ));
        }
        Ok(())
    }
}

impl std::fmt::Display for MethodIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_empty() {
            f.write_str("no spec and no model hash")
        } else {
            write!(f, "spec {}, model sha256 {}", self.spec, self.model_sha256)
        }
    }
}

/// One finished episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRow {
    /// Map name.
    pub map: String,
    /// Map index in the evaluation's map order.
    pub map_index: usize,
    /// Method (planner) name.
    pub method: String,
    /// The method's spec and model hash (see [`MethodIdentity`]).
    pub identity: MethodIdentity,
    /// Agents.
    pub agents: usize,
    /// Episode seed.
    pub seed: u64,
    /// The episode's metrics.
    pub metrics: EpisodeMetrics,
}

impl EpisodeRow {
    /// The row with its timing columns (`wall_s`, `plan_ms_per_step`) zeroed, for comparisons.
    pub fn without_timing(&self) -> Self {
        let mut r = self.clone();
        r.metrics.wall_s = 0.0;
        r.metrics.plan_ms_per_step = 0.0;
        r
    }

    fn record(&self, columns: Columns) -> Vec<String> {
        let m = &self.metrics;
        let mut f = vec![
            self.map.clone(),
            self.map_index.to_string(),
            self.method.clone(),
        ];
        if columns.identity {
            f.push(self.identity.spec.clone());
            f.push(self.identity.model_sha256.clone());
        }
        f.extend([
            self.agents.to_string(),
            self.seed.to_string(),
            m.success.to_string(),
            m.explored_rate.to_string(),
            m.steps.to_string(),
            m.d_max.to_string(),
            m.d_sum.to_string(),
            m.d_imbalance.to_string(),
        ]);
        f.extend(m.travel_m.iter().map(f64::to_string));
        f.push(m.d_max_at_90.map_or(String::new(), |d| d.to_string()));
        f.push(m.overlap_ratio.to_string());
        f.push(m.wall_s.to_string());
        f.push(m.plan_ms_per_step.to_string());
        f.push(m.stand_still_steps.to_string());
        f.push(m.return_steps.to_string());
        if let Some(p) = &m.physics {
            f.push(p.makespan_s.to_string());
            f.extend(p.driven_m.iter().map(f64::to_string));
            f.extend(
                [p.collisions, p.wall_contacts, p.near_misses, p.blocked_hops]
                    .map(|n| n.to_string()),
            );
        }
        if columns.recovery {
            f.push(m.recovery_steps.unwrap_or(0).to_string());
        }
        f
    }

    fn parse(r: &StringRecord, columns: Columns) -> Result<Self, String> {
        let Columns {
            agents,
            physics,
            recovery,
            identity,
        } = columns;
        let fields = 17
            + agents
            + if physics { 5 + agents } else { 0 }
            + usize::from(recovery)
            + if identity { 2 } else { 0 };
        if r.len() != fields {
            return Err(format!("{} fields, expected {fields}", r.len()));
        }
        let mut f = Fields { r, next: 0 };
        let map = f.text();
        let map_index = f.num()?;
        let method = f.text();
        let identity = if identity {
            let id = MethodIdentity {
                spec: f.text(),
                model_sha256: f.text(),
            };
            id.check()?;
            id
        } else {
            MethodIdentity::default()
        };
        let agents_field = f.num()?;
        let seed = f.num()?;
        let success = match f.text().as_str() {
            "true" => true,
            "false" => false,
            s => return Err(format!("success is not true/false: {s:?}")),
        };
        let explored_rate = f.num()?;
        let steps = f.num()?;
        let d_max = f.num()?;
        let d_sum = f.num()?;
        let d_imbalance = f.num()?;
        let travel_m = (0..agents)
            .map(|_| f.num())
            .collect::<Result<Vec<f64>, _>>()?;
        let d_max_at_90 = f.optional_num()?;
        let overlap_ratio = f.num()?;
        let wall_s = f.num()?;
        let plan_ms_per_step = f.num()?;
        let stand_still_steps = f.num()?;
        let return_steps = f.num()?;
        let physics = if physics {
            Some(PhysicsMetrics {
                makespan_s: f.num()?,
                driven_m: (0..agents)
                    .map(|_| f.num())
                    .collect::<Result<Vec<f64>, _>>()?,
                collisions: f.num()?,
                wall_contacts: f.num()?,
                near_misses: f.num()?,
                blocked_hops: f.num()?,
            })
        } else {
            None
        };
        let recovery_steps = if recovery { Some(f.num()?) } else { None };
        Ok(Self {
            map,
            map_index,
            method,
            identity,
            agents: agents_field,
            seed,
            metrics: EpisodeMetrics {
                success,
                explored_rate,
                steps,
                travel_m,
                d_max,
                d_sum,
                d_imbalance,
                d_max_at_90,
                overlap_ratio,
                wall_s,
                plan_ms_per_step,
                stand_still_steps,
                return_steps,
                recovery_steps,
                physics,
            },
        })
    }
}

/// The fields of a record, read in order.
struct Fields<'a> {
    r: &'a StringRecord,
    next: usize,
}

impl Fields<'_> {
    fn text(&mut self) -> String {
        self.next += 1;
        self.r[self.next - 1].to_string()
    }

    fn num<T: std::str::FromStr>(&mut self) -> Result<T, String> {
        let i = self.next;
        self.next += 1;
        self.r[i]
            .parse()
            .map_err(|_| format!("field {} is not a number: {:?}", i + 1, &self.r[i]))
    }

    fn optional_num<T: std::str::FromStr>(&mut self) -> Result<Option<T>, String> {
        if self.r[self.next].is_empty() {
            self.next += 1;
            Ok(None)
        } else {
            self.num().map(Some)
        }
    }
}

/// The CSV header of `columns`.
pub fn header(columns: Columns) -> Vec<String> {
    let Columns {
        agents,
        physics,
        recovery,
        identity,
    } = columns;
    let mut h: Vec<String> = ["map", "map_index", "method"].map(String::from).to_vec();
    if identity {
        h.extend(["spec", "model_sha256"].map(String::from));
    }
    h.extend(
        [
            "agents",
            "seed",
            "success",
            "explored_rate",
            "steps",
            "d_max",
            "d_sum",
            "d_imbalance",
        ]
        .map(String::from),
    );
    h.extend((0..agents).map(|a| format!("travel_m_{a}")));
    h.extend(
        [
            "d_max_at_90",
            "overlap_ratio",
            "wall_s",
            "plan_ms_per_step",
            "stand_still_steps",
            "return_steps",
        ]
        .map(String::from),
    );
    if physics {
        h.push("makespan_s".into());
        h.extend((0..agents).map(|a| format!("driven_m_{a}")));
        h.extend(["collisions", "wall_contacts", "near_misses", "blocked_hops"].map(String::from));
    }
    if recovery {
        h.push("recovery_steps".into());
    }
    h
}

/// The complete rows of a results CSV.
#[derive(Clone, Debug, Default)]
pub struct ResultsFile {
    /// Rows in file order.
    pub rows: Vec<EpisodeRow>,
    /// Bytes up to the end of the last complete line (a torn last line lies beyond).
    pub valid_len: u64,
    /// The columns the file has (`None`: no header yet, so a writer picks its own).
    pub columns: Option<Columns>,
}

/// Reads the results CSV at `path` (no file: no rows). A last line without its newline, left by
/// an interrupted write, is ignored; any other bad line is an error. The file's header must be
/// that of `columns` with or without the identity columns (files older than them): the
/// returned [`ResultsFile::columns`] says which.
pub fn read_results(path: &Path, columns: Columns) -> Result<ResultsFile, EvalError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(ResultsFile::default()),
        Err(source) => {
            return Err(EvalError::Io {
                path: path.into(),
                source,
            });
        }
    };
    let valid_len = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut rows = Vec::new();
    let mut found_columns = None;
    if valid_len > 0 {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(&bytes[..valid_len]);
        let csv_err = |source| EvalError::Csv {
            path: path.into(),
            source,
        };
        let found = reader.headers().map_err(csv_err)?.clone();
        let matches = |c: Columns| found.iter().eq(header(c).iter().map(String::as_str));
        let other = Columns {
            identity: !columns.identity,
            ..columns
        };
        let file_columns = [columns, other].into_iter().find(|&c| matches(c));
        let Some(file_columns) = file_columns else {
            if bytes[..valid_len].iter().filter(|&&b| b == b'\n').count() == 1 {
                // A header of other arguments and no rows: nothing to keep.
                return Ok(ResultsFile::default());
            }
            return Err(EvalError::BadRow {
                path: path.into(),
                line: 1,
                reason: format!(
                    "header is {:?}, expected {:?}",
                    found.iter().collect::<Vec<_>>().join(","),
                    header(columns).join(",")
                ),
            });
        };
        found_columns = Some(file_columns);
        for record in reader.records() {
            let record = record.map_err(csv_err)?;
            let line = record.position().map_or(0, |p| p.line());
            let row =
                EpisodeRow::parse(&record, file_columns).map_err(|reason| EvalError::BadRow {
                    path: path.into(),
                    line,
                    reason,
                })?;
            rows.push(row);
        }
    }
    Ok(ResultsFile {
        rows,
        valid_len: valid_len as u64,
        columns: found_columns,
    })
}

/// Appends rows to a results CSV, flushing each one.
pub struct Appender {
    path: PathBuf,
    writer: csv::Writer<File>,
    columns: Columns,
}

impl Appender {
    /// Opens `path` for appending after its first `valid_len` bytes (dropping a torn last line);
    /// writes the header when the file holds no complete line.
    pub fn open(path: &Path, valid_len: u64, columns: Columns) -> Result<Self, EvalError> {
        let io = |source| EvalError::Io {
            path: path.into(),
            source,
        };
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io)?;
        file.set_len(valid_len).map_err(io)?;
        let mut a = Self {
            path: path.into(),
            writer: csv::WriterBuilder::new()
                .has_headers(false)
                .from_writer(file),
            columns,
        };
        if valid_len == 0 {
            a.write(&header(columns))?;
        }
        Ok(a)
    }

    /// Appends one row and flushes it to the file.
    pub fn append(&mut self, row: &EpisodeRow) -> Result<(), EvalError> {
        self.write(&row.record(self.columns))
    }

    fn write(&mut self, fields: &[String]) -> Result<(), EvalError> {
        self.writer
            .write_record(fields)
            .map_err(|source| EvalError::Csv {
                path: self.path.clone(),
                source,
            })?;
        self.writer.flush().map_err(|source| EvalError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

/// The whole CSV text of `rows` (header first).
pub fn to_csv(rows: &[EpisodeRow], columns: Columns) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(header(columns))?;
    for r in rows {
        w.write_record(r.record(columns))?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// reader sees the old file or the new one, never a part. The temporary (`.NAME.tmp`) is
/// created exclusively, after removing what an interrupted writer left there (a file or a
/// link, never what a link points to), and removed again when the write fails.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| EvalError::Io { path: p, source }
    };
    if std::fs::symlink_metadata(&tmp).is_ok_and(|m| !m.is_dir()) {
        std::fs::remove_file(&tmp).map_err(io(&tmp))?;
    }
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(io(&tmp))?;
    let written = f.write_all(bytes).and_then(|()| f.sync_all());
    drop(f);
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(&tmp)(e));
    }
    std::fs::rename(&tmp, path).map_err(io(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(i: usize) -> EpisodeRow {
        EpisodeRow {
            map: format!("{i}.png"),
            map_index: i,
            method: "nearest".into(),
            identity: MethodIdentity::default(),
            agents: 2,
            seed: 7,
            metrics: EpisodeMetrics {
                success: true,
                explored_rate: 0.1 + 0.2,
                steps: 3,
                travel_m: vec![1.0 / 3.0, 2.5],
                d_max: 2.5,
                d_sum: 2.5 + 1.0 / 3.0,
                d_imbalance: 2.5 - 1.0 / 3.0,
                d_max_at_90: if i == 0 { None } else { Some(1e-300) },
                overlap_ratio: 0.25,
                wall_s: 0.5,
                plan_ms_per_step: 1.5,
                stand_still_steps: i,
                return_steps: 2 * i,
                recovery_steps: None,
                physics: None,
            },
        }
    }

    #[test]
    fn rows_round_trip_bit_exactly_and_torn_lines_are_dropped() {
        let dir = std::env::temp_dir().join(format!("pcdp-eval-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("results.csv");
        let _ = std::fs::remove_file(&path);
        let mut a = Appender::open(&path, 0, Columns::plain(2)).unwrap();
        a.append(&row(0)).unwrap();
        a.append(&row(1)).unwrap();
        drop(a);
        let full = std::fs::read(&path).unwrap();
        assert_eq!(full, to_csv(&[row(0), row(1)], Columns::plain(2)).unwrap());
        std::fs::write(&path, &full[..full.len() - 5]).unwrap();
        let r = read_results(&path, Columns::plain(2)).unwrap();
        assert_eq!(r.rows, vec![row(0)]);
        let mut a = Appender::open(&path, r.valid_len, Columns::plain(2)).unwrap();
        a.append(&row(1)).unwrap();
        drop(a);
        assert_eq!(std::fs::read(&path).unwrap(), full);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn physics_columns_round_trip_and_a_plain_file_is_not_read_as_physics() {
        let dir = std::env::temp_dir().join(format!("pcdp-eval-csv-ph-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("results.csv");
        let mut r = row(1);
        r.metrics.physics = Some(PhysicsMetrics {
            makespan_s: 12.25,
            driven_m: vec![1.0 / 3.0, 2.0],
            collisions: 1,
            wall_contacts: 2,
            near_misses: 3,
            blocked_hops: 4,
        });
        let physics = Columns {
            physics: true,
            ..Columns::plain(2)
        };
        std::fs::write(&path, to_csv(std::slice::from_ref(&r), physics).unwrap()).unwrap();
        assert_eq!(read_results(&path, physics).unwrap().rows, vec![r]);
        assert!(header(physics).contains(&"driven_m_1".to_string()));
        // The same file read as a plain evaluation: its header does not match.
        assert!(matches!(
            read_results(&path, Columns::plain(2)),
            Err(EvalError::BadRow { line: 1, .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn recovery_column_round_trips_last_and_a_plain_file_is_not_read_with_it() {
        let dir = std::env::temp_dir().join(format!("pcdp-eval-csv-rc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("results.csv");
        let mut r = row(1);
        r.metrics.recovery_steps = Some(17);
        let recovery = Columns {
            recovery: true,
            ..Columns::plain(2)
        };
        std::fs::write(&path, to_csv(std::slice::from_ref(&r), recovery).unwrap()).unwrap();
        assert_eq!(read_results(&path, recovery).unwrap().rows, vec![r.clone()]);
        assert_eq!(
            header(recovery).last().map(String::as_str),
            Some("recovery_steps")
        );
        assert!(matches!(
            read_results(&path, Columns::plain(2)),
            Err(EvalError::BadRow { line: 1, .. })
        ));
        std::fs::write(&path, to_csv(&[r], Columns::plain(2)).unwrap()).unwrap();
        assert!(matches!(
            read_results(&path, recovery),
            Err(EvalError::BadRow { line: 1, .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn learned_row(i: usize) -> EpisodeRow {
        EpisodeRow {
            method: "pcdp-rerank".into(),
            identity: MethodIdentity {
                spec: "pcdp/per-planner:1/joint/paper".into(),
                model_sha256: "ab".repeat(32),
            },
            ..row(i)
        }
    }

    #[test]
    fn identity_columns_follow_the_method_and_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let rows = [row(0), learned_row(1)];
        let bytes = to_csv(&rows, Columns::plain(2)).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("map,map_index,method,spec,model_sha256,agents,seed,"));
        assert!(text.contains("nearest,,,2,7,true,"));
        assert!(text.contains(&format!(
            "pcdp-rerank,pcdp/per-planner:1/joint/paper,{},2,7,",
            "ab".repeat(32)
        )));
        std::fs::write(&path, &bytes).unwrap();
        let r = read_results(&path, Columns::plain(2)).unwrap();
        assert_eq!(r.rows, rows);
        assert_eq!(r.columns, Some(Columns::plain(2)));
    }

    #[test]
    fn a_file_older_than_the_identity_columns_reads_and_rewrites_in_its_own_format() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let old = Columns {
            identity: false,
            ..Columns::plain(2)
        };
        let bytes = to_csv(&[row(0), row(1)], old).unwrap();
        assert!(String::from_utf8_lossy(&bytes).starts_with("map,map_index,method,agents,seed,"));
        std::fs::write(&path, &bytes).unwrap();
        // Read as this version reads (asking for the identity columns).
        let r = read_results(&path, Columns::plain(2)).unwrap();
        assert_eq!(r.rows, vec![row(0), row(1)]);
        assert_eq!(r.columns, Some(old));
        assert_eq!(to_csv(&r.rows, old).unwrap(), bytes);
        // Appending continues in the file's format.
        let mut a = Appender::open(&path, r.valid_len, old).unwrap();
        a.append(&row(2)).unwrap();
        drop(a);
        let r = read_results(&path, Columns::plain(2)).unwrap();
        assert_eq!(r.rows, vec![row(0), row(1), row(2)]);
        assert_eq!(r.columns, Some(old));
    }

    #[test]
    fn a_bad_identity_is_an_error_naming_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let mut bad = learned_row(1);
        bad.identity.model_sha256 = "not-a-hash".into();
        std::fs::write(&path, to_csv(&[row(0), bad], Columns::plain(2)).unwrap()).unwrap();
        let e = read_results(&path, Columns::plain(2)).unwrap_err();
        assert!(matches!(e, EvalError::BadRow { line: 3, .. }), "{e}");
        assert!(e.to_string().contains("not-a-hash"), "{e}");
        let mut half = learned_row(1);
        half.identity.spec.clear();
        std::fs::write(&path, to_csv(&[half], Columns::plain(2)).unwrap()).unwrap();
        let e = read_results(&path, Columns::plain(2)).unwrap_err();
        assert!(e.to_string().contains("give both or neither"), "{e}");
    }

    #[test]
    fn the_temporary_of_an_atomic_write_never_follows_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"precious").unwrap();
        let path = dir.path().join("table.md");
        std::os::unix::fs::symlink(&victim, dir.path().join(".table.md.tmp")).unwrap();
        write_atomic(&path, b"the table").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(&path).unwrap(), b"the table");
        assert!(std::fs::symlink_metadata(dir.path().join(".table.md.tmp")).is_err());
        // A stale temporary file is replaced too.
        std::fs::write(dir.path().join(".table.md.tmp"), b"left by a crash").unwrap();
        write_atomic(&path, b"again").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"again");
    }
}
