//! The range sensor of DARE: 720 rays over 360 degrees, 20 m range, no noise.
//!
//! Each ray walks the supercover cells from the robot's cell to the cell nearest its end point
//! (rounded, as in DARE), copying the true cell into the belief, and stops after the first
//! obstacle it reveals, at the range limit or at the map edge. The rays are precomputed once as a
//! prefix tree of cell offsets, so cells shared by many rays near the robot are visited once.

use crate::grid::{CELL_SIZE_M, Cell, CellXY, OccupancyGrid};
use crate::traversal::supercover;

/// DARE's sensor range in metres.
pub const SENSOR_RANGE_M: f64 = 20.0;
/// DARE's number of rays (0.5 degree steps).
pub const SENSOR_RAYS: usize = 720;

/// What one sensing changed and saw.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Scan {
    /// Row-major indices of cells that were unknown in the belief and are now known.
    pub revealed: Vec<u32>,
    /// Row-major indices of every cell the rays reached (the sensing footprint), each once.
    pub observed: Vec<u32>,
}

impl Scan {
    /// The bounding box `(min, max)` of the revealed cells, if any.
    pub fn revealed_bounds(&self, grid_width: usize) -> Option<(CellXY, CellXY)> {
        bounds(self.revealed.iter().map(|&i| {
            CellXY::new(
                (i as usize % grid_width) as i32,
                (i as usize / grid_width) as i32,
            )
        }))
    }
}

/// The bounding box of some cells.
pub fn bounds(cells: impl IntoIterator<Item = CellXY>) -> Option<(CellXY, CellXY)> {
    cells.into_iter().fold(None, |acc, c| match acc {
        None => Some((c, c)),
        Some((lo, hi)) => Some((
            CellXY::new(lo.x.min(c.x), lo.y.min(c.y)),
            CellXY::new(hi.x.max(c.x), hi.y.max(c.y)),
        )),
    })
}

/// One cell of the ray tree: its offset from the robot and the range of its children.
#[derive(Clone, Copy, Debug)]
struct RayNode {
    dx: i16,
    dy: i16,
    first_child: u32,
    child_count: u32,
}

/// A precomputed range sensor.
#[derive(Clone, Debug)]
pub struct Sensor {
    range_cells: i32,
    /// Breadth-first prefix tree of all rays; node 0 is the robot's cell.
    nodes: Vec<RayNode>,
    /// Largest offset per axis a ray reaches.
    radius_cells: i32,
}

impl Default for Sensor {
    fn default() -> Self {
        Self::new(SENSOR_RANGE_M, SENSOR_RAYS)
    }
}

impl Sensor {
    /// A sensor of `range_m` metres with `rays` evenly spaced rays (the first along +x).
    pub fn new(range_m: f64, rays: usize) -> Self {
        let range_cells = (range_m / CELL_SIZE_M).round() as i32;
        // Build a trie of offset sequences, then lay it out breadth-first.
        let mut children: Vec<Vec<(i16, i16, usize)>> = vec![Vec::new()];
        let mut offsets: Vec<(i16, i16)> = vec![(0, 0)];
        for k in 0..rays {
            let angle = k as f64 * std::f64::consts::TAU / rays as f64;
            let end = CellXY::new(
                (f64::from(range_cells) * angle.cos()).round() as i32,
                (f64::from(range_cells) * angle.sin()).round() as i32,
            );
            let mut at = 0usize;
            supercover(CellXY::new(0, 0), end, |c| {
                if c.x == 0 && c.y == 0 {
                    return true;
                }
                let (dx, dy) = (c.x as i16, c.y as i16);
                at = match children[at].iter().find(|&&(x, y, _)| (x, y) == (dx, dy)) {
                    Some(&(_, _, n)) => n,
                    None => {
                        let n = offsets.len();
                        offsets.push((dx, dy));
                        children.push(Vec::new());
                        children[at].push((dx, dy, n));
                        n
                    }
                };
                true
            });
        }
        let mut nodes = Vec::with_capacity(offsets.len());
        let mut order = vec![0usize];
        let mut head = 0;
        while head < order.len() {
            let n = order[head];
            head += 1;
            let first_child = (order.len()) as u32;
            for &(_, _, c) in &children[n] {
                order.push(c);
            }
            nodes.push(RayNode {
                dx: offsets[n].0,
                dy: offsets[n].1,
                first_child,
                child_count: children[n].len() as u32,
            });
        }
        Self {
            range_cells,
            nodes,
            radius_cells: range_cells + 1,
        }
    }

    /// Range in cells.
    pub fn range_cells(&self) -> i32 {
        self.range_cells
    }

    /// Largest offset (in cells, per axis) a ray can reach.
    pub fn radius_cells(&self) -> i32 {
        self.radius_cells
    }

