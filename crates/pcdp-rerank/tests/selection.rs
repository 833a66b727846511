//! Cross-checks of the selectors: branch and bound against exhaustive,
//! determinism across thread counts, anytime gaps, the Python reference.

use pcdp_rerank::bench_support::{instance_to_json, synthetic_instance};
use pcdp_rerank::{
    AnytimeConfig, Candidate, Footprint, OverlapTable, RerankError, Selector, Weights, anytime,
    branch_and_bound, exhaustive, independent, select, select_team,
};
use proptest::prelude::*;

/// Random group: 2-5 agents, 1-8 candidates each, cells from a small 6x6 patch
/// (many overlaps), integer travel (many ties), optional integer gain.
/// Raw candidate: cells, integer travel, integer gain.
type RawCandidate = (Vec<(i32, i32)>, u8, u8);

fn group_strategy() -> impl Strategy<Value = Vec<Vec<RawCandidate>>> {
    let cand = (
        prop::collection::vec((0..6_i32, 0..6_i32), 0..10),
        0..5_u8,
        0..3_u8,
    );
    prop::collection::vec(prop::collection::vec(cand, 1..=8), 2..=5)
}

fn build(raw: &[Vec<RawCandidate>], with_gain: bool) -> Vec<Vec<Candidate>> {
    raw.iter()
        .map(|agent| {
            agent
                .iter()
                .map(|(cells, travel, gain)| {
                    let c = Candidate::new(cells.iter().copied(), f64::from(*travel)).unwrap();
                    if with_gain {
                        c.with_gain(f64::from(*gain)).unwrap()
                    } else {
                        c
                    }
                })
                .collect()
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn branch_and_bound_equals_exhaustive(raw in group_strategy(), gain in any::<bool>(),
                                          overlap_w in 0..3_u8) {
        let cands = build(&raw, gain);
        let w = Weights {
            overlap: f64::from(overlap_w) * 0.5,
            gain: if gain { 0.1 } else { 0.0 },
            ..Weights::default()
        };
        let t = OverlapTable::new(&cands, &w).unwrap();
        let ex = exhaustive(&t).unwrap();
        let bb = branch_and_bound(&t);
        prop_assert_eq!(&bb.choice, &ex.choice);
        prop_assert_eq!(bb.score.to_bits(), ex.score.to_bits());
        prop_assert_eq!(t.score(&ex.choice).to_bits(), ex.score.to_bits());
        // anytime never beats the optimum, and its gap is exact
        let any = anytime(&t, &AnytimeConfig { restarts: 8, ..AnytimeConfig::default() },
                          Some(ex.score));
        prop_assert!(any.gap.unwrap() >= 0.0);
        prop_assert_eq!(any.gap.unwrap(), any.score - ex.score);
        prop_assert!(independent(&t).score >= ex.score);
    }
}

#[test]
fn branch_and_bound_equals_exhaustive_on_lattice_walks() {
    for seed in 0..40 {
        let agents = 2 + (seed % 4) as usize;
        let inst = synthetic_instance(agents, 6, seed);
        for w in [
            Weights::default(),
            Weights {
                conflict: 0.7,
                conflict_distance: 4.0,
                ..Weights::default()
            },
        ] {
            let t = OverlapTable::new(&inst.candidates, &w).unwrap();
            let ex = exhaustive(&t).unwrap();
            let bb = branch_and_bound(&t);
            assert_eq!(bb.choice, ex.choice, "seed {seed}");
            assert_eq!(bb.score.to_bits(), ex.score.to_bits(), "seed {seed}");
        }
    }
}

#[test]
fn deterministic_across_thread_counts() {
    // 6 agents x 8 candidates = 262144 combinations, many chunks; also a
    // tie-heavy variant where all travel costs are equal.
    let inst = synthetic_instance(6, 8, 3);
    let flat: Vec<Vec<Candidate>> = inst
        .candidates
        .iter()
        .map(|l| {
            l.iter()
                .map(|c| Candidate::new(c.cells().iter().copied(), 10.0).unwrap())
                .collect()
        })
        .collect();
    for cands in [&inst.candidates, &flat] {
        let t = OverlapTable::new(cands, &Weights::default()).unwrap();
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| exhaustive(&t).unwrap())
        };
        let one = run(1);
        let two = run(2);
        let four = run(4);
        assert_eq!(one.choice, two.choice);
        assert_eq!(one.choice, four.choice);
        assert_eq!(one.score.to_bits(), two.score.to_bits());
        assert_eq!(one.score.to_bits(), four.score.to_bits());
        let bb = branch_and_bound(&t);
        assert_eq!(bb.choice, one.choice);
        assert_eq!(bb.score.to_bits(), one.score.to_bits());
    }
}

