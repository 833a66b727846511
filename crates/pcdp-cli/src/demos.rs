//! The `pcdp demos` command line: generate, `stats`, `windows`.
//!
//! ```text
//! pcdp demos (--maps DIR [--map-count N] | --generate N [--size-m 100]) [--planners all|LIST]
//!            [--episodes-per-planner N] [--seed S] --out DIR [--shard K/N] [--resume]
//!            [--agents 1] [--threads T] [--max-steps N] [--rotate-mb 64]
//!            [--labels executed|plan]
//! pcdp demos stats DIR [--json] [--skip-damaged]
//! pcdp demos windows DIR [--count-only] [--planners LIST] [--include-failed] [--skip-damaged]
//! pcdp demos log DIR --episode I [--maps DIR] --out RUN.mcap
//! ```
//! For DARE's training maps use `--maps /work/shared/maps/dare-train --map-count 3900`: files
//! `1.png ..= 3900.png` (the first 3900 in numeric order), used in string order; `3901.png ..=
//! 4000.png` are the validation set.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Subcommand};

use crate::bounds::{
    MAX_AGENTS, MAX_EPISODES_PER_PLANNER, MAX_MAPS, MAX_ROTATE_MB, MAX_STEPS, MAX_THREADS,
    in_range, in_range_usize,
};
use crate::output::{out, outln};
use pcdp_demos::DemoError;
use pcdp_demos::classes::Classes;
use pcdp_demos::config::{GenerateConfig, Labels};
use pcdp_demos::plan::{MapSet, Shard};
use pcdp_demos::reader::{Dataset, Detail, Filter, OnDamage, demo_files};
use pcdp_demos::run::generate;
use pcdp_demos::stats::DatasetStats;
use pcdp_demos::windows::build_windows;
use pcdp_demos::writer::PARTIAL_SUFFIX;
use pcdp_log::LogStart;
use pcdp_map::MapSource;

/// `pcdp demos`: generate a dataset, or inspect one.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DemosArgs {
    #[command(subcommand)]
    command: Option<DemosCommand>,
    #[command(flatten)]
    generate: GenerateArgs,
}

#[derive(Subcommand, Debug)]
enum DemosCommand {
    /// Per-planner summary of a dataset, from its files alone.
    Stats {
        /// The dataset folder.
        dir: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Read a damaged finished file up to the damage instead of refusing it.
        #[arg(long)]
        skip_damaged: bool,
    },
    /// Build training windows (T_o = 2, T_p = 8) and time it.
    Windows {
        /// The dataset folder.
        dir: PathBuf,
        /// Only count the windows (reads actions, skips observations).
        #[arg(long)]
        count_only: bool,
        /// Planner classes to keep (comma-separated; default all).
        #[arg(long)]
        planners: Option<String>,
        /// Keep failed episodes (step limit reached) too.
        #[arg(long)]
        include_failed: bool,
        /// Read a damaged finished file up to the damage instead of refusing it.
        #[arg(long)]
        skip_damaged: bool,
    },
    /// Replay one episode into an MCAP log Foxglove opens (docs/foxglove_layout.json).
    Log {
        /// The dataset folder.
        dir: PathBuf,
        /// Global index of the episode.
        #[arg(long)]
        episode: u64,
        /// Folder of the episode's map file (not needed for generated maps).
        #[arg(long)]
        maps: Option<PathBuf>,
        /// The log to write.
        #[arg(long, value_name = "RUN.mcap")]
        out: PathBuf,
        /// Count the log's message times from this Unix time (whole seconds) instead of the
        /// wall clock now: replays of one episode then write the same bytes.
        #[arg(long, value_name = "UNIX_S")]
        log_start: Option<u32>,
    },
}

