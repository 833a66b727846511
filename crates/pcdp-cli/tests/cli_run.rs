//! `pcdp run --json` says what ran (planner, agents, seed, map) beside the metrics, generated
//! maps default to the paper's 140 m evaluation size, and `pcdp bench decide --json` gives its
//! rate beside the threads' measured peak.

mod common;

use std::process::Command;

use common::pcdp_json;

fn run_json(args: &[&str]) -> serde_json::Value {
    pcdp_json(&[&["run", "--json"], args].concat())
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

#[test]
fn bench_decide_reports_its_rate_beside_the_threads_peak() {
    let v = pcdp_json(&[
        "bench",
        "decide",
        "--generate",
        "0",
        "--size-m",
        "40",
        "--agents",
        "2",
        "--k",
        "2",
        "--sampler",
        "ddim:2",
        "--decisions",
        "2",
        "--json",
    ]);
    let f = |key: &str| v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"));
    assert_eq!(v["decisions"], 2);
    assert_eq!(v["threads"], 1);
    let (gflop, median, gflops, peak) = (
        f("gflop_per_decision"),
        f("median_ms"),
        f("gflops"),
        f("peak_gflops"),
    );
    assert!(gflop > 0.0 && median > 0.0 && peak > 0.0, "{v}");
    assert!(
        (gflops - gflop / (median / 1e3)).abs() <= 1e-9 * gflops,
        "{v}"
    );
    assert!((f("peak_fraction") - gflops / peak).abs() <= 1e-12, "{v}");
}
