//! `pcdp eval`: determinism across thread counts, resuming, bad arguments, folder order.

use std::path::{Path, PathBuf};
use std::process::Command;

use pcdp_eval::{
    Columns, EvalConfig, EvalError, EvalReport, MapSource, RESULTS_CSV, TABLE_MD, TIMING_HEADING,
    episode_seed, read_results, run_eval,
};
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_sim::planners::PLANNER_NAMES;

const SEED: u64 = 11;

/// A fresh folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("eval")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The baselines registered so far (nearest always).
fn methods() -> Vec<String> {
    ["nearest", "nbvp", "tare", "ground_truth"]
        .into_iter()
        .filter(|m| PLANNER_NAMES.contains(m))
        .map(String::from)
        .collect()
}

fn config(out: &Path, maps: usize, threads: Option<usize>) -> EvalConfig {
    EvalConfig {
        threads,
        ..EvalConfig::new(
            MapSource::Generated {
                count: maps,
                size_m: 50.0,
            },
            methods(),
            2,
            SEED,
            out.to_path_buf(),
        )
    }
}

/// `table.md` without its timing section.
fn table_without_timing(out: &Path) -> String {
    let t = std::fs::read_to_string(out.join(TABLE_MD)).unwrap();
    t.split(TIMING_HEADING).next().unwrap().to_string()
}

fn csv_without_timing(out: &Path) -> Vec<pcdp_eval::EpisodeRow> {
    let r = read_results(&out.join(RESULTS_CSV), Columns::plain(2)).unwrap();
    r.rows.iter().map(|r| r.without_timing()).collect()
}

fn no_timing(report: &EvalReport) -> Vec<pcdp_eval::EpisodeRow> {
    report.rows.iter().map(|r| r.without_timing()).collect()
}

#[test]
fn results_are_identical_with_one_and_two_threads() {
    let (a, b) = (scratch("threads1"), scratch("threads2"));
    let ra = run_eval(&config(&a, 4, Some(1))).unwrap();
    let rb = run_eval(&config(&b, 4, Some(2))).unwrap();
    assert_eq!(ra.rows.len(), 4 * methods().len());
    assert_eq!(no_timing(&ra), no_timing(&rb));
    assert_eq!(csv_without_timing(&a), csv_without_timing(&b));
    assert_eq!(table_without_timing(&a), table_without_timing(&b));
    // Every method ran on the same maps with the same episode seed.
    for r in &ra.rows {
        assert_eq!(r.seed, episode_seed(SEED, r.map_index));
        assert_eq!(r.map, format!("gen50m_{}", SEED + r.map_index as u64));
    }
}

#[test]
fn interrupted_eval_resumes_without_redoing_finished_episodes() {
    let (full, cut) = (scratch("resume_full"), scratch("resume_cut"));
    run_eval(&config(&full, 3, Some(2))).unwrap();
    let total = 3 * methods().len();
    run_eval(&config(&cut, 3, Some(2))).unwrap();

    // As if killed while writing the fourth line: header, two rows and half of a third.
    let csv = cut.join(RESULTS_CSV);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let kept = &lines[1..3];
    let torn = &lines[3][..lines[3].len() / 2];
    std::fs::write(
        &csv,
        format!("{}\n{}\n{}\n{torn}", lines[0], kept[0], kept[1]),
    )
    .unwrap();
    std::fs::remove_file(cut.join(TABLE_MD)).unwrap();

    let resumed = run_eval(&config(&cut, 3, Some(2))).unwrap();
    assert_eq!(resumed.reused, 2);
    assert_eq!(resumed.ran, total - 2);
    let after = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(after.lines().count(), 1 + total);
    for line in kept {
        // Kept verbatim, timings included: not run again.
        assert!(after.lines().any(|l| l == *line), "{line} was redone");
    }
    assert_eq!(table_without_timing(&cut), table_without_timing(&full));
    assert_eq!(csv_without_timing(&cut), csv_without_timing(&full));

    // A finished evaluation re-run does nothing and keeps its results.
    let again = run_eval(&config(&cut, 3, Some(1))).unwrap();
    assert_eq!((again.ran, again.reused), (0, total));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), after);
}

#[test]
fn added_method_reuses_the_finished_ones() {
    if methods().len() < 2 {
        return;
    }
    let out = scratch("add_method");
    let mut first = config(&out, 2, Some(2));
    first.methods.truncate(1);
    run_eval(&first).unwrap();
    let all = run_eval(&config(&out, 2, Some(2))).unwrap();
    assert_eq!((all.reused, all.ran), (2, 2 * (methods().len() - 1)));
}

