//! Generation runs: resume after an interruption, shards, the map count, the same bytes on any
//! thread count.

mod common;

use std::path::PathBuf;

use pcdp_demos::reader::demo_files;
use pcdp_demos::{Dataset, DemoError, Detail, Filter, Shard, generate};

use common::*;

#[test]
fn resume_after_an_interruption_gives_the_same_episodes() {
    let whole_guard = scratch("resume-whole");
    let whole = whole_guard.path();
    let cut_guard = scratch("resume-cut");
    let cut = cut_guard.path();
    let planners = ["nearest", "directional_+x", "directional_-y"];
    generate(&config(whole, &planners, 3)).unwrap();
    let mut cfg = config(cut, &planners, 3);
    cfg.rotate_bytes = 20_000;
    cfg.threads = Some(1);
    generate(&cfg).unwrap();
    let files = demo_files(cut).unwrap();
    assert!(files.len() >= 2, "rotation gave {} files", files.len());
    // The run is "killed" while writing its last file: that file is still .partial and cut.
    let last = files.last().unwrap();
    let bytes = std::fs::read(last).unwrap();
    let partial = PathBuf::from(format!("{}.partial", last.display()));
    std::fs::write(&partial, &bytes[..bytes.len() * 3 / 5]).unwrap();
    std::fs::remove_file(last).unwrap();
    let before = Dataset::load(cut, Detail::Actions, &Filter::default())
        .unwrap()
        .episodes
        .len();
    assert!(before < 9);
    cfg.resume = true;
    cfg.threads = None;
    let report = generate(&cfg).unwrap();
    assert_eq!(report.already_done as usize, before);
    assert_eq!(report.generated as usize, 9 - before);
    assert_eq!(report.stats.total.episodes, 9);
    assert!(
        demo_files(cut)
            .unwrap()
            .iter()
            .all(|f| f.extension().unwrap() == "mcap")
    );
    assert_eq!(full(cut), full(whole));
    // Resuming with other settings is refused.
    let mut other = config(cut, &planners, 3);
    other.seed = 12;
    other.resume = true;
    assert!(matches!(generate(&other), Err(DemoError::Config(_))));
    // Without resume a folder holding demonstrations is refused.
    let again = config(cut, &planners, 3);
    assert!(matches!(
        generate(&again),
        Err(DemoError::OutputNotEmpty { .. })
    ));
}

#[test]
fn three_shards_together_equal_the_unsharded_run() {
    let whole_guard = scratch("shards-whole");
    let whole = whole_guard.path();
    let planners = ["nearest", "info_gain"];
    let mut cfg = config(whole, &planners, 4);
    cfg.threads = Some(1);
    generate(&cfg).unwrap();
    let mut files = Vec::new();
    let mut guards = Vec::new();
    for k in 1..=3 {
        let dir_guard = scratch(&format!("shard-{k}"));
        let dir = dir_guard.path().to_path_buf();
        let mut cfg = config(&dir, &planners, 4);
        cfg.shard = Shard::parse(&format!("{k}/3")).unwrap();
        let r = generate(&cfg).unwrap();
        let mine: Vec<u64> = (0..8).filter(|i| i % 3 == k - 1).collect();
        assert_eq!(r.generated as usize, mine.len());
        files.extend(demo_files(&dir).unwrap());
        guards.push(dir_guard); // the files are read after the loop
    }
    let sharded = Dataset::load_files(&files, Detail::Full, &Filter::default()).unwrap();
    assert_eq!(sharded.episodes, full(whole));
    assert!(Shard::parse("0/3").is_err() && Shard::parse("4/3").is_err());
}

#[test]
fn map_count_keeps_the_first_files_in_numeric_order_and_uses_them_in_string_order() {
    let dir = std::env::temp_dir().join(format!("pcdp-demos-mapcount-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["1.png", "2.png", "10.png", "11.png", "100.png", "notes.png"] {
        std::fs::write(dir.join(name), b"x").unwrap();
    }
    match pcdp_demos::MapSet::from_dir(&dir, Some(4)).unwrap() {
        pcdp_demos::MapSet::Files { names, .. } => {
            assert_eq!(names, ["1.png", "10.png", "11.png", "2.png"])
        }
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_same_plan_writes_the_same_bytes_on_any_thread_count() {
    let files = |threads: usize| {
        let dir_guard = scratch(&format!("threads{threads}"));
        let mut cfg = config(dir_guard.path(), &["nearest", "tare", "info_gain"], 3);
        cfg.threads = Some(threads);
        cfg.rotate_bytes = 20_000;
        let report = generate(&cfg).unwrap();
        let indices: Vec<u64> = full(dir_guard.path())
            .iter()
            .map(|e| e.header.index)
            .collect();
        assert_eq!(indices, (0..9).collect::<Vec<u64>>(), "{threads} threads");
        let mut bytes: Vec<(String, Vec<u8>)> = report
            .files
            .iter()
            .map(|f| {
                let name = f.file_name().unwrap().to_string_lossy().into_owned();
                (name, std::fs::read(f).unwrap())
            })
            .collect();
        bytes.sort();
        bytes
    };
    let one = files(1);
    assert!(one.len() > 1, "the run should rotate files");
    assert!(
        one == files(3),
        "1 and 3 worker threads wrote different files"
    );
}
