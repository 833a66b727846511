//! Replays the `map_png` fuzz target's seeds and regressions (fuzz/corpus, fuzz/regressions):
//! every input decodes or is a clear error naming the file, and never panics.

use pcdp_map::MapFile;
use std::path::{Path, PathBuf};

fn inputs(kind: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(kind)
        .join("map_png");
    let mut files: Vec<_> = std::fs::read_dir(&root)
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

#[test]
fn seeds_decode() {
    let seeds = inputs("corpus");
    assert!(!seeds.is_empty());
    for seed in seeds {
        let map = MapFile::decode(&std::fs::read(&seed).unwrap(), &seed)
            .unwrap_or_else(|e| panic!("{}: {e}", seed.display()));
        let (w, h, pixels) = map.to_pixels();
        assert_eq!(pixels.len(), (w * h) as usize);
    }
}

#[test]
fn regressions_are_clear_errors_or_maps() {
    for input in inputs("regressions") {
        if let Err(e) = MapFile::decode(&std::fs::read(&input).unwrap(), Path::new("fuzz.png")) {
            assert!(
                e.to_string().contains("fuzz.png"),
                "{}: {e}",
                input.display()
            );
        }
    }
}
