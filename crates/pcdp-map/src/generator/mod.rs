//! A seeded generator of maps in the style of DARE's training maps.
//!
//! # How DARE's maps look
//!
//! DARE's 500 x 500 px training maps are a 20 x 20 grid of 25 px (5 m) tiles, each tile all
//! obstacle or all free (checked on all 4000 files); the border tiles are obstacles. Free tiles
//! form rectangular rooms of 2 to 4 tiles a side joined by 1-tile-wide corridors, there are no
//! dead ends, and all free space is one component. The start tile's eight neighbouring tiles are
//! always free (the middle of a 3 x 3 free patch). In 3852 of the 4000 maps the start block
//! (value 208) is the whole start tile, 12 x 12 cells after pooling, so the start (rank 10) is
//! the tile's first row, eleventh column; in the other 148 it is a 16 x 16 px square
//! (7 or 8 cells a side) at a corner of the tile. The lattice phase this sets matters: with the
//! start in column 2 of an even tile, DARE's 4 m lattice falls on the cells between tiles and
//! loses about 6% of its nodes, so the generator copies DARE's placement.
//!
//! # How the generator works
//!
//! Everything is decided on the tile grid (`size_m / 5` tiles a side), with one
//! [`ChaCha8Rng`] seeded by `seed_from_u64(seed)` and only integer draws and `u64`-to-float
//! conversions, so a seed gives the same map on every machine.
//!
//! 1. Draw a target free fraction uniformly in [`GeneratorParams::target_free_fraction`].
//! 2. Place rooms one by one: random size (`room_min_tiles..=room_max_tiles` a side; the first
//!    room is at least 3 x 3 so the start has room), random position inside the border, at
//!    least one tile of wall from every other room. Each new room is joined to its nearest room
//!    by a 1-tile corridor: the cheapest 4-connected tile path between the two rooms, where a
//!    turn costs extra (straight and L-shaped corridors), a wall tile that touches other free
//!    tiles costs [`GeneratorParams::corridor_penalty`] more per touch (corridors keep a wall
//!    between themselves and the rooms they pass), existing free tiles are cheap (corridors
//!    merge) and a random cost per tile varies the routes. Corridors end inside rooms, so there
//!    are no dead ends. A room that would push the free fraction above
//!    [`GeneratorParams::max_free_fraction`] is undone. Stop at the target, or after
//!    [`GeneratorParams::placement_tries`] failed placements.
//! 3. Add loops: for each room, with probability [`GeneratorParams::loop_probability`], one more
//!    corridor to one of its three nearest rooms (again undone if it overshoots).
//! 4. Pool the tiles into cells exactly as DARE's loader pools pixels: tile `k` covers pixels
//!    `25k .. 25k + 25`, cell `c` covers pixels `2c, 2c + 1`, and a cell is free only when every
//!    tile it touches is free (the 2 x 2 min-pool; obstacle wins). Tiles thus alternate 12 and 13
//!    cells, and writing the map with [`MapFile::write`] and reading it back gives the same map.
//! 5. Pick a random tile whose 3 x 3 tile neighbourhood is free and make it the start block
//!    ([`StartBlock::WholeTile`], DARE's usual case, the default) or put a 16 x 16 px block at its
//!    top-left corner ([`StartBlock::Square16Px`]); the start (rank 10 of the block) is then at
//!    least 12 cells from any wall.
//! 6. Check that all free cells are 8-connected to the start ([`OccupancyGrid::free_component`]);
//!    any unreachable cells are filled as obstacles. (Free tiles are 4-connected, and two
//!    side-adjacent free tiles always share free cells, so this never changes a map; it is a
//!    guard.) A map whose free fraction is below [`GeneratorParams::min_free_fraction`] is
//!    discarded and the whole draw repeated with the same RNG stream (up to
//!    [`GeneratorParams::map_tries`] times; the fullest draw is kept if none qualifies, which
//!    only happens on very small maps).
//!
//! Sizes: any multiple of 5 m from 30 m to 500 m. The grid has `floor(12.5 * tiles)` cells a
//! side (100 m: 250 x 250 cells, 140 m: 350 x 350); for an odd tile count the last half cell of
//! the (obstacle) border is dropped so the PNG has an even side, as DARE's loader requires.
//!
//! # Calibration against dare-train
//!
//! Measured on all 4000 maps of `shared/maps/dare-train` (pooled 250 x 250 cells); "nodes" are
//! the free cells in the start's free component on DARE's 4 m (10-cell) lattice aligned to the
//! start, per 100 m^2 of free area (0.16 m^2 a cell):
//!
//! | statistic | DARE (4000 maps) | generator, 100 m (1000 seeds) | generator, 140 m (300 seeds) |
//! |---|---|---|---|
//! | free fraction mean | 0.4115 | 0.4056 | 0.4148 |
//! | free fraction min / max | 0.333 / 0.499 | 0.370 / 0.445 | 0.377 / 0.445 |
//! | nodes per 100 m^2 mean | 6.581 | 6.479 (-1.5%) | 6.441 (-2.1%) |
//! | nodes per 100 m^2 min / max | 5.60 / 7.51 | 5.64 / 7.43 | 5.87 / 7.00 |
//! | free tiles per map | 169.2 of 400 | 167.0 of 400 | 334.4 of 784 |
//! | free tiles with 2 / 3 / 4 free side neighbours | 40.1 / 45.6 / 14.4% | 40.5 / 48.5 / 11.0% | 40.4 / 48.5 / 11.1% |
//!
//! DARE's maps have no free border tile, almost no dead-end tile (33 of degree 1 in 4000 maps;
//! the generator makes none) and all free space connected. The generator keeps every map's free
//! fraction in [0.37, 0.445], inside the [0.36, 0.45] band DARE's maps mostly fall in (DARE's own
//! range is wider). The test `statistics_match_dare` repeats the comparison on a 200-file sample
//! of dare-train (mean 6.568 nodes per 100 m^2) against 50 seeds of 100 m maps (6.458) and 20
//! seeds of 140 m maps (6.407); the ignored test `calibration_report` produces the table above
//! (`cargo test -p pcdp-map --lib calibration_report -- --ignored --nocapture`) and writes
//! sample maps to `/tmp/genmaps`. A 500 m map takes about 0.2 s.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::grid::{Cell, CellXY, OccupancyGrid};
use crate::map_file::MapFile;

