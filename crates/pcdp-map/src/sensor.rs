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

/// One cell of the ray tree: its offset from the robot, its slot in the sensing window and the
/// end of its subtree in the depth-first layout.
#[derive(Clone, Copy, Debug)]
struct RayNode {
    dx: i16,
    dy: i16,
    /// Row-major index of the offset in the `(2 radius + 1)^2` window around the robot.
    slot: u32,
    /// One past the last node of this node's subtree: where a ray that stops here resumes.
    subtree_end: u32,
}

/// A precomputed range sensor.
#[derive(Clone, Debug)]
pub struct Sensor {
    range_cells: i32,
    /// Depth-first (pre-order) prefix tree of all rays; node 0 is the robot's cell.
    nodes: Vec<RayNode>,
    /// Largest offset per axis a ray reaches.
    radius_cells: i32,
}

impl Default for Sensor {
    fn default() -> Self {
        Self::new(SENSOR_RANGE_M, SENSOR_RAYS)
    }
}

/// Window states of one sensing: not reached, reached, reached and revealed.
const REACHED: u8 = 1;
const REVEALED: u8 = 2;

impl Sensor {
    /// A sensor of `range_m` metres with `rays` evenly spaced rays (the first along +x).
    pub fn new(range_m: f64, rays: usize) -> Self {
        let range_cells = (range_m / CELL_SIZE_M).round() as i32;
        let radius_cells = range_cells + 1;
        // Build a trie of offset sequences, then lay it out depth-first.
        let mut children: Vec<Vec<usize>> = vec![Vec::new()];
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
                let d = (c.x as i16, c.y as i16);
                at = match children[at].iter().find(|&&n| offsets[n] == d) {
                    Some(&n) => n,
                    None => {
                        let n = offsets.len();
                        offsets.push(d);
                        children.push(Vec::new());
                        children[at].push(n);
                        n
                    }
                };
                true
            });
        }
        let side = 2 * radius_cells + 1;
        let mut nodes = Vec::with_capacity(offsets.len());
        // Pre-order: a node, then each child's subtree in insertion order.
        let mut stack = vec![(0usize, false)];
        let mut open: Vec<usize> = Vec::new(); // layout index of each node on the current path
        while let Some((n, done)) = stack.pop() {
            if done {
                let at = open.pop().expect("a node opened before it closes");
                nodes[at] = RayNode {
                    subtree_end: nodes.len() as u32,
                    ..nodes[at]
                };
                continue;
            }
            let (dx, dy) = offsets[n];
            open.push(nodes.len());
            nodes.push(RayNode {
                dx,
                dy,
                slot: ((i32::from(dy) + radius_cells) * side + i32::from(dx) + radius_cells) as u32,
                subtree_end: 0,
            });
            stack.push((n, true));
            stack.extend(children[n].iter().rev().map(|&c| (c, false)));
        }
        Self {
            range_cells,
            nodes,
            radius_cells,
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
        let r = self.radius_cells;
        let side = (2 * r + 1) as usize;
        let mut window = vec![0u8; side * side];
        let inside = truth.contains(CellXY::new(at.x - r, at.y - r))
            && truth.contains(CellXY::new(at.x + r, at.y + r));
        // Walk the tree depth-first; a ray that ends (an obstacle, the map edge) skips its subtree.
        let mut n = 0;
        while let Some(node) = self.nodes.get(n) {
            let c = CellXY::new(at.x + i32::from(node.dx), at.y + i32::from(node.dy));
            if !inside && !truth.contains(c) {
                n = node.subtree_end as usize;
                continue;
            }
            let i = truth.index(c);
            let t = truth.get_index(i);
            let state = &mut window[node.slot as usize];
            if *state == 0 {
                *state = REACHED;
                if belief.get_index(i) == Cell::Unknown {
                    belief.set(c, t);
                    *state = REVEALED;
                }
            }
            n = if t == Cell::Occupied {
                node.subtree_end as usize
            } else {
                n + 1
            };
        }
        // The window in row order is the grid in row-major order: both lists come out sorted.
        let mut scan = Scan::default();
        let width = truth.width() as i64;
        for (row, states) in window.chunks_exact(side).enumerate() {
            if states.iter().all(|&s| s == 0) {
                continue;
            }
            let y = i64::from(at.y - r) + row as i64;
            let x0 = i64::from(at.x - r);
            for (col, &s) in states.iter().enumerate() {
                if s != 0 {
                    let i = (y * width + x0 + col as i64) as u32;
                    scan.observed.push(i);
                    if s == REVEALED {
                        scan.revealed.push(i);
                    }
                }
            }
        }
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

    /// The sensor's definition, ray by ray, without the tree: each ray copies cells until it
    /// leaves the map or passes its first obstacle.
    fn reference_sense(
        truth: &OccupancyGrid,
        belief: &mut OccupancyGrid,
        at: CellXY,
        range_cells: i32,
    ) -> Scan {
        let mut observed = std::collections::BTreeSet::new();
        let mut revealed = std::collections::BTreeSet::new();
        for k in 0..SENSOR_RAYS {
            let angle = k as f64 * std::f64::consts::TAU / SENSOR_RAYS as f64;
            let end = CellXY::new(
                at.x + (f64::from(range_cells) * angle.cos()).round() as i32,
                at.y + (f64::from(range_cells) * angle.sin()).round() as i32,
            );
            supercover(at, end, |c| {
                let Some(t) = truth.get(c) else {
                    return false;
                };
                let i = truth.index(c) as u32;
                observed.insert(i);
                if belief.get(c) == Some(Cell::Unknown) {
                    belief.set(c, t);
                    revealed.insert(i);
                }
                t != Cell::Occupied
            });
        }
        Scan {
            revealed: revealed.into_iter().collect(),
            observed: observed.into_iter().collect(),
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        /// The tree walk equals the ray-by-ray definition: same belief, same sorted lists, also
        /// near the map's edges and with part of the map already known.
        #[test]
        fn tree_walk_equals_ray_by_ray_sensing(
            seed in 0u64..u64::MAX,
            w in 20usize..140,
            h in 20usize..140,
            density in 0.0f64..0.5,
            known in 0.0f64..0.6,
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let cells = (0..w * h)
                .map(|_| if rng.random_bool(density) { Cell::Occupied } else { Cell::Free })
                .collect();
            let truth = OccupancyGrid::from_cells(w, h, cells).unwrap();
            let mut belief = OccupancyGrid::filled(w, h, Cell::Unknown);
            for i in 0..w * h {
                if rng.random_bool(known) {
                    let c = truth.cell_at(i);
                    belief.set(c, truth.get_index(i));
                }
            }
            let at = CellXY::new(rng.random_range(0..w as i32), rng.random_range(0..h as i32));
            let sensor = Sensor::default();
            let mut expected_belief = belief.clone();
            let expected = reference_sense(&truth, &mut expected_belief, at, sensor.range_cells());
            let scan = sensor.sense(&truth, &mut belief, at);
            proptest::prop_assert_eq!(&scan, &expected);
            proptest::prop_assert!(belief == expected_belief);
        }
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
