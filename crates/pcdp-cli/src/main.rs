//! The `pcdp` command-line tool (see [`pcdp_cli::main_with`]).

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(pcdp_cli::main_with(std::env::args_os()))
}
