//! Replays every fuzz target's seeds and regressions (fuzz/corpus/TARGET, fuzz/regressions/TARGET)
//! the way its harness in fuzz/fuzz_targets reads them: a seed reads completely, a regression
//! reads or is a clear error naming the file, and nothing panics.

use pcdp_demos::{Detail, Filter, OnDamage, build_windows, read_file_with};
use pcdp_eval::{Columns, read_results};
use pcdp_map::MapFile;
use std::path::{Path, PathBuf};

/// The inputs of `target` under fuzz/`kind` (`corpus` or `regressions`), sorted.
fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(kind)
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&root)
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// Runs `replay` on every input of `target`: each seed must give a positive count, each
/// regression a count or an error whose text names `file`.
fn check(target: &str, file: &str, replay: impl Fn(&[u8], &Path) -> Result<usize, String>) {
    let dir = tempfile::tempdir().unwrap();
    let seeds = inputs("corpus", target);
    assert!(!seeds.is_empty(), "{target}: no seeds");
    for seed in seeds {
        let n = replay(&std::fs::read(&seed).unwrap(), dir.path())
            .unwrap_or_else(|e| panic!("{}: {e}", seed.display()));
        assert!(n > 0, "{}: read nothing", seed.display());
    }
    for input in inputs("regressions", target) {
        if let Err(e) = replay(&std::fs::read(&input).unwrap(), dir.path()) {
            assert!(e.contains(file), "{}: {e}", input.display());
        }
    }
}

/// map_png: the bytes are a PNG map; the count is its pixels.
#[test]
fn map_png_inputs() {
    check("map_png", "fuzz.png", |data, _| {
        let map = MapFile::decode(data, Path::new("fuzz.png")).map_err(|e| e.to_string())?;
        let (w, h, pixels) = map.to_pixels();
        assert_eq!(pixels.len(), (w * h) as usize);
        Ok(pixels.len())
    });
}

/// demos_reader: the first byte picks the file name (finished or `.partial`), the detail and the
/// damage policy; the count is the episodes read.
#[test]
fn demos_reader_inputs() {
    check("demos_reader", "part0000.mcap", |data, dir| {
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
    });
}

/// eval_csv: the first byte picks the agent count and the physics columns; the count is the rows.
#[test]
fn eval_csv_inputs() {
    check("eval_csv", "results.csv", |data, dir| {
        let (&mode, body) = data.split_first().expect("an input has its mode byte");
        let path = dir.join("results.csv");
        std::fs::write(&path, body).unwrap();
        let columns = Columns {
            physics: mode & 4 != 0,
            ..Columns::plain(1 + (mode & 3) as usize)
        };
        let file = read_results(&path, columns).map_err(|e| e.to_string())?;
        Ok(file.rows.len())
    });
}
