//! Every `pcdp` subcommand stops quietly when its stdout is closed (`pcdp … | head -c 1`):
//! exit status 141 (128 + SIGPIPE), nothing on stderr, no panic.

mod common;

use std::process::Command;

use common::{pcdp_output, tiny_demos, tiny_eval};

/// Runs `pcdp args` with stdout a pipe whose reading end is already closed.
fn into_closed_pipe(args: &[&str]) -> std::process::Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(args)
        .stdout(writer)
        .output()
        .unwrap()
}

#[test]
fn every_subcommand_exits_quietly_into_a_closed_pipe() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let (maps, demos, eval) = (d("maps"), d("demos"), d("eval"));
    let (demos2, log) = (d("demos2"), d("log.mcap"));
    // Inputs for the reading commands, made with stdout open.
    for args in [
        vec!["maps", "generate", "--size-m", "40", "--out", &maps],
        tiny_demos(&demos),
    ] {
        let out = pcdp_output(&args);
        assert!(out.status.success(), "{args:?}: {out:?}");
    }
    let map = format!("{maps}/0.png");
    let cases: Vec<Vec<&str>> = vec![
        vec!["run", "--generate", "1", "--size-m", "40", "--json"],
        vec!["run", "--generate", "1", "--size-m", "40"],
        vec!["maps", "info", &map],
        vec!["maps", "info", &map, "--json"],
        vec![
            "maps", "generate", "--size-m", "40", "--seed", "5", "--out", &maps,
        ],
        vec!["bench", "step", "--map", &map, "--max-steps", "2"],
        vec![
            "bench",
            "rerank",
            "--agents",
            "2",
            "--k",
            "2",
            "--repeats",
            "1",
        ],
        vec!["demos", "stats", &demos],
        vec!["demos", "stats", &demos, "--json"],
        vec!["demos", "windows", &demos, "--count-only"],
        tiny_eval(&eval),
        tiny_demos(&demos2),
        vec!["demos", "log", &demos, "--episode", "0", "--out", &log],
        vec![
            "bench",
            "physics",
            "--generate",
            "1",
            "--size-m",
            "40",
            "--agents",
            "1",
            "--max-steps",
            "2",
        ],
        vec![
            "two-robots",
            "--generate",
            "1",
            "--size-m",
            "40",
            "--steps",
            "2",
        ],
        vec![
            "safety",
            "--generate",
            "1",
            "--size-m",
            "40",
            "--agents",
            "2",
            "--max-steps",
            "2",
        ],
        vec!["--help"],
    ];
    for args in cases {
        let out = into_closed_pipe(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        // Clap prints the help ignoring write errors: 0; every command: 141.
        let expected = if args == ["--help"] { 0 } else { 141 };
        assert!(
            out.status.code() == Some(expected),
            "{args:?}: {:?} {stderr}",
            out.status
        );
        assert!(
            !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
            "{args:?}: {stderr}"
        );
    }
}
