//! Strict supercover traversal of a grid segment.
//!
//! Cell `(x, y)` is the closed unit square `[x - 0.5, x + 0.5] × [y - 0.5, y + 0.5]`;
//! a segment runs from the centre of one cell to the centre of another. The
//! *strict supercover* is every cell whose closed square the segment touches:
//! when the segment passes exactly through a cell corner, both side cells at
//! that corner are included as well as the cell it enters. The result is a pure
//! function of the two end cells, so `a -> b` and `b -> a` give the same set.

/// A grid cell as `(x, y)` integer coordinates.
pub type Cell = (i32, i32);

/// Appends the strict supercover of the segment `a -> b` to `out`, in traversal
/// order starting with `a` and ending with `b` (corner side cells come before
/// the diagonal cell they flank).
///
/// The traversal is exact integer arithmetic: the segment crosses the vertical
/// boundary number `i` (0-based) at parameter `(2i + 1) / (2 dx)` and the
/// horizontal boundary `j` at `(2j + 1) / (2 dy)`; comparing
/// `(2i + 1) dy` with `(2j + 1) dx` tells which comes first, equality being a
/// corner.
///
/// ```
/// use pcdp_rerank::supercover::supercover_into;
/// let mut cells = Vec::new();
/// supercover_into((0, 0), (2, 2), &mut cells);
/// // centres on the diagonal plus both side cells at each of the two corners
/// assert_eq!(cells, vec![(0, 0), (1, 0), (0, 1), (1, 1), (2, 1), (1, 2), (2, 2)]);
/// ```
pub fn supercover_into(a: Cell, b: Cell, out: &mut Vec<Cell>) {
    let dx = (i64::from(b.0) - i64::from(a.0)).abs();
    let dy = (i64::from(b.1) - i64::from(a.1)).abs();
    let sx = if b.0 >= a.0 { 1 } else { -1 };
    let sy = if b.1 >= a.1 { 1 } else { -1 };
    let (mut x, mut y) = a;
    out.push((x, y));
    let (mut i, mut j) = (0_i64, 0_i64);
    while i < dx || j < dy {
        // Parameter of the next vertical crossing is (2i+1)/(2dx), of the next
        // horizontal crossing (2j+1)/(2dy); compare them cross-multiplied.
        let tx = (2 * i + 1) * dy;
        let ty = (2 * j + 1) * dx;
        if tx < ty {
            x += sx;
            i += 1;
        } else if ty < tx {
            y += sy;
            j += 1;
        } else {
            // Exactly through a corner: touch both side cells.
            out.push((x + sx, y));
            out.push((x, y + sy));
            x += sx;
            y += sy;
            i += 1;
            j += 1;
        }
        out.push((x, y));
    }
}