#[test]
fn rerun_drops_only_its_methods_rows_and_keeps_the_old_csv() {
    let out = scratch("rerun");
    let first = run_eval(&config(&out, 2, Some(2))).unwrap();
    let before = std::fs::read(out.join(RESULTS_CSV)).unwrap();
    // A name outside --methods is refused before anything is touched.
    let bad = EvalConfig {
        rerun: vec!["nearest".into(), "not_a_method".into()],
        ..config(&out, 2, Some(2))
    };
    assert!(matches!(run_eval(&bad), Err(EvalError::RerunNotInMethods(m)) if m == "not_a_method"));
    assert_eq!(std::fs::read(out.join(RESULTS_CSV)).unwrap(), before);
    assert!(!out.join("results.rerun-1.csv").exists());
    let again = run_eval(&EvalConfig {
        rerun: vec!["nearest".into()],
        ..config(&out, 2, Some(2))
    })
    .unwrap();
    // Nearest ran again on both maps, the rest was kept; the same seeds give the same rows.
    assert_eq!((again.ran, again.reused), (2, 2 * (methods().len() - 1)));
    assert_eq!(no_timing(&again), no_timing(&first));
    assert_eq!(
        std::fs::read(out.join("results.rerun-1.csv")).unwrap(),
        before
    );
    // A second re-run keeps the CSV under the next free name.
    run_eval(&EvalConfig {
        rerun: vec!["nearest".into()],
        ..config(&out, 2, Some(2))
    })
    .unwrap();
    assert!(out.join("results.rerun-2.csv").exists());
}

#[test]
fn the_table_lists_every_method_of_the_folder_in_its_order() {
    let all = methods();
    if all.len() < 3 {
        return;
    }
    let out = scratch("table_methods");
    run_eval(&config(&out, 2, Some(2))).unwrap();
    let names = |r: &EvalReport| -> Vec<String> {
        r.summary.methods.iter().map(|m| m.method.clone()).collect()
    };
    // A run of one method keeps the other rows in the table, in the folder's order.
    let mut one = config(&out, 2, Some(2));
    one.methods = vec![all[1].clone()];
    let r = run_eval(&one).unwrap();
    assert_eq!((r.ran, names(&r)), (0, all.clone()));
    let table = std::fs::read_to_string(out.join(TABLE_MD)).unwrap();
    assert!(all.iter().all(|m| table.contains(&format!("| {m}"))));
    // Naming every method reorders the table.
    let mut reversed = config(&out, 2, Some(2));
    reversed.methods.reverse();
    let r = run_eval(&reversed).unwrap();
    assert_eq!(names(&r), all.iter().rev().cloned().collect::<Vec<_>>());
    // A new method goes after the folder's earlier order.
    let mut first_two = config(&out, 2, Some(2));
    first_two.methods = all[..2].to_vec();
    let fresh = scratch("table_methods_new");
    let mut start = config(&fresh, 2, Some(2));
    start.methods = vec![all[2].clone(), all[0].clone()];
    run_eval(&start).unwrap();
    first_two.out = fresh.clone();
    let r = run_eval(&first_two).unwrap();
    assert_eq!(
        names(&r),
        vec![all[2].clone(), all[0].clone(), all[1].clone()]
    );
}

#[test]
fn results_of_other_arguments_are_refused() {
    let out = scratch("mismatch");
    run_eval(&config(&out, 2, Some(2))).unwrap();
    let mismatch = |c: EvalConfig, what: &str| match run_eval(&c) {
        Err(EvalError::ConfigMismatch { what: w, .. }) => assert!(w.contains(what), "{w}"),
        other => panic!("expected a mismatch on {what}, got {other:?}"),
    };
    let mut c = config(&out, 2, None);
    c.agents = 1;
    mismatch(c, "agents");
    let mut c = config(&out, 2, None);
    c.seed += 1;
    mismatch(c, "seed");
    mismatch(config(&out, 3, None), "maps");
    let mut c = config(&out, 2, None);
    c.max_steps = Some(5);
    mismatch(c, "max steps");

    std::fs::remove_file(out.join("eval.json")).unwrap();
    assert!(matches!(
        run_eval(&config(&out, 2, None)),
        Err(EvalError::MissingManifest { .. })
    ));
}

