//! The `pcdp` binary turns bad map files into clear errors: non-zero exit, the file named, the
//! problem said, no panic.

use std::path::{Path, PathBuf};

mod common;

use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_map::map_file::{PIXEL_FREE, PIXEL_OCCUPIED, PIXEL_START};

/// Runs `pcdp args`: whether it succeeded, and its stderr.
fn pcdp(args: &[&str]) -> (bool, String) {
    let (code, stderr) = common::pcdp(args);
    (code == Some(0), stderr)
}

fn write_png(path: &Path, w: u32, h: u32, depth: png::BitDepth, data: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(file, w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(depth);
    enc.write_header().unwrap().write_image_data(data).unwrap();
}

/// A folder of this test's own (tests run in parallel and clean up after themselves).
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pcdp-cli-bad-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn bad_map_files_are_clear_errors() {
    let dir = scratch("bad-maps");
    let good = generate(&GeneratorParams::for_size(40.0).unwrap(), 1).unwrap();
    let (w, h, px) = good.to_pixels();
    type Make = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Make, &str)> = vec![
        ("missing.png", Box::new(|_: &Path| {}), "No such file"),
        (
            "text.png",
            Box::new(|p: &Path| std::fs::write(p, "hello").unwrap()),
            "not a readable PNG",
        ),
        (
            "deep.png",
            Box::new(|p: &Path| write_png(p, 40, 40, png::BitDepth::Sixteen, &[0; 3200])),
            "8-bit greyscale",
        ),
        (
            "odd.png",
            Box::new(|p: &Path| write_png(p, 41, 40, png::BitDepth::Eight, &[195; 1640])),
            "even sides",
        ),
        (
            "nostart.png",
            Box::new(move |p: &Path| {
                let px: Vec<u8> = px
                    .iter()
                    .map(|&v| if v == PIXEL_START { PIXEL_FREE } else { v })
                    .collect();
                write_png(p, w, h, png::BitDepth::Eight, &px)
            }),
            "no start block",
        ),
        (
            "enclosed.png",
            Box::new(|p: &Path| {
                // A start block walled in on a free map.
                let mut px = vec![PIXEL_FREE; 80 * 80];
                for y in 18..42 {
                    for x in 18..42 {
                        px[y * 80 + x] = PIXEL_OCCUPIED;
                    }
                }
                for y in 20..40 {
                    for x in 20..40 {
                        px[y * 80 + x] = PIXEL_START;
                    }
                }
                write_png(p, 80, 80, png::BitDepth::Eight, &px)
            }),
            "enclosed by walls",
        ),
    ];
    for (name, make, problem) in cases {
        let path = dir.join(name);
        make(&path);
        for args in [
            vec!["maps", "info", path.to_str().unwrap()],
            vec!["bench", "step", "--map", path.to_str().unwrap()],
        ] {
            let (ok, stderr) = pcdp(&args);
            assert!(!ok, "{name}: succeeded");
            assert!(
                stderr.contains(name) && stderr.contains(problem),
                "{name}: {stderr}"
            );
            assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn generated_maps_round_trip_through_the_cli() {
    let root = scratch("round-trip");
    let dir = root.join("gen");
    let (ok, stderr) = pcdp(&[
        "maps",
        "generate",
        "--size-m",
        "40",
        "--count",
        "2",
        "--seed",
        "7",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let out = common::pcdp_output(&[
        "maps",
        "info",
        "--json",
        dir.join("8.png").to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let expect = generate(&GeneratorParams::for_size(40.0).unwrap(), 8).unwrap();
    assert_eq!(
        info["start"][0].as_i64().unwrap(),
        i64::from(expect.start.x)
    );
    assert_eq!(
        info["width_cells"].as_u64().unwrap() as usize,
        expect.truth.width()
    );
    assert_eq!(info["free_cells"], info["connected_free_cells"]);
    assert!(info["lattice_nodes"].as_u64().unwrap() > 5);
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn existing_maps_are_not_overwritten_and_a_planner_named_twice_is_refused() {
    let root = scratch("no-overwrite");
    let _ = std::fs::remove_dir_all(root.join("gen"));
    let dir = root.join("gen");
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "maps", "generate", "--size-m", "40", "--count", "2", "--seed", "3",
        ];
        a.extend_from_slice(extra);
        a
    };
    let d = dir.to_str().unwrap().to_string();
    let with_out = |extra: &[&'static str]| {
        let mut a: Vec<String> = args(extra).into_iter().map(String::from).collect();
        a.extend(["--out".to_string(), d.clone()]);
        a
    };
    let run = |a: Vec<String>| pcdp(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(run(with_out(&[])).0);
    let before = std::fs::read(dir.join("3.png")).unwrap();
    std::fs::write(dir.join("4.png"), b"keep me").unwrap();
    let (ok, stderr) = run(with_out(&[]));
    assert!(
        !ok && stderr.contains("3.png") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(dir.join("4.png")).unwrap(), b"keep me");
    assert!(run(with_out(&["--force"])).0);
    assert_eq!(std::fs::read(dir.join("3.png")).unwrap(), before);
    let (ok, stderr) = pcdp(&[
        "maps",
        "generate",
        "--seed",
        "18446744073709551615",
        "--count",
        "2",
        "--out",
        &d,
    ]);
    assert!(!ok && stderr.contains("overflows"), "{stderr}");
    let (ok, stderr) = pcdp(&[
        "demos",
        "--generate",
        "1",
        "--planners",
        "nearest,nearest",
        "--out",
        root.join("demos").to_str().unwrap(),
    ]);
    assert!(!ok && stderr.contains("named twice"), "{stderr}");
    std::fs::remove_dir_all(&root).ok();
}
