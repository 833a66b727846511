//! Walls of the true map as few axis-aligned rectangles (one static collider each).
//!
//! Every cell that is not free (occupied, or unknown in the truth) is a wall. Runs of wall
//! cells along each row are merged, and a run continues downward while the next row has the
//! same run, so a 350 x 350 map of rooms and corridors becomes a few hundred rectangles instead
//! of tens of thousands of cells.

use pcdp_map::{Cell, OccupancyGrid};

/// A rectangle of cells: columns `x0..x1`, rows `y0..y1` (half-open).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellRect {
    /// First column.
    pub x0: usize,
    /// First row.
    pub y0: usize,
    /// One past the last column.
    pub x1: usize,
    /// One past the last row.
    pub y1: usize,
}

impl CellRect {
    /// Cells covered.
    pub fn area(&self) -> usize {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
}

/// The wall rectangles of `truth`: disjoint, covering exactly its non-free cells.
pub fn wall_rects(truth: &OccupancyGrid) -> Vec<CellRect> {
    let (w, h) = (truth.width(), truth.height());
    let wall = |x: usize, y: usize| truth.cells()[y * w + x] != Cell::Free;
    let mut done: Vec<CellRect> = Vec::new();
    // Rectangles still growing downward, keyed by their column run.
    let mut open: Vec<CellRect> = Vec::new();
    for y in 0..h {
        let mut runs = Vec::new();
        let mut x = 0;
        while x < w {
            if wall(x, y) {
                let start = x;
                while x < w && wall(x, y) {
                    x += 1;
                }
                runs.push((start, x));
            } else {
                x += 1;
            }
        }
        let mut next = Vec::with_capacity(runs.len());
        for (x0, x1) in runs {
            match open.iter().position(|r| r.x0 == x0 && r.x1 == x1) {
                Some(i) => {
                    let mut r = open.swap_remove(i);
                    r.y1 = y + 1;
                    next.push(r);
                }
                None => next.push(CellRect {
                    x0,
                    y0: y,
                    x1,
                    y1: y + 1,
                }),
            }
        }
        done.append(&mut open);
        open = next;
    }
    done.append(&mut open);
    done.sort_by_key(|r| (r.y0, r.x0));
    done
}

#[cfg(test)]
mod tests {
    use super::*;
    use pcdp_map::generator::{GeneratorParams, generate};

    #[test]
    fn rectangles_cover_exactly_the_walls_without_overlap() {
        let map = generate(&GeneratorParams::for_size(60.0).unwrap(), 3).unwrap();
        let t = &map.truth;
        let rects = wall_rects(t);
        let mut covered = vec![0u8; t.width() * t.height()];
        for r in &rects {
            for y in r.y0..r.y1 {
                for x in r.x0..r.x1 {
                    covered[y * t.width() + x] += 1;
                }
            }
        }
        for (i, &c) in t.cells().iter().enumerate() {
            assert_eq!(covered[i], u8::from(c != Cell::Free), "cell {i}");
        }
        let walls = t.cells().iter().filter(|&&c| c != Cell::Free).count();
        assert!(
            rects.len() * 20 < walls,
            "{} rects for {walls} cells",
            rects.len()
        );
    }
}
