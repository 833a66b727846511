//! Replays the `eval_csv` fuzz target's seeds and regressions (fuzz/corpus, fuzz/regressions):
//! the first byte picks the agent count and the physics columns, as in
//! fuzz/fuzz_targets/eval_csv.rs; every input parses or is a clear error naming the file.

use pcdp_eval::read_results;
use std::path::{Path, PathBuf};

fn inputs(kind: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(kind)
        .join("eval_csv");
    let mut files: Vec<_> = std::fs::read_dir(&root)
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

fn replay(data: &[u8], dir: &Path) -> Result<usize, String> {
    let (&mode, body) = data.split_first().expect("an input has its mode byte");
    let path = dir.join("results.csv");
    std::fs::write(&path, body).unwrap();
    let file =
        read_results(&path, 1 + (mode & 3) as usize, mode & 4 != 0).map_err(|e| e.to_string())?;
    Ok(file.rows.len())
}

#[test]
fn seeds_parse() {
    let dir = tempfile::tempdir().unwrap();
    let seeds = inputs("corpus");
    assert!(!seeds.is_empty());
    for seed in seeds {
        let rows = replay(&std::fs::read(&seed).unwrap(), dir.path())
            .unwrap_or_else(|e| panic!("{}: {e}", seed.display()));
        assert!(rows > 0, "{}: no rows", seed.display());
    }
}

#[test]
fn regressions_are_clear_errors_or_rows() {
    let dir = tempfile::tempdir().unwrap();
    for input in inputs("regressions") {
        if let Err(e) = replay(&std::fs::read(&input).unwrap(), dir.path()) {
            assert!(e.contains("results.csv"), "{}: {e}", input.display());
        }
    }
}
