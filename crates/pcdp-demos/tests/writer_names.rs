//! The demonstration writer's temporary names: created exclusively (a planted link is never
//! followed, a taken name is skipped); a rotating writer never replaces a file at a final name
//! (a single-file writer replaces the file its caller named); a single-file writer's stale
//! temporary is replaced; readers take only `*.mcap` and `*.mcap.partial`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pcdp_demos::reader::demo_files;
use pcdp_demos::schema::class_id;
use pcdp_demos::writer::{DemoWriter, EncodedEpisode};
use pcdp_demos::{
    Dataset, Detail, EpisodeRecord, Filter, GenerateConfig, MapSet, generate, read_file,
};

/// Three real episodes (a small generation, read back).
fn episodes() -> Vec<EncodedEpisode> {
    let dir = tempfile::tempdir().unwrap();
    let maps = MapSet::Generated {
        count: 2,
        size_m: 40.0,
        first_seed: 7,
    };
    let config = GenerateConfig::new(maps, vec![class_id("nearest").unwrap()], 3, 5, dir.path());
    generate(&config).unwrap();
    Dataset::load(dir.path(), Detail::Full, &Filter::default())
        .unwrap()
        .episodes
        .into_iter()
        .map(|e| EncodedEpisode::new(e.header, &e.steps))
        .collect()
}

fn read(path: &Path) -> Vec<EpisodeRecord> {
    let mut out = Vec::new();
    read_file(path, Detail::Actions, &Filter::default(), |e| out.push(e)).unwrap();
    out
}

fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

#[test]
fn a_link_planted_at_the_next_temporary_name_is_not_followed() {
    let eps = episodes();
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, b"precious").unwrap();
    // Listed empty, then a link appears at the name the writer would take first.
    let mut w = DemoWriter::new(dir.path(), "shard1of1", u64::MAX, BTreeMap::new()).unwrap();
    std::os::unix::fs::symlink(&victim, dir.path().join("shard1of1-part0000.mcap.partial"))
        .unwrap();
    for e in &eps {
        w.write(e).unwrap();
    }
    let files = w.finish().unwrap();
    assert_eq!(files, vec![dir.path().join("shard1of1-part0001.mcap")]);
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    assert_eq!(read(&files[0]).len(), eps.len());
}

#[test]
fn a_file_that_appears_at_the_final_name_is_not_replaced() {
    let eps = episodes();
    let dir = tempfile::tempdir().unwrap();
    let mut w = DemoWriter::new(dir.path(), "shard1of1", u64::MAX, BTreeMap::new()).unwrap();
    w.write(&eps[0]).unwrap();
    let done = dir.path().join("shard1of1-part0000.mcap");
    std::fs::write(&done, b"the user's").unwrap();
    let e = w.finish().unwrap_err().to_string();
    assert!(e.contains(&done.display().to_string()), "{e}");
    assert!(e.contains("keeps its name"), "{e}");
    assert_eq!(std::fs::read(&done).unwrap(), b"the user's");
    // The finished file is still there, under its temporary name, and reads whole.
    let partial = dir.path().join("shard1of1-part0000.mcap.partial");
    assert_eq!(read(&partial).len(), 1);
}

#[test]
fn a_single_file_writer_replaces_its_stale_temporary_without_following_a_link() {
    let eps = episodes();
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, b"precious").unwrap();
    let done = dir.path().join("dagger-000001.mcap");
    let temp = dir.path().join("dagger-000001.mcap.writing");
    // An interrupted writer of the same file left a link (or a file) at its temporary name.
    std::os::unix::fs::symlink(&victim, &temp).unwrap();
    let mut w = DemoWriter::single(&done, ".mcap.writing", BTreeMap::new()).unwrap();
    w.write(&eps[0]).unwrap();
    assert_eq!(w.finish().unwrap(), vec![done.clone()]);
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    assert!(!temp.exists() && std::fs::symlink_metadata(&temp).is_err());
    assert_eq!(read(&done).len(), 1);
    // The caller named the file: writing it again replaces it (DAgger re-runs an episode).
    let mut w = DemoWriter::single(&done, ".mcap.writing", BTreeMap::new()).unwrap();
    w.write(&eps[2]).unwrap();
    w.finish().unwrap();
    let again = read(&done);
    assert_eq!(again.len(), 1);
    assert_eq!(again[0].header, eps[2].header);
    // A stale plain file there is replaced too.
    std::fs::write(&temp, b"left by a crash").unwrap();
    let other = dir.path().join("dagger-000002.mcap");
    let stale = dir.path().join("dagger-000002.mcap.writing");
    std::fs::rename(&temp, &stale).unwrap();
    let mut w = DemoWriter::single(&other, ".mcap.writing", BTreeMap::new()).unwrap();
    w.write(&eps[1]).unwrap();
    w.finish().unwrap();
    assert_eq!(read(&other).len(), 1);
    assert!(!stale.exists());
}

#[test]
fn readers_take_finished_and_cut_files_only() {
    let eps = episodes();
    let dir = tempfile::tempdir().unwrap();
    let files = {
        let mut w = DemoWriter::new(dir.path(), "shard1of1", u64::MAX, BTreeMap::new()).unwrap();
        w.write(&eps[0]).unwrap();
        w.finish().unwrap()
    };
    // A file being written by another shard: read as cut, up to its complete episodes.
    let mut open = DemoWriter::new(dir.path(), "shard2of2", u64::MAX, BTreeMap::new()).unwrap();
    open.write(&eps[1]).unwrap();
    for leftover in ["x.mcap.writing", "y.mcap.repairing", "z.mcap.tmp"] {
        std::fs::write(dir.path().join(leftover), b"not data").unwrap();
    }
    let listed: Vec<PathBuf> = demo_files(dir.path()).unwrap();
    assert_eq!(
        listed,
        vec![
            files[0].clone(),
            dir.path().join("shard2of2-part0000.mcap.partial")
        ]
    );
    let all = Dataset::load(dir.path(), Detail::Actions, &Filter::default()).unwrap();
    assert_eq!(all.episodes.len(), 2);
    open.finish().unwrap();
    assert!(names(dir.path()).contains(&"shard2of2-part0000.mcap".to_string()));
}
