//! Helpers shared by the tests that run the `pcdp` binary.
#![allow(dead_code)] // each test crate uses some of them

use std::process::{Command, Output};

/// Runs `pcdp args` to its end.
pub fn pcdp_output(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs `pcdp args`, which must succeed (else its stderr is the failure), and parses its stdout
/// as JSON.
pub fn pcdp_json(args: &[&str]) -> serde_json::Value {
    let out = pcdp_output(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Runs `pcdp args`: its exit code and stderr.
pub fn pcdp(args: &[&str]) -> (Option<i32>, String) {
    let out = pcdp_output(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `pcdp demos` arguments for one `nearest` episode on generated 40 m map 1, written to `out`.
pub fn tiny_demos(out: &str) -> Vec<&str> {
    vec![
        "demos",
        "--generate",
        "1",
        "--size-m",
        "40",
        "--planners",
        "nearest",
        "--episodes-per-planner",
        "1",
        "--out",
        out,
    ]
}

/// `pcdp eval` arguments for one `nearest` episode of one agent on generated 40 m map 1, into `out`.
pub fn tiny_eval(out: &str) -> Vec<&str> {
    vec![
        "eval",
        "--generate",
        "1",
        "--size-m",
        "40",
        "--methods",
        "nearest",
        "--agents",
        "1",
        "--quiet",
        "--out",
        out,
    ]
}
