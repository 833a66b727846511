//! The names of demonstration files: each temporary file created exclusively (never through
//! a symbolic link, never over an existing file), and a closed file given its final name only
//! if no file has it.

use std::fs::{File, OpenOptions};
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use crate::DemoError;

/// Suffix of files being written.
pub const PARTIAL_SUFFIX: &str = ".partial";

/// Creates a writer's next temporary file, exclusively, and returns it with its temporary and
/// final paths: a rotating writer (files `{prefix}-part{NNNN}.mcap` of `dir`, the next part
/// number `next_part`) skips a part number whose name is taken; a single-file writer (`single`:
/// its temporary and final paths) first removes what an interrupted writer of the same file left
/// at its temporary name (a file or a link, never what a link points to).
pub(super) fn create_file(
    dir: &Path,
    prefix: &str,
    next_part: &mut u32,
    single: Option<&(PathBuf, PathBuf)>,
) -> Result<(File, PathBuf, PathBuf), DemoError> {
    let exclusive = |p: &Path| OpenOptions::new().write(true).create_new(true).open(p);
    if let Some((partial, done)) = single.cloned() {
        match std::fs::symlink_metadata(&partial) {
            Ok(m) if m.is_dir() => {
                return Err(DemoError::io(
                    &partial,
                    std::io::Error::new(
                        ErrorKind::AlreadyExists,
                        "a folder has the temporary file's name",
                    ),
                ));
            }
            Ok(_) => std::fs::remove_file(&partial).map_err(|e| DemoError::io(&partial, e))?,
            Err(_) => {}
        }
        let file = exclusive(&partial).map_err(|e| DemoError::io(&partial, e))?;
        return Ok((file, partial, done));
    }
    for _ in 0..1000 {
        let name = format!("{}-part{:04}.mcap", prefix, *next_part);
        *next_part += 1;
        let partial = dir.join(format!("{name}{PARTIAL_SUFFIX}"));
        let done = dir.join(&name);
        if done.exists() {
            continue;
        }
        match exclusive(&partial) {
            Ok(file) => return Ok((file, partial, done)),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(DemoError::io(&partial, e)),
        }
    }
    Err(DemoError::Config(format!(
        "{}: no free file name after part {} of {}",
        dir.display(),
        *next_part,
        prefix
    )))
}

/// Renames `from` to `to` unless a file is at `to`: a hard link, then `from` removed (where the
/// file system has no hard links, a check, then a rename).
pub(super) fn rename_new(from: &Path, to: &Path) -> Result<(), DemoError> {
    match std::fs::hard_link(from, to) {
        Ok(()) => std::fs::remove_file(from).map_err(|e| DemoError::io(from, e)),
        Err(e) if e.kind() == ErrorKind::AlreadyExists => Err(DemoError::io(
            to,
            std::io::Error::new(
                ErrorKind::AlreadyExists,
                format!(
                    "a file has this name, so the finished {} keeps its name",
                    from.display()
                ),
            ),
        )),
        Err(_) if std::fs::symlink_metadata(to).is_err() => {
            std::fs::rename(from, to).map_err(|e| DemoError::io(from, e))
        }
        Err(e) => Err(DemoError::io(to, e)),
    }
}
