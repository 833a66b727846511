//! Routing over a dense symmetric distance matrix: the open-path TSP and the min-max open VRP
//! that order the viewpoints of `tare` and `ground_truth`.
//!
//! A route is open: it starts at its vehicle's depot (a robot) and ends at its last customer (a
//! viewpoint), with no return leg. Construction is cheapest insertion; local search is 2-opt and
//! or-opt (segments of 1 to 3, both orientations) inside a route and, for several vehicles,
//! relocate and exchange between routes. The VRP objective is the longest route, ties broken by
//! the sum of the routes (lexicographic). Everything is deterministic; distances are assumed
//! symmetric (graph shortest paths are).

/// Improvements smaller than this (metres) are ignored, so local search terminates.
const EPS: f64 = 1e-7;
/// Bound on local-search rounds (each round is one full pass over the moves).
const MAX_ROUNDS: usize = 200;

/// A dense `n` x `n` distance matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceMatrix {
    n: usize,
    d: Vec<f64>,
}

impl DistanceMatrix {
    /// The matrix with entries `f(i, j)`.
    pub fn from_fn(n: usize, mut f: impl FnMut(usize, usize) -> f64) -> Self {
        let mut d = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                d.push(f(i, j));
            }
        }
        Self { n, d }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the matrix has no points.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Distance from `i` to `j`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.d[i * self.n + j]
    }
}

/// Length of the open route from `depot` through `route` in order.
pub fn route_length(m: &DistanceMatrix, depot: usize, route: &[usize]) -> f64 {
    let mut at = depot;
    let mut len = 0.0;
    for &c in route {
        len += m.get(at, c);
        at = c;
    }
    len
}

/// The cheapest place to insert `c` into an open route: `(position, added length)`; position `p`
/// means before `route[p]` (`route.len()` appends).
fn best_insertion(m: &DistanceMatrix, depot: usize, route: &[usize], c: usize) -> (usize, f64) {
    let mut best = (route.len(), f64::INFINITY);
    let mut prev = depot;
    for (p, &next) in route.iter().enumerate() {
        let inc = m.get(prev, c) + m.get(c, next) - m.get(prev, next);
        if inc < best.1 - EPS {
            best = (p, inc);
        }
        prev = next;
    }
    let tail = m.get(prev, c);
    if tail < best.1 - EPS {
        best = (route.len(), tail);
    }
    best
}

/// Open-path TSP from `depot` over `customers`: cheapest insertion, then 2-opt and or-opt.
pub fn solve_open_tsp(m: &DistanceMatrix, depot: usize, customers: &[usize]) -> Vec<usize> {
    let mut route: Vec<usize> = Vec::with_capacity(customers.len());
    let mut left: Vec<usize> = customers.to_vec();
    // Best insertion per unrouted customer, refreshed lazily.
    while !left.is_empty() {
        let mut pick = (0, 0, f64::INFINITY);
        for (k, &c) in left.iter().enumerate() {
            let (p, inc) = best_insertion(m, depot, &route, c);
            if inc < pick.2 - EPS {
                pick = (k, p, inc);
            }
        }
        let c = left.swap_remove(pick.0);
        route.insert(pick.1, c);
    }
    improve_route(m, depot, &mut route);
    route
}

/// 2-opt on an open route (first improvement, repeated until no move helps); returns whether
/// the route changed. Never lengthens the route.
pub fn two_opt(m: &DistanceMatrix, depot: usize, route: &mut [usize]) -> bool {
    let k = route.len();
    let mut changed = false;
    let mut improved = true;
    let mut rounds = 0;
    while improved && rounds < MAX_ROUNDS {
        improved = false;
        rounds += 1;
        for i in 0..k {
            let prev = if i == 0 { depot } else { route[i - 1] };
            for j in i + 1..k {
                let (a, b) = (route[i], route[j]);
                let mut delta = m.get(prev, b) - m.get(prev, a);
                if j + 1 < k {
                    let next = route[j + 1];
                    delta += m.get(a, next) - m.get(b, next);
                }
                if delta < -EPS {
                    route[i..=j].reverse();
                    improved = true;
                    changed = true;
                    break;
                }
            }
        }
    }
    changed
}

