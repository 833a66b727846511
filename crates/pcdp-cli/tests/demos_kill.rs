//! `pcdp demos` killed with SIGKILL mid-run resumes to the episodes of an uninterrupted run.

use std::path::Path;

use pcdp_demos::reader::demo_files;
use pcdp_demos::{Dataset, Detail, EpisodeRecord, Filter};

/// A fresh, empty folder for one test, removed when the returned guard drops (also when the
/// test fails).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("pcdp-demos-{name}-"))
        .tempdir()
        .unwrap()
}

fn full(dir: &Path) -> Vec<EpisodeRecord> {
    Dataset::load(dir, Detail::Full, &Filter::default())
        .unwrap()
        .episodes
}

#[test]
fn a_run_killed_with_sigkill_resumes_to_the_same_episodes() {
    let killed_guard = scratch("sigkill");
    let killed = killed_guard.path();
    let whole_guard = scratch("sigkill-whole");
    let whole = whole_guard.path();
    let args = |out: &Path| {
        vec![
            "demos".to_string(),
            "--generate".into(),
            "6".into(),
            "--size-m".into(),
            "50".into(),
            "--planners".into(),
            "nearest,directional_-x".into(),
            "--episodes-per-planner".into(),
            "40".into(),
            "--seed".into(),
            "3".into(),
            "--rotate-mb".into(),
            "1".into(),
            "--out".into(),
            out.display().to_string(),
        ]
    };
    let bin = env!("CARGO_BIN_EXE_pcdp");
    let mut child = std::process::Command::new(bin)
        .args(args(killed))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill -9 as soon as some episodes are on disk (or let it finish on a fast machine).
    let t = std::time::Instant::now();
    while t.elapsed().as_secs() < 20 && child.try_wait().unwrap().is_none() {
        let bytes: u64 = demo_files(killed)
            .unwrap()
            .iter()
            .map(|f| std::fs::metadata(f).map_or(0, |m| m.len()))
            .sum();
        if bytes > 300_000 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // Whatever is on disk reads without error.
    Dataset::load(killed, Detail::Actions, &Filter::default()).unwrap();
    let status = std::process::Command::new(bin)
        .args(args(killed))
        .arg("--resume")
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let status = std::process::Command::new(bin)
        .args(args(whole))
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let a = full(killed);
    assert_eq!(a.len(), 80);
    assert_eq!(a, full(whole));
}
