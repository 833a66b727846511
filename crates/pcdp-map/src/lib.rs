//! Occupancy grids, DARE's map files, a map generator, the range sensor and frontiers.
//!
//! This crate is the bottom layer of pcdp: it knows cells, not graphs. The units and frames are
//! DARE's (0.4 m cells, origin at the start cell, `x` = column, `y` = row).

pub mod error;
pub mod frontier;
pub mod generator;
pub mod grid;
pub mod hash;
pub mod map_file;
pub mod sensor;
pub mod source;
pub mod traversal;

pub use error::MapError;
pub use frontier::{FrontierSet, is_frontier};
pub use generator::{GeneratorError, GeneratorParams, StartBlock, generate};
pub use grid::{CELL_SIZE_M, Cell, CellXY, OccupancyGrid, WorldFrame};
pub use map_file::MapFile;
pub use sensor::{Scan, Sensor};
pub use source::MapSource;
