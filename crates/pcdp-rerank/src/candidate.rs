//! A candidate trajectory reduced to what the reranker needs.

use crate::error::{RerankError, Result};
use crate::footprint::Footprint;
use crate::supercover::Cell;

/// Default grid cell size of the paper's occupancy grid, in metres (the map's).
pub const DEFAULT_CELL_SIZE: f64 = pcdp_map::grid::CELL_SIZE_M;

/// One candidate trajectory of one agent.
///
/// It holds the sorted, deduplicated set of grid cells it *covers*, its travel
/// cost in metres, an optional predicted gain (new frontier cells, used only
/// when [`crate::Weights::gain`] is non-zero) and optional per-step positions
/// (used only by the conflict term).
///
/// **Overlap definition.** The overlap of two candidates is
/// `|cells(a) ∩ cells(b)|`, the number of distinct grid cells present in both
/// sets, each shared cell counting once however often either path crosses it.
/// Which cells a candidate covers depends on the constructor: the strict
/// supercover of its path (paper default), a corridor around it, or a
/// caller-supplied sensed-cell set.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    cells: Vec<Cell>,
    travel: f64,
    gain: f64,
    waypoints: Vec<[f64; 2]>,
    bbox: Option<[i32; 4]>,
}

/// `[x_min, x_max, y_min, y_max]` of sorted cells, `None` when empty.
fn bbox_of(cells: &[Cell]) -> Option<[i32; 4]> {
    let (first, last) = (cells.first()?, cells.last()?);
    let (y0, y1) = cells.iter().fold((i32::MAX, i32::MIN), |(lo, hi), c| {
        (lo.min(c.1), hi.max(c.1))
    });
    Some([first.0, last.0, y0, y1])
}

fn check_cost(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(RerankError::InvalidCost { what, value })
    }
}

fn check_cell_size(cell_size: f64) -> Result<f64> {
    if cell_size.is_finite() && cell_size > 0.0 {
        Ok(cell_size)
    } else {
        Err(RerankError::InvalidCellSize { cell_size })
    }
}

/// Travel length (metres) and node positions (metres) of a lattice path.
fn path_geometry(start: Cell, steps: &[Cell], cell_size: f64) -> (f64, Vec<[f64; 2]>) {
    let mut travel = 0.0;
    let mut at = start;
    let mut waypoints = Vec::with_capacity(steps.len() + 1);
    waypoints.push([f64::from(at.0) * cell_size, f64::from(at.1) * cell_size]);
    for &(dx, dy) in steps {
        travel += f64::from(dx).hypot(f64::from(dy)) * cell_size;
        at = (at.0 + dx, at.1 + dy);
        waypoints.push([f64::from(at.0) * cell_size, f64::from(at.1) * cell_size]);
    }
    (travel, waypoints)
}

impl Candidate {
    /// A candidate from an explicit cell set (any order, duplicates allowed)
    /// and a travel cost in metres. Rejects a NaN, infinite or negative cost.
    ///
    /// ```
    /// use pcdp_rerank::Candidate;
    /// let c = Candidate::new([(1, 1), (0, 0), (1, 1)], 2.5).unwrap();
    /// assert_eq!(c.cells(), &[(0, 0), (1, 1)]);
    /// assert!(Candidate::new([], f64::NAN).is_err());
    /// ```
    pub fn new(cells: impl IntoIterator<Item = Cell>, travel: f64) -> Result<Self> {
        let travel = check_cost("travel cost", travel)?;
        let mut cells: Vec<Cell> = cells.into_iter().collect();
        cells.sort_unstable();
        cells.dedup();
        Ok(Self {
            bbox: bbox_of(&cells),
            cells,
            travel,
            gain: 0.0,
            waypoints: Vec::new(),
        })
    }

    /// A candidate from a lattice path: `start` cell and step displacements in
    /// cells. Cells come from `footprint`, travel is the cumulative Euclidean
    /// length times `cell_size` (metres), waypoints are the node positions in
    /// metres (start included).
    ///
    /// ```
    /// use pcdp_rerank::{Candidate, Footprint, DEFAULT_CELL_SIZE};
    /// let c = Candidate::from_path((0, 0), &[(10, 0), (0, -10)], DEFAULT_CELL_SIZE,
    ///     Footprint::Supercover).unwrap();
    /// assert!((c.travel() - 8.0).abs() < 1e-12);
    /// assert_eq!(c.cells().len(), 21);
    /// assert_eq!(c.waypoints().len(), 3);
    /// ```
    pub fn from_path(
        start: Cell,
        steps: &[Cell],
        cell_size: f64,
        footprint: Footprint,
    ) -> Result<Self> {
        let cell_size = check_cell_size(cell_size)?;
        let (travel, waypoints) = path_geometry(start, steps, cell_size);
        let cells = footprint.cells(start, steps);
        Ok(Self {
            bbox: bbox_of(&cells),
            cells,
            travel,
            gain: 0.0,
            waypoints,
        })
    }

