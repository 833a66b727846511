//! The 4 m node lattice, aligned to the start cell, and its 5 x 5 edge neighbourhood.

use pcdp_map::{CELL_SIZE_M, CellXY};

/// Lattice spacing in cells (4 m, DARE's `NODE_RESOLUTION`).
pub const NODE_SPACING_CELLS: i32 = 10;
/// Lattice spacing in metres.
pub const NODE_SPACING_M: f64 = NODE_SPACING_CELLS as f64 * CELL_SIZE_M;
/// Number of neighbourhood offsets (5 x 5, self included).
pub const NEIGHBOURHOOD: usize = 25;
/// Bit of the self offset in an edge mask.
pub const SELF_BIT: u32 = 12;

/// A lattice point, as a row-major index into the lattice.
pub type LatticeId = u32;

/// The lattice offset `(di, dj)` in `-2..=2` of neighbourhood bit `bit`.
#[inline]
pub const fn offset_of_bit(bit: u32) -> (i32, i32) {
    ((bit % 5) as i32 - 2, (bit / 5) as i32 - 2)
}

/// The bit of lattice offset `(di, dj)`.
#[inline]
pub const fn bit_of_offset(di: i32, dj: i32) -> u32 {
    ((dj + 2) * 5 + di + 2) as u32
}

/// The bit of the opposite offset.
#[inline]
pub const fn opposite_bit(bit: u32) -> u32 {
    24 - bit
}

/// Lattice points of a `width` x `height` grid: every 10th cell in x and y from the start's
/// residue (DARE's node coordinates are multiples of 4 m from the start, inside the map).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lattice {
    /// The cell of lattice point (0, 0).
    pub origin: CellXY,
    /// Lattice columns.
    pub nx: usize,
    /// Lattice rows.
    pub ny: usize,
}

impl Lattice {
    /// The lattice of a grid with the given start cell.
    pub fn new(width: usize, height: usize, start: CellXY) -> Self {
        let s = NODE_SPACING_CELLS;
        let origin = CellXY::new(start.x.rem_euclid(s), start.y.rem_euclid(s));
        let count = |len: usize, o: i32| {
            if (len as i32) > o {
                ((len as i32 - 1 - o) / s + 1) as usize
            } else {
                0
            }
        };
        Self {
            origin,
            nx: count(width, origin.x),
            ny: count(height, origin.y),
        }
    }

    /// Number of lattice points.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the lattice has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The grid cell of a lattice point.
    #[inline]
    pub fn cell(&self, id: LatticeId) -> CellXY {
        let (i, j) = self.ij(id);
        CellXY::new(
            self.origin.x + NODE_SPACING_CELLS * i,
            self.origin.y + NODE_SPACING_CELLS * j,
        )
    }

    /// Lattice column and row of a point.
    #[inline]
    pub fn ij(&self, id: LatticeId) -> (i32, i32) {
        (
            (id as usize % self.nx) as i32,
            (id as usize / self.nx) as i32,
        )
    }

    /// The point at lattice column `i`, row `j`, if inside.
    #[inline]
    pub fn id(&self, i: i32, j: i32) -> Option<LatticeId> {
        (i >= 0 && j >= 0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| (j as usize * self.nx + i as usize) as LatticeId)
    }

    /// The lattice point at a cell, if the cell is one.
    pub fn id_of_cell(&self, c: CellXY) -> Option<LatticeId> {
        let (dx, dy) = (c.x - self.origin.x, c.y - self.origin.y);
        if dx.rem_euclid(NODE_SPACING_CELLS) != 0 || dy.rem_euclid(NODE_SPACING_CELLS) != 0 {
            return None;
        }
        self.id(
            dx.div_euclid(NODE_SPACING_CELLS),
            dy.div_euclid(NODE_SPACING_CELLS),
        )
    }

    /// The neighbour of `id` at neighbourhood bit `bit`, if inside the lattice.
    #[inline]
    pub fn neighbour(&self, id: LatticeId, bit: u32) -> Option<LatticeId> {
        let (i, j) = self.ij(id);
        let (di, dj) = offset_of_bit(bit);
        self.id(i + di, j + dj)
    }

    /// Lattice points whose cells lie in the cell box `[lo, hi]` (clamped to the lattice).
    pub fn ids_in_box(&self, lo: CellXY, hi: CellXY) -> impl Iterator<Item = LatticeId> + '_ {
        let s = NODE_SPACING_CELLS;
        let i0 = (lo.x - self.origin.x).div_euclid(s)
            + i32::from((lo.x - self.origin.x).rem_euclid(s) != 0);
        let j0 = (lo.y - self.origin.y).div_euclid(s)
            + i32::from((lo.y - self.origin.y).rem_euclid(s) != 0);
        let i1 = (hi.x - self.origin.x).div_euclid(s).min(self.nx as i32 - 1);
        let j1 = (hi.y - self.origin.y).div_euclid(s).min(self.ny as i32 - 1);
        let (i0, j0) = (i0.max(0), j0.max(0));
        (j0..=j1).flat_map(move |j| {
            (i0..=i1).map(move |i| (j as usize * self.nx + i as usize) as LatticeId)
        })
    }

    /// Euclidean length in metres of the hop between two lattice points.
    #[inline]
    pub fn hop_m(&self, a: LatticeId, b: LatticeId) -> f64 {
        self.cell(a).dist_cells(self.cell(b)) * CELL_SIZE_M
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_aligned_to_the_start_and_inside_the_map() {
        let l = Lattice::new(250, 250, CellXY::new(83, 81));
        assert_eq!(l.origin, CellXY::new(3, 1));
        assert_eq!((l.nx, l.ny), (25, 25));
        let start = l.id_of_cell(CellXY::new(83, 81)).unwrap();
        assert_eq!(l.cell(start), CellXY::new(83, 81));
        assert_eq!(l.id_of_cell(CellXY::new(84, 81)), None);
        assert_eq!(l.cell(l.id(24, 24).unwrap()), CellXY::new(243, 241));
        let bit = bit_of_offset(2, -1);
        assert_eq!(offset_of_bit(bit), (2, -1));
        assert_eq!(offset_of_bit(opposite_bit(bit)), (-2, 1));
        let n = l.neighbour(start, bit).unwrap();
        assert_eq!(l.cell(n), CellXY::new(103, 71));
        assert!((l.hop_m(start, n) - (20f64 * 20.0 + 10.0 * 10.0).sqrt() * 0.4).abs() < 1e-9);
        let in_box: Vec<_> = l
            .ids_in_box(CellXY::new(80, 80), CellXY::new(104, 92))
            .map(|id| l.cell(id))
            .collect();
        assert_eq!(
            in_box,
            [
                CellXY::new(83, 81),
                CellXY::new(93, 81),
                CellXY::new(103, 81),
                CellXY::new(83, 91),
                CellXY::new(93, 91),
                CellXY::new(103, 91)
            ]
        );
    }
}
