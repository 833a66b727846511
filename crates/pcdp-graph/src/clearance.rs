//! Robot-footprint clearance of edges with parry2d: exact distance from the segment to the
//! squares of non-free cells.
//!
//! DARE models a point robot (radius 0). With a radius `r > 0` an edge is kept only when no
//! obstacle or unknown cell square lies within `r` of the segment between the node centres.

use parry2d::math::{Pose, Vector};
use parry2d::query::distance;
use parry2d::shape::{Cuboid, Segment};
use pcdp_map::{CELL_SIZE_M, Cell, CellXY, OccupancyGrid};

use crate::line_of_sight::Sight;

/// Checks the clearance of a segment against the belief.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearance {
    /// Robot radius in metres (0 disables the check).
    pub radius_m: f64,
}

impl Clearance {
    /// Whether the check does anything.
    pub fn is_active(&self) -> bool {
        self.radius_m > 0.0
    }

    /// The clearance verdict of the segment `a`-`b` (cells). `Blocked` when an obstacle is within
    /// the radius, else `Unknown` when an unknown cell is, else `Clear`.
    pub fn sight(&self, belief: &OccupancyGrid, a: CellXY, b: CellXY) -> Sight {
        let r_cells = self.radius_m / CELL_SIZE_M;
        let pad = r_cells.ceil() as i32 + 1;
        let seg = Segment::new(
            Vector::new(a.x as f32, a.y as f32),
            Vector::new(b.x as f32, b.y as f32),
        );
        let square = Cuboid::new(Vector::new(0.5, 0.5));
        let mut verdict = Sight::Clear;
        for y in a.y.min(b.y) - pad..=a.y.max(b.y) + pad {
            for x in a.x.min(b.x) - pad..=a.x.max(b.x) + pad {
                let kind = belief.get(CellXY::new(x, y));
                if kind == Some(Cell::Free)
                    || (verdict == Sight::Unknown && kind == Some(Cell::Unknown))
                {
                    continue;
                }
                let d = distance(
                    &Pose::identity(),
                    &seg,
                    &Pose::translation(x as f32, y as f32),
                    &square,
                )
                .map(|d| f64::from(d.distance))
                .unwrap_or(0.0);
                if d < r_cells {
                    match kind {
                        Some(Cell::Unknown) => verdict = Sight::Unknown,
                        _ => return Sight::Blocked,
                    }
                }
            }
        }
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clearance_rejects_edges_that_graze_walls() {
        let mut g = OccupancyGrid::filled(40, 20, Cell::Free);
        for x in 0..40 {
            g.set(CellXY::new(x, 5), Cell::Occupied);
        }
        let (a, b) = (CellXY::new(5, 7), CellXY::new(35, 7));
        // The segment runs 2 cells (0.8 m) from the wall's centre line, 1.5 cells from its face.
        assert_eq!(Clearance { radius_m: 0.5 }.sight(&g, a, b), Sight::Clear);
        assert_eq!(Clearance { radius_m: 0.7 }.sight(&g, a, b), Sight::Blocked);
        g.set(CellXY::new(20, 9), Cell::Unknown);
        assert_eq!(Clearance { radius_m: 0.5 }.sight(&g, a, b), Sight::Clear);
        assert_eq!(Clearance { radius_m: 0.65 }.sight(&g, a, b), Sight::Blocked);
        let mut h = OccupancyGrid::filled(40, 20, Cell::Free);
        h.set(CellXY::new(20, 9), Cell::Unknown);
        assert_eq!(Clearance { radius_m: 0.65 }.sight(&h, a, b), Sight::Unknown);
    }
}
