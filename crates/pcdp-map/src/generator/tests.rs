use super::*;
use std::path::{Path, PathBuf};

const DARE_DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/maps/dare-train"
);

/// Per-map statistics used for calibration.
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    free_fraction: f64,
    nodes_per_100m2: f64,
    free_tiles: usize,
    degree: [usize; 5],
}

fn stats(map: &MapFile) -> Stats {
    let g = &map.truth;
    let free = g.count(Cell::Free);
    let comp = g.free_component(map.start);
    let nodes = comp
        .iter()
        .enumerate()
        .filter(|&(i, &b)| {
            let c = g.cell_at(i);
            b && (c.x - map.start.x).rem_euclid(10) == 0 && (c.y - map.start.y).rem_euclid(10) == 0
        })
        .count();
    // A tile is free when its centre cell is (tiles are uniform in both kinds of map).
    let n = 2 * g.width() / TILE_PX;
    let tile = |x: i32, y: i32| {
        (0..n as i32).contains(&x)
            && (0..n as i32).contains(&y)
            && g.is_free(CellXY::new(
                (TILE_PX as i32 * x + 12) / 2,
                (TILE_PX as i32 * y + 12) / 2,
            ))
    };
    let mut st = Stats {
        free_fraction: free as f64 / g.cells().len() as f64,
        nodes_per_100m2: nodes as f64 / (free as f64 * 0.16) * 100.0,
        ..Stats::default()
    };
    for y in 0..n as i32 {
        for x in 0..n as i32 {
            if tile(x, y) {
                st.free_tiles += 1;
                let d = [(0, 1), (1, 0), (0, -1), (-1, 0)]
                    .iter()
                    .filter(|(dx, dy)| tile(x + dx, y + dy))
                    .count();
                st.degree[d] += 1;
            }
        }
    }
    st
}

fn summary(name: &str, all: &[Stats]) -> (f64, f64) {
    let k = all.len() as f64;
    let mean = |f: &dyn Fn(&Stats) -> f64| all.iter().map(f).sum::<f64>() / k;
    let min = |f: &dyn Fn(&Stats) -> f64| all.iter().map(f).fold(f64::INFINITY, f64::min);
    let max = |f: &dyn Fn(&Stats) -> f64| all.iter().map(f).fold(0.0, f64::max);
    let ff = |s: &Stats| s.free_fraction;
    let npa = |s: &Stats| s.nodes_per_100m2;
    let mut deg = [0usize; 5];
    for s in all {
        for (d, c) in deg.iter_mut().zip(s.degree) {
            *d += c;
        }
    }
    let tot: usize = deg.iter().sum();
    println!(
        "{name}: {} maps; free fraction mean {:.4} min {:.4} max {:.4}; nodes/100m2 mean {:.3} \
         min {:.3} max {:.3}; free tiles mean {:.1}; degree share {:?}",
        all.len(),
        mean(&ff),
        min(&ff),
        max(&ff),
        mean(&npa),
        min(&npa),
        max(&npa),
        mean(&|s| s.free_tiles as f64),
        deg.map(|d| (1000.0 * d as f64 / tot as f64).round() / 10.0),
    );
    (mean(&ff), mean(&npa))
}

fn dare_files(count: usize) -> Option<Vec<PathBuf>> {
    let dir = Path::new(DARE_DIR);
    if !dir.is_dir() {
        println!("skipping: {} is missing", dir.display());
        return None;
    }
    // Spread the sample over the whole set.
    let step = (4000 / count).max(1);
    Some(
        (0..count)
            .map(|i| dir.join(format!("{}.png", 1 + i * step)))
            .filter(|p| p.is_file())
            .collect(),
    )
}

fn gen_stats(size_m: f64, seeds: std::ops::Range<u64>) -> Vec<Stats> {
    let p = GeneratorParams::for_size(size_m).unwrap();
    seeds.map(|s| stats(&generate(&p, s).unwrap())).collect()
}

#[test]
fn same_seed_same_map_different_seeds_differ() {
    let p = GeneratorParams::for_size(100.0).unwrap();
    let a = generate(&p, 7).unwrap();
    assert_eq!(a, generate(&p, 7).unwrap());
    assert_ne!(a.truth, generate(&p, 8).unwrap().truth);
    assert_eq!((a.truth.width(), a.truth.height()), (250, 250));
    let b = generate(&GeneratorParams::for_size(140.0).unwrap(), 7).unwrap();
    assert_eq!((b.truth.width(), b.truth.height()), (350, 350));
}

/// FNV-1a over the cells and the start block.
fn fingerprint(m: &MapFile) -> u64 {
    let bytes = m.truth.cells().iter().map(|&c| c as u8);
    let block = m.start_block.iter().flat_map(|i| i.to_le_bytes());
    let mut h = crate::hash::Fnv1a::new();
    h.write(bytes.chain(block));
    h.finish()
}

/// Pins the output: a change here means every seed's map changed (new RNG stream or new
/// parameters), which breaks reproducibility of generated data sets.
#[test]
fn output_is_pinned_across_machines() {
    let m = generate(&GeneratorParams::for_size(100.0).unwrap(), 0).unwrap();
    assert_eq!(m.start, CellXY::new(185, 88));
    assert_eq!(fingerprint(&m), 8_610_158_894_132_461_714);
}