#[test]
fn bad_arguments_give_errors() {
    let out = scratch("bad_args");
    let err = |f: fn(&mut EvalConfig)| {
        let mut c = config(&out, 2, None);
        f(&mut c);
        run_eval(&c).unwrap_err()
    };
    let e = err(|c| c.methods = vec!["nearest".into(), "no_such".into()]);
    assert!(matches!(e, EvalError::UnknownMethod { .. }));
    assert!(e.to_string().contains("known: nearest"), "{e}");
    assert!(matches!(
        err(|c| c.methods.clear()),
        EvalError::NoMethods { .. }
    ));
    assert!(matches!(
        err(|c| c.methods = vec!["nearest".into(); 2]),
        EvalError::DuplicateMethod(_)
    ));
    assert!(matches!(err(|c| c.agents = 0), EvalError::NoAgents));
    assert!(matches!(
        err(|c| c.threads = Some(0)),
        EvalError::ZeroThreads
    ));
    assert!(matches!(
        err(|c| c.maps = MapSource::Generated {
            count: 0,
            size_m: 50.0
        }),
        EvalError::NoGeneratedMaps
    ));
    assert!(matches!(
        err(|c| c.maps = MapSource::Generated {
            count: 1,
            size_m: 52.0
        }),
        EvalError::Generator(_)
    ));
    let e = err(|c| c.agents = 100_000);
    assert!(
        matches!(
            e,
            EvalError::Episode {
                source: pcdp_sim::EpisodeError::TooManyAgents { .. },
                ..
            }
        ),
        "{e:?}"
    );
    // Nothing was written for the failed runs.
    assert!(!out.join(RESULTS_CSV).exists());

    let folder = |maps: &Path| {
        let mut c = config(&out, 1, None);
        c.maps = MapSource::Folder(maps.to_path_buf());
        run_eval(&c).unwrap_err()
    };
    let empty = scratch("bad_args_empty");
    assert!(matches!(folder(&empty), EvalError::NoPngMaps(_)));
    std::fs::write(empty.join("notes.txt"), "no maps").unwrap();
    assert!(matches!(folder(&empty), EvalError::NoPngMaps(_)));
    assert!(matches!(
        folder(&empty.join("missing")),
        EvalError::MapFolder { .. }
    ));
    assert!(matches!(
        folder(&empty.join("notes.txt")),
        EvalError::NotAFolder(_)
    ));
    std::fs::write(empty.join("broken.png"), "not a png").unwrap();
    assert!(matches!(folder(&empty), EvalError::Map(_)));
}

#[test]
fn folder_maps_run_in_string_sorted_order() {
    let maps = scratch("sorted_maps");
    // Generator seeds SEED, SEED+1, SEED+2 under names whose string order is 1, 10, 2.
    let params = GeneratorParams::for_size(50.0).unwrap();
    for (k, name) in ["1.png", "10.png", "2.png"].iter().enumerate() {
        let map = generate(&params, SEED + k as u64).unwrap();
        map.write(&maps.join(name)).unwrap();
    }
    let out = scratch("sorted_out");
    let mut c = config(&out, 1, Some(2));
    c.maps = MapSource::Folder(maps.clone());
    let from_folder = run_eval(&c).unwrap();
    let names: Vec<_> = from_folder
        .rows
        .iter()
        .map(|r| (r.map_index, r.map.as_str()))
        .collect();
    let expected: Vec<_> = [(0, "1.png"), (1, "10.png"), (2, "2.png")]
        .iter()
        .flat_map(|&p| std::iter::repeat_n(p, methods().len()))
        .collect();
    assert_eq!(names, expected);
    // The same maps generated in place give the same episodes.
    let generated = run_eval(&config(&scratch("sorted_gen"), 3, Some(2))).unwrap();
    let metrics = |r: &EvalReport| {
        r.rows
            .iter()
            .map(|r| r.without_timing().metrics)
            .collect::<Vec<_>>()
    };
    assert_eq!(metrics(&from_folder), metrics(&generated));

    // A changed map file is detected on resume.
    let map = generate(&params, SEED + 7).unwrap();
    map.write(&maps.join("2.png")).unwrap();
    assert!(matches!(
        run_eval(&c),
        Err(EvalError::ConfigMismatch { .. })
    ));
}

