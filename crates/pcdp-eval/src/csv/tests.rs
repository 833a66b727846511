use super::*;
use crate::error::EvalError;
use pcdp_sim::metrics::{EpisodeMetrics, PhysicsMetrics};

fn row(i: usize) -> EpisodeRow {
    EpisodeRow {
        map: format!("{i}.png"),
        map_index: i,
        method: "nearest".into(),
        identity: MethodIdentity::default(),
        agents: 2,
        seed: 7,
        metrics: EpisodeMetrics {
            success: true,
            explored_rate: 0.1 + 0.2,
            steps: 3,
            travel_m: vec![1.0 / 3.0, 2.5],
            d_max: 2.5,
            d_sum: 2.5 + 1.0 / 3.0,
            d_imbalance: 2.5 - 1.0 / 3.0,
            d_max_at_90: if i == 0 { None } else { Some(1e-300) },
            overlap_ratio: 0.25,
            wall_s: 0.5,
            plan_ms_per_step: 1.5,
            stand_still_steps: i,
            return_steps: 2 * i,
            recovery_steps: None,
            physics: None,
        },
    }
}

#[test]
fn rows_round_trip_bit_exactly_and_torn_lines_are_dropped() {
    let dir = std::env::temp_dir().join(format!("pcdp-eval-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("results.csv");
    let _ = std::fs::remove_file(&path);
    let mut a = Appender::open(&path, 0, Columns::plain(2)).unwrap();
    a.append(&row(0)).unwrap();
    a.append(&row(1)).unwrap();
    drop(a);
    let full = std::fs::read(&path).unwrap();
    assert_eq!(full, to_csv(&[row(0), row(1)], Columns::plain(2)).unwrap());
    std::fs::write(&path, &full[..full.len() - 5]).unwrap();
    let r = read_results(&path, Columns::plain(2)).unwrap();
    assert_eq!(r.rows, vec![row(0)]);
    let mut a = Appender::open(&path, r.valid_len, Columns::plain(2)).unwrap();
    a.append(&row(1)).unwrap();
    drop(a);
    assert_eq!(std::fs::read(&path).unwrap(), full);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn physics_columns_round_trip_and_a_plain_file_is_not_read_as_physics() {
    let dir = std::env::temp_dir().join(format!("pcdp-eval-csv-ph-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("results.csv");
    let mut r = row(1);
    r.metrics.physics = Some(PhysicsMetrics {
        makespan_s: 12.25,
        driven_m: vec![1.0 / 3.0, 2.0],
        collisions: 1,
        wall_contacts: 2,
        near_misses: 3,
        blocked_hops: 4,
    });
    let physics = Columns {
        physics: true,
        ..Columns::plain(2)
    };
    std::fs::write(&path, to_csv(std::slice::from_ref(&r), physics).unwrap()).unwrap();
    assert_eq!(read_results(&path, physics).unwrap().rows, vec![r]);
    assert!(header(physics).contains(&"driven_m_1".to_string()));
    // The same file read as a plain evaluation: its header does not match.
    assert!(matches!(
        read_results(&path, Columns::plain(2)),
        Err(EvalError::BadRow { line: 1, .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn recovery_column_round_trips_last_and_a_plain_file_is_not_read_with_it() {
    let dir = std::env::temp_dir().join(format!("pcdp-eval-csv-rc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("results.csv");
    let mut r = row(1);
    r.metrics.recovery_steps = Some(17);
    let recovery = Columns {
        recovery: true,
        ..Columns::plain(2)
    };
    std::fs::write(&path, to_csv(std::slice::from_ref(&r), recovery).unwrap()).unwrap();
    assert_eq!(read_results(&path, recovery).unwrap().rows, vec![r.clone()]);
    assert_eq!(
        header(recovery).last().map(String::as_str),
        Some("recovery_steps")
    );
    assert!(matches!(
        read_results(&path, Columns::plain(2)),
        Err(EvalError::BadRow { line: 1, .. })
    ));
    std::fs::write(&path, to_csv(&[r], Columns::plain(2)).unwrap()).unwrap();
    assert!(matches!(
        read_results(&path, recovery),
        Err(EvalError::BadRow { line: 1, .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn learned_row(i: usize) -> EpisodeRow {
    EpisodeRow {
        method: "pcdp-rerank".into(),
        identity: MethodIdentity {
            spec: "pcdp/per-planner:1/joint/paper".into(),
            model_sha256: "ab".repeat(32),
        },
        ..row(i)
    }
}

#[test]
fn identity_columns_follow_the_method_and_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results.csv");
    let rows = [row(0), learned_row(1)];
    let bytes = to_csv(&rows, Columns::plain(2)).unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(text.starts_with("map,map_index,method,spec,model_sha256,agents,seed,"));
    assert!(text.contains("nearest,,,2,7,true,"));
    assert!(text.contains(&format!(
        "pcdp-rerank,pcdp/per-planner:1/joint/paper,{},2,7,",
        "ab".repeat(32)
    )));
    std::fs::write(&path, &bytes).unwrap();
    let r = read_results(&path, Columns::plain(2)).unwrap();
    assert_eq!(r.rows, rows);
    assert_eq!(r.columns, Some(Columns::plain(2)));
}

#[test]
fn a_file_older_than_the_identity_columns_reads_and_rewrites_in_its_own_format() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results.csv");
    let old = Columns {
        identity: false,
        ..Columns::plain(2)
    };
    let bytes = to_csv(&[row(0), row(1)], old).unwrap();
    assert!(String::from_utf8_lossy(&bytes).starts_with("map,map_index,method,agents,seed,"));
    std::fs::write(&path, &bytes).unwrap();
    // Read as this version reads (asking for the identity columns).
    let r = read_results(&path, Columns::plain(2)).unwrap();
    assert_eq!(r.rows, vec![row(0), row(1)]);
    assert_eq!(r.columns, Some(old));
    assert_eq!(to_csv(&r.rows, old).unwrap(), bytes);
    // Appending continues in the file's format.
    let mut a = Appender::open(&path, r.valid_len, old).unwrap();
    a.append(&row(2)).unwrap();
    drop(a);
    let r = read_results(&path, Columns::plain(2)).unwrap();
    assert_eq!(r.rows, vec![row(0), row(1), row(2)]);
    assert_eq!(r.columns, Some(old));
}

#[test]
fn a_bad_identity_is_an_error_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results.csv");
    let mut bad = learned_row(1);
    bad.identity.model_sha256 = "not-a-hash".into();
    std::fs::write(&path, to_csv(&[row(0), bad], Columns::plain(2)).unwrap()).unwrap();
    let e = read_results(&path, Columns::plain(2)).unwrap_err();
    assert!(matches!(e, EvalError::BadRow { line: 3, .. }), "{e}");
    assert!(e.to_string().contains("not-a-hash"), "{e}");
    let mut half = learned_row(1);
    half.identity.spec.clear();
    std::fs::write(&path, to_csv(&[half], Columns::plain(2)).unwrap()).unwrap();
    let e = read_results(&path, Columns::plain(2)).unwrap_err();
    assert!(e.to_string().contains("give both or neither"), "{e}");
}
