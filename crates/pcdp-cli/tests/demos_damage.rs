//! Hostile and damaged demonstration files: counts that claim more than the file holds,
//! damaged finished files, foreign MCAP files and episode index collisions are errors naming
//! the file (and the byte offset), never an abort; `.partial` files and `--skip-damaged` read
//! up to the damage.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::pcdp_output as pcdp;

use pcdp_demos::schema::StepObservation;
use pcdp_demos::writer::{DemoWriter, EncodedEpisode};
use pcdp_demos::{
    Dataset, DemoError, Detail, EpisodeHeader, EpisodeRecord, Filter, MapRef, OnDamage, StepRecord,
    read_file, read_file_with,
};

fn header(index: u64, agents: usize, steps: u32) -> EpisodeHeader {
    EpisodeHeader {
        index,
        seed: 1000 + index,
        map: MapRef::Generated {
            seed: index,
            size_m: 40.0,
        },
        planner: 0,
        start_cells: vec![[3, 4]; agents],
        step_limit: 128,
        success: true,
        steps,
        explored_rate: 0.5,
        travel_m: vec![1.5; agents],
    }
}

fn episode(index: u64, steps: u32, seed: u64) -> EpisodeRecord {
    EpisodeRecord {
        header: EpisodeHeader {
            seed,
            ..header(index, 1, steps)
        },
        steps: (0..steps)
            .map(|t| StepRecord {
                episode: index,
                t,
                agent: 0,
                planner: 0,
                action: [1, -1],
                plan: None,
                cell: [t as i32 + seed as i32, 2],
                nodes: 3,
                observation: Some(StepObservation {
                    features: vec![[0.5, t as f32, 0.0, 1.0, seed as f32]; 3],
                    edges: vec![[0, 0], [0, 1], [1, 1], [2, 2]],
                    current: 1,
                }),
            })
            .collect(),
    }
}

fn write(dir: &Path, prefix: &str, episodes: &[EpisodeRecord]) -> PathBuf {
    let mut w = DemoWriter::new(dir, prefix, u64::MAX, BTreeMap::new()).unwrap();
    for e in episodes {
        w.write(&EncodedEpisode::new(e.header.clone(), &e.steps))
            .unwrap();
    }
    let mut files = w.finish().unwrap();
    assert_eq!(files.len(), 1);
    files.remove(0)
}

/// The top-level MCAP records of `bytes` as (offset, opcode, body length).
fn records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((at, bytes[at], len));
        if bytes[at] == 0x02 {
            break;
        }
        at += 9 + len;
    }
    out
}

fn chunks(bytes: &[u8]) -> Vec<(usize, usize)> {
    records(bytes)
        .into_iter()
        .filter(|r| r.1 == 0x06)
        .map(|r| (r.0, r.2))
        .collect()
}

fn assert_clean_failure(out: &std::process::Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{n:?} not in {stderr}");
    }
}

#[test]
fn an_episode_claiming_2_pow_40_step_messages_is_an_error_not_an_abort() {
    let dir = tempfile::tempdir().unwrap();
    // 256 agents x (2^32 - 1) steps: about 2^40 step messages, none in the file.
    let claim = header(0, 256, u32::MAX);
    let path = write(
        dir.path(),
        "claim",
        &[EpisodeRecord {
            header: claim,
            steps: Vec::new(),
        }],
    );
    let e = read_file(&path, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains(&path.display().to_string()) && text.contains("claims"),
        "{text}"
    );
    let out = pcdp(&["demos", "stats", dir.path().to_str().unwrap()]);
    assert_clean_failure(&out, &["claim-part0000.mcap", "claims", "256 agents"]);
    let out = pcdp(&["demos", "windows", dir.path().to_str().unwrap()]);
    assert_clean_failure(&out, &["claim-part0000.mcap", "claims"]);
}

#[test]
fn an_agent_count_longer_than_its_record_is_an_error() {
    let mut bytes = Vec::new();
    header(0, 1, 3).encode(&mut bytes);
    // index, seed, map kind 1, generator seed, size: the agent count follows the planner byte.
    let at = 8 + 8 + 1 + 8 + 4 + 1;
    bytes[at..at + 2].copy_from_slice(&u16::MAX.to_le_bytes());
    let e = EpisodeHeader::decode(&bytes).unwrap_err();
    assert!(e.contains("65535 agents"), "{e}");
}

