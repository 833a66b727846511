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

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::grid::{Cell, CellXY, OccupancyGrid};
use crate::map_file::MapFile;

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

/// A rectangle of tiles: `x0..x1`, `y0..y1`.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Rect {
    /// Gap in tiles between two rectangles (0 when they touch or overlap), Chebyshev-style.
    fn gap(&self, o: &Rect) -> usize {
        let dx = (o.x0.saturating_sub(self.x1)).max(self.x0.saturating_sub(o.x1));
        let dy = (o.y0.saturating_sub(self.y1)).max(self.y0.saturating_sub(o.y1));
        dx.max(dy)
    }

    /// Manhattan gap, used to find near rooms.
    fn distance(&self, o: &Rect) -> usize {
        let dx = (o.x0.saturating_sub(self.x1)).max(self.x0.saturating_sub(o.x1));
        let dy = (o.y0.saturating_sub(self.y1)).max(self.y0.saturating_sub(o.y1));
        dx + dy
    }
}

/// The tile layout of one map and the free fraction it pools to.
struct TileMap {
    n: usize,
    corridor_penalty: u32,
    free: Vec<bool>,
    /// For each cell index along one axis, the first and last tile it touches.
    cell_tiles: Vec<(usize, usize)>,
    /// Runs of consecutive cells touching the same tiles: (first tile, last tile, cells).
    axis_groups: Vec<(usize, usize, usize)>,
}

fn draw_u(rng: &mut ChaCha8Rng, lo: usize, hi_incl: usize) -> usize {
    rng.random_range(lo as u32..=hi_incl as u32) as usize
}

fn draw_unit(rng: &mut ChaCha8Rng) -> f64 {
    // 53 random bits, portable.
    (rng.random::<u64>() >> 11) as f64 / (1u64 << 53) as f64
}

impl TileMap {
    fn new(params: &GeneratorParams) -> Self {
        let n = params.tiles();
        let cell_tiles = (0..params.cells())
            .map(|c| ((2 * c) / TILE_PX, (2 * c + 1) / TILE_PX))
            .collect::<Vec<_>>();
        let mut axis_groups: Vec<(usize, usize, usize)> = Vec::new();
        for &(t0, t1) in &cell_tiles {
            match axis_groups.last_mut() {
                Some(g) if (g.0, g.1) == (t0, t1) => g.2 += 1,
                _ => axis_groups.push((t0, t1, 1)),
            }
        }
        Self {
            axis_groups,
            n,
            corridor_penalty: params.corridor_penalty,
            free: vec![false; n * n],
            cell_tiles,
        }
    }

    fn is_free(&self, x: usize, y: usize) -> bool {
        self.free[y * self.n + x]
    }

    fn cell_free(&self, cx: usize, cy: usize) -> bool {
        let (x0, x1) = self.cell_tiles[cx];
        let (y0, y1) = self.cell_tiles[cy];
        self.is_free(x0, y0) && self.is_free(x1, y0) && self.is_free(x0, y1) && self.is_free(x1, y1)
    }

    /// Free cells / all cells of the pooled grid.
    fn free_fraction(&self) -> f64 {
        // Cells that touch the same tiles are counted together: O(tiles^2), not O(cells^2).
        let mut free = 0usize;
        for &(y0, y1, ny) in &self.axis_groups {
            for &(x0, x1, nx) in &self.axis_groups {
                let all_free = self.is_free(x0, y0)
                    && self.is_free(x1, y0)
                    && self.is_free(x0, y1)
                    && self.is_free(x1, y1);
                free += usize::from(all_free) * nx * ny;
            }
        }
        let m = self.cell_tiles.len();
        free as f64 / (m * m) as f64
    }

