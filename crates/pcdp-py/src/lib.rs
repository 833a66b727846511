//! `pcdp._core`: the thin PyO3 layer over the pcdp crates. It converts values and errors and
//! releases the GIL around long work; all logic lives in the other crates.

mod batch;
mod dataset;
mod demo_file;
mod episode;
mod errors;
mod evaluation;
mod log;
mod map;
mod out_lock;
mod policy;
mod user_planner;

use pyo3::prelude::*;

/// Runs the `pcdp` command line with `argv` (without the program name) and returns its exit
/// status (`python -m pcdp` and the `pcdp` console script of the wheel; feature `cli`).
#[cfg(feature = "cli")]
#[pyfunction]
fn cli(py: Python<'_>, argv: Vec<String>) -> u8 {
    let args = std::iter::once("pcdp".to_string()).chain(argv);
    py.detach(|| pcdp_cli::main_with(args))
}

/// The data contract between Rust and Python (tests/python/test_contract.py checks that
/// `pcdp.constants` and `pcdp.config` agree with it): every number and name Python shares with
/// the Rust crates.
fn contract(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use pcdp_graph::{lattice, observation};
    use pcdp_run::bounds;
    m.add("CELL_SIZE_M", pcdp_map::CELL_SIZE_M)?;
    m.add("NODE_SPACING_CELLS", lattice::NODE_SPACING_CELLS)?;
    m.add("DEFAULT_SIZE_M", pcdp_run::DEFAULT_SIZE_M)?;
    m.add("MAX_MAPS", bounds::MAX_MAPS)?;
    m.add("MAX_AGENTS", bounds::MAX_AGENTS)?;
    m.add("MAX_STEPS", bounds::MAX_STEPS)?;
    m.add("MAX_EPISODES_PER_PLANNER", bounds::MAX_EPISODES_PER_PLANNER)?;
    m.add("MAX_CANDIDATES", bounds::MAX_CANDIDATES)?;
    m.add("MAX_ROTATE_MB", bounds::MAX_ROTATE_MB)?;
    m.add("MAX_THREADS", bounds::MAX_THREADS)?;
    m.add("COORDINATION_RADIUS_M", pcdp_rerank::DEFAULT_RADIUS)?;
    m.add("DEMO_MAX_STEPS", pcdp_demos::config::DEMO_MAX_STEPS)?;
    m.add("DEMO_SIZE_M", pcdp_demos::config::DEMO_SIZE_M)?;
    m.add("DEFAULT_ROTATE_MB", pcdp_demos::writer::DEFAULT_ROTATE_MB)?;
    m.add(
        "DEMONSTRATOR_CLASSES",
        pcdp_sim::planners::DEMONSTRATOR_CLASSES.to_vec(),
    )?;
    m.add("SELECTOR_NAMES", pcdp_rerank::Selector::NAMES.to_vec())?;
    m.add("SCORE_NAMES", pcdp_sim::selection::Score::NAMES.to_vec())?;
    m.add("POSITION_SCALE_M", observation::POSITION_SCALE_M)?;
    m.add("UTILITY_SCALE", observation::UTILITY_SCALE)?;
    m.add(
        "MAX_VISIBLE_FRONTIERS",
        pcdp_graph::graph::MAX_VISIBLE_FRONTIERS,
    )?;
    m.add("MAX_PLANNERS", pcdp_policy::config::MAX_PLANNERS)?;
    m.add("NODE_FEATURES", observation::NODE_FEATURES)?;
    m.add("NODE_SPACING_M", lattice::NODE_SPACING_M)?;
    m.add("NEIGHBOURHOOD", lattice::NEIGHBOURHOOD)?;
    m.add("SELF_BIT", lattice::SELF_BIT)?;
    let offsets: Vec<(i32, i32)> = (0..lattice::NEIGHBOURHOOD as u32)
        .map(lattice::offset_of_bit)
        .collect();
    m.add("OFFSET_OF_BIT", offsets)?;
    m.add("OBS_HORIZON", pcdp_demos::windows::OBS_HORIZON)?;
    m.add("PRED_HORIZON", pcdp_demos::windows::PRED_HORIZON)?;
    Ok(())
}

/// The native core of pcdp: maps (`Map`), multi-agent episodes (`Episode`), demonstration
/// datasets (`Dataset`, `generate_demos`), evaluations (`Evaluation`) and the `pcdp` command
/// line (`cli`). Cells are `CELL_SIZE_M` metres; lattice nodes `NODE_SPACING_CELLS` cells apart.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<map::PyMap>()?;
    m.add_class::<episode::PyEpisode>()?;
    m.add_class::<dataset::PyDataset>()?;
    m.add_class::<demo_file::PyDemoFile>()?;
    m.add_class::<evaluation::PyEvaluation>()?;
    m.add_class::<log::PyEpisodeLog>()?;
    m.add_class::<policy::PyPolicy>()?;
    m.add_class::<policy::PyDriver>()?;
    m.add_class::<user_planner::PyTeamView>()?;
    m.add_function(wrap_pyfunction!(dataset::generate_demos, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::demo_files, m)?)?;
    m.add_function(wrap_pyfunction!(map::map_files, m)?)?;
    m.add_function(wrap_pyfunction!(evaluation::run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(evaluation::run_user_episode, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::demo_episode_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::demo_planner_classes, m)?)?;
    #[cfg(feature = "cli")]
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add("PLANNER_NAMES", pcdp_sim::planners::PLANNER_NAMES.to_vec())?;
    m.add("METHOD_PRESETS", pcdp_policy::PRESETS.to_vec())?;
    out_lock::register(m)?;
    contract(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