#[test]
fn chunk_and_record_lengths_beyond_the_file_are_damage_with_the_offset() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "len", &[episode(0, 2, 1), episode(1, 2, 1)]);
    let bytes = std::fs::read(&path).unwrap();
    // The first chunk holds the schemas and channels, one chunk per episode follows.
    let (chunk, _) = *chunks(&bytes).last().unwrap();
    // The chunk's uncompressed size (after two u64 times) claims 2^40 bytes.
    let mut big = bytes.clone();
    big[chunk + 9 + 16..chunk + 9 + 24].copy_from_slice(&(1u64 << 40).to_le_bytes());
    std::fs::write(&path, &big).unwrap();
    let e = read_file(&path, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    assert!(
        matches!(&e, DemoError::Damaged { offset, .. } if *offset == chunk as u64),
        "{e}"
    );
    assert!(e.to_string().contains("claims 1099511627776"), "{e}");
    // A top-level record length past the end of the file.
    let mut long = bytes.clone();
    long[chunk + 1..chunk + 9].copy_from_slice(&(1u64 << 40).to_le_bytes());
    std::fs::write(&path, &long).unwrap();
    let e = read_file(&path, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    assert!(
        e.to_string().contains(&format!("damaged at byte {chunk}")),
        "{e}"
    );
    // Skipping keeps the episode before the damage.
    let mut got = Vec::new();
    let r = read_file_with(
        &path,
        Detail::Full,
        &Filter::default(),
        OnDamage::Skip,
        |e| got.push(e),
    )
    .unwrap();
    assert_eq!(got, vec![episode(0, 2, 1)]);
    assert_eq!(r.skipped_bytes, (bytes.len() - chunk) as u64);
}

#[test]
fn a_damaged_finished_file_is_an_error_and_skip_damaged_reads_up_to_it() {
    let dir = tempfile::tempdir().unwrap();
    let episodes: Vec<_> = (0..3).map(|i| episode(i, 4, 7)).collect();
    let path = write(dir.path(), "dmg", &episodes);
    let bytes = std::fs::read(&path).unwrap();
    let all = chunks(&bytes);
    let (chunk, len) = all[all.len() - 2];
    let mut bad = bytes.clone();
    bad[chunk + 9 + len / 2 + 20] ^= 0x5a;
    std::fs::write(&path, &bad).unwrap();
    let e = read_file(&path, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    assert!(
        matches!(&e, DemoError::Damaged { offset, .. } if *offset == chunk as u64),
        "{e}"
    );
    let d = dir.path().to_str().unwrap();
    let out = pcdp(&["demos", "stats", d]);
    assert_clean_failure(
        &out,
        &["dmg-part0000.mcap", &format!("damaged at byte {chunk}")],
    );
    let out = pcdp(&["demos", "stats", d, "--skip-damaged"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    let skipped = bytes.len() - chunk;
    assert!(
        stdout.contains(&format!("1 damaged, skipped {skipped} bytes")),
        "{stdout}"
    );
    let out = pcdp(&["demos", "windows", d, "--skip-damaged", "--count-only"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.starts_with("4 windows from 1 episodes"),
        "{stdout}"
    );
    // A finished file cut short is damage too; the same bytes as a `.partial` file are a cut.
    std::fs::write(&path, &bytes[..bytes.len() - 30]).unwrap();
    let e = read_file(&path, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    assert!(matches!(e, DemoError::Damaged { .. }), "{e}");
    let partial = dir.path().join("dmg-part0000.mcap.partial");
    std::fs::rename(&path, &partial).unwrap();
    let mut got = Vec::new();
    let r = read_file(&partial, Detail::Full, &Filter::default(), |e| got.push(e)).unwrap();
    assert_eq!(got, episodes);
    assert!(r.stopped.is_some());
}

#[test]
fn a_foreign_mcap_file_is_an_error() {
    // A Foxglove run log (`pcdp run --log`) in a demonstrations folder: MCAP, but not ours.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut args: Vec<&str> = "run --generate 1 --size-m 40 --agents 2 --log"
        .split(' ')
        .collect();
    args.push(path.to_str().unwrap());
    let out = pcdp(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let e = read_file(&path, Detail::Full, &Filter::default(), |_| {}).unwrap_err();
    assert!(matches!(e, DemoError::Foreign { .. }), "{e}");
    let out = pcdp(&["demos", "stats", dir.path().to_str().unwrap()]);
    assert_clean_failure(&out, &["run.mcap", "not a demonstration file"]);
}

#[test]
fn two_datasets_in_one_folder_with_colliding_indices_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "runa", &[episode(0, 2, 1), episode(1, 2, 1)]);
    // The same episodes again (a repeated shard) are kept once.
    let again = write(dir.path(), "runb", &[episode(1, 2, 1)]);
    let data = Dataset::load(dir.path(), Detail::Actions, &Filter::default()).unwrap();
    assert_eq!(data.episodes.len(), 2);
    // Another run's episode 1 (another seed) collides, even when filtered out.
    std::fs::remove_file(&again).unwrap();
    let b = write(dir.path(), "runc", &[episode(1, 2, 2)]);
    let only_zero = Filter {
        below_index: Some(1),
        ..Filter::default()
    };
    for filter in [Filter::default(), only_zero] {
        let e = Dataset::load(dir.path(), Detail::Actions, &filter).unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(e, DemoError::Collision { index: 1, .. })
                && text.contains(&a.display().to_string())
                && text.contains(&b.display().to_string()),
            "{text}"
        );
    }
    let out = pcdp(&["demos", "stats", dir.path().to_str().unwrap()]);
    assert_clean_failure(&out, &["runa-part0000.mcap", "runc-part0000.mcap"]);
}

#[test]
fn a_replay_log_never_replaces_its_dataset_and_map_names_stay_in_their_folder() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    let file = write(&data, "demo", &[episode(0, 3, 1)]);
    let before = std::fs::read(&file).unwrap();
    let d = data.to_str().unwrap();
    let out = pcdp(&[
        "demos",
        "log",
        d,
        "--episode",
        "0",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, &["is an input of this run"]);
    assert_eq!(
        std::fs::read(&file).unwrap(),
        before,
        "the dataset file is kept"
    );

    // A header naming a map outside --maps (a path, not a file name) is refused.
    let hostile = dir.path().join("hostile");
    std::fs::create_dir(&hostile).unwrap();
    let mut e = episode(0, 3, 1);
    e.header.map = MapRef::File("../secret.png".into());
    write(&hostile, "demo", &[e]);
    let maps = dir.path().join("maps");
    std::fs::create_dir(&maps).unwrap();
    let out = pcdp(&[
        "demos",
        "log",
        hostile.to_str().unwrap(),
        "--episode",
        "0",
        "--maps",
        maps.to_str().unwrap(),
        "--out",
        dir.path().join("run.mcap").to_str().unwrap(),
    ]);
    assert_clean_failure(&out, &["../secret.png", "not a file name inside --maps"]);
}