mod layout;
#[cfg(test)]
mod tests;

use layout::TileMap;

/// Side of one tile in metres (DARE's 25 px tiles at 0.2 m a pixel).
pub const TILE_M: f64 = 5.0;
/// Side of one tile in pixels of the PNG.
pub const TILE_PX: usize = 25;
/// Side of the [`StartBlock::Square16Px`] start block in cells (16 px).
pub const START_BLOCK_CELLS: usize = 8;
/// Smallest accepted map side in metres.
pub const MIN_SIZE_M: f64 = 30.0;
/// Largest accepted map side in metres.
pub const MAX_SIZE_M: f64 = 500.0;
/// Extra routing cost of a turn in a corridor.
const TURN_COST: u32 = 6;
/// Tiles beyond the two rooms' bounding box that a corridor may use.
const ROUTE_MARGIN: usize = 4;

/// The generator's parameters could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeneratorError {
    /// The map side is not a multiple of 5 m within the accepted range.
    #[error(
        "map size {size_m} m is not a multiple of 5 m between {MIN_SIZE_M} m and {MAX_SIZE_M} m"
    )]
    BadSize {
        /// The rejected size in metres.
        size_m: f64,
    },
    /// Another parameter is out of range.
    #[error("bad generator parameter: {0}")]
    BadParam(&'static str),
}

/// Parameters of [`generate`]; start from [`GeneratorParams::for_size`].
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratorParams {
    /// Side of the square map in metres: a multiple of 5 m from 30 m to 500 m.
    pub size_m: f64,
    /// Smallest room side in tiles.
    pub room_min_tiles: u32,
    /// Largest room side in tiles.
    pub room_max_tiles: u32,
    /// Range from which each map draws the free fraction at which room placement stops.
    pub target_free_fraction: [f64; 2],
    /// Rooms or corridors that would push the free fraction above this are undone.
    pub max_free_fraction: f64,
    /// Maps below this free fraction are redrawn.
    pub min_free_fraction: f64,
    /// Probability, per room, of one extra corridor making a loop.
    pub loop_probability: f64,
    /// Extra cost of a corridor tile per free tile it touches (side 3x, corner 1x).
    pub corridor_penalty: u32,
    /// Failed room placements after which a map stops growing.
    pub placement_tries: u32,
    /// Draws of a whole map before the fullest one is kept.
    pub map_tries: u32,
    /// The shape of the start block.
    pub start_block: StartBlock,
}

