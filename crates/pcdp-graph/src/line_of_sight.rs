//! Line of sight through the belief by supercover grid traversal.

use pcdp_map::{Cell, CellXY, OccupancyGrid, traversal::supercover};

/// What a segment crosses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sight {
    /// Only known free cells.
    Clear,
    /// An unknown cell first (may clear later).
    Unknown,
    /// An obstacle (or the map edge) first: blocked for good, since known cells never change.
    Blocked,
}

/// Traverses the segment between two cell centres and reports the first non-free cell's kind.
#[inline]
pub fn sight(belief: &OccupancyGrid, a: CellXY, b: CellXY) -> Sight {
    let mut result = Sight::Clear;
    supercover(a, b, |c| match belief.get(c) {
        Some(Cell::Free) => true,
        Some(Cell::Unknown) => {
            result = Sight::Unknown;
            false
        }
        Some(Cell::Occupied) | None => {
            result = Sight::Blocked;
            false
        }
    });
    result
}

/// Whether the segment crosses only known free cells.
#[inline]
pub fn clear(belief: &OccupancyGrid, a: CellXY, b: CellXY) -> bool {
    sight(belief, a, b) == Sight::Clear
}
