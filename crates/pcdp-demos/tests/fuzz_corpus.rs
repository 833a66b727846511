//! Replays the `demos_reader` fuzz target's seeds and regressions (fuzz/corpus,
//! fuzz/regressions): the first byte picks the file name (finished or `.partial`), the detail
//! and the damage policy, as in fuzz/fuzz_targets/demos_reader.rs; every input reads or is a
//! clear error naming the file, and never panics.

use pcdp_demos::{Detail, Filter, OnDamage, build_windows, read_file_with};
use std::path::{Path, PathBuf};

fn inputs(kind: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(kind)
        .join("demos_reader");
    let mut files: Vec<_> = std::fs::read_dir(&root)
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// Reads one fuzz input; the episodes' count, or the error's text.
fn replay(data: &[u8], dir: &Path) -> Result<usize, String> {
    let (&mode, body) = data.split_first().expect("an input has its mode byte");
    let name = if mode & 1 == 0 {
        "shard1of1-part0000.mcap"
    } else {
        "shard1of1-part0000.mcap.partial"
    };
    let detail = if mode & 2 == 0 {
        Detail::Full
    } else {
        Detail::Actions
    };
    let on_damage = if mode & 4 == 0 {
        OnDamage::Fail
    } else {
        OnDamage::Skip
    };
    let path = dir.join(name);
    std::fs::write(&path, body).unwrap();
    let mut episodes = Vec::new();
    read_file_with(&path, detail, &Filter::default(), on_damage, |e| {
        episodes.push(e)
    })
    .map_err(|e| e.to_string())?;
    if detail == Detail::Full {
        let steps: usize = episodes.iter().map(|e| e.steps.len()).sum();
        assert!(build_windows(&episodes, true).len() <= steps);
    }
    Ok(episodes.len())
}

#[test]
fn seeds_read_completely() {
    let dir = tempfile::tempdir().unwrap();
    let seeds = inputs("corpus");
    assert!(!seeds.is_empty());
    for seed in seeds {
        let n = replay(&std::fs::read(&seed).unwrap(), dir.path())
            .unwrap_or_else(|e| panic!("{}: {e}", seed.display()));
        assert!(n > 0, "{}: no episodes", seed.display());
    }
}

#[test]
fn regressions_are_clear_errors_or_episodes() {
    let dir = tempfile::tempdir().unwrap();
    for input in inputs("regressions") {
        if let Err(e) = replay(&std::fs::read(&input).unwrap(), dir.path()) {
            assert!(e.contains("part0000.mcap"), "{}: {e}", input.display());
        }
    }
}