/// The shape of the start block (value 208) in the start tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum StartBlock {
    /// The whole start tile (25 x 25 px, 12 x 12 cells after pooling), as in 96% of DARE's
    /// training maps; the start is the tile's first row, eleventh column.
    #[default]
    WholeTile,
    /// A 16 x 16 px (8 x 8 cells) square at the tile's top-left corner, as in the other 4%; the
    /// start is the square's second row, third column.
    Square16Px,
}

impl GeneratorParams {
    /// DARE-calibrated parameters for a square map of `size_m` metres a side.
    pub fn for_size(size_m: f64) -> Result<Self, GeneratorError> {
        let p = Self {
            size_m,
            room_min_tiles: 2,
            room_max_tiles: 4,
            target_free_fraction: [0.385, 0.435],
            max_free_fraction: 0.445,
            min_free_fraction: 0.37,
            loop_probability: 0.5,
            corridor_penalty: 4,
            placement_tries: 2000,
            map_tries: 16,
            start_block: StartBlock::WholeTile,
        };
        p.validate()?;
        Ok(p)
    }

    /// Tiles a side (`size_m / 5`).
    pub fn tiles(&self) -> usize {
        (self.size_m / TILE_M).round() as usize
    }

    /// Cells a side: `floor(12.5 * tiles)`.
    pub fn cells(&self) -> usize {
        TILE_PX * self.tiles() / 2
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), GeneratorError> {
        let tiles = self.size_m / TILE_M;
        if !(MIN_SIZE_M..=MAX_SIZE_M).contains(&self.size_m) || (tiles - tiles.round()).abs() > 1e-9
        {
            return Err(GeneratorError::BadSize {
                size_m: self.size_m,
            });
        }
        if self.room_min_tiles < 1 || self.room_max_tiles < self.room_min_tiles.max(3) {
            return Err(GeneratorError::BadParam(
                "need 1 <= room_min_tiles <= room_max_tiles and room_max_tiles >= 3",
            ));
        }
        if self.room_max_tiles as usize > self.tiles() - 2 {
            return Err(GeneratorError::BadParam(
                "room_max_tiles exceeds the map's interior",
            ));
        }
        let [lo, hi] = self.target_free_fraction;
        let fractions_ok = 0.0 <= self.min_free_fraction
            && self.min_free_fraction <= lo
            && lo <= hi
            && hi <= self.max_free_fraction
            && self.max_free_fraction <= 1.0;
        if !fractions_ok {
            return Err(GeneratorError::BadParam(
                "need 0 <= min_free_fraction <= target_free_fraction[0] <= target_free_fraction[1] <= max_free_fraction <= 1",
            ));
        }
        if !(0.0..=1.0).contains(&self.loop_probability) {
            return Err(GeneratorError::BadParam(
                "loop_probability must lie in [0, 1]",
            ));
        }
        if self.map_tries == 0 {
            return Err(GeneratorError::BadParam("map_tries must be at least 1"));
        }
        Ok(())
    }
}

/// Generates a DARE-style map; the same `params` and `seed` give the same map on every machine.
pub fn generate(params: &GeneratorParams, seed: u64) -> Result<MapFile, GeneratorError> {
    params.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(f64, MapFile)> = None;
    for _ in 0..params.map_tries {
        let tiles = TileMap::draw(params, &mut rng);
        let map = tiles.to_map(params.start_block, &mut rng);
        let ff = map.truth.count(Cell::Free) as f64 / map.truth.cells().len() as f64;
        if ff >= params.min_free_fraction {
            return Ok(map);
        }
        if best.as_ref().is_none_or(|(b, _)| ff > *b) {
            best = Some((ff, map));
        }
    }
    Ok(best.expect("map_tries >= 1").1)
}
