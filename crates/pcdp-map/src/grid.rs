//! Occupancy grids and the world frame.
//!
//! Cells are 0.4 m squares. A cell is addressed by `CellXY { x, y }` with `x` the image column and
//! `y` the image row (so `y` grows downwards in the image). The world frame of DARE puts its origin
//! at the centre of the start cell: `world = (cell - start) * CELL_SIZE_M`.

/// Side of one grid cell in metres (DARE's `CELL_SIZE`).
pub const CELL_SIZE_M: f64 = 0.4;

/// What is known about one cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
#[repr(u8)]
pub enum Cell {
    /// Not observed yet (only in beliefs).
    #[default]
    Unknown = 0,
    /// Traversable.
    Free = 1,
    /// An obstacle.
    Occupied = 2,
}

/// Integer cell coordinates: `x` = column, `y` = row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct CellXY {
    /// Column.
    pub x: i32,
    /// Row.
    pub y: i32,
}

impl CellXY {
    /// A cell from its column and row.
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }

    /// Euclidean distance to `other`, in cells.
    pub fn dist_cells(self, other: CellXY) -> f64 {
        let dx = f64::from(self.x - other.x);
        let dy = f64::from(self.y - other.y);
        (dx * dx + dy * dy).sqrt()
    }
}

/// A rectangular grid of cells stored row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    cells: Vec<Cell>,
}

impl OccupancyGrid {
    /// A `width` x `height` grid filled with `fill`.
    pub fn filled(width: usize, height: usize, fill: Cell) -> Self {
        Self {
            width,
            height,
            cells: vec![fill; width * height],
        }
    }

    /// A grid from row-major cells; `None` when the length is not `width * height`.
    pub fn from_cells(width: usize, height: usize, cells: Vec<Cell>) -> Option<Self> {
        (cells.len() == width * height).then_some(Self {
            width,
            height,
            cells,
        })
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Row-major cells.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Whether `c` lies inside the grid.
    #[inline]
    pub fn contains(&self, c: CellXY) -> bool {
        c.x >= 0 && c.y >= 0 && (c.x as usize) < self.width && (c.y as usize) < self.height
    }

    /// Row-major index of an in-grid cell.
    #[inline]
    pub fn index(&self, c: CellXY) -> usize {
        debug_assert!(self.contains(c));
        c.y as usize * self.width + c.x as usize
    }

    /// The cell at a row-major index.
    #[inline]
    pub fn cell_at(&self, index: usize) -> CellXY {
        CellXY::new((index % self.width) as i32, (index / self.width) as i32)
    }

    /// The value of `c`, or `None` outside the grid.
    #[inline]
    pub fn get(&self, c: CellXY) -> Option<Cell> {
        self.contains(c).then(|| self.cells[self.index(c)])
    }

    /// The value at a row-major index.
    #[inline]
    pub fn get_index(&self, index: usize) -> Cell {
        self.cells[index]
    }

    /// Sets an in-grid cell.
    #[inline]
    pub fn set(&mut self, c: CellXY, value: Cell) {
        let i = self.index(c);
        self.cells[i] = value;
    }

    /// Whether `c` is inside and free.
    #[inline]
    pub fn is_free(&self, c: CellXY) -> bool {
        self.get(c) == Some(Cell::Free)
    }

    /// Number of cells equal to `value`.
    pub fn count(&self, value: Cell) -> usize {
        self.cells.iter().filter(|&&c| c == value).count()
    }

    /// The cells 8-connected to `seed` through free cells (a mask, row-major); all false if
    /// `seed` is not free.
    pub fn free_component(&self, seed: CellXY) -> Vec<bool> {
        let mut mask = vec![false; self.cells.len()];
        if !self.is_free(seed) {
            return mask;
        }
        let mut stack = vec![seed];
        mask[self.index(seed)] = true;
        while let Some(c) = stack.pop() {
            for n in neighbours8(c) {
                if self.is_free(n) {
                    let i = self.index(n);
                    if !mask[i] {
                        mask[i] = true;
                        stack.push(n);
                    }
                }
            }
        }
        mask
    }
}

/// The 8 neighbours of a cell (some may lie outside a grid).
#[inline]
pub fn neighbours8(c: CellXY) -> [CellXY; 8] {
    [
        CellXY::new(c.x - 1, c.y - 1),
        CellXY::new(c.x, c.y - 1),
        CellXY::new(c.x + 1, c.y - 1),
        CellXY::new(c.x - 1, c.y),
        CellXY::new(c.x + 1, c.y),
        CellXY::new(c.x - 1, c.y + 1),
        CellXY::new(c.x, c.y + 1),
        CellXY::new(c.x + 1, c.y + 1),
    ]
}

/// Converts between cells and world metres for a map whose origin is `start`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WorldFrame {
    /// The cell at the world origin.
    pub start: CellXY,
}

impl WorldFrame {
    /// World position (metres) of a cell's centre.
    pub fn world_from_cell(&self, c: CellXY) -> [f64; 2] {
        [
            f64::from(c.x - self.start.x) * CELL_SIZE_M,
            f64::from(c.y - self.start.y) * CELL_SIZE_M,
        ]
    }

    /// The cell containing a world position (nearest cell centre).
    pub fn cell_from_world(&self, p: [f64; 2]) -> CellXY {
        CellXY::new(
            self.start.x + (p[0] / CELL_SIZE_M).round() as i32,
            self.start.y + (p[1] / CELL_SIZE_M).round() as i32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_frame_round_trips_and_puts_start_at_origin() {
        let f = WorldFrame {
            start: CellXY::new(83, 81),
        };
        assert_eq!(f.world_from_cell(CellXY::new(83, 81)), [0.0, 0.0]);
        let p = f.world_from_cell(CellXY::new(93, 71));
        assert!((p[0] - 4.0).abs() < 1e-9 && (p[1] + 4.0).abs() < 1e-9);
        assert_eq!(f.cell_from_world(p), CellXY::new(93, 71));
    }

    #[test]
    fn free_component_is_eight_connected_and_stops_at_walls() {
        // Two free cells touching only diagonally are connected; a walled-off cell is not.
        let mut g = OccupancyGrid::filled(5, 5, Cell::Occupied);
        g.set(CellXY::new(1, 1), Cell::Free);
        g.set(CellXY::new(2, 2), Cell::Free);
        g.set(CellXY::new(4, 4), Cell::Free);
        let m = g.free_component(CellXY::new(1, 1));
        assert!(m[g.index(CellXY::new(2, 2))]);
        assert!(!m[g.index(CellXY::new(4, 4))]);
        assert_eq!(m.iter().filter(|&&b| b).count(), 2);
        assert!(g.free_component(CellXY::new(0, 0)).iter().all(|&b| !b));
    }
}
