//! `pcdp maps`: generate map files, and inspect one.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use pcdp_map::MapFile;
use pcdp_run::map_info::map_info;

use crate::bounds::{MAX_MAPS, in_range};
use crate::map_arg::generate;
use crate::output::outln;

#[derive(Subcommand)]
pub enum MapsCommand {
    /// Generate DARE-style maps (rooms and corridors on a 5 m tile grid) as PNG files.
    Generate {
        /// Map side in metres (100 for training maps, 140 for evaluation maps).
        #[arg(long, default_value_t = pcdp_run::DEFAULT_SIZE_M)]
        size_m: f64,
        /// Number of maps.
        #[arg(long, default_value_t = 1, value_parser = in_range::<1, MAX_MAPS>)]
        count: u64,
        /// Seed of the first map; map k uses seed + k.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder (created if missing); files are named SEED.png.
        #[arg(long)]
        out: PathBuf,
        /// Replace map files that already exist (refused otherwise).
        #[arg(long)]
        force: bool,
    },
    /// Size, start, free space and full-knowledge graph of a map file.
    Info {
        /// The map file.
        map: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Runs `pcdp maps COMMAND`.
pub fn run(command: MapsCommand) -> Result<()> {
    match command {
        MapsCommand::Generate {
            size_m,
            count,
            seed,
            out,
            force,
        } => {
            if seed.checked_add(count).is_none() {
                bail!("--seed {seed} + --count {count} overflows the seed range");
            }
            std::fs::create_dir_all(&out)
                .with_context(|| format!("{}: cannot create folder", out.display()))?;
            let paths: Vec<PathBuf> = (0..count)
                .map(|k| out.join(format!("{}.png", seed + k)))
                .collect();
            if let Some(existing) = paths.iter().find(|p| p.exists()).filter(|_| !force) {
                bail!(
                    "{}: exists; refusing to overwrite maps (use --force to replace them)",
                    existing.display()
                );
            }
            for (k, path) in (0..count).zip(&paths) {
                generate(size_m, seed + k)?.write(path)?;
            }
            outln!("wrote {count} maps of {size_m} m to {}", out.display())?;
        }
        MapsCommand::Info { map, json } => print_info(&map, json)?,
    }
    Ok(())
}

fn print_info(path: &Path, json: bool) -> Result<()> {
    let info = map_info(&MapFile::read(path)?);
    if json {
        outln!("{}", serde_json::to_string_pretty(&info)?)?;
    } else {
        outln!("map            {}", path.display())?;
        outln!(
            "size           {} x {} cells ({} x {} m)",
            info.width_cells,
            info.height_cells,
            info.width_m,
            info.height_m
        )?;
        outln!("start          ({}, {})", info.start[0], info.start[1])?;
        outln!(
            "free cells     {} ({:.4} of the map)",
            info.free_cells,
            info.free_fraction
        )?;
        outln!("connected free {}", info.connected_free_cells)?;
        outln!(
            "lattice        {} nodes, {} edges",
            info.lattice_nodes,
            info.lattice_edges
        )?;
    }
    Ok(())
}
