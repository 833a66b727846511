//! Frontiers: free belief cells next to unknown space, thinned to one point per 1.6 m square.
//!
//! A frontier cell is a free belief cell with 2 to 7 unknown cells among its 8 neighbours (cells
//! outside the map do not count as unknown), as in DARE. Thinning keeps one representative per
//! 4 x 4-cell (1.6 m) bin; bins are aligned to the start cell. The representative is the bin's
//! frontier cell nearest the bin's first cell (DARE keeps the point nearest the voxel corner);
//! ties go to the smaller `(y, x)`. DARE truncates voxel indices toward zero, which makes the bins
//! around the origin twice as wide; we use floor so every bin is 1.6 m.

use crate::grid::{Cell, CellXY, OccupancyGrid, neighbours8};

/// Side of a thinning bin in cells (1.6 m).
pub const FRONTIER_BIN_CELLS: i32 = 4;

/// Whether `c` is a frontier cell of `belief`.
#[inline]
pub fn is_frontier(belief: &OccupancyGrid, c: CellXY) -> bool {
    if belief.get(c) != Some(Cell::Free) {
        return false;
    }
    let unknown = neighbours8(c)
        .iter()
        .filter(|&&n| belief.get(n) == Some(Cell::Unknown))
        .count();
    (2..=7).contains(&unknown)
}

/// How the thinned frontier points changed in an update.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FrontierChange {
    /// Points that appeared (sorted).
    pub added: Vec<CellXY>,
    /// Points that disappeared (sorted).
    pub removed: Vec<CellXY>,
}

impl FrontierChange {
    /// Whether nothing changed.
    pub fn is_empty(&self) -> bool {
        self.added.is_empty() && self.removed.is_empty()
    }
}

/// The frontier cells of a belief and their thinned points, kept up to date incrementally.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrontierSet {
    width: usize,
    height: usize,
    /// Cell of the bin grid's first bin corner (may lie outside the map).
    bin_origin: CellXY,
    bins_x: usize,
    bins_y: usize,
    frontier: Vec<bool>,
    /// Representative cell per bin (row-major bins).
    points: Vec<Option<CellXY>>,
    count: usize,
}

impl FrontierSet {
    /// The frontiers of `belief`, thinned in bins aligned to `start`.
    pub fn new(belief: &OccupancyGrid, start: CellXY) -> Self {
        let b = FRONTIER_BIN_CELLS;
        let bin_origin = CellXY::new(
            start.x - b * start.x.div_euclid(b) - if start.x % b == 0 { 0 } else { b },
            start.y - b * start.y.div_euclid(b) - if start.y % b == 0 { 0 } else { b },
        );
        let bins = |len: usize, o: i32| ((len as i32 - 1 - o).div_euclid(b) + 1) as usize;
        let (width, height) = (belief.width(), belief.height());
        let bins_x = bins(width, bin_origin.x);
        let bins_y = bins(height, bin_origin.y);
        let mut set = Self {
            width,
            height,
            bin_origin,
            bins_x,
            bins_y,
            frontier: vec![false; width * height],
            points: vec![None; bins_x * bins_y],
            count: 0,
        };
        for i in 0..width * height {
            set.frontier[i] = is_frontier(belief, belief.cell_at(i));
        }
        for bin in 0..set.points.len() {
            set.points[bin] = set.representative(bin);
        }
        set.count = set.points.iter().flatten().count();
        set
    }

    /// Number of thinned frontier points.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether there are no frontier points.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Whether the cell at a row-major index is a frontier cell (before thinning).
    pub fn is_frontier_cell(&self, index: usize) -> bool {
        self.frontier[index]
    }

