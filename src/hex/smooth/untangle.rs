//! Untangling one node exactly: the position that maximises the smallest corner Jacobian of its
//! hexes.
//!
//! With every other node held, the Jacobian determinant at each corner of each hex around a node
//! `v` is affine in `v` (a determinant of three edge vectors, each affine in `v`, of which `v` is
//! at most the common origin or one end). The smallest of them is therefore a concave, piecewise
//! linear function of `v`, finite for inverted hexes, and its maximum over a box around `v` is a
//! linear program in four unknowns (`v` and the bound `t`):
//!
//! ```text
//!   maximise t   subject to   g_c . (v - v0) + a_c >= t   for every corner c,   |v - v0|_inf <= L
//! ```
//!
//! solved here with a dense simplex tableau (Bland's rule, so it cannot cycle). This is the
//! untangling objective the smoother tries before its pattern search: the pattern search on the
//! scaled Jacobian stalls where a node must cross a whole fold to make its hexes positive.
//!
//! The smallest value stalls in its turn on a fold of flat hexes, node after node: when two of a
//! node's corners at zero can only rise one at the other's cost, its best is where it is. The total
//! deficit below a target, `sum_c max(target - a_c, 0)` (an untangling objective of Knupp's kind),
//! still falls there by raising the other corners; it is a linear program too, with a deficit
//! variable per corner ([`minimise_deficit`]).

/// A corner constraint: the Jacobian at the corner is `gradient . (v - v0) + value`.
#[derive(Debug, Clone, Copy)]
pub struct Affine {
    pub gradient: [f64; 3],
    pub value: f64,
}

impl Affine {
    /// The value at offset `d`.
    pub fn at(&self, d: [f64; 3]) -> f64 {
        self.value + self.gradient[0] * d[0] + self.gradient[1] * d[1] + self.gradient[2] * d[2]
    }
}

const PIVOT_EPS: f64 = 1.0e-12;
/// Pivots the simplex may take: this many, and as many again for each further
/// [`PIVOT_BUDGET_ROWS`] rows of its tableau (the deficit's has two rows a corner).
const MAX_PIVOTS: usize = 200;
const PIVOT_BUDGET_ROWS: usize = 16;

/// The offset `d` (each component within `[-reach, reach]`) that maximises `min_c a_c(d)`, and that
/// minimum. `None` for no constraints or a degenerate program.
pub fn maximise_min(corners: &[Affine], reach: f64) -> Option<([f64; 3], f64)> {
    if corners.is_empty() || !(reach > 0.0) {
        return None;
    }
    // Shift to nonnegative unknowns: y_i = d_i + reach in [0, 2 reach], s = t + big >= 0, with
    // `big` such that y = 0, s = 0 is feasible (every right-hand side positive).
    let big = 1.0 + corners.iter().map(|c| at_low_corner(c, reach).abs()).fold(0.0, f64::max);
    // Rows: s - g_c . y <= a_c(-reach) + big.
    let rows = corners
        .iter()
        .map(|c| vec![-c.gradient[0], -c.gradient[1], -c.gradient[2], 1.0, at_low_corner(c, reach) + big]);
    let y = simplex(4, rows, reach, &[0.0, 0.0, 0.0, 1.0])?;
    Some(([y[0] - reach, y[1] - reach, y[2] - reach], y[3] - big))
}

