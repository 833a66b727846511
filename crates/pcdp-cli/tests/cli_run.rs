//! `pcdp run --json` says what ran (planner, agents, seed, map) beside the metrics, and
//! generated maps default to the paper's 140 m evaluation size.

use std::process::Command;

fn run_json(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(["run", "--json"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn run_json_names_the_planner_agents_seed_and_map() {
    let v = run_json(&[
        "--generate",
        "3",
        "--size-m",
        "40",
        "--agents",
        "2",
        "--seed",
        "5",
    ]);
    assert_eq!(v["planner"], "nearest");
    assert_eq!(v["agents"], 2);
    assert_eq!(v["seed"], 5);
    assert_eq!(v["map"], "generated:40m:seed=3");
    assert_eq!(v["travel_m"].as_array().unwrap().len(), 2);
    assert!(v["d_max"].as_f64().unwrap() > 0.0);
}

#[test]
fn generated_maps_default_to_140_m() {
    let dir = std::env::temp_dir().join(format!("pcdp-cli-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(["maps", "generate", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success());
    let info = Command::new(env!("CARGO_BIN_EXE_pcdp"))
        .args(["maps", "info", "--json"])
        .arg(dir.join("0.png"))
        .output()
        .unwrap();
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["width_m"].as_f64().unwrap().round(), 140.0);
    std::fs::remove_dir_all(&dir).unwrap();
}
