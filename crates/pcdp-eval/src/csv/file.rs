//! The results CSV as a file: read (a torn last line ignored), appended row by row (flushed),
//! rewritten whole.

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

use super::row::{Columns, EpisodeRow, header};
use crate::error::EvalError;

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
