//! `--map FILE | --generate SEED [--size-m M]`: the one map of `pcdp run`, `bench` and
//! `two-robots`.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use pcdp_map::MapFile;

/// Where a command's map comes from.
#[derive(Args, Clone)]
pub struct MapArg {
    /// A map file.
    #[arg(long, conflicts_with = "generate")]
    map: Option<PathBuf>,
    /// Generate a map from this seed instead.
    #[arg(long)]
    generate: Option<u64>,
    /// Side in metres of a generated map (140: the paper's evaluation size).
    #[arg(long, default_value_t = pcdp_run::DEFAULT_SIZE_M)]
    size_m: f64,
}

impl MapArg {
    /// The map file, if the map is one.
    pub fn file(&self) -> Option<&std::path::Path> {
        self.map.as_deref()
    }

    /// What the source names: the file's path or `generated:SIZE_m:seed=SEED`.
    pub fn describe(&self) -> String {
        match (&self.map, self.generate) {
            (Some(path), _) => path.display().to_string(),
            (None, Some(seed)) => format!("generated:{}m:seed={seed}", self.size_m),
            (None, None) => String::new(),
        }
    }
}

impl MapArg {
    pub fn load(&self) -> Result<MapFile> {
        match (&self.map, self.generate) {
            (Some(path), _) => Ok(MapFile::read(path)?),
            (None, Some(seed)) => generate(self.size_m, seed),
            (None, None) => bail!("give a map: --map MAP.png or --generate SEED"),
        }
    }
}

/// Generated map `seed` of side `size_m` metres.
pub fn generate(size_m: f64, seed: u64) -> Result<MapFile> {
    let params = pcdp_map::generator::GeneratorParams::for_size(size_m)?;
    Ok(pcdp_map::generator::generate(&params, seed)?)
}