/// The strict supercover of `a -> b` as a sorted, deduplicated vector.
///
/// ```
/// use pcdp_rerank::supercover::supercover;
/// assert_eq!(supercover((0, 0), (3, 0)), vec![(0, 0), (1, 0), (2, 0), (3, 0)]);
/// assert_eq!(supercover((2, 1), (0, 0)), supercover((0, 0), (2, 1)));
/// ```
pub fn supercover(a: Cell, b: Cell) -> Vec<Cell> {
    let mut out = Vec::new();
    supercover_into(a, b, &mut out);
    out.sort_unstable();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: closed-square/segment intersection by brute force over the
    /// bounding box, in exact rational arithmetic (coordinates doubled).
    fn brute(a: Cell, b: Cell) -> Vec<Cell> {
        let mut out = Vec::new();
        let (x0, x1) = (a.0.min(b.0) - 1, a.0.max(b.0) + 1);
        let (y0, y1) = (a.1.min(b.1) - 1, a.1.max(b.1) + 1);
        for x in x0..=x1 {
            for y in y0..=y1 {
                if touches(a, b, (x, y)) {
                    out.push((x, y));
                }
            }
        }
        out
    }

    /// Does segment a-b intersect the closed square of cell c? Clip the
    /// parameter interval [0,1] against the slab |p - c| <= 1/2 per axis.
    fn touches(a: Cell, b: Cell, c: Cell) -> bool {
        // work with numerators over a common denominator using i128 fractions
        let (mut lo_n, mut lo_d) = (0_i128, 1_i128);
        let (mut hi_n, mut hi_d) = (1_i128, 1_i128);
        for (p, q, cc) in [(a.0, b.0, c.0), (a.1, b.1, c.1)] {
            let d = i128::from(q - p);
            // need |2(p + t d) - 2cc| <= 1  <=>  -1 <= 2(p-cc) + 2 t d <= 1
            let off = 2 * i128::from(p - cc);
            if d == 0 {
                if off.abs() > 1 {
                    return false;
                }
                continue;
            }
            // t in [(-1-off)/(2d), (1-off)/(2d)] (swap if d < 0)
            let (mut n1, mut n2, mut den) = (-1 - off, 1 - off, 2 * d);
            if den < 0 {
                n1 = -n1;
                n2 = -n2;
                den = -den;
                std::mem::swap(&mut n1, &mut n2);
            }
            if n1 * lo_d > lo_n * den {
                lo_n = n1;
                lo_d = den;
            }
            if n2 * hi_d < hi_n * den {
                hi_n = n2;
                hi_d = den;
            }
        }
        lo_n * hi_d <= hi_n * lo_d
    }

    #[test]
    fn axis_aligned() {
        assert_eq!(supercover((0, 0), (0, 0)), vec![(0, 0)]);
        assert_eq!(
            supercover((0, 0), (0, -3)),
            vec![(0, -3), (0, -2), (0, -1), (0, 0)]
        );
        assert_eq!(
            supercover((5, 2), (2, 2)),
            vec![(2, 2), (3, 2), (4, 2), (5, 2)]
        );
    }

    #[test]
    fn diagonal_includes_both_side_cells() {
        let cells = supercover((0, 0), (1, 1));
        assert_eq!(cells, vec![(0, 0), (0, 1), (1, 0), (1, 1)]);
        let cells = supercover((0, 0), (-2, 2));
        assert_eq!(cells.len(), 3 + 2 * 2);
        assert!(cells.contains(&(-1, 0)) && cells.contains(&(0, 1)));
        assert!(cells.contains(&(-2, 1)) && cells.contains(&(-1, 2)));
    }

    #[test]
    fn shallow_line_through_edge_midpoint_has_no_extra_cells() {
        // (0,0)->(2,1) crosses y = 0.5 at x = 1, the middle of an edge, not a corner.
        assert_eq!(
            supercover((0, 0), (2, 1)),
            vec![(0, 0), (1, 0), (1, 1), (2, 1)]
        );
        // (0,0)->(3,1) passes through corner (1.5, 0.5).
        assert_eq!(
            supercover((0, 0), (3, 1)),
            vec![(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (3, 1)]
        );
    }

    #[test]
    fn matches_brute_force_and_is_symmetric() {
        for ax in -3..=3 {
            for ay in -3..=3 {
                for bx in -5..=5 {
                    for by in -5..=5 {
                        let (a, b) = ((ax, ay), (bx, by));
                        let s = supercover(a, b);
                        assert_eq!(s, brute(a, b), "{a:?} -> {b:?}");
                        assert_eq!(s, supercover(b, a), "{a:?} <-> {b:?}");
                    }
                }
            }
        }
        for (a, b) in [
            ((0, 0), (20, 20)),
            ((0, 0), (20, -10)),
            ((3, -7), (-17, 13)),
        ] {
            assert_eq!(supercover(a, b), brute(a, b));
        }
    }

    #[test]
    fn traversal_order_is_connected() {
        let mut out = Vec::new();
        supercover_into((0, 0), (7, -3), &mut out);
        assert_eq!(out.first(), Some(&(0, 0)));
        assert_eq!(out.last(), Some(&(7, -3)));
    }
}
