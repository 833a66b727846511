//! The `pcdp` command-line tool (see [`pcdp_sim::cli`]).

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(pcdp_sim::cli::main_with(std::env::args_os()))
}
