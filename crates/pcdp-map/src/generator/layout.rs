//! The tile layout of a generated map: rooms, corridors and loops placed on the tile grid, and
//! the pooling of tiles into cells (steps 2 to 4 of the [module documentation](super)).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::*;

/// A rectangle of tiles: `x0..x1`, `y0..y1`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Rect {
    /// Gap in tiles between two rectangles (0 when they touch or overlap), Chebyshev-style.
    pub(super) fn gap(&self, o: &Rect) -> usize {
        let dx = (o.x0.saturating_sub(self.x1)).max(self.x0.saturating_sub(o.x1));
        let dy = (o.y0.saturating_sub(self.y1)).max(self.y0.saturating_sub(o.y1));
        dx.max(dy)
    }

    /// Manhattan gap, used to find near rooms.
    pub(super) fn distance(&self, o: &Rect) -> usize {
        let dx = (o.x0.saturating_sub(self.x1)).max(self.x0.saturating_sub(o.x1));
        let dy = (o.y0.saturating_sub(self.y1)).max(self.y0.saturating_sub(o.y1));
        dx + dy
    }
}

/// The tile layout of one map and the free fraction it pools to.
pub(super) struct TileMap {
    n: usize,
    corridor_penalty: u32,
    free: Vec<bool>,
    /// For each cell index along one axis, the first and last tile it touches.
    cell_tiles: Vec<(usize, usize)>,
    /// Runs of consecutive cells touching the same tiles: (first tile, last tile, cells).
    axis_groups: Vec<(usize, usize, usize)>,
}

pub(super) fn draw_u(rng: &mut ChaCha8Rng, lo: usize, hi_incl: usize) -> usize {
    rng.random_range(lo as u32..=hi_incl as u32) as usize
}

pub(super) fn draw_unit(rng: &mut ChaCha8Rng) -> f64 {
    // 53 random bits, portable.
    (rng.random::<u64>() >> 11) as f64 / (1u64 << 53) as f64
}

impl TileMap {
    pub(super) fn new(params: &GeneratorParams) -> Self {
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

    pub(super) fn is_free(&self, x: usize, y: usize) -> bool {
        self.free[y * self.n + x]
    }

    pub(super) fn cell_free(&self, cx: usize, cy: usize) -> bool {
        let (x0, x1) = self.cell_tiles[cx];
        let (y0, y1) = self.cell_tiles[cy];
        self.is_free(x0, y0) && self.is_free(x1, y0) && self.is_free(x0, y1) && self.is_free(x1, y1)
    }

    /// Free cells / all cells of the pooled grid.
    pub(super) fn free_fraction(&self) -> f64 {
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

    pub(super) fn fill(&mut self, r: &Rect) {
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
    pub(super) fn corridor(&mut self, rng: &mut ChaCha8Rng, a: &Rect, b: &Rect) {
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
    pub(super) fn draw(params: &GeneratorParams, rng: &mut ChaCha8Rng) -> Self {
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
    pub(super) fn to_map(&self, start_block: StartBlock, rng: &mut ChaCha8Rng) -> MapFile {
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