/// The offset `d` (each component within `[-reach, reach]`) that minimises the total deficit
/// `sum_c max(target - a_c(d), 0)` (an untangling objective of Knupp's kind), and that deficit.
/// Unlike the smallest value, the sum sees every corner short of the target: of two flat corners
/// that only rise one at the other's cost, the smallest cannot rise, the sum can (by raising a
/// third).
pub fn minimise_deficit(corners: &[Affine], target: f64, reach: f64) -> Option<([f64; 3], f64)> {
    if corners.is_empty() || !(reach > 0.0) {
        return None;
    }
    // With y = d + reach and each deficit e_c = big - z_c (0 <= z_c <= big), e_c >= target - a_c
    // reads z_c - g_c . y <= big - target + a_c(-reach); `big` at least the largest deficit
    // anywhere in the box, so that y = 0, z = 0 is feasible and no y is cut off.
    let big = 1.0
        + corners
            .iter()
            .map(|c| {
                (target - at_low_corner(c, reach)).abs() + 2.0 * reach * c.gradient.iter().map(|g| g.abs()).sum::<f64>()
            })
            .fold(0.0, f64::max);
    let width = 3 + corners.len();
    let rows = corners.iter().enumerate().flat_map(|(i, c)| {
        let mut deficit = vec![0.0; width + 1];
        deficit[..3].copy_from_slice(&c.gradient.map(|g| -g));
        deficit[3 + i] = 1.0;
        deficit[width] = big - target + at_low_corner(c, reach);
        let mut cap = vec![0.0; width + 1];
        cap[3 + i] = 1.0;
        cap[width] = big;
        [deficit, cap]
    });
    let mut objective = vec![1.0; width];
    objective[..3].fill(0.0);
    let y = simplex(width, rows, reach, &objective)?;
    let d = [y[0] - reach, y[1] - reach, y[2] - reach];
    Some((d, deficit(corners, target, d)))
}

/// `sum_c max(target - a_c(d), 0)`.
pub fn deficit(corners: &[Affine], target: f64, d: [f64; 3]) -> f64 {
    corners.iter().map(|c| (target - c.at(d)).max(0.0)).sum()
}

/// `a_c` at the offset `(-reach, -reach, -reach)`, where the shifted unknowns are zero.
fn at_low_corner(c: &Affine, reach: f64) -> f64 {
    c.value - reach * (c.gradient[0] + c.gradient[1] + c.gradient[2])
}