/// Or-opt on an open route: moves segments of 1 to 3 customers elsewhere, possibly reversed;
/// returns whether the route changed. Never lengthens the route.
pub fn or_opt(m: &DistanceMatrix, depot: usize, route: &mut Vec<usize>) -> bool {
    let mut changed = false;
    let mut rounds = 0;
    'outer: while rounds < MAX_ROUNDS {
        rounds += 1;
        let k = route.len();
        for len in 1..=3.min(k) {
            for i in 0..=k - len {
                let prev = if i == 0 { depot } else { route[i - 1] };
                let (first, last) = (route[i], route[i + len - 1]);
                let next = route.get(i + len).copied();
                let gain =
                    m.get(prev, first) + next.map_or(0.0, |n| m.get(last, n) - m.get(prev, n));
                // Insert between rest[p - 1] (or the depot) and rest[p] (or the end).
                let rest: Vec<usize> = route[..i]
                    .iter()
                    .chain(&route[i + len..])
                    .copied()
                    .collect();
                let mut best: Option<(usize, bool, f64)> = None;
                for p in 0..=rest.len() {
                    if p == i {
                        continue;
                    }
                    let a = if p == 0 { depot } else { rest[p - 1] };
                    let b = rest.get(p).copied();
                    let base = b.map_or(0.0, |b| m.get(a, b));
                    for rev in [false, true] {
                        let (s, e) = if rev { (last, first) } else { (first, last) };
                        let add = m.get(a, s) + b.map_or(0.0, |b| m.get(e, b)) - base;
                        if add < gain - EPS && best.is_none_or(|(_, _, x)| add < x) {
                            best = Some((p, rev, add));
                        }
                    }
                }
                if let Some((p, rev, _)) = best {
                    let mut seg: Vec<usize> = route[i..i + len].to_vec();
                    if rev {
                        seg.reverse();
                    }
                    let mut out = rest[..p].to_vec();
                    out.extend(seg);
                    out.extend(&rest[p..]);
                    *route = out;
                    changed = true;
                    continue 'outer;
                }
            }
        }
        break;
    }
    changed
}

/// Alternates 2-opt and or-opt until neither improves the route.
pub fn improve_route(m: &DistanceMatrix, depot: usize, route: &mut Vec<usize>) {
    for _ in 0..MAX_ROUNDS {
        let a = two_opt(m, depot, route);
        let b = or_opt(m, depot, route);
        if !a && !b {
            break;
        }
    }
}

/// The VRP objective of routes: `(longest, sum)`.
pub fn objective(m: &DistanceMatrix, depots: &[usize], routes: &[Vec<usize>]) -> (f64, f64) {
    let lens: Vec<f64> = depots
        .iter()
        .zip(routes)
        .map(|(&d, r)| route_length(m, d, r))
        .collect();
    (lens.iter().copied().fold(0.0, f64::max), lens.iter().sum())
}

/// Whether objective `a` is better than `b` (longest route first, then the sum).
pub fn better(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 < b.0 - EPS || (a.0 <= b.0 + EPS && a.1 < b.1 - EPS)
}

/// Min-max open VRP: one open route per depot covering every customer once, minimising the
/// longest route (then the sum). With one depot this is [`solve_open_tsp`].
///
/// Two starts are improved by local search and the better kept: min-max parallel cheapest
/// insertion, and every customer on the first vehicle (so the longest route never exceeds the
/// first vehicle's single-vehicle tour).
pub fn solve_open_vrp(
    m: &DistanceMatrix,
    depots: &[usize],
    customers: &[usize],
) -> Vec<Vec<usize>> {
    assert!(!depots.is_empty(), "a VRP needs at least one vehicle");
    if depots.len() == 1 {
        return vec![solve_open_tsp(m, depots[0], customers)];
    }
    let a = solve_open_vrp_from(m, depots, vec![Vec::new(); depots.len()], customers);
    let mut single = vec![Vec::new(); depots.len()];
    single[0] = solve_open_tsp(m, depots[0], customers);
    let b = improve_solution(m, depots, single);
    if better(objective(m, depots, &b), objective(m, depots, &a)) {
        b
    } else {
        a
    }
}

/// Completes `routes` with the `missing` customers by min-max cheapest insertion (each time the
/// customer and route whose insertion gives the shortest resulting route), then improves it.
pub fn solve_open_vrp_from(
    m: &DistanceMatrix,
    depots: &[usize],
    mut routes: Vec<Vec<usize>>,
    missing: &[usize],
) -> Vec<Vec<usize>> {
    assert_eq!(depots.len(), routes.len());
    let mut lens: Vec<f64> = depots
        .iter()
        .zip(&routes)
        .map(|(&d, r)| route_length(m, d, r))
        .collect();
    let mut left = missing.to_vec();
    while !left.is_empty() {
        // (customer slot, route, position, resulting length, added length)
        let mut pick = (0, 0, 0, f64::INFINITY, f64::INFINITY);
        for (k, &c) in left.iter().enumerate() {
            for (r, route) in routes.iter().enumerate() {
                let (p, inc) = best_insertion(m, depots[r], route, c);
                let res = lens[r] + inc;
                if res < pick.3 - EPS || (res <= pick.3 + EPS && inc < pick.4 - EPS) {
                    pick = (k, r, p, res, inc);
                }
            }
        }
        let c = left.swap_remove(pick.0);
        routes[pick.1].insert(pick.2, c);
        lens[pick.1] = pick.3;
    }
    improve_solution(m, depots, routes)
}