#[test]
fn anytime_finds_small_optima_with_zero_gap() {
    let mut zero = 0;
    for seed in 0..20 {
        let inst = synthetic_instance(4, 6, 100 + seed);
        let t = OverlapTable::new(&inst.candidates, &Weights::default()).unwrap();
        let opt = branch_and_bound(&t);
        let any = anytime(&t, &AnytimeConfig::default(), Some(opt.score));
        let gap = any.gap.unwrap();
        assert!(gap >= 0.0);
        if any.choice == opt.choice {
            assert_eq!(gap, 0.0);
            zero += 1;
        }
    }
    assert!(zero >= 15, "anytime found only {zero}/20 optima");
}

#[test]
fn anytime_is_seed_deterministic_on_large_groups() {
    let inst = synthetic_instance(16, 8, 5);
    let t = OverlapTable::new(&inst.candidates, &Weights::default()).unwrap();
    let cfg = AnytimeConfig {
        seed: 9,
        ..AnytimeConfig::default()
    };
    let a = anytime(&t, &cfg, None);
    let b = anytime(&t, &cfg, None);
    assert_eq!(a, b);
    assert_eq!(a.gap, None);
    assert!(a.score <= independent(&t).score);
    assert_eq!(t.score(&a.choice), a.score);
}

#[test]
fn team_selection_reports_gaps_and_assembles_choice() {
    let inst = synthetic_instance(5, 5, 11);
    let mut positions = inst.positions.clone();
    positions[4] = [1000.0, 1000.0]; // isolated agent
    let w = Weights::default();
    let exact = select_team(
        &positions,
        25.0,
        &inst.candidates,
        &w,
        &Selector::Exhaustive,
    )
    .unwrap();
    assert_eq!(exact.groups.len(), 2);
    let bnb = select_team(
        &positions,
        25.0,
        &inst.candidates,
        &w,
        &Selector::BranchAndBound,
    )
    .unwrap();
    assert_eq!(exact, bnb);
    let any = select_team(
        &positions,
        25.0,
        &inst.candidates,
        &w,
        &Selector::Anytime(AnytimeConfig::default()),
    )
    .unwrap();
    assert!(any.groups.iter().all(|g| g.gap.is_some_and(|x| x >= 0.0)));
    let ind = select_team(
        &positions,
        25.0,
        &inst.candidates,
        &w,
        &Selector::Independent,
    )
    .unwrap();
    assert!(ind.score >= exact.score);
    // the isolated agent is independent in every selector
    assert_eq!(ind.choice[4], exact.choice[4]);
}

