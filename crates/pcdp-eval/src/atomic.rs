//! Atomic writes: a reader of an evaluation folder sees an old file or a new one, never a part
//! (the results CSV rewritten, `eval.json`, `table.md`, `summary.json`).

use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

use crate::error::EvalError;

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

/// Writes `value` to `path` as pretty JSON with a final newline, atomically ([`write_atomic`]).
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), EvalError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|source| EvalError::Json {
        path: path.into(),
        source,
    })?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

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
