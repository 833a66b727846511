//! Supercover grid traversal: every cell a straight segment between two cell centres touches.
//!
//! When the segment passes exactly through a cell corner both side cells are visited, so the
//! traversal is 4-connected and a line of sight never leaks between two diagonal obstacles
//! (Bresenham does). The cell set from `a` to `b` equals the set from `b` to `a`.

use crate::grid::CellXY;

/// Visits the cells of the segment from `a` to `b` in order, starting at `a` and ending at `b`.
///
/// `visit` returns `false` to stop early; the function returns `false` when it was stopped.
///
/// ```
/// use pcdp_map::{CellXY, traversal::supercover};
/// let mut cells = Vec::new();
/// supercover(CellXY::new(0, 0), CellXY::new(2, 2), |c| { cells.push((c.x, c.y)); true });
/// // Through two corners: both side cells each time.
/// assert_eq!(cells, [(0, 0), (1, 0), (0, 1), (1, 1), (2, 1), (1, 2), (2, 2)]);
/// ```
#[inline]
pub fn supercover(a: CellXY, b: CellXY, mut visit: impl FnMut(CellXY) -> bool) -> bool {
    let dx = i64::from((b.x - a.x).abs());
    let dy = i64::from((b.y - a.y).abs());
    let sx = if b.x > a.x { 1 } else { -1 };
    let sy = if b.y > a.y { 1 } else { -1 };
    let (mut x, mut y) = (a.x, a.y);
    if !visit(a) {
        return false;
    }
    // ix / iy: vertical / horizontal cell borders crossed so far. The next vertical border is at
    // parameter (2 ix + 1) / (2 dx), the next horizontal one at (2 iy + 1) / (2 dy); compare the
    // cross-multiplied integers.
    let (mut ix, mut iy) = (0i64, 0i64);
    while ix < dx || iy < dy {
        let tx = (2 * ix + 1) * dy;
        let ty = (2 * iy + 1) * dx;
        if tx == ty {
            // Exactly through a corner: both side cells, then the diagonal cell.
            if !visit(CellXY::new(x + sx, y)) || !visit(CellXY::new(x, y + sy)) {
                return false;
            }
            x += sx;
            y += sy;
            ix += 1;
            iy += 1;
        } else if tx < ty {
            x += sx;
            ix += 1;
        } else {
            y += sy;
            iy += 1;
        }
        if !visit(CellXY::new(x, y)) {
            return false;
        }
    }
    true
}

/// The cells of the segment from `a` to `b`, in traversal order.
pub fn supercover_cells(a: CellXY, b: CellXY) -> Vec<CellXY> {
    let mut out = Vec::new();
    supercover(a, b, |c| {
        out.push(c);
        true
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    #[test]
    fn axis_aligned_segments_visit_each_cell_once() {
        let cells = supercover_cells(CellXY::new(3, 2), CellXY::new(-1, 2));
        let xs: Vec<i32> = cells.iter().map(|c| c.x).collect();
        assert_eq!(xs, [3, 2, 1, 0, -1]);
        assert!(cells.iter().all(|c| c.y == 2));
        assert_eq!(
            supercover_cells(CellXY::new(1, 1), CellXY::new(1, 1)),
            [CellXY::new(1, 1)]
        );
    }

    #[test]
    fn shallow_line_crosses_no_corner() {
        // From (0,0) to (10,3): the borders never meet exactly, 10 + 3 + 1 cells.
        let cells = supercover_cells(CellXY::new(0, 0), CellXY::new(10, 3));
        assert_eq!(cells.len(), 14);
    }

    proptest! {
        #[test]
        fn traversal_is_four_connected_symmetric_and_tight(
            ax in -30i32..30, ay in -30i32..30, bx in -30i32..30, by in -30i32..30
        ) {
            let (a, b) = (CellXY::new(ax, ay), CellXY::new(bx, by));
            let fwd = supercover_cells(a, b);
            prop_assert_eq!(fwd[0], a);
            prop_assert_eq!(*fwd.last().unwrap(), b);
            // 4-connected except across a corner, where both side cells precede the diagonal.
            for w in fwd.windows(2) {
                let step = (w[1].x - w[0].x).abs() + (w[1].y - w[0].y).abs();
                prop_assert!(step <= 2);
            }
            let fwd_set: BTreeSet<_> = fwd.iter().copied().collect();
            let bwd_set: BTreeSet<_> = supercover_cells(b, a).into_iter().collect();
            prop_assert_eq!(&fwd_set, &bwd_set);
            prop_assert_eq!(fwd_set.len(), fwd.len());
            // Every visited cell really touches the segment between the centres (distance from
            // the cell centre to the line at most half a diagonal), and every cell the segment
            // passes through the interior of is visited.
            let (dx, dy) = (f64::from(bx - ax), f64::from(by - ay));
            let len = (dx * dx + dy * dy).sqrt();
            for c in &fwd {
                if len > 0.0 {
                    let d = ((f64::from(c.x - ax)) * dy - (f64::from(c.y - ay)) * dx).abs() / len;
                    prop_assert!(d <= 0.5 * 2f64.sqrt() + 1e-9);
                }
            }
            for k in 0..=200 {
                let t = f64::from(k) / 200.0;
                let px = f64::from(ax) + t * dx;
                let py = f64::from(ay) + t * dy;
                // Skip samples on a cell border, where rounding is ambiguous.
                if (px - px.floor() - 0.5).abs() < 1e-6 || (py - py.floor() - 0.5).abs() < 1e-6 {
                    continue;
                }
                let c = CellXY::new(px.round() as i32, py.round() as i32);
                prop_assert!(fwd_set.contains(&c), "missed {:?}", c);
            }
        }

        #[test]
        fn diagonal_obstacle_pairs_block_the_line(x in 0i32..20, y in 0i32..20) {
            // Any segment crossing between two diagonally touching cells visits one of them.
            let a = CellXY::new(x, y);
            let b = CellXY::new(x + 1, y + 1);
            let cells: BTreeSet<_> = supercover_cells(a, b).into_iter().collect();
            prop_assert!(cells.contains(&CellXY::new(x + 1, y)) && cells.contains(&CellXY::new(x, y + 1)));
        }
    }
}