#[test]
fn degenerate_inputs() {
    let w = Weights::default();
    // one agent, one candidate, empty cells
    let one = vec![vec![Candidate::new([], 0.0).unwrap()]];
    let t = OverlapTable::new(&one, &w).unwrap();
    for s in [
        independent(&t),
        exhaustive(&t).unwrap(),
        branch_and_bound(&t),
    ] {
        assert_eq!(s.choice, vec![0]);
        assert_eq!(s.score, 0.0);
        assert_eq!(s.gap, Some(0.0));
    }
    // K = 32 for 3 agents
    let inst = synthetic_instance(3, 32, 1);
    let t = OverlapTable::new(&inst.candidates, &w).unwrap();
    assert_eq!(branch_and_bound(&t), exhaustive(&t).unwrap());
    // invalid inputs
    let groups = vec![vec![0, 1]];
    let cands = vec![vec![Candidate::new([], 1.0).unwrap()], vec![]];
    assert_eq!(
        select(&groups, &cands, &w, &Selector::Exhaustive).unwrap_err(),
        RerankError::NoCandidates { agent: 1 }
    );
    let cands = vec![vec![Candidate::new([], 1.0).unwrap()]; 2];
    assert_eq!(
        select(&[vec![0]], &cands, &w, &Selector::Exhaustive).unwrap_err(),
        RerankError::MissingAgent { agent: 1 }
    );
    assert_eq!(
        select(&[vec![0, 1, 1]], &cands, &w, &Selector::Exhaustive).unwrap_err(),
        RerankError::DuplicateAgent { agent: 1 }
    );
    assert_eq!(
        select(&[vec![0, 2]], &cands, &w, &Selector::Exhaustive).unwrap_err(),
        RerankError::AgentOutOfRange {
            agent: 2,
            agents: 2
        }
    );
    assert_eq!(
        select(&[vec![0, 1], vec![]], &cands, &w, &Selector::Exhaustive).unwrap_err(),
        RerankError::EmptyGroup { group: 1 }
    );
    assert!(matches!(
        select_team(&[[0.0, 0.0]; 2], -3.0, &cands, &w, &Selector::Independent),
        Err(RerankError::InvalidRadius { radius }) if radius == -3.0
    ));
    let bad = Weights { travel: -0.1, ..w };
    assert!(matches!(
        select(&[vec![0, 1]], &cands, &bad, &Selector::Exhaustive),
        Err(RerankError::InvalidWeight { name: "travel", .. })
    ));
    assert!(Candidate::new([], f64::NAN).is_err());
    // too many combinations for exhaustive: 16 agents x 8
    let inst = synthetic_instance(16, 8, 2);
    let t = OverlapTable::new(&inst.candidates, &w).unwrap();
    assert!(matches!(
        exhaustive(&t),
        Err(RerankError::TooManyCombinations { agents: 16, .. })
    ));
}

#[test]
fn corridor_and_sensed_candidates_select() {
    let w = Weights::default();
    let mk = |start, fp| {
        vec![
            Candidate::from_path(start, &[(20, 0), (0, 20)], 0.4, fp).unwrap(),
            Candidate::from_path(start, &[(-20, 0), (0, -20)], 0.4, fp).unwrap(),
        ]
    };
    let fp = Footprint::Corridor {
        half_width_cells: 2,
    };
    let cands = vec![mk((0, 0), fp), mk((10, 0), fp)];
    let t = OverlapTable::new(&cands, &w).unwrap();
    let s = exhaustive(&t).unwrap();
    // heading apart avoids overlap: agent 0 goes -x, agent 1 goes +x
    assert_eq!(s.choice, vec![1, 0]);
    let sensed = vec![
        vec![Candidate::from_path_sensed((0, 0), &[(10, 0)], 0.4, [(1, 1), (2, 2)]).unwrap()],
        vec![Candidate::from_path_sensed((5, 5), &[(10, 0)], 0.4, [(2, 2)]).unwrap()],
    ];
    let t = OverlapTable::new(&sensed, &w).unwrap();
    assert_eq!(t.overlap(0, 0, 1, 0), 1);
}

#[test]
fn plain_python_reference_agrees() {
    let python = std::process::Command::new("python3")
        .arg("--version")
        .output();
    if !python.is_ok_and(|o| o.status.success()) {
        eprintln!("python3 not on PATH, skipping");
        return;
    }
    let inst = synthetic_instance(3, 5, 21);
    let t = OverlapTable::new(&inst.candidates, &Weights::default()).unwrap();
    let ex = exhaustive(&t).unwrap();
    let path = std::env::temp_dir().join(format!("pcdp_rerank_{}.json", std::process::id()));
    std::fs::write(&path, instance_to_json(&inst.candidates)).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/plain_rerank.py");
    let out = std::process::Command::new("python3")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let best = text
        .split("\"best\": [")
        .nth(1)
        .and_then(|s| s.split(']').next())
        .unwrap_or_else(|| panic!("unexpected output {text}"));
    let best: Vec<usize> = best.split(',').map(|x| x.trim().parse().unwrap()).collect();
    let score: f64 = text
        .split("\"score\": ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(best, ex.choice, "python: {text}");
    assert!((score - ex.score).abs() < 1e-9);
}