#[derive(Args, Debug)]
struct GenerateArgs {
    /// Folder of PNG training maps (used in string order of file names).
    #[arg(long, conflicts_with = "generate")]
    maps: Option<PathBuf>,
    /// Use only the first N map files in numeric order of their names (3900 for dare-train
    /// leaves out the validation maps 3901-4000).
    #[arg(long)]
    map_count: Option<usize>,
    /// Generate N maps instead (map k from generator seed SEED + k).
    #[arg(long, value_parser = in_range::<1, MAX_MAPS>)]
    generate: Option<u64>,
    /// Side in metres of generated maps.
    #[arg(long, default_value_t = pcdp_demos::config::DEMO_SIZE_M)]
    size_m: f64,
    /// `all` (the 8 demonstrator classes) or a comma-separated list of class names.
    #[arg(long, default_value = "all")]
    planners: String,
    /// Episodes per planner.
    #[arg(long, default_value_t = 1000, value_parser = in_range::<1, MAX_EPISODES_PER_PLANNER>)]
    episodes_per_planner: u64,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Compute shard K of N (episode i belongs to shard i mod N + 1).
    #[arg(long)]
    shard: Option<String>,
    /// Continue an interrupted run in --out.
    #[arg(long)]
    resume: bool,
    /// Agents per episode.
    #[arg(long, default_value_t = 1, value_parser = in_range_usize::<1, MAX_AGENTS>)]
    agents: usize,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = in_range_usize::<1, MAX_THREADS>)]
    threads: Option<usize>,
    /// Decision limit per episode (see `DEMO_MAX_STEPS`).
    #[arg(long, default_value_t = pcdp_demos::config::DEMO_MAX_STEPS,
        value_parser = in_range_usize::<1, MAX_STEPS>)]
    max_steps: usize,
    /// Rotate files at this many MB.
    #[arg(long, default_value_t = pcdp_demos::writer::DEFAULT_ROTATE_MB,
        value_parser = in_range::<1, MAX_ROTATE_MB>)]
    rotate_mb: u64,
    /// What training windows take after the current move: `executed` (the moves made later,
    /// DARE's) or `plan` (the demonstrator's own plan at the step, made on its belief without
    /// sensing on the way: targets the observation determines).
    #[arg(long, default_value = "executed", value_parser = ["executed", "plan"])]
    labels: String,
}

/// Runs `pcdp demos …`, printing to stdout.
pub fn run(args: DemosArgs) -> anyhow::Result<()> {
    match args.command {
        Some(DemosCommand::Stats {
            dir,
            json,
            skip_damaged,
        }) => stats(&dir, json, skip_damaged)?,
        Some(DemosCommand::Windows {
            dir,
            count_only,
            planners,
            include_failed,
            skip_damaged,
        }) => windows(
            &dir,
            count_only,
            planners.as_deref(),
            include_failed,
            skip_damaged,
        )?,
        Some(DemosCommand::Log {
            dir,
            episode,
            maps,
            out,
            log_start,
        }) => {
            let start = log_start.map_or_else(LogStart::now, LogStart::from_unix_s);
            let r = pcdp_log::replay_to_log(&dir, episode, maps.as_deref(), &out, start)?;
            outln!(
                "episode {episode} ({}, {} steps) replayed into {}",
                r.planner,
                r.steps,
                out.display()
            )?;
        }
        None => generate_demos(args.generate)?,
    }
    Ok(())
}

/// `pcdp demos stats DIR`: the statistics of a folder's files, as text or JSON.
fn stats(dir: &Path, json: bool, skip_damaged: bool) -> anyhow::Result<()> {
    let t = Instant::now();
    let files = demo_files(dir)?;
    let data = Dataset::load_files_with(
        &files,
        Detail::Actions,
        &Filter::default(),
        on_damage(skip_damaged),
    )?;
    let mut stats = DatasetStats::from_episodes(&data.episodes, &data.classes);
    stats.bytes = Some(files_bytes(&files));
    let secs = t.elapsed().as_secs_f64();
    if json {
        let v = serde_json::to_string_pretty(&stats).expect("stats serialise");
        outln!("{v}")?;
    } else {
        out!("{stats}")?;
        outln!(
            "{} files ({}), read in {secs:.2} s",
            files.len(),
            damage_note(&data)
        )?;
    }
    Ok(())
}

