//! A row of `results.csv` names its spec and its model's hash (`spec`, `model_sha256`): a
//! resume whose rows were made with another spec or model is refused naming the file, the row
//! and both values; folders written before these columns (the committed ones under `runs/`)
//! still read, resume and table exactly as before, and keep their format.

use std::path::{Path, PathBuf};

use pcdp_eval::{
    Columns, EvalConfig, EvalError, EvalSession, MapSource, MethodIdentity, RESULTS_CSV,
    read_results, run_eval,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn learned(names: &[&str]) -> Vec<(String, pcdp_policy::ResolvedMethod)> {
    let names: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    pcdp_policy::learned::resolve_methods(&names, &repo().join("models")).unwrap()
}

/// Copies the committed folder `runs/NAME` into `dir`.
fn copy_run(name: &str, dir: &Path) -> PathBuf {
    let from = repo().join("runs").join(name);
    let to = dir.join(name);
    std::fs::create_dir_all(&to).unwrap();
    for f in ["eval.json", "results.csv", "table.md", "summary.json"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
    to
}

/// Every output file of `out` equals the committed one, but that `table.md` may have gained
/// the list of learned rows (from `eval.json`), which tables have had since after
/// `runs/rust-gen140` was committed.
fn assert_unchanged(name: &str, out: &Path) {
    let from = repo().join("runs").join(name);
    for f in ["results.csv", "summary.json", "eval.json"] {
        assert!(
            std::fs::read(from.join(f)).unwrap() == std::fs::read(out.join(f)).unwrap(),
            "{name}/{f} changed"
        );
    }
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    let table = match table.find("Learned rows (`pcdp methods`):") {
        Some(i) => {
            let end = i + table[i..].find("|\n\n").expect("the list ends") + 3;
            format!("{}{}", &table[..i], &table[end..])
        }
        None => table,
    };
    assert_eq!(
        std::fs::read_to_string(from.join("table.md")).unwrap(),
        table,
        "{name}/table.md changed"
    );
}

fn generated(count: usize, size_m: f64) -> MapSource {
    MapSource::Generated { count, size_m }
}

#[test]
fn committed_folders_without_the_identity_columns_resume_and_table_exactly_as_before() {
    let dir = tempfile::tempdir().unwrap();
    // The Rust harness's paper rows: three learned methods, their identity in eval.json only.
    let out = copy_run("rust-gen140", dir.path());
    let methods = [
        "nearest",
        "nbvp",
        "tare",
        "dare-independent",
        "dare-rerank",
        "pcdp-rerank",
    ];
    let config = EvalConfig {
        learned: learned(&methods),
        ..EvalConfig::new(
            generated(100, 140.0),
            methods.map(String::from).to_vec(),
            4,
            0,
            out.clone(),
        )
    };
    let file = read_results(&out.join(RESULTS_CSV), Columns::plain(4)).unwrap();
    assert_eq!(file.rows.len(), 600);
    assert_eq!(file.columns.map(|c| c.identity), Some(false));
    assert!(file.rows.iter().all(|r| r.identity.is_empty()));
    let s = EvalSession::open(&config).unwrap();
    assert!(s.pending().is_empty());
    let report = s.finish().unwrap();
    assert_eq!((report.ran, report.reused), (0, 600));
    assert_unchanged("rust-gen140", &out);

    // Physics columns, classical rows only.
    let out = copy_run("physics20", dir.path());
    let config = EvalConfig {
        physics: true,
        ..EvalConfig::new(
            generated(20, 140.0),
            vec!["nearest".into(), "tare".into()],
            4,
            0,
            out.clone(),
        )
    };
    let report = run_eval(&config).unwrap();
    assert_eq!((report.ran, report.reused), (0, 40));
    assert_unchanged("physics20", &out);
}

#[test]
fn an_old_folder_gains_rows_in_its_own_format() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("old");
    let config = |methods: &[&str]| {
        EvalConfig::new(
            generated(2, 40.0),
            methods.iter().map(|m| m.to_string()).collect(),
            2,
            3,
            out.clone(),
        )
    };
    run_eval(&config(&["nearest"])).unwrap();
    // As an older version wrote it: no identity columns.
    let csv = out.join(RESULTS_CSV);
    let old = Columns {
        identity: false,
        ..Columns::plain(2)
    };
    let rows = read_results(&csv, Columns::plain(2)).unwrap().rows;
    std::fs::write(&csv, pcdp_eval::csv::to_csv(&rows, old).unwrap()).unwrap();
    let report = run_eval(&config(&["nearest", "tare"])).unwrap();
    assert_eq!((report.ran, report.reused), (2, 2));
    let file = read_results(&csv, Columns::plain(2)).unwrap();
    assert_eq!(file.columns, Some(old));
    assert_eq!(file.rows.len(), 4);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("map,map_index,method,agents,"), "{text}");
}

