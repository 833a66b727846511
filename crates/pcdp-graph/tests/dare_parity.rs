//! Parity with DARE's loading rules on the validation maps: start cell and the node count of the
//! full-knowledge graph, as DARE's own code computes them.

use std::path::PathBuf;

use pcdp_graph::{GraphConfig, LatticeGraph};
use pcdp_map::{CellXY, FrontierSet, MapFile};

fn dare_train() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/maps/dare-train"
    ))
}

#[test]
fn start_cells_and_full_knowledge_node_counts_match_dare() {
    let expected = [
        ("3901.png", (83, 81), 286),
        ("3902.png", (166, 81), 275),
        ("3903.png", (166, 164), 296),
        ("3904.png", (83, 151), 267),
        ("3905.png", (152, 81), 245),
        ("3906.png", (94, 81), 271),
        ("3907.png", (166, 93), 262),
        ("3908.png", (152, 164), 249),
        ("3909.png", (166, 93), 250),
        ("3910.png", (94, 164), 254),
    ];
    for (name, (x, y), nodes) in expected {
        let map = MapFile::read(&dare_train().join(name)).unwrap();
        assert_eq!(
            (map.truth.width(), map.truth.height()),
            (250, 250),
            "{name}"
        );
        assert_eq!(map.start, CellXY::new(x, y), "{name}");
        let frontiers = FrontierSet::new(&map.truth, map.start);
        assert!(frontiers.is_empty());
        let g = LatticeGraph::build(
            &map.truth,
            &frontiers,
            map.start,
            GraphConfig::default(),
            &[],
        );
        assert_eq!(g.node_count(), nodes, "{name}");
        assert_eq!(g.total_utility(), 0, "{name}");
    }
}