/// `pcdp demos windows DIR`: how many training windows the folder's episodes give, and how
/// fast they are read and cut.
fn windows(
    dir: &Path,
    count_only: bool,
    planners: Option<&str>,
    include_failed: bool,
    skip_damaged: bool,
) -> anyhow::Result<()> {
    let t = Instant::now();
    let filter = Filter {
        planners: planners.map(|p| Classes::default().parse(p)).transpose()?,
        // Failed episodes give no windows by default: do not load them at all.
        success: (!include_failed).then_some(true),
        ..Filter::default()
    };
    let detail = if count_only {
        Detail::Actions
    } else {
        Detail::Full
    };
    let data =
        Dataset::load_files_with(&demo_files(dir)?, detail, &filter, on_damage(skip_damaged))?;
    let read_s = t.elapsed().as_secs_f64();
    let windows = build_windows(&data.episodes, include_failed);
    let total_s = t.elapsed().as_secs_f64();
    outln!(
        "{} windows from {} episodes ({} agent steps) in {total_s:.2} s (reading {read_s:.2} s); {}",
        windows.len(),
        data.episodes.len(),
        data.steps(),
        damage_note(&data)
    )?;
    Ok(())
}

/// `pcdp demos --maps DIR | --generate N --out DIR …`: a generation (or its resume), then its
/// statistics.
fn generate_demos(g: GenerateArgs) -> anyhow::Result<()> {
    let source = match (&g.maps, g.generate) {
        (Some(dir), _) => MapSource::Folder(dir.clone()),
        (None, Some(count)) => MapSource::Generated {
            count: count as usize,
            size_m: g.size_m,
        },
        (None, None) => {
            return Err(DemoError::Config(
                "give the maps: --maps DIR or --generate N (or a subcommand: stats, windows)"
                    .into(),
            )
            .into());
        }
    };
    let maps = MapSet::from_source(&source, g.map_count, g.seed)?;
    let out = g
        .out
        .ok_or_else(|| DemoError::Config("give the output folder: --out DIR".into()))?;
    let mut config = GenerateConfig::new(
        maps,
        Classes::default().parse(&g.planners)?,
        g.episodes_per_planner,
        g.seed,
        &out,
    );
    if let Some(s) = &g.shard {
        config.shard = Shard::parse(s)?;
    }
    config.resume = g.resume;
    config.agents = g.agents;
    config.threads = g.threads;
    config.max_steps = Some(g.max_steps);
    config.rotate_bytes = g.rotate_mb << 20;
    config.labels = Labels::parse(&g.labels)?;
    config.progress = crate::progress::demos_bar();
    let r = generate(&config)?;
    out!("{}", r.stats)?;
    outln!(
        "this run: {} episodes in {:.1} s ({:.2} episodes/s, {} agent steps), {} already done, {} cut files repaired",
        r.generated,
        r.wall_s,
        r.episodes_per_s(),
        r.new_stats.total.steps,
        r.already_done,
        r.repaired.len()
    )?;
    if let Some(per) = r.new_stats.bytes_per_step() {
        outln!(
            "files written: {} ({:.1} MB, {per:.0} bytes per step, rotation at {} MB)",
            r.files.len(),
            r.new_stats.bytes.unwrap_or(0) as f64 / 1e6,
            config.rotate_bytes / (1 << 20)
        )?;
    }
    Ok(())
}

fn on_damage(skip: bool) -> OnDamage {
    if skip { OnDamage::Skip } else { OnDamage::Fail }
}

/// How many files were cut or damaged and how much of them was skipped.
fn damage_note(data: &Dataset) -> String {
    let stopped = |partial: bool| {
        let files: Vec<_> = data
            .files
            .iter()
            .filter(|f| f.stopped.is_some())
            .filter(|f| f.path.to_string_lossy().ends_with(PARTIAL_SUFFIX) == partial)
            .collect();
        let bytes: u64 = files.iter().map(|f| f.skipped_bytes).sum();
        let messages: usize = files.iter().map(|f| f.incomplete_messages).sum();
        (files.len(), bytes, messages)
    };
    let (cut, cut_bytes, _) = stopped(true);
    let (damaged, bytes, messages) = stopped(false);
    let mut note = format!("{cut} cut or still being written");
    if cut > 0 {
        note += &format!(", {cut_bytes} bytes unread");
    }
    if damaged > 0 {
        note += &format!(
            "; {damaged} damaged, skipped {bytes} bytes and {messages} messages of incomplete episodes"
        );
    }
    note
}

fn files_bytes(files: &[PathBuf]) -> u64 {
    files
        .iter()
        .map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0))
        .sum()
}