#[test]
fn command_line_rejects_bad_arguments() {
    let out = scratch("cli");
    let pcdp = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_pcdp"))
            .arg("eval")
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    // One generated 50 m map and nearest, with `extra` arguments.
    let on_one_map = |extra: &[&str]| {
        let mut args = vec!["--generate", "1", "--size-m", "50", "--methods", "nearest"];
        args.extend_from_slice(extra);
        pcdp(&args)
    };
    let (code, err) = pcdp(&["--methods", "nearest"]);
    assert_ne!(code, Some(0));
    assert!(
        err.contains("--maps") && err.contains("--generate"),
        "{err}"
    );
    let (code, err) = on_one_map(&["--methods", "nope"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("unknown method \"nope\"") && err.contains("nearest"),
        "{err}"
    );
    let (code, err) = on_one_map(&["--agents", "0"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("at least 1 agent"), "{err}");
    let (code, err) = pcdp(&["--maps", "/nonexistent/maps", "--methods", "nearest"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("/nonexistent/maps"), "{err}");
    let (code, _) = on_one_map(&["--agents", "1", "--quiet"]);
    assert_eq!(code, Some(0));
    let (code, err) = on_one_map(&["--agents", "1", "--quiet", "--rerun", "tare"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("--rerun \"tare\": not one of --methods"),
        "{err}"
    );
    let (code, _) = on_one_map(&["--agents", "1", "--quiet", "--rerun", "nearest"]);
    assert_eq!(code, Some(0));
    assert!(out.join("results.rerun-1.csv").exists());
}

#[test]
fn a_session_records_external_methods_beside_classical_ones_and_resumes() {
    use pcdp_eval::EvalSession;
    let dir = scratch("session");
    let mut config = config(&dir, 2, Some(1));
    config.methods = vec!["nearest".into(), "policy".into()];
    config.external_methods = vec!["policy".into()];
    // Not as a classical evaluation.
    assert!(matches!(
        pcdp_eval::run_eval(&config),
        Err(EvalError::ExternalMethod(_))
    ));
    let s = EvalSession::open(&config).unwrap();
    assert_eq!(s.pending().len(), 4);
    let map = s.load_map(0).unwrap();
    s.run_classical(map.clone(), 0, 0).unwrap();
    // The caller's episode: same map, start and seed as the session's.
    let metrics = s.episode(map, 0).unwrap().metrics();
    s.record(0, "policy", metrics.clone()).unwrap();
    assert!(
        s.record(0, "policy", metrics.clone()).is_err(),
        "recorded twice"
    );
    assert!(
        s.record(0, "other", metrics.clone()).is_err(),
        "not a method"
    );
    assert!(s.record(9, "policy", metrics).is_err(), "no such map");
    drop(s);
    // Resumed: only map 1 is left.
    let s = EvalSession::open(&config).unwrap();
    assert_eq!(s.pending(), vec![(1, 0), (1, 1)]);
    let report = s.finish().unwrap();
    assert_eq!(report.rows.len(), 2);
    let table = std::fs::read_to_string(dir.join("table.md")).unwrap();
    assert!(table.contains("| policy |") && table.contains("Stand-still rate"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn physics_evaluations_add_their_columns_resume_and_refuse_a_plain_rerun() {
    let out = scratch("physics");
    let physics = |threads| EvalConfig {
        physics: true,
        methods: vec!["nearest".into()],
        ..config(&out, 2, threads)
    };
    let first = run_eval(&physics(Some(2))).unwrap();
    assert_eq!(first.rows.len(), 2);
    for r in &first.rows {
        let p = r.metrics.physics.as_ref().expect("physics metrics");
        assert!(p.makespan_s > 0.0 && p.driven_m.len() == 2);
    }
    let rows = read_results(
        &out.join(RESULTS_CSV),
        Columns {
            physics: true,
            ..Columns::plain(2)
        },
    )
    .unwrap()
    .rows;
    assert_eq!(
        no_timing(&first),
        rows.iter().map(|r| r.without_timing()).collect::<Vec<_>>()
    );
    let table = std::fs::read_to_string(out.join(TABLE_MD)).unwrap();
    assert!(table.contains("## Physics") && table.contains("every hop under physics"));
    // Resumed: nothing left to run, the same rows (physics is deterministic across threads).
    let again = run_eval(&physics(Some(1))).unwrap();
    assert_eq!(again.ran, 0);
    assert_eq!(no_timing(&again), no_timing(&first));
    // The same folder without --physics is another evaluation.
    let plain = EvalConfig {
        methods: vec!["nearest".into()],
        ..config(&out, 2, Some(1))
    };
    let err = run_eval(&plain).unwrap_err().to_string();
    assert!(err.contains("physics"), "{err}");
}