#[test]
fn sizes_are_validated() {
    for bad in [0.0, 25.0, 102.0, -100.0, f64::NAN, f64::INFINITY, 505.0] {
        let e = GeneratorParams::for_size(bad).unwrap_err();
        assert!(matches!(e, GeneratorError::BadSize { .. }), "{bad}: {e}");
    }
    for (size, cells) in [(30.0, 75), (35.0, 87), (100.0, 250), (140.0, 350)] {
        let p = GeneratorParams::for_size(size).unwrap();
        assert_eq!(p.cells(), cells);
        let m = generate(&p, 1).unwrap();
        assert_eq!(m.truth.width(), cells);
    }
    let mut p = GeneratorParams::for_size(100.0).unwrap();
    p.loop_probability = 2.0;
    assert!(matches!(generate(&p, 1), Err(GeneratorError::BadParam(_))));
}

#[test]
fn border_is_obstacle_and_free_space_is_connected_to_the_start() {
    for (size, seeds) in [(100.0, 0..10), (140.0, 0..3), (30.0, 0..5), (45.0, 0..5)] {
        let p = GeneratorParams::for_size(size).unwrap();
        for seed in seeds {
            let m = generate(&p, seed).unwrap();
            let g = &m.truth;
            let w = g.width() as i32;
            // The border tile is 12 cells deep on every side.
            for i in 0..w {
                for d in 0..12 {
                    for c in [
                        CellXY::new(i, d),
                        CellXY::new(i, w - 1 - d),
                        CellXY::new(d, i),
                        CellXY::new(w - 1 - d, i),
                    ] {
                        assert_eq!(g.get(c), Some(Cell::Occupied), "{size} m seed {seed} {c:?}");
                    }
                }
            }
            let comp = g.free_component(m.start);
            let reachable = comp.iter().filter(|&&b| b).count();
            assert_eq!(reachable, g.count(Cell::Free), "{size} m seed {seed}");
            // The start is at least 12 cells from every wall.
            for dy in -12..=12 {
                for dx in -12..=12 {
                    let c = CellXY::new(m.start.x + dx, m.start.y + dy);
                    assert!(g.is_free(c), "{size} m seed {seed}: wall near the start");
                }
            }
        }
    }
}

#[test]
fn both_start_blocks_give_dare_starts() {
    let mut p = GeneratorParams::for_size(100.0).unwrap();
    let m = generate(&p, 11).unwrap();
    assert_eq!(m.start_block.len(), 144);
    // Rank 10 of a 12 x 12 block: first row, eleventh column.
    let w = m.truth.width() as u32;
    let first = m.start_block[0];
    assert_eq!(
        m.start,
        CellXY::new((first % w + 10) as i32, (first / w) as i32)
    );
    p.start_block = StartBlock::Square16Px;
    let m = generate(&p, 11).unwrap();
    assert_eq!(m.start_block.len(), 64);
    let first = m.start_block[0];
    assert_eq!(
        m.start,
        CellXY::new((first % w + 2) as i32, (first / w + 1) as i32)
    );
    let dir = std::env::temp_dir().join(format!("pcdp-map-gen16-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.png");
    m.write(&path).unwrap();
    assert_eq!(MapFile::read(&path).unwrap(), m);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn png_round_trip_gives_the_generated_map() {
    let dir = std::env::temp_dir().join(format!("pcdp-map-gen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (size, seed) in [(100.0, 3), (140.0, 4), (35.0, 5)] {
        let m = generate(&GeneratorParams::for_size(size).unwrap(), seed).unwrap();
        let path = dir.join(format!("{size}-{seed}.png"));
        m.write(&path).unwrap();
        assert_eq!(MapFile::read(&path).unwrap(), m, "{size} m seed {seed}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn statistics_match_dare() {
    let Some(files) = dare_files(200) else {
        return;
    };
    let dare: Vec<Stats> = files
        .iter()
        .map(|p| stats(&MapFile::read(p).unwrap()))
        .collect();
    let (_, dare_npa) = summary("dare-train sample", &dare);
    for (size, seeds) in [(100.0, 0..50), (140.0, 0..20)] {
        let ours = gen_stats(size, seeds);
        let (_, npa) = summary(&format!("generator {size} m"), &ours);
        for (i, s) in ours.iter().enumerate() {
            assert!(
                (0.36..=0.45).contains(&s.free_fraction),
                "{size} m seed {i}: free fraction {}",
                s.free_fraction
            );
        }
        assert!(
            (npa / dare_npa - 1.0).abs() < 0.05,
            "{size} m: nodes per 100 m^2 {npa:.3} vs DARE {dare_npa:.3}"
        );
    }
}

/// The full calibration run behind the module docs (about a minute).
#[test]
#[ignore = "slow: all of dare-train and 1300 generated maps"]
fn calibration_report() {
    if let Some(files) = dare_files(4000) {
        let dare: Vec<Stats> = files
            .iter()
            .map(|p| stats(&MapFile::read(p).unwrap()))
            .collect();
        summary("dare-train", &dare);
    }
    summary("generator 100 m", &gen_stats(100.0, 0..1000));
    summary("generator 140 m", &gen_stats(140.0, 0..300));
    let t = std::time::Instant::now();
    let big = generate(&GeneratorParams::for_size(MAX_SIZE_M).unwrap(), 1).unwrap();
    println!("{MAX_SIZE_M} m map in {:?}", t.elapsed());
    summary("generator 500 m", &[stats(&big)]);
    let dir = Path::new("/tmp/genmaps");
    std::fs::create_dir_all(dir).unwrap();
    for (size, seed) in [(100.0, 1), (100.0, 2), (100.0, 3), (140.0, 1)] {
        let m = generate(&GeneratorParams::for_size(size).unwrap(), seed).unwrap();
        m.write(&dir.join(format!("gen-{size}m-{seed}.png")))
            .unwrap();
    }
}