    /// The "sensed cells" variant: travel and waypoints from the lattice path,
    /// but the covered cells are `sensed`, the unknown cells the caller
    /// predicts the path's nodes will observe.
    ///
    /// ```
    /// use pcdp_rerank::Candidate;
    /// let c = Candidate::from_path_sensed((0, 0), &[(3, 4)], 1.0, [(9, 9), (8, 8)]).unwrap();
    /// assert_eq!(c.cells(), &[(8, 8), (9, 9)]);
    /// assert_eq!(c.travel(), 5.0);
    /// ```
    pub fn from_path_sensed(
        start: Cell,
        steps: &[Cell],
        cell_size: f64,
        sensed: impl IntoIterator<Item = Cell>,
    ) -> Result<Self> {
        let cell_size = check_cell_size(cell_size)?;
        let (travel, waypoints) = path_geometry(start, steps, cell_size);
        let mut c = Self::new(sensed, travel)?;
        c.waypoints = waypoints;
        Ok(c)
    }

    /// Sets the predicted gain (e.g. new frontier cells). Rejects NaN,
    /// infinite or negative values.
    pub fn with_gain(mut self, gain: f64) -> Result<Self> {
        self.gain = check_cost("gain", gain)?;
        Ok(self)
    }

    /// Sets per-step positions in metres (index 0 = start), used by the
    /// conflict term. Rejects non-finite coordinates.
    pub fn with_waypoints(mut self, waypoints: Vec<[f64; 2]>) -> Result<Self> {
        for p in &waypoints {
            for &v in p {
                if !v.is_finite() {
                    return Err(RerankError::InvalidCost {
                        what: "waypoint coordinate",
                        value: v,
                    });
                }
            }
        }
        self.waypoints = waypoints;
        Ok(self)
    }

    /// The covered cells, sorted and deduplicated.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Bounding box `[x_min, x_max, y_min, y_max]` of the cells, `None` if
    /// there are none.
    pub fn bbox(&self) -> Option<[i32; 4]> {
        self.bbox
    }

    /// Travel cost in metres.
    pub fn travel(&self) -> f64 {
        self.travel
    }

    /// Predicted gain (0 unless set).
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// Per-step positions in metres (empty unless known).
    pub fn waypoints(&self) -> &[[f64; 2]] {
        &self.waypoints
    }

    /// `|cells(self) ∩ cells(other)|` by a sorted merge.
    ///
    /// ```
    /// use pcdp_rerank::Candidate;
    /// let a = Candidate::new([(0, 0), (1, 0), (2, 0)], 0.0).unwrap();
    /// let b = Candidate::new([(2, 0), (1, 0), (5, 5)], 0.0).unwrap();
    /// assert_eq!(a.overlap(&b), 2);
    /// ```
    pub fn overlap(&self, other: &Candidate) -> usize {
        let (a, b) = (&self.cells, &other.cells);
        let (mut i, mut j, mut n) = (0, 0, 0);
        while i < a.len() && j < b.len() {
            match a[i].cmp(&b[j]) {
                std::cmp::Ordering::Less => i += 1,
                std::cmp::Ordering::Greater => j += 1,
                std::cmp::Ordering::Equal => {
                    n += 1;
                    i += 1;
                    j += 1;
                }
            }
        }
        n
    }

    /// Number of step indices at which `self` and `other` are within
    /// `distance` metres of each other (only indices both know).
    ///
    /// ```
    /// use pcdp_rerank::Candidate;
    /// let a = Candidate::from_path((0, 0), &[(10, 0)], 0.4, Default::default()).unwrap();
    /// let b = Candidate::from_path((0, 2), &[(10, 0), (10, 0)], 0.4, Default::default()).unwrap();
    /// assert_eq!(a.conflicts(&b, 1.0), 2);
    /// assert_eq!(a.conflicts(&b, 0.5), 0);
    /// ```
    pub fn conflicts(&self, other: &Candidate, distance: f64) -> usize {
        let d2 = distance * distance;
        self.waypoints
            .iter()
            .zip(&other.waypoints)
            .filter(|(p, q)| {
                let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                dx * dx + dy * dy <= d2
            })
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_travel_is_euclidean() {
        let c = Candidate::from_path(
            (0, 0),
            &[(20, 20), (0, 0), (-10, 0)],
            0.4,
            Footprint::Supercover,
        )
        .unwrap();
        let want = (800.0_f64).sqrt() * 0.4 + 4.0;
        assert!((c.travel() - want).abs() < 1e-12);
        assert_eq!(c.waypoints().last(), Some(&[4.0, 8.0]));
    }

    #[test]
    fn rejects_bad_inputs() {
        assert!(matches!(
            Candidate::new([], -1.0),
            Err(RerankError::InvalidCost { value, .. }) if value == -1.0
        ));
        assert!(Candidate::from_path((0, 0), &[], 0.0, Footprint::Supercover).is_err());
        assert!(
            Candidate::new([], 1.0)
                .unwrap()
                .with_gain(f64::NAN)
                .is_err()
        );
        assert!(
            Candidate::new([], 1.0)
                .unwrap()
                .with_waypoints(vec![[0.0, f64::INFINITY]])
                .is_err()
        );
    }

    #[test]
    fn empty_cells_allowed() {
        let a = Candidate::new([], 0.0).unwrap();
        let b = Candidate::new([(0, 0)], 0.0).unwrap();
        assert_eq!(a.overlap(&b), 0);
    }
}
