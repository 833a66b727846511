//! Absurd sizes on the command line are clear errors before anything is allocated: counts,
//! agents, candidates and limits have upper bounds, and arithmetic on counts is checked.

mod common;

use common::pcdp;

use pcdp_demos::{GenerateConfig, MapSet, generate};

#[test]
fn absurd_sizes_are_refused_with_their_range() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let max = u64::MAX.to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "eval",
                "--generate",
                &max,
                "--methods",
                "nearest",
                "--out",
                out,
            ],
            "--generate",
        ),
        (
            vec![
                "demos",
                "--generate",
                "1",
                "--episodes-per-planner",
                &max,
                "--out",
                out,
            ],
            "--episodes-per-planner",
        ),
        (
            vec![
                "demos",
                "--generate",
                "1",
                "--episodes-per-planner",
                "1000001",
                "--out",
                out,
            ],
            "--episodes-per-planner",
        ),
        (
            vec!["demos", "--generate", &max, "--out", out],
            "--generate",
        ),
        (vec!["bench", "rerank", "--k", "0"], "--k"),
        (vec!["bench", "rerank", "--k", "100000"], "--k"),
        (vec!["bench", "rerank", "--agents", "1000"], "--agents"),
        (
            vec!["maps", "generate", "--count", &max, "--out", out],
            "--count",
        ),
        (
            vec!["run", "--generate", "1", "--agents", "100000"],
            "--agents",
        ),
        (
            vec!["run", "--generate", "1", "--max-steps", &max],
            "--max-steps",
        ),
    ];
    for (args, flag) in cases {
        let (code, stderr) = pcdp(&args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(flag) && stderr.contains("outside 1..="),
            "{args:?}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    assert!(!dir.path().join("out").exists(), "nothing is written");
}

#[test]
fn generation_checks_its_counts_before_planning() {
    let dir = tempfile::tempdir().unwrap();
    let maps = |count, first_seed| MapSet::Generated {
        count,
        size_m: 40.0,
        first_seed,
    };
    let cases = [
        (
            GenerateConfig::new(maps(1, 0), vec![0], u64::MAX, 0, dir.path()),
            "episodes per planner",
        ),
        (
            GenerateConfig::new(maps(u64::MAX, 0), vec![0], 1, 0, dir.path()),
            "generated maps",
        ),
        (
            GenerateConfig::new(maps(2, u64::MAX), vec![0], 1, 0, dir.path()),
            "overflows",
        ),
    ];
    for (config, problem) in cases {
        let e = generate(&config).unwrap_err().to_string();
        assert!(e.contains(problem), "{e}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
