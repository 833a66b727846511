//! `pcdp demos --resume` refuses a folder written with other settings, naming the setting, and
//! `--maps DIR` checks every map file before the first episode.

use std::path::Path;

use pcdp_demos::reader::demo_files;
use pcdp_demos::schema::class_id;
use pcdp_demos::{GenerateConfig, MapSet, generate};
use pcdp_map::generator::{GeneratorParams, generate as generate_map};

fn config(out: &Path, maps: MapSet) -> GenerateConfig {
    let mut c = GenerateConfig::new(maps, vec![class_id("nearest").unwrap()], 2, 3, out);
    c.max_steps = Some(12);
    c.threads = Some(1);
    c
}

fn generated(size_m: f64) -> MapSet {
    MapSet::Generated {
        count: 2,
        size_m,
        first_seed: 5,
    }
}

fn resume_error(c: &mut GenerateConfig) -> String {
    c.resume = true;
    generate(c).unwrap_err().to_string()
}

#[test]
fn resume_names_the_setting_that_differs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    generate(&config(out, generated(40.0))).unwrap();
    type Change = Box<dyn Fn(&mut GenerateConfig)>;
    let cases: Vec<(Change, &str)> = vec![
        (Box::new(|c| c.max_steps = Some(13)), "max_steps"),
        (Box::new(|c| c.maps = generated(45.0)), "map_set"),
        (Box::new(|c| c.seed = 4), "seed"),
        (Box::new(|c| c.agents = 2), "agents"),
        (
            Box::new(|c| c.planners = vec![class_id("tare").unwrap()]),
            "planners",
        ),
    ];
    for (change, setting) in cases {
        let mut c = config(out, generated(40.0));
        change(&mut c);
        let e = resume_error(&mut c);
        assert!(
            e.contains(&format!("written with {setting} = ")) && e.contains("part0000.mcap"),
            "{setting}: {e}"
        );
    }
    let mut same = config(out, generated(40.0));
    same.resume = true;
    let r = generate(&same).unwrap();
    assert_eq!((r.generated, r.already_done), (0, 2));
}

#[test]
fn resume_notices_a_changed_map_file_and_bad_maps_fail_before_any_episode() {
    let dir = tempfile::tempdir().unwrap();
    let maps = dir.path().join("maps");
    std::fs::create_dir(&maps).unwrap();
    let params = GeneratorParams::for_size(40.0).unwrap();
    for seed in [1, 2] {
        generate_map(&params, seed)
            .unwrap()
            .write(&maps.join(format!("{seed}.png")))
            .unwrap();
    }
    let out = dir.path().join("out");
    let set = || MapSet::from_dir(&maps, None).unwrap();
    generate(&config(&out, set())).unwrap();
    // Same name, other content.
    generate_map(&params, 9)
        .unwrap()
        .write(&maps.join("2.png"))
        .unwrap();
    let e = resume_error(&mut config(&out, set()));
    assert!(e.contains("written with map_set = "), "{e}");

    // A bad file among good ones fails the run before its first episode, naming the file.
    let fresh = dir.path().join("fresh");
    std::fs::write(maps.join("3.png"), b"not a png").unwrap();
    let e = generate(&config(&fresh, set())).unwrap_err().to_string();
    assert!(e.contains("3.png") && e.contains("PNG"), "{e}");
    assert_eq!(e.matches("3.png").count(), 1, "the file is named once: {e}");
    assert!(demo_files(&fresh).unwrap().is_empty());
}
