//! Coordination groups: connected components of the proximity graph.

use crate::error::{RerankError, Result};

/// Default coordination radius `R_local` of the paper, in metres.
pub const DEFAULT_RADIUS: f64 = 25.0;

/// Splits a team into coordination groups.
///
/// Agents `i` and `j` are adjacent when their Euclidean distance is `<= radius`
/// (metres); groups are the connected components of that graph. The order is
/// deterministic: each group is sorted by agent index and groups are sorted by
/// their first agent. A negative or NaN radius, or a non-finite position, is
/// rejected.
///
/// ```
/// use pcdp_rerank::coordination_groups;
/// let pos = [[0.0, 0.0], [100.0, 0.0], [20.0, 0.0], [40.0, 0.0]];
/// let groups = coordination_groups(&pos, 25.0).unwrap();
/// assert_eq!(groups, vec![vec![0, 2, 3], vec![1]]);
/// assert!(coordination_groups(&pos, -1.0).is_err());
/// ```
pub fn coordination_groups(positions: &[[f64; 2]], radius: f64) -> Result<Vec<Vec<usize>>> {
    if radius.is_nan() || radius < 0.0 {
        return Err(RerankError::InvalidRadius { radius });
    }
    for (agent, p) in positions.iter().enumerate() {
        if !p[0].is_finite() || !p[1].is_finite() {
            return Err(RerankError::InvalidPosition {
                agent,
                x: p[0],
                y: p[1],
            });
        }
    }
    let n = positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let r2 = radius * radius;
    for i in 0..n {
        for j in i + 1..n {
            let (dx, dy) = (
                positions[i][0] - positions[j][0],
                positions[i][1] - positions[j][1],
            );
            if dx * dx + dy * dy <= r2 {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                // Keep the smallest index as the root so roots are first agents.
                if a != b {
                    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                    parent[hi] = lo;
                }
            }
        }
    }
    let mut slot = vec![usize::MAX; n];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        let root = find(&mut parent, i);
        if slot[root] == usize::MAX {
            slot[root] = groups.len();
            groups.push(Vec::new());
        }
        groups[slot[root]].push(i);
    }
    Ok(groups)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_20m_apart_is_one_group() {
        let pos: Vec<[f64; 2]> = (0..6).map(|i| [20.0 * i as f64, 0.0]).collect();
        assert_eq!(
            coordination_groups(&pos, DEFAULT_RADIUS).unwrap(),
            vec![(0..6).collect::<Vec<_>>()]
        );
    }

    #[test]
    fn far_agents_are_separate_and_ordered() {
        let pos = [
            [500.0, 0.0],
            [0.0, 0.0],
            [0.0, 300.0],
            [510.0, 5.0],
            [10.0, 10.0],
        ];
        assert_eq!(
            coordination_groups(&pos, DEFAULT_RADIUS).unwrap(),
            vec![vec![0, 3], vec![1, 4], vec![2]]
        );
    }

    #[test]
    fn boundary_distance_is_inclusive_and_zero_radius() {
        let pos = [[0.0, 0.0], [25.0, 0.0], [25.0, 0.0]];
        assert_eq!(
            coordination_groups(&pos, 25.0).unwrap(),
            vec![vec![0, 1, 2]]
        );
        assert_eq!(
            coordination_groups(&pos, 0.0).unwrap(),
            vec![vec![0], vec![1, 2]]
        );
    }

    #[test]
    fn merging_order_does_not_matter() {
        // 3 connects to 0 only through 4; roots must still come out sorted.
        let pos = [
            [0.0, 0.0],
            [200.0, 0.0],
            [400.0, 0.0],
            [40.0, 0.0],
            [20.0, 0.0],
        ];
        assert_eq!(
            coordination_groups(&pos, 25.0).unwrap(),
            vec![vec![0, 3, 4], vec![1], vec![2]]
        );
    }

    #[test]
    fn rejects_bad_radius_and_positions() {
        assert_eq!(
            coordination_groups(&[], f64::NAN).unwrap_err().to_string(),
            "coordination radius must be a non-negative number, got NaN"
        );
        assert!(matches!(
            coordination_groups(&[[0.0, f64::NAN]], 1.0),
            Err(RerankError::InvalidPosition { agent: 0, .. })
        ));
        assert!(coordination_groups(&[], 1.0).unwrap().is_empty());
    }
}