    fn fill(&mut self, r: &Rect) {
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                self.free[y * self.n + x] = true;
            }
        }
    }

    /// A 1-tile corridor from room `a` to room `b`: the cheapest tile path, where a wall tile
    /// costs more when it touches other free tiles (so corridors keep a wall between them and
    /// the rooms they pass), each turn costs extra (straight and L-shaped corridors) and a random
    /// amount per tile varies the routes; free tiles are cheap to reuse.
    fn corridor(&mut self, rng: &mut ChaCha8Rng, a: &Rect, b: &Rect) {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        const SIDES: [(i32, i32); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];
        let n = self.n;
        let jitter: Vec<u32> = (0..n * n).map(|_| rng.random_range(0..4u32)).collect();
        let inside =
            |r: &Rect, x: usize, y: usize| (r.x0..r.x1).contains(&x) && (r.y0..r.y1).contains(&y);
        // Search only near the two rooms (and never in the border).
        let reach = Rect {
            x0: a.x0.min(b.x0).saturating_sub(ROUTE_MARGIN).max(1),
            y0: a.y0.min(b.y0).saturating_sub(ROUTE_MARGIN).max(1),
            x1: (a.x1.max(b.x1) + ROUTE_MARGIN).min(n - 1),
            y1: (a.y1.max(b.y1) + ROUTE_MARGIN).min(n - 1),
        };
        // States are (tile, direction of the last step); direction 4 = still in `a`.
        let state = |tile: usize, dir: usize| tile * 5 + dir;
        let mut dist = vec![u32::MAX; n * n * 5];
        let mut prev = vec![usize::MAX; n * n * 5];
        let mut heap = BinaryHeap::new();
        for y in a.y0..a.y1 {
            for x in a.x0..a.x1 {
                dist[state(y * n + x, 4)] = 0;
                heap.push(Reverse((0u32, state(y * n + x, 4))));
            }
        }
        let mut end = usize::MAX;
        while let Some(Reverse((d, si))) = heap.pop() {
            if d > dist[si] {
                continue;
            }
            let (i, dir) = (si / 5, si % 5);
            let (x, y) = (i % n, i / n);
            if inside(b, x, y) {
                end = si;
                break;
            }
            for (nd, (dx, dy)) in SIDES.into_iter().enumerate() {
                let (u, v) = ((x as i32 + dx) as usize, (y as i32 + dy) as usize);
                if !inside(&reach, u, v) {
                    continue;
                }
                let j = v * n + u;
                let step = if inside(b, u, v) {
                    0
                } else if inside(a, u, v) {
                    // Moving inside the start room is free and keeps no direction.
                    if dir == 4 { 0 } else { continue }
                } else {
                    let turn = if dir != 4 && dir != nd { TURN_COST } else { 0 };
                    if self.free[j] {
                        1 + turn
                    } else {
                        let mut touching = 0;
                        for ex in -1i32..=1 {
                            for ey in -1i32..=1 {
                                let (p, q) = ((u as i32 + ex) as usize, (v as i32 + ey) as usize);
                                if (ex, ey) != (0, 0)
                                    && (p, q) != (x, y)
                                    && self.free[q * n + p]
                                    && !inside(b, p, q)
                                {
                                    touching += if ex == 0 || ey == 0 { 3 } else { 1 };
                                }
                            }
                        }
                        3 + turn + jitter[j] + self.corridor_penalty * touching
                    }
                };
                let nd = if inside(a, u, v) { 4 } else { nd };
                let sj = state(j, nd);
                if d + step < dist[sj] {
                    dist[sj] = d + step;
                    prev[sj] = si;
                    heap.push(Reverse((d + step, sj)));
                }
            }
        }
        let mut si = end;
        while si != usize::MAX && si % 5 != 4 {
            self.free[si / 5] = true;
            si = prev[si];
        }
    }

    /// One draw of rooms and corridors.
    fn draw(params: &GeneratorParams, rng: &mut ChaCha8Rng) -> Self {
        let mut t = Self::new(params);
        let n = t.n;
        let [lo, hi] = params.target_free_fraction;
        let target = lo + (hi - lo) * draw_unit(rng);
        let (rmin, rmax) = (
            params.room_min_tiles as usize,
            params.room_max_tiles as usize,
        );
        let mut rooms: Vec<Rect> = Vec::new();
        let mut fails = 0;
        let mut ff = 0.0;
        while ff < target && fails < params.placement_tries {
            let min_side = if rooms.is_empty() { 3 } else { rmin };
            let w = draw_u(rng, min_side, rmax);
            let h = draw_u(rng, min_side, rmax);
            let x0 = draw_u(rng, 1, n - 1 - w);
            let y0 = draw_u(rng, 1, n - 1 - h);
            let r = Rect {
                x0,
                y0,
                x1: x0 + w,
                y1: y0 + h,
            };
            if rooms.iter().any(|o| r.gap(o) < 1) {
                fails += 1;
                continue;
            }
            let saved = t.free.clone();
            t.fill(&r);
            if let Some(near) = rooms.iter().min_by_key(|o| r.distance(o)).copied() {
                t.corridor(rng, &r, &near);
            }
            let f = t.free_fraction();
            // The first room is always kept: it holds the start.
            if f > params.max_free_fraction && !rooms.is_empty() {
                t.free = saved;
                fails += 1;
                continue;
            }
            ff = f;
            rooms.push(r);
        }
        for i in 0..rooms.len() {
            if rooms.len() < 3 || draw_unit(rng) >= params.loop_probability {
                continue;
            }
            let mut near: Vec<usize> = (0..rooms.len()).filter(|&j| j != i).collect();
            near.sort_by_key(|&j| (rooms[i].distance(&rooms[j]), j));
            let j = near[draw_u(rng, 0, near.len().min(3) - 1)];
            let saved = t.free.clone();
            t.corridor(rng, &rooms[i], &rooms[j]);
            if t.free_fraction() > params.max_free_fraction {
                t.free = saved;
            }
        }
        t
    }

    /// Pools the tiles into cells, places the start block and checks connectivity.
    fn to_map(&self, start_block: StartBlock, rng: &mut ChaCha8Rng) -> MapFile {
        let m = self.cell_tiles.len();
        let mut cells = Vec::with_capacity(m * m);
        for cy in 0..m {
            for cx in 0..m {
                cells.push(if self.cell_free(cx, cy) {
                    Cell::Free
                } else {
                    Cell::Occupied
                });
            }
        }
        let mut truth = OccupancyGrid::from_cells(m, m, cells).expect("m * m cells");
        // Tiles whose 3 x 3 neighbourhood is free; the first room guarantees one.
        let n = self.n;
        let eligible: Vec<(usize, usize)> = (1..n - 1)
            .flat_map(|y| (1..n - 1).map(move |x| (x, y)))
            .filter(|&(x, y)| (y - 1..=y + 1).all(|v| (x - 1..=x + 1).all(|u| self.is_free(u, v))))
            .collect();
        let (tx, ty) = eligible[draw_u(rng, 0, eligible.len() - 1)];
        // The first whole cell of tile k is ceil(25k / 2); a tile holds 12 whole cells.
        let (cx0, cy0) = ((TILE_PX * tx).div_ceil(2), (TILE_PX * ty).div_ceil(2));
        let side = match start_block {
            StartBlock::WholeTile => TILE_PX / 2,
            StartBlock::Square16Px => START_BLOCK_CELLS,
        };
        let block: Vec<u32> = (cy0..cy0 + side)
            .flat_map(|y| (cx0..cx0 + side).map(move |x| (y * m + x) as u32))
            .collect();
        let start_rank = crate::map_file::START_RANK;
        let start = CellXY::new(
            (block[start_rank] as usize % m) as i32,
            (block[start_rank] as usize / m) as i32,
        );
        let component = truth.free_component(start);
        for (i, reachable) in component.into_iter().enumerate() {
            if !reachable && truth.get_index(i) == Cell::Free {
                truth.set(truth.cell_at(i), Cell::Occupied);
            }
        }
        MapFile::new(truth, block).expect("the start block lies in a free 3 x 3 tile patch")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::{Path, PathBuf};

    const DARE_DIR: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/maps/dare-train"
    );

    /// Per-map statistics used for calibration.
    #[derive(Clone, Copy, Debug, Default)]
    struct Stats {
        free_fraction: f64,
        nodes_per_100m2: f64,
        free_tiles: usize,
        degree: [usize; 5],
    }

    fn stats(map: &MapFile) -> Stats {
        let g = &map.truth;
        let free = g.count(Cell::Free);
        let comp = g.free_component(map.start);
        let nodes = comp
            .iter()
            .enumerate()
            .filter(|&(i, &b)| {
                let c = g.cell_at(i);
                b && (c.x - map.start.x).rem_euclid(10) == 0
                    && (c.y - map.start.y).rem_euclid(10) == 0
            })
            .count();
        // A tile is free when its centre cell is (tiles are uniform in both kinds of map).
        let n = 2 * g.width() / TILE_PX;
        let tile = |x: i32, y: i32| {
            (0..n as i32).contains(&x)
                && (0..n as i32).contains(&y)
                && g.is_free(CellXY::new(
                    (TILE_PX as i32 * x + 12) / 2,
                    (TILE_PX as i32 * y + 12) / 2,
                ))
        };
        let mut st = Stats {
            free_fraction: free as f64 / g.cells().len() as f64,
            nodes_per_100m2: nodes as f64 / (free as f64 * 0.16) * 100.0,
            ..Stats::default()
        };
        for y in 0..n as i32 {
            for x in 0..n as i32 {
                if tile(x, y) {
                    st.free_tiles += 1;
                    let d = [(0, 1), (1, 0), (0, -1), (-1, 0)]
                        .iter()
                        .filter(|(dx, dy)| tile(x + dx, y + dy))
                        .count();
                    st.degree[d] += 1;
                }
            }
        }
        st
    }

    fn summary(name: &str, all: &[Stats]) -> (f64, f64) {
        let k = all.len() as f64;
        let mean = |f: &dyn Fn(&Stats) -> f64| all.iter().map(f).sum::<f64>() / k;
        let min = |f: &dyn Fn(&Stats) -> f64| all.iter().map(f).fold(f64::INFINITY, f64::min);
        let max = |f: &dyn Fn(&Stats) -> f64| all.iter().map(f).fold(0.0, f64::max);
        let ff = |s: &Stats| s.free_fraction;
        let npa = |s: &Stats| s.nodes_per_100m2;
        let mut deg = [0usize; 5];
        for s in all {
            for (d, c) in deg.iter_mut().zip(s.degree) {
                *d += c;
            }
        }
        let tot: usize = deg.iter().sum();
        println!(
            "{name}: {} maps; free fraction mean {:.4} min {:.4} max {:.4}; nodes/100m2 mean {:.3} \
             min {:.3} max {:.3}; free tiles mean {:.1}; degree share {:?}",
            all.len(),
            mean(&ff),
            min(&ff),
            max(&ff),
            mean(&npa),
            min(&npa),
            max(&npa),
            mean(&|s| s.free_tiles as f64),
            deg.map(|d| (1000.0 * d as f64 / tot as f64).round() / 10.0),
        );
        (mean(&ff), mean(&npa))
    }

    fn dare_files(count: usize) -> Option<Vec<PathBuf>> {
        let dir = Path::new(DARE_DIR);
        if !dir.is_dir() {
            println!("skipping: {} is missing", dir.display());
            return None;
        }
        // Spread the sample over the whole set.
        let step = (4000 / count).max(1);
        Some(
            (0..count)
                .map(|i| dir.join(format!("{}.png", 1 + i * step)))
                .filter(|p| p.is_file())
                .collect(),
        )
    }

    fn gen_stats(size_m: f64, seeds: std::ops::Range<u64>) -> Vec<Stats> {
        let p = GeneratorParams::for_size(size_m).unwrap();
        seeds.map(|s| stats(&generate(&p, s).unwrap())).collect()
    }

    #[test]
    fn same_seed_same_map_different_seeds_differ() {
        let p = GeneratorParams::for_size(100.0).unwrap();
        let a = generate(&p, 7).unwrap();
        assert_eq!(a, generate(&p, 7).unwrap());
        assert_ne!(a.truth, generate(&p, 8).unwrap().truth);
        assert_eq!((a.truth.width(), a.truth.height()), (250, 250));
        let b = generate(&GeneratorParams::for_size(140.0).unwrap(), 7).unwrap();
        assert_eq!((b.truth.width(), b.truth.height()), (350, 350));
    }

    /// FNV-1a over the cells and the start block.
    fn fingerprint(m: &MapFile) -> u64 {
        let bytes = m.truth.cells().iter().map(|&c| c as u8);
        let block = m.start_block.iter().flat_map(|i| i.to_le_bytes());
        let mut h = crate::hash::Fnv1a::new();
        h.write(bytes.chain(block));
        h.finish()
    }

    /// Pins the output: a change here means every seed's map changed (new RNG stream or new
    /// parameters), which breaks reproducibility of generated data sets.
    #[test]
    fn output_is_pinned_across_machines() {
        let m = generate(&GeneratorParams::for_size(100.0).unwrap(), 0).unwrap();
        assert_eq!(m.start, CellXY::new(185, 88));
        assert_eq!(fingerprint(&m), 8_610_158_894_132_461_714);
    }

    #[test]
    fn sizes_are_validated() {
        for bad in [0.0, 25.0, 102.0, -100.0, f64::NAN, f64::INFINITY, 505.0] {
            let e = GeneratorParams::for_size(bad).unwrap_err();
            assert!(matches!(e, GeneratorError::BadSize { .. }), "{bad}: {e}");
        }
        for (size, cells) in [(30.0, 75), (35.0, 87), (100.0, 250), (140.0, 350)] {
            let p = GeneratorParams::for_size(size).unwrap();
            assert_eq!(p.cells(), cells);
            let m = generate(&p, 1).unwrap();
            assert_eq!(m.truth.width(), cells);
        }
        let mut p = GeneratorParams::for_size(100.0).unwrap();
        p.loop_probability = 2.0;
        assert!(matches!(generate(&p, 1), Err(GeneratorError::BadParam(_))));
    }

    #[test]
    fn border_is_obstacle_and_free_space_is_connected_to_the_start() {
        for (size, seeds) in [(100.0, 0..10), (140.0, 0..3), (30.0, 0..5), (45.0, 0..5)] {
            let p = GeneratorParams::for_size(size).unwrap();
            for seed in seeds {
                let m = generate(&p, seed).unwrap();
                let g = &m.truth;
                let w = g.width() as i32;
                // The border tile is 12 cells deep on every side.
                for i in 0..w {
                    for d in 0..12 {
                        for c in [
                            CellXY::new(i, d),
                            CellXY::new(i, w - 1 - d),
                            CellXY::new(d, i),
                            CellXY::new(w - 1 - d, i),
                        ] {
                            assert_eq!(
                                g.get(c),
                                Some(Cell::Occupied),
                                "{size} m seed {seed} {c:?}"
                            );
                        }
                    }
                }
                let comp = g.free_component(m.start);
                let reachable = comp.iter().filter(|&&b| b).count();
                assert_eq!(reachable, g.count(Cell::Free), "{size} m seed {seed}");
                // The start is at least 12 cells from every wall.
                for dy in -12..=12 {
                    for dx in -12..=12 {
                        let c = CellXY::new(m.start.x + dx, m.start.y + dy);
                        assert!(g.is_free(c), "{size} m seed {seed}: wall near the start");
                    }
                }
            }
        }
    }

    #[test]
    fn both_start_blocks_give_dare_starts() {
        let mut p = GeneratorParams::for_size(100.0).unwrap();
        let m = generate(&p, 11).unwrap();
        assert_eq!(m.start_block.len(), 144);
        // Rank 10 of a 12 x 12 block: first row, eleventh column.
        let w = m.truth.width() as u32;
        let first = m.start_block[0];
        assert_eq!(
            m.start,
            CellXY::new((first % w + 10) as i32, (first / w) as i32)
        );
        p.start_block = StartBlock::Square16Px;
        let m = generate(&p, 11).unwrap();
        assert_eq!(m.start_block.len(), 64);
        let first = m.start_block[0];
        assert_eq!(
            m.start,
            CellXY::new((first % w + 2) as i32, (first / w + 1) as i32)
        );
        let dir = std::env::temp_dir().join(format!("pcdp-map-gen16-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.png");
        m.write(&path).unwrap();
        assert_eq!(MapFile::read(&path).unwrap(), m);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_round_trip_gives_the_generated_map() {
        let dir = std::env::temp_dir().join(format!("pcdp-map-gen-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (size, seed) in [(100.0, 3), (140.0, 4), (35.0, 5)] {
            let m = generate(&GeneratorParams::for_size(size).unwrap(), seed).unwrap();
            let path = dir.join(format!("{size}-{seed}.png"));
            m.write(&path).unwrap();
            assert_eq!(MapFile::read(&path).unwrap(), m, "{size} m seed {seed}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn statistics_match_dare() {
        let Some(files) = dare_files(200) else {
            return;
        };
        let dare: Vec<Stats> = files
            .iter()
            .map(|p| stats(&MapFile::read(p).unwrap()))
            .collect();
        let (_, dare_npa) = summary("dare-train sample", &dare);
        for (size, seeds) in [(100.0, 0..50), (140.0, 0..20)] {
            let ours = gen_stats(size, seeds);
            let (_, npa) = summary(&format!("generator {size} m"), &ours);
            for (i, s) in ours.iter().enumerate() {
                assert!(
                    (0.36..=0.45).contains(&s.free_fraction),
                    "{size} m seed {i}: free fraction {}",
                    s.free_fraction
                );
            }
            assert!(
                (npa / dare_npa - 1.0).abs() < 0.05,
                "{size} m: nodes per 100 m^2 {npa:.3} vs DARE {dare_npa:.3}"
            );
        }
    }

    /// The full calibration run behind the module docs (about a minute).
    #[test]
    #[ignore = "slow: all of dare-train and 1300 generated maps"]
    fn calibration_report() {
        if let Some(files) = dare_files(4000) {
            let dare: Vec<Stats> = files
                .iter()
                .map(|p| stats(&MapFile::read(p).unwrap()))
                .collect();
            summary("dare-train", &dare);
        }
        summary("generator 100 m", &gen_stats(100.0, 0..1000));
        summary("generator 140 m", &gen_stats(140.0, 0..300));
        let t = std::time::Instant::now();
        let big = generate(&GeneratorParams::for_size(MAX_SIZE_M).unwrap(), 1).unwrap();
        println!("{MAX_SIZE_M} m map in {:?}", t.elapsed());
        summary("generator 500 m", &[stats(&big)]);
        let dir = Path::new("/tmp/genmaps");
        std::fs::create_dir_all(dir).unwrap();
        for (size, seed) in [(100.0, 1), (100.0, 2), (100.0, 3), (140.0, 1)] {
            let m = generate(&GeneratorParams::for_size(size).unwrap(), seed).unwrap();
            m.write(&dir.join(format!("gen-{size}m-{seed}.png")))
                .unwrap();
        }
    }
}
