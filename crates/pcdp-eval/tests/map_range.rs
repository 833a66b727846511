//! `--first` / `--count` select folder maps by the number in their names, as `pcdp demos
//! --map-count` does, and the episodes run in DARE's string order: on dare-train, skipping 3900
//! leaves exactly the validation maps 3901-4000, which `--map-count 3900` never trains on.

use pcdp_eval::{EvalConfig, EvalPlan};
use pcdp_map::source::MapSource;
use std::path::Path;

#[test]
fn skipping_3900_of_dare_train_leaves_its_validation_maps() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/maps/dare-train");
    if !dir.is_dir() {
        eprintln!("skipped: {} is not here", dir.display());
        return;
    }
    let out = tempfile::tempdir().unwrap();
    let mut config = EvalConfig::new(
        MapSource::Folder(dir),
        vec!["nearest".into()],
        1,
        0,
        out.path().into(),
    );
    config.first_map = 3900;
    config.map_count = Some(100);
    let plan = EvalPlan::resolve(&config).unwrap();
    let names: Vec<&str> = plan.maps.iter().map(|m| m.name.as_str()).collect();
    let numbers: Vec<u32> = names
        .iter()
        .map(|n| n.trim_end_matches(".png").parse().unwrap())
        .collect();
    assert_eq!(numbers.len(), 100);
    assert!(
        numbers.iter().all(|&n| (3901..=4000).contains(&n)),
        "{names:?}"
    );
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted, "episodes run in string order");
}
