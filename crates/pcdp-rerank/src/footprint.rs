//! Which grid cells a lattice path occupies.

use crate::supercover::{Cell, supercover_into};

/// How a lattice path is turned into a set of traversed cells.
///
/// A path is a start cell plus a list of step displacements (in cells); each
/// step is a straight segment between cell centres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Footprint {
    /// The strict supercover of every segment (the paper's default): every
    /// cell whose closed square the path touches, see [`crate::supercover`].
    #[default]
    Supercover,
    /// The supercover plus every cell whose centre lies within
    /// `half_width_cells` cell widths (Euclidean) of the path. With a half
    /// width of 0 this equals [`Footprint::Supercover`].
    Corridor {
        /// Half width of the corridor, in cells.
        half_width_cells: u32,
    },
}

impl Footprint {
    /// The sorted, deduplicated cells of the path `start, start + steps[0], ...`.
    ///
    /// ```
    /// use pcdp_rerank::Footprint;
    /// let line = Footprint::Supercover.cells((0, 0), &[(3, 0)]);
    /// assert_eq!(line, vec![(0, 0), (1, 0), (2, 0), (3, 0)]);
    /// let wide = Footprint::Corridor { half_width_cells: 1 }.cells((0, 0), &[(3, 0)]);
    /// assert_eq!(wide.len(), 4 * 3 + 2); // three rows plus the end caps (-1,0), (4,0)
    /// ```
    pub fn cells(&self, start: Cell, steps: &[Cell]) -> Vec<Cell> {
        let mut out = Vec::new();
        let mut a = start;
        for &(dx, dy) in steps {
            let b = (a.0 + dx, a.1 + dy);
            supercover_into(a, b, &mut out);
            if let Footprint::Corridor { half_width_cells } = *self {
                corridor_into(a, b, half_width_cells, &mut out);
            }
            a = b;
        }
        if steps.is_empty() {
            supercover_into(a, a, &mut out);
            if let Footprint::Corridor { half_width_cells } = *self {
                corridor_into(a, a, half_width_cells, &mut out);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Appends every cell whose centre is within `r` cells of segment `a -> b`
/// (exact integer test).
fn corridor_into(a: Cell, b: Cell, r: u32, out: &mut Vec<Cell>) {
    let r = i64::from(r);
    let (ax, ay, bx, by) = (
        i64::from(a.0),
        i64::from(a.1),
        i64::from(b.0),
        i64::from(b.1),
    );
    let (dx, dy) = (bx - ax, by - ay);
    let len2 = i128::from(dx * dx + dy * dy);
    let r2 = i128::from(r * r);
    for x in ax.min(bx) - r..=ax.max(bx) + r {
        for y in ay.min(by) - r..=ay.max(by) + r {
            let (wx, wy) = (x - ax, y - ay);
            let t = i128::from(wx * dx + wy * dy);
            let inside = if len2 == 0 || t <= 0 {
                i128::from(wx * wx + wy * wy) <= r2
            } else if t >= len2 {
                let (ex, ey) = (x - bx, y - by);
                i128::from(ex * ex + ey * ey) <= r2
            } else {
                let cross = i128::from(dx * wy - dy * wx);
                cross * cross <= r2 * len2
            };
            if inside {
                // Cells are i32 by construction of the bounding box around i32 ends.
                out.push((x as i32, y as i32));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corridor_zero_equals_supercover() {
        let steps = [(20, 10), (-10, 0), (0, -20), (20, 20)];
        assert_eq!(
            Footprint::Corridor {
                half_width_cells: 0
            }
            .cells((3, 4), &steps),
            Footprint::Supercover.cells((3, 4), &steps)
        );
    }

    #[test]
    fn corridor_contains_supercover_and_grows() {
        let steps = [(20, 20), (10, -20)];
        let s = Footprint::Supercover.cells((0, 0), &steps);
        let c1 = Footprint::Corridor {
            half_width_cells: 1,
        }
        .cells((0, 0), &steps);
        let c3 = Footprint::Corridor {
            half_width_cells: 3,
        }
        .cells((0, 0), &steps);
        assert!(s.iter().all(|c| c1.binary_search(c).is_ok()));
        assert!(c1.iter().all(|c| c3.binary_search(c).is_ok()));
        assert!(c3.len() > c1.len() && c1.len() > s.len());
    }

    #[test]
    fn empty_path_is_start_cell() {
        assert_eq!(Footprint::Supercover.cells((1, 2), &[]), vec![(1, 2)]);
        assert_eq!(
            Footprint::Corridor {
                half_width_cells: 1
            }
            .cells((0, 0), &[])
            .len(),
            5
        );
    }

    #[test]
    fn zero_steps_add_nothing() {
        let a = Footprint::Supercover.cells((0, 0), &[(10, 0), (0, 0), (0, 10)]);
        let b = Footprint::Supercover.cells((0, 0), &[(10, 0), (0, 10)]);
        assert_eq!(a, b);
    }
}
