//! The registered planner is a row of pcdp's evaluation beside the built-in ones: same maps,
//! starts and seeds, the same results on any thread count, and its own travel.

use pcdp_eval::{EvalConfig, MapSource, run_eval};
use pcdp_example_planner::{NAME, register_planner};

fn evaluate(threads: usize) -> Vec<(String, String, f64)> {
    let dir = tempfile::tempdir().unwrap();
    let maps = MapSource::Generated {
        count: 3,
        size_m: 60.0,
    };
    let methods = vec!["nearest".to_string(), NAME.to_string()];
    let config = EvalConfig {
        threads: Some(threads),
        ..EvalConfig::new(maps, methods, 3, 7, dir.path().to_path_buf())
    };
    let report = run_eval(&config).unwrap();
    assert_eq!(report.ran, 6);
    let mut rows = csv::Reader::from_path(dir.path().join("results.csv")).unwrap();
    let headers = rows.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let (map, method, d_max) = (col("map"), col("method"), col("d_max"));
    rows.records()
        .map(|r| {
            let r = r.unwrap();
            (
                r[map].to_string(),
                r[method].to_string(),
                r[d_max].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn a_registered_planner_is_a_row_of_the_evaluation() {
    register_planner().unwrap();
    assert!(
        register_planner()
            .unwrap_err()
            .contains("already a planner")
    );
    assert!(pcdp_sim::planners::planner_names().contains(&NAME));
    let rows = evaluate(1);
    assert_eq!(rows, evaluate(2), "the same results on any thread count");
    let own: Vec<f64> = rows.iter().filter(|r| r.1 == NAME).map(|r| r.2).collect();
    let nearest: Vec<f64> = rows
        .iter()
        .filter(|r| r.1 == "nearest")
        .map(|r| r.2)
        .collect();
    assert_eq!(own.len(), 3);
    assert!(own.iter().all(|d| *d > 0.0));
    assert_ne!(own, nearest, "another rule travels otherwise");
}