    /// Senses from cell `at`: copies what the rays reach from `truth` into `belief`.
    ///
    /// `truth` and `belief` must have the same size and `at` must lie inside.
    pub fn sense(&self, truth: &OccupancyGrid, belief: &mut OccupancyGrid, at: CellXY) -> Scan {
        assert_eq!(
            (truth.width(), truth.height()),
            (belief.width(), belief.height())
        );
        assert!(truth.contains(at), "sensing from {at:?} outside the map");
        let mut scan = Scan::default();
        let mut seen = vec![false; self.nodes.len()];
        // The tree is breadth-first, so a parent always comes before its children: one pass
        // marks which nodes the rays reach.
        seen[0] = true;
        let side = 2 * self.radius_cells + 1;
        let mut visited_cell = vec![false; (side * side) as usize];
        for (n, node) in self.nodes.iter().enumerate() {
            if !seen[n] {
                continue;
            }
            let c = CellXY::new(at.x + i32::from(node.dx), at.y + i32::from(node.dy));
            if !truth.contains(c) {
                continue;
            }
            let i = truth.index(c);
            let slot = ((i32::from(node.dy) + self.radius_cells) * side
                + i32::from(node.dx)
                + self.radius_cells) as usize;
            if !visited_cell[slot] {
                visited_cell[slot] = true;
                scan.observed.push(i as u32);
            }
            let t = truth.get_index(i);
            if belief.get_index(i) == Cell::Unknown {
                belief.set(c, t);
                scan.revealed.push(i as u32);
            }
            if t != Cell::Occupied {
                let first = node.first_child as usize;
                seen[first..first + node.child_count as usize].fill(true);
            }
        }
        scan.revealed.sort_unstable();
        scan.observed.sort_unstable();
        scan
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room(w: usize, h: usize) -> OccupancyGrid {
        let mut g = OccupancyGrid::filled(w, h, Cell::Free);
        for x in 0..w as i32 {
            g.set(CellXY::new(x, 0), Cell::Occupied);
            g.set(CellXY::new(x, h as i32 - 1), Cell::Occupied);
        }
        for y in 0..h as i32 {
            g.set(CellXY::new(0, y), Cell::Occupied);
            g.set(CellXY::new(w as i32 - 1, y), Cell::Occupied);
        }
        g
    }

    #[test]
    fn open_room_is_seen_to_the_range_limit() {
        let truth = room(200, 200);
        let mut belief = OccupancyGrid::filled(200, 200, Cell::Unknown);
        let s = Sensor::default();
        let at = CellXY::new(100, 100);
        let scan = s.sense(&truth, &mut belief, at);
        // Roughly the disk of radius 50 cells: pi * 50^2 = 7854.
        let known = 200 * 200 - belief.count(Cell::Unknown);
        assert_eq!(known, scan.revealed.len());
        assert!((7000..8700).contains(&known), "{known}");
        assert!(belief.get(CellXY::new(150, 100)) == Some(Cell::Free));
        assert!(belief.get(CellXY::new(152, 100)) == Some(Cell::Unknown));
        // Sensing again reveals nothing new but observes the same footprint.
        let again = s.sense(&truth, &mut belief, at);
        assert!(again.revealed.is_empty());
        assert_eq!(again.observed, scan.observed);
    }

    #[test]
    fn rays_stop_after_the_first_obstacle() {
        let mut truth = room(120, 120);
        // A thick wall at x = 60..63.
        for y in 0..120 {
            for x in 60..64 {
                truth.set(CellXY::new(x, y), Cell::Occupied);
            }
        }
        let mut belief = OccupancyGrid::filled(120, 120, Cell::Unknown);
        Sensor::default().sense(&truth, &mut belief, CellXY::new(50, 60));
        assert_eq!(belief.get(CellXY::new(60, 60)), Some(Cell::Occupied));
        assert_eq!(belief.get(CellXY::new(61, 60)), Some(Cell::Unknown));
        assert_eq!(belief.get(CellXY::new(70, 60)), Some(Cell::Unknown));
    }

    #[test]
    fn rays_do_not_leak_through_diagonal_gaps() {
        // A diagonal wall of single cells touching at corners is opaque.
        let mut truth = OccupancyGrid::filled(100, 100, Cell::Free);
        for k in 0..100 {
            truth.set(CellXY::new(k, 99 - k), Cell::Occupied);
        }
        let mut belief = OccupancyGrid::filled(100, 100, Cell::Unknown);
        Sensor::default().sense(&truth, &mut belief, CellXY::new(30, 30));
        for y in 0..100 {
            for x in 0..100 {
                if x + y > 99 {
                    assert_eq!(
                        belief.get(CellXY::new(x, y)),
                        Some(Cell::Unknown),
                        "({x},{y})"
                    );
                }
            }
        }
    }
}
