//! Errors of the map crate.

use std::path::PathBuf;

/// A map file could not be read or written; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be opened, read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        error: std::io::Error,
    },
    /// The bytes are not a readable PNG.
    #[error("{path}: not a readable PNG image ({reason})")]
    NotPng {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        reason: String,
    },
    /// The PNG is not 8-bit greyscale.
    #[error("{path}: expected an 8-bit greyscale PNG, found {found}")]
    PixelFormat {
        /// The file.
        path: PathBuf,
        /// The colour type and bit depth found.
        found: String,
    },
    /// The image size cannot be a map.
    #[error("{path}: image is {width} x {height} px; a map needs even sides of {min} to {max} px")]
    Size {
        /// The file.
        path: PathBuf,
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Smallest side accepted.
        min: u32,
        /// Largest side accepted.
        max: u32,
    },
    /// Too few start-block cells (value 208) to apply DARE's start rule.
    #[error(
        "{path}: no start block: {found} cells of value 208 after the 2 x 2 min-pool, \
         DARE's start rule needs at least 11"
    )]
    NoStart {
        /// The file.
        path: PathBuf,
        /// Start cells found.
        found: usize,
    },
    /// The start cell cannot reach any free cell outside its start block.
    #[error(
        "{path}: the start cell ({x}, {y}) is enclosed by walls: its free space has only \
         {reachable} cells, all in the start block"
    )]
    EnclosedStart {
        /// The file.
        path: PathBuf,
        /// Start column.
        x: i32,
        /// Start row.
        y: i32,
        /// Free cells reachable from the start.
        reachable: usize,
    },
}