/// Local search on a VRP solution: intra-route 2-opt / or-opt, inter-route relocate and
/// exchange, each accepted when it improves the objective; never worsens it.
pub fn improve_solution(
    m: &DistanceMatrix,
    depots: &[usize],
    mut routes: Vec<Vec<usize>>,
) -> Vec<Vec<usize>> {
    let v = depots.len();
    for (r, route) in routes.iter_mut().enumerate() {
        improve_route(m, depots[r], route);
    }
    if v == 1 {
        return routes;
    }
    let mut lens: Vec<f64> = (0..v)
        .map(|r| route_length(m, depots[r], &routes[r]))
        .collect();
    let obj_with = |lens: &[f64], a: usize, la: f64, b: usize, lb: f64| {
        let mut max: f64 = 0.0;
        let mut sum = 0.0;
        for (r, &l) in lens.iter().enumerate() {
            let l = if r == a {
                la
            } else if r == b {
                lb
            } else {
                l
            };
            max = max.max(l);
            sum += l;
        }
        (max, sum)
    };
    for _ in 0..MAX_ROUNDS {
        let current = obj_with(&lens, usize::MAX, 0.0, usize::MAX, 0.0);
        let mut moved = false;
        // Relocate: one customer from route a to its best place in route b.
        'relocate: for a in 0..v {
            for i in 0..routes[a].len() {
                let c = routes[a][i];
                let prev = if i == 0 { depots[a] } else { routes[a][i - 1] };
                let next = routes[a].get(i + 1).copied();
                let gain = m.get(prev, c) + next.map_or(0.0, |n| m.get(c, n) - m.get(prev, n));
                let la = lens[a] - gain;
                for b in 0..v {
                    if b == a {
                        continue;
                    }
                    let (p, inc) = best_insertion(m, depots[b], &routes[b], c);
                    let lb = lens[b] + inc;
                    if better(obj_with(&lens, a, la, b, lb), current) {
                        routes[a].remove(i);
                        routes[b].insert(p, c);
                        lens[a] = la;
                        lens[b] = lb;
                        moved = true;
                        break 'relocate;
                    }
                }
            }
        }
        // Exchange: swap one customer of route a with one of route b, in place.
        if !moved {
            'exchange: for a in 0..v {
                for b in a + 1..v {
                    for i in 0..routes[a].len() {
                        for j in 0..routes[b].len() {
                            let la =
                                lens[a] + swap_delta(m, depots[a], &routes[a], i, routes[b][j]);
                            let lb =
                                lens[b] + swap_delta(m, depots[b], &routes[b], j, routes[a][i]);
                            if better(obj_with(&lens, a, la, b, lb), current) {
                                let t = routes[a][i];
                                routes[a][i] = routes[b][j];
                                routes[b][j] = t;
                                lens[a] = la;
                                lens[b] = lb;
                                moved = true;
                                break 'exchange;
                            }
                        }
                    }
                }
            }
        }
        if !moved {
            break;
        }
        for r in 0..v {
            improve_route(m, depots[r], &mut routes[r]);
            lens[r] = route_length(m, depots[r], &routes[r]);
        }
    }
    routes
}

/// Change in length when `route[i]` is replaced by `c`.
fn swap_delta(m: &DistanceMatrix, depot: usize, route: &[usize], i: usize, c: usize) -> f64 {
    let old = route[i];
    let prev = if i == 0 { depot } else { route[i - 1] };
    let mut d = m.get(prev, c) - m.get(prev, old);
    if let Some(&n) = route.get(i + 1) {
        d += m.get(c, n) - m.get(old, n);
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points_matrix(pts: &[(f64, f64)]) -> DistanceMatrix {
        DistanceMatrix::from_fn(pts.len(), |i, j| {
            ((pts[i].0 - pts[j].0).powi(2) + (pts[i].1 - pts[j].1).powi(2)).sqrt()
        })
    }

    #[test]
    fn tsp_on_a_line_visits_in_order() {
        let pts: Vec<(f64, f64)> = (0..8).map(|k| (f64::from(k), 0.0)).collect();
        let m = points_matrix(&pts);
        let r = solve_open_tsp(&m, 0, &[5, 2, 7, 1, 3, 6, 4]);
        assert_eq!(r, [1, 2, 3, 4, 5, 6, 7]);
        assert!((route_length(&m, 0, &r) - 7.0).abs() < 1e-9);
    }

    #[test]
    fn or_opt_moves_a_misplaced_customer() {
        let pts: Vec<(f64, f64)> = (0..6).map(|k| (f64::from(k), 0.0)).collect();
        let m = points_matrix(&pts);
        let mut r = vec![1, 2, 5, 3, 4];
        assert!(or_opt(&m, 0, &mut r));
        assert!((route_length(&m, 0, &r) - 5.0).abs() < 1e-9);
    }
}
