//! `pcdp-with-mine`: pcdp's command line with [`pcdp_example_planner::UtilityPerMetre`]
//! registered, so `pcdp-with-mine eval --methods nearest,utility_per_metre_rs ...` and
//! `pcdp-with-mine run --planner utility_per_metre_rs` run it like a built-in planner.

fn main() -> std::process::ExitCode {
    if let Err(e) = pcdp_example_planner::register_planner() {
        eprintln!("pcdp-with-mine: {e}");
        return std::process::ExitCode::from(2);
    }
    std::process::ExitCode::from(pcdp_cli::main_with(std::env::args()))
}
