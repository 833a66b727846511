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
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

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

/// Example command lines per command (its path of subcommand names; `pcdp` itself is the empty
/// path), shown at the end of its `--help`. Every command has one (a test walks the tree), and
/// every example parses.
const EXAMPLES: &[(&[&str], &[&str])] = &[
    (
        &[],
        &[
            "pcdp run --generate 0 --planner tare --agents 4",
            "pcdp eval --generate 5 --methods nearest,tare,pcdp-rerank --out runs/mini",
            "pcdp methods",
        ],
    ),
    (
        &["maps"],
        &["pcdp maps generate --size-m 140 --count 5 --out maps/"],
    ),
    (
        &["maps", "generate"],
        &["pcdp maps generate --size-m 140 --count 5 --seed 0 --out maps/"],
    ),
    (&["maps", "info"], &["pcdp maps info maps/0.png --json"]),
    (
        &["run"],
        &[
            "pcdp run --generate 0 --planner tare --agents 4 --json",
            "pcdp run --method pcdp-rerank --generate 0 --log run.mcap",
        ],
    ),
    (
        &["bench"],
        &[
            "pcdp bench step --generate 0",
            "pcdp bench rerank --agents 4 --k 8",
        ],
    ),
    (
        &["bench", "decide"],
        &["pcdp bench decide --generate 0 --agents 4 --k 8 --decisions 30"],
    ),
    (
        &["bench", "step"],
        &["pcdp bench step --generate 0 --size-m 140"],
    ),
    (
        &["bench", "physics"],
        &["pcdp bench physics --generate 0 --planner nearest --agents 4"],
    ),
    (
        &["bench", "rerank"],
        &["pcdp bench rerank --agents 4 --k 8"],
    ),
    (
        &["eval"],
        &[
            "pcdp eval --generate 100 --size-m 140 --agents 4 --methods nearest,tare,pcdp-rerank --out runs/table1",
            "pcdp eval --maps ../shared/maps/dare-train --first 3900 --count 100 --methods nearest --out runs/val",
        ],
    ),
    (&["methods"], &["pcdp methods"]),
    (
        &["demos"],
        &[
            "pcdp demos --generate 20 --episodes-per-planner 10 --out demos/",
            "pcdp demos --maps ../shared/maps/dare-train --map-count 3900 --out data/pcdp8k",
        ],
    ),
    (&["demos", "stats"], &["pcdp demos stats demos/"]),
    (
        &["demos", "windows"],
        &["pcdp demos windows demos/ --planners all"],
    ),
    (
        &["demos", "log"],
        &["pcdp demos log demos/ --episode 0 --out episode0.mcap"],
    ),
    (&["safety"], &["pcdp safety --generate 20 --agents 4"]),
    (
        &["two-robots"],
        &["pcdp two-robots --generate 0 --apart 8,40 --steps 40"],
    ),
];

/// The command line of `pcdp`: [`Cli`] with the [`EXAMPLES`] at the end of each `--help`.
fn command() -> clap::Command {
    fn with_examples(cmd: clap::Command, path: &[&str], examples: &[&str]) -> clap::Command {
        match path.split_first() {
            None => cmd.after_help(format!("Examples:\n  {}", examples.join("\n  "))),
            Some((name, rest)) => {
                cmd.mut_subcommand(*name, |sub| with_examples(sub, rest, examples))
            }
        }
    }
    EXAMPLES
        .iter()
        .fold(Cli::command(), |cmd, (path, examples)| {
            with_examples(cmd, path, examples)
        })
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
    let parsed = command()
        .try_get_matches_from(args)
        .and_then(|matches| Cli::from_arg_matches(&matches));
    let cli = match parsed {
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
        pcdp_sim::planners::planner_names().join(", ")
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every command's path of subcommand names (clap's own `help` left out).
    fn paths(cmd: &clap::Command, path: Vec<String>, out: &mut Vec<Vec<String>>) {
        out.push(path.clone());
        for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
            let mut next = path.clone();
            next.push(sub.get_name().to_string());
            paths(sub, next, out);
        }
    }

    #[test]
    fn every_command_ends_its_help_with_examples_that_parse() {
        let mut all = Vec::new();
        paths(&Cli::command(), Vec::new(), &mut all);
        assert!(all.len() > 10, "{all:?}");
        for path in &all {
            let argv: Vec<&str> = std::iter::once("pcdp")
                .chain(path.iter().map(String::as_str))
                .chain(["--help"])
                .collect();
            let help = command()
                .try_get_matches_from(&argv)
                .unwrap_err()
                .to_string();
            let (_, examples) = help
                .split_once("\nExamples:\n")
                .unwrap_or_else(|| panic!("`{}` has no examples:\n{help}", argv.join(" ")));
            let prefix = ["pcdp"]
                .into_iter()
                .chain(path.iter().map(String::as_str))
                .collect::<Vec<_>>()
                .join(" ");
            let lines: Vec<&str> = examples
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect();
            assert!(
                lines.iter().any(|l| l.starts_with(&prefix)),
                "`{prefix} --help`: no example of `{prefix}`: {lines:?}"
            );
        }
    }

    #[test]
    fn every_example_is_a_command_line_pcdp_accepts() {
        for (path, examples) in EXAMPLES {
            for example in *examples {
                let argv: Vec<&str> = example.split_whitespace().collect();
                if let Err(e) = command().try_get_matches_from(&argv) {
                    panic!("{path:?}: `{example}` does not parse: {e}");
                }
            }
        }
    }
}