    /// The thinned frontier points, in bin order (row-major by bin).
    pub fn points(&self) -> impl Iterator<Item = CellXY> + '_ {
        self.points.iter().flatten().copied()
    }

    /// Thinned points whose bins intersect the cell box `[lo, hi]`.
    pub fn points_in_box(&self, lo: CellXY, hi: CellXY) -> impl Iterator<Item = CellXY> + '_ {
        let (bx0, by0) = self.bin_of_clamped(lo);
        let (bx1, by1) = self.bin_of_clamped(hi);
        (by0..=by1).flat_map(move |by| {
            (bx0..=bx1).filter_map(move |bx| self.points[by * self.bins_x + bx])
        })
    }

    /// Updates after the cells at `revealed` (row-major indices) became known in `belief`.
    pub fn update(&mut self, belief: &OccupancyGrid, revealed: &[u32]) -> FrontierChange {
        let mut bins = Vec::new();
        for &i in revealed {
            let c = belief.cell_at(i as usize);
            for n in std::iter::once(c).chain(neighbours8(c)) {
                if !belief.contains(n) {
                    continue;
                }
                let j = belief.index(n);
                let f = is_frontier(belief, n);
                if self.frontier[j] != f {
                    self.frontier[j] = f;
                    let (bx, by) = self.bin_of_clamped(n);
                    bins.push(by * self.bins_x + bx);
                }
            }
        }
        bins.sort_unstable();
        bins.dedup();
        let mut change = FrontierChange::default();
        for bin in bins {
            let new = self.representative(bin);
            let old = self.points[bin];
            if new != old {
                change.removed.extend(old);
                change.added.extend(new);
                self.count = self.count + usize::from(new.is_some()) - usize::from(old.is_some());
                self.points[bin] = new;
            }
        }
        change.added.sort_unstable();
        change.removed.sort_unstable();
        change
    }

    fn bin_of_clamped(&self, c: CellXY) -> (usize, usize) {
        let b = FRONTIER_BIN_CELLS;
        let bx = (c.x - self.bin_origin.x)
            .div_euclid(b)
            .clamp(0, self.bins_x as i32 - 1);
        let by = (c.y - self.bin_origin.y)
            .div_euclid(b)
            .clamp(0, self.bins_y as i32 - 1);
        (bx as usize, by as usize)
    }

    fn representative(&self, bin: usize) -> Option<CellXY> {
        let b = FRONTIER_BIN_CELLS;
        let corner = CellXY::new(
            self.bin_origin.x + b * (bin % self.bins_x) as i32,
            self.bin_origin.y + b * (bin / self.bins_x) as i32,
        );
        let mut best: Option<(i32, CellXY)> = None;
        for y in corner.y.max(0)..(corner.y + b).min(self.height as i32) {
            for x in corner.x.max(0)..(corner.x + b).min(self.width as i32) {
                if self.frontier[y as usize * self.width + x as usize] {
                    let d = (x - corner.x).pow(2) + (y - corner.y).pow(2);
                    // Row-major scan: the first cell at the smallest distance has the smallest (y, x).
                    if best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, CellXY::new(x, y)));
                    }
                }
            }
        }
        best.map(|(_, c)| c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::Sensor;

    #[test]
    fn frontier_needs_two_to_seven_unknown_neighbours() {
        let mut b = OccupancyGrid::filled(5, 5, Cell::Unknown);
        b.set(CellXY::new(2, 2), Cell::Free);
        // 8 unknown neighbours: not a frontier (an isolated speck).
        assert!(!is_frontier(&b, CellXY::new(2, 2)));
        b.set(CellXY::new(1, 2), Cell::Free);
        assert!(is_frontier(&b, CellXY::new(2, 2)));
        // A corner cell of the map has only 3 in-map neighbours.
        let mut c = OccupancyGrid::filled(3, 3, Cell::Free);
        c.set(CellXY::new(1, 0), Cell::Unknown);
        assert!(!is_frontier(&c, CellXY::new(0, 0)));
        c.set(CellXY::new(1, 1), Cell::Unknown);
        assert!(is_frontier(&c, CellXY::new(0, 0)));
        assert!(!is_frontier(&c, CellXY::new(1, 1)));
    }

    #[test]
    fn incremental_update_equals_recomputation_along_a_walk() {
        let mut truth = OccupancyGrid::filled(160, 120, Cell::Free);
        for k in 20..140 {
            truth.set(CellXY::new(k, 60), Cell::Occupied);
            truth.set(CellXY::new(80, k.min(119)), Cell::Occupied);
        }
        let start = CellXY::new(30, 30);
        let mut belief = OccupancyGrid::filled(160, 120, Cell::Unknown);
        let sensor = Sensor::default();
        let mut set = FrontierSet::new(&belief, start);
        assert!(set.is_empty());
        for at in [
            start,
            CellXY::new(60, 40),
            CellXY::new(100, 20),
            CellXY::new(130, 90),
        ] {
            let before: Vec<_> = set.points().collect();
            let scan = sensor.sense(&truth, &mut belief, at);
            let change = set.update(&belief, &scan.revealed);
            let fresh = FrontierSet::new(&belief, start);
            assert_eq!(set, fresh);
            // The reported change turns the old point set into the new one.
            let mut expect: Vec<_> = before
                .into_iter()
                .filter(|p| !change.removed.contains(p))
                .chain(change.added.clone())
                .collect();
            expect.sort();
            let mut now: Vec<_> = set.points().collect();
            now.sort();
            assert_eq!(now, expect);
            assert!(!set.is_empty());
        }
        // Thinning: no two points share a 4 x 4 bin aligned to the start.
        let pts: Vec<_> = set.points().collect();
        let mut bins: Vec<_> = pts
            .iter()
            .map(|p| ((p.x - 30).div_euclid(4), (p.y - 30).div_euclid(4)))
            .collect();
        bins.sort();
        bins.dedup();
        assert_eq!(bins.len(), pts.len());
    }
}
