//! `pcdp demos` on a disk that takes no more bytes (a real limit: RLIMIT_FSIZE set in the
//! child by bash's `ulimit -f`, SIGXFSZ ignored, so a write past it fails with EFBIG as a full
//! disk fails with ENOSPC): it stops non-zero with a message naming the file and the problem,
//! the cut file holds exactly its complete episodes (nothing torn fills the disk), a file with
//! none is removed, and a resume without the limit ends with the episodes of an uninterrupted
//! run.

use std::path::Path;
use std::process::Command;

use pcdp_demos::reader::demo_files;
use pcdp_demos::{Dataset, Detail, EpisodeRecord, Filter};

fn args(out: &Path) -> Vec<String> {
    [
        "demos",
        "--generate",
        "3",
        "--size-m",
        "50",
        "--planners",
        "nearest,tare",
        "--episodes-per-planner",
        "6",
        "--seed",
        "3",
        "--out",
    ]
    .map(String::from)
    .into_iter()
    .chain([out.display().to_string()])
    .collect()
}

/// Runs `pcdp demos` on `out` with files limited to `limit_kib` KiB; returns (status, stderr).
fn run_limited(out: &Path, limit_kib: u64, extra: &[&str]) -> (Option<i32>, String) {
    let mut command = format!(
        "trap '' XFSZ; ulimit -f {limit_kib}; exec \"{}\"",
        env!("CARGO_BIN_EXE_pcdp")
    );
    for a in args(out)
        .iter()
        .map(String::as_str)
        .chain(extra.iter().copied())
    {
        command.push_str(&format!(" '{a}'"));
    }
    let o = Command::new("bash")
        .arg("-c")
        .arg(&command)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn episodes(dir: &Path) -> Vec<EpisodeRecord> {
    Dataset::load(dir, Detail::Full, &Filter::default())
        .unwrap()
        .episodes
}

fn files_named(dir: &Path, pred: impl Fn(&str) -> bool) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| pred(n))
        .collect();
    v.sort();
    v
}

#[test]
fn a_write_that_fails_keeps_the_finished_episodes_and_resumes() {
    if Command::new("bash")
        .arg("-c")
        .arg("ulimit -f 1")
        .status()
        .is_err()
    {
        eprintln!("skipped: no bash here");
        return;
    }
    let whole = tempfile::tempdir().unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(args(whole.path()))
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let expected = episodes(whole.path());
    let total: u64 = demo_files(whole.path())
        .unwrap()
        .iter()
        .map(|f| std::fs::metadata(f).unwrap().len())
        .sum();

    // A limit of about half the data: some episodes are written, then a write fails.
    let cut = tempfile::tempdir().unwrap();
    let limit_kib = total / 2 / 1024;
    let (code, err) = run_limited(cut.path(), limit_kib, &[]);
    assert_eq!(code, Some(1), "{err}");
    let partial = cut.path().join("shard1of1-part0000.mcap.partial");
    assert!(
        err.contains(&partial.display().to_string()) && err.contains("cannot write episode"),
        "{err}"
    );
    assert!(err.contains("File too large"), "{err}");
    assert!(err.contains("complete episode(s)"), "{err}");
    assert!(!err.contains("compression stream"), "{err}");
    // Only the cut file: its complete episodes, nothing after them.
    assert_eq!(
        files_named(cut.path(), |n| n.contains(".mcap")),
        vec!["shard1of1-part0000.mcap.partial".to_string()]
    );
    let kept = episodes(cut.path());
    assert!(
        !kept.is_empty() && kept.len() < expected.len(),
        "{}",
        kept.len()
    );
    assert_eq!(kept[..], expected[..kept.len()]);
    let len = std::fs::metadata(&partial).unwrap().len();
    assert!(
        len < limit_kib * 1024,
        "{len} bytes, the limit {limit_kib} KiB"
    );

    // Resumed with room: the same episodes as the uninterrupted run, no temporary left.
    let status = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(args(cut.path()))
        .arg("--resume")
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(episodes(cut.path()), expected);
    assert!(files_named(cut.path(), |n| n.ends_with(".partial")).is_empty());

    // A limit hit by the file's header, before any episode: no file is left at all.
    let none = tempfile::tempdir().unwrap();
    let (code, err) = run_limited(none.path(), 1, &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("cannot start the file: File too large"),
        "{err}"
    );
    assert!(err.contains("the unfinished file was removed"), "{err}");
    assert!(
        files_named(none.path(), |n| n.contains(".mcap")).is_empty(),
        "{err}"
    );
}