/// Maximise `objective . x` over `x >= 0` subject to `rows` (each the coefficients of `x` and a
/// right-hand side, which must be nonnegative: `x = 0` is feasible) and `x_i <= 2 reach` for the
/// first three unknowns (the offset, shifted). A dense tableau with Bland's rule, so it cannot
/// cycle. `None` for an unbounded or degenerate program.
fn simplex(n: usize, rows: impl Iterator<Item = Vec<f64>>, reach: f64, objective: &[f64]) -> Option<Vec<f64>> {
    let mut body: Vec<Vec<f64>> = rows.collect();
    for i in 0..3 {
        let mut row = vec![0.0; n + 1];
        row[i] = 1.0;
        row[n] = 2.0 * reach;
        body.push(row);
    }
    let m = body.len();
    // Rows: [coefficients | slacks | rhs]; constraints A x <= b.
    let width = n + m + 1;
    let mut tab = vec![0.0; (m + 1) * width];
    for (r, row) in body.iter().enumerate() {
        let t = &mut tab[r * width..(r + 1) * width];
        t[..n].copy_from_slice(&row[..n]);
        t[n + r] = 1.0;
        t[width - 1] = row[n];
    }
    // Objective row: z - objective . x = 0.
    for (j, o) in objective.iter().enumerate() {
        tab[m * width + j] = -o;
    }
    let mut basis: Vec<usize> = (n..n + m).collect();
    for _ in 0..MAX_PIVOTS * (1 + m / PIVOT_BUDGET_ROWS) {
        // Entering: the first column with a negative reduced cost (Bland).
        let Some(col) = (0..n + m).find(|&j| tab[m * width + j] < -PIVOT_EPS) else {
            let mut x = vec![0.0; n];
            for (r, &b) in basis.iter().enumerate() {
                if b < n {
                    x[b] = tab[r * width + width - 1];
                }
            }
            return Some(x);
        };
        // Leaving: the smallest ratio, ties to the smallest basic variable (Bland).
        let mut pick: Option<(f64, usize, usize)> = None;
        for r in 0..m {
            let a = tab[r * width + col];
            if a > PIVOT_EPS {
                let ratio = tab[r * width + width - 1] / a;
                let better = match pick {
                    None => true,
                    Some((q, _, b)) => ratio < q - PIVOT_EPS || (ratio <= q + PIVOT_EPS && basis[r] < b),
                };
                if better {
                    pick = Some((ratio, r, basis[r]));
                }
            }
        }
        let (_, row, _) = pick?;
        let p = tab[row * width + col];
        for j in 0..width {
            tab[row * width + j] /= p;
        }
        for r in 0..=m {
            if r != row {
                let f = tab[r * width + col];
                if f != 0.0 {
                    for j in 0..width {
                        tab[r * width + j] -= f * tab[row * width + j];
                    }
                }
            }
        }
        basis[row] = col;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(c: &[Affine], d: [f64; 3]) -> f64 {
        c.iter().map(|a| a.at(d)).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn two_opposing_planes_meet_in_the_middle() {
        // t <= 1 + x and t <= 1 - x: the best is x = 0, t = 1, whatever y and z.
        let c = [Affine { gradient: [1.0, 0.0, 0.0], value: 1.0 }, Affine { gradient: [-1.0, 0.0, 0.0], value: 1.0 }];
        let (d, t) = maximise_min(&c, 2.0).unwrap();
        assert!((t - 1.0).abs() < 1e-9 && d[0].abs() < 1e-9, "{d:?} {t}");
    }

    #[test]
    fn the_box_bounds_an_unbounded_direction() {
        // t <= -1 + x alone grows with x: the box stops it at x = reach.
        let c = [Affine { gradient: [1.0, 0.0, 0.0], value: -1.0 }];
        let (d, t) = maximise_min(&c, 0.5).unwrap();
        assert!((d[0] - 0.5).abs() < 1e-9 && (t + 0.5).abs() < 1e-9, "{d:?} {t}");
    }

    /// 50 random programs of 12 corners each.
    fn random_programs(mut seed: u64) -> Vec<Vec<Affine>> {
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        (0..50).map(|_| (0..12).map(|_| Affine { gradient: [rnd(), rnd(), rnd()], value: rnd() }).collect()).collect()
    }

    /// The points of a 21 x 21 x 21 grid over the box `[-1, 1]^3`.
    fn grid() -> impl Iterator<Item = [f64; 3]> {
        let k = 20;
        (0..=k).flat_map(move |i| {
            (0..=k).flat_map(move |j| (0..=k).map(move |l| [i, j, l].map(|x| -1.0 + 2.0 * x as f64 / k as f64)))
        })
    }

    #[test]
    fn matches_a_grid_search_on_random_programs() {
        for c in random_programs(12345) {
            let (d, t) = maximise_min(&c, 1.0).unwrap();
            assert!(d.iter().all(|x| x.abs() <= 1.0 + 1e-9));
            assert!((eval(&c, d) - t).abs() < 1e-9);
            for g in grid() {
                assert!(eval(&c, g) <= t + 1e-9, "grid point {g:?} beats the optimum {t}");
            }
        }
    }

    #[test]
    fn the_deficit_matches_a_grid_search_on_random_programs() {
        for c in random_programs(777) {
            let (d, e) = minimise_deficit(&c, 0.1, 1.0).unwrap();
            assert!(d.iter().all(|x| x.abs() <= 1.0 + 1e-9));
            for g in grid() {
                assert!(deficit(&c, 0.1, g) >= e - 1e-9, "grid point {g:?} beats the optimum {e}");
            }
        }
    }

    #[test]
    fn flat_corners_that_stop_the_smallest_do_not_stop_the_deficit() {
        // Corners x and -x at zero can only trade: the smallest of them and y stays at zero
        // wherever y goes; the deficit below 0.2 falls from 0.6 to 0.4 as y rises to 0.2.
        let c = [
            Affine { gradient: [1.0, 0.0, 0.0], value: 0.0 },
            Affine { gradient: [-1.0, 0.0, 0.0], value: 0.0 },
            Affine { gradient: [0.0, 1.0, 0.0], value: 0.0 },
        ];
        let (_, t) = maximise_min(&c, 0.5).unwrap();
        assert!(t.abs() < 1e-9, "{t}");
        let (d, e) = minimise_deficit(&c, 0.2, 0.5).unwrap();
        assert!(d[1] >= 0.2 - 1e-9 && (e - 0.4).abs() < 1e-9, "{d:?} {e}");
    }
}
