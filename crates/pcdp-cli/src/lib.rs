//! The `pcdp` command-line tool: [`main_with`] runs it on an argument list (the binary's
//! `main`, and `python -m pcdp` through the extension).

mod bench;
mod bench_decide;
pub mod bench_rerank;
pub mod bench_step;
pub mod bounds;
mod demos;
mod episode_args;
mod eval;
mod map_arg;
mod maps;
mod method_args;
pub mod output;
pub mod progress;
mod run;
mod safety;
mod two_robots;

use anyhow::Result;
use clap::{Parser, Subcommand};

use crate::output::{EXIT_BROKEN_PIPE, is_broken_pipe};

#[derive(Parser)]
#[command(
    name = "pcdp",
    version,
    about = "Planner-conditioned diffusion for multi-agent exploration"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Map files: generate and inspect.
    Maps {
        #[command(subcommand)]
        command: maps::MapsCommand,
    },
    /// One exploration episode with a planner; prints its metrics.
    Run(run::RunArgs),
    /// Speed figures.
    Bench {
        #[command(subcommand)]
        command: bench::BenchCommand,
    },
    /// Evaluate methods on the same maps: per-episode CSV (resumable), Markdown table.
    Eval(eval::EvalArgs),
    /// Every method preset: its name, spec and what it is.
    Methods,
    /// Demonstration datasets: generate (MCAP), `stats`, `windows`.
    Demos(demos::DemosArgs),
    /// The collision-aware selection study: planner-style candidates under physics, with and
    /// without the reranker's conflict term (one table).
    Safety(safety::SafetyArgs),
    /// The paper's two-robot scenario: two robots starting inside and outside the 25 m range,
    /// with joint and with independent selection; do they diverge to different frontiers?
    TwoRobots(two_robots::TwoRobotsArgs),
}

/// Runs `pcdp` with `args` (the program name first) and returns its exit status: 0 on
/// success and for `--help`/`--version`, 2 for a bad command line, 1 when the command fails
/// (the error is printed to stderr), [`EXIT_BROKEN_PIPE`] without a message when stdout was
/// closed before everything was written.
pub fn main_with<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match run(cli) {
        Ok(()) => 0,
        // Stdout was closed (`pcdp … | head`): stop quietly, as Unix tools do.
        Err(e) if is_broken_pipe(&e) => EXIT_BROKEN_PIPE,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Eval(args) => eval::run(args),
        Command::Methods => methods(),
        Command::Safety(args) => safety::run(args),
        Command::TwoRobots(args) => two_robots::run(args),
        Command::Demos(args) => demos::run(args),
        Command::Maps { command } => maps::run(command),
        Command::Run(args) => run::run(args),
        Command::Bench { command } => bench::run(command),
    }
}

/// `pcdp methods`: the classical planners, then every learned preset with its spec.
fn methods() -> Result<()> {
    use crate::output::outln;
    outln!(
        "classical: {}",
        pcdp_sim::planners::PLANNER_NAMES.join(", ")
    )?;
    outln!("learned presets (name, spec MODEL/PROPOSER/SELECTION/SCORE[/OPTIONS], what it is):")?;
    let width = pcdp_policy::PRESETS
        .iter()
        .map(|p| p.0.len())
        .max()
        .unwrap_or(0);
    let spec_width = pcdp_policy::PRESETS
        .iter()
        .map(|p| p.1.len())
        .max()
        .unwrap_or(0);
    for (name, spec, about) in pcdp_policy::PRESETS {
        outln!("  {name:width$}  {spec:spec_width$}  {about}")?;
    }
    Ok(())
}