/// Replaces field `field` (0-based) of CSV line `line` (1-based) of `path`.
fn edit_field(path: &Path, line: usize, field: usize, value: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut fields: Vec<&str> = lines[line - 1].split(',').collect();
    fields[field] = value;
    lines[line - 1] = fields.join(",");
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

#[test]
fn a_resume_whose_rows_name_another_spec_or_model_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval");
    let config = EvalConfig {
        learned: learned(&["pcdp-rerank"]),
        ..EvalConfig::new(
            generated(2, 40.0),
            vec!["nearest".into(), "pcdp-rerank".into()],
            2,
            5,
            out.clone(),
        )
    };
    let run = &config.learned[0].1;
    let spec = run.spec.to_string();
    let sha = run.model_sha256.clone();
    let s = EvalSession::open(&config).unwrap();
    for m in 0..2 {
        let map = s.load_map(m).unwrap();
        s.run_classical(map.clone(), m, 0).unwrap();
        // A learned row recorded from elsewhere (a Ray task) gets the run's identity.
        let metrics = s.episode(map, m).unwrap().metrics();
        let row = s.record(m, "pcdp-rerank", metrics).unwrap();
        assert_eq!(
            (
                row.identity.spec.as_str(),
                row.identity.model_sha256.as_str()
            ),
            (spec.as_str(), sha.as_str())
        );
    }
    s.finish().unwrap();
    let csv = out.join(RESULTS_CSV);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("map,map_index,method,spec,model_sha256,agents,"));
    assert!(text.contains("nearest,,,2,"), "{text}");
    assert!(
        text.contains(&format!("pcdp-rerank,{spec},{sha},2,")),
        "{text}"
    );
    let good = text.clone();
    assert!(EvalSession::open(&config).unwrap().pending().is_empty());

    // Line 3 is map 0's pcdp-rerank (sorted by map, method): another model.
    let other = "0".repeat(64);
    for line in [3, 5] {
        std::fs::write(&csv, &good).unwrap();
        edit_field(&csv, line, 4, &other);
        let e = EvalSession::open(&config).err().expect("refused");
        let msg = e.to_string();
        assert!(
            matches!(e, EvalError::BadRow { line: l, .. } if l == line as u64),
            "{msg}"
        );
        assert!(msg.contains(&csv.display().to_string()), "{msg}");
        assert!(msg.contains(&other) && msg.contains(&sha), "{msg}");
        assert!(msg.contains("--rerun pcdp-rerank"), "{msg}");
    }
    // Both rows another model: one version, but not this run's.
    std::fs::write(&csv, &good).unwrap();
    edit_field(&csv, 3, 4, &other);
    edit_field(&csv, 5, 4, &other);
    let msg = EvalSession::open(&config)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        msg.contains("line 3") && msg.contains("this run's pcdp-rerank is"),
        "{msg}"
    );
    // ... and --rerun drops them.
    let rerun = EvalConfig {
        rerun: vec!["pcdp-rerank".into()],
        ..config.clone()
    };
    assert_eq!(EvalSession::open(&rerun).unwrap().pending().len(), 2);

    // Another spec.
    std::fs::write(&csv, &good).unwrap();
    edit_field(&csv, 3, 3, "pcdp/per-planner:2/joint/paper");
    let msg = EvalSession::open(&config)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        msg.contains("pcdp/per-planner:2/joint/paper") && msg.contains(&spec),
        "{msg}"
    );
    // A classical row that names a model.
    std::fs::write(&csv, &good).unwrap();
    edit_field(&csv, 2, 3, &spec);
    edit_field(&csv, 2, 4, &sha);
    let msg = EvalSession::open(&config)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        msg.contains("line 2") && msg.contains("no spec and no model hash"),
        "{msg}"
    );
}

#[test]
fn an_external_method_keeps_one_identity_per_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval");
    let config = EvalConfig {
        external_methods: vec!["policy".into()],
        ..EvalConfig::new(
            generated(3, 40.0),
            vec!["nearest".into(), "policy".into()],
            2,
            5,
            out.clone(),
        )
    };
    let a = MethodIdentity {
        spec: "my-policy/v1".into(),
        model_sha256: "a".repeat(64),
    };
    let b = MethodIdentity {
        model_sha256: "b".repeat(64),
        ..a.clone()
    };
    let s = EvalSession::open(&config).unwrap();
    let metrics = |s: &EvalSession, m| s.episode(s.load_map(m).unwrap(), m).unwrap().metrics();
    // None given (as callers did before): an empty identity, as before.
    let none = s.record(0, "nearest", metrics(&s, 0)).unwrap();
    assert!(none.identity.is_empty());
    s.record_as(0, "policy", metrics(&s, 0), Some(a.clone()))
        .unwrap();
    let e = s
        .record_as(1, "policy", metrics(&s, 1), Some(b.clone()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&a.model_sha256) && e.contains(&b.model_sha256),
        "{e}"
    );
    // A classical planner has no model; a bad hash is refused.
    let e = s
        .record_as(1, "nearest", metrics(&s, 1), Some(a.clone()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("this run's nearest is no spec"), "{e}");
    let bad = MethodIdentity {
        model_sha256: "xyz".into(),
        ..a.clone()
    };
    assert!(s.record_as(1, "policy", metrics(&s, 1), Some(bad)).is_err());
    drop(s);
    // Resumed: the folder's identity of `policy` is a's.
    let s = EvalSession::open(&config).unwrap();
    let e = s
        .record_as(1, "policy", metrics(&s, 1), Some(b))
        .unwrap_err()
        .to_string();
    assert!(e.contains("results.csv, line 3,"), "{e}");
    s.record_as(1, "policy", metrics(&s, 1), Some(a.clone()))
        .unwrap();
    let e = s
        .record(2, "policy", metrics(&s, 2))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no spec and no model hash"), "{e}");
    s.finish().unwrap();
}
