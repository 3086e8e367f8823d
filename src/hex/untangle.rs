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

/// A corner constraint: the Jacobian at the corner is `gradient . (v - v0) + value`.
#[derive(Debug, Clone, Copy)]
pub struct Affine {
    pub gradient: [f64; 3],
    pub value: f64,
}

const PIVOT_EPS: f64 = 1.0e-12;
const MAX_PIVOTS: usize = 200;

/// The offset `d` (each component within `[-reach, reach]`) that maximises `min_c a_c(d)`, and that
/// minimum. `None` for no constraints or a degenerate program.
pub fn maximise_min(corners: &[Affine], reach: f64) -> Option<([f64; 3], f64)> {
    if corners.is_empty() || !(reach > 0.0) {
        return None;
    }
    // Shift to nonnegative unknowns: y_i = d_i + reach in [0, 2 reach], s = t + big >= 0, with
    // `big` such that y = 0, s = 0 is feasible (every right-hand side positive).
    let at_origin = |c: &Affine| c.value - reach * (c.gradient[0] + c.gradient[1] + c.gradient[2]);
    let big = 1.0 + corners.iter().map(|c| at_origin(c).abs()).fold(0.0, f64::max);
    let m = corners.len() + 3;
    let n = 4;
    // Rows: [coefficients of y0 y1 y2 s | slacks | rhs]; constraints A y <= b.
    let width = n + m + 1;
    let mut tab = vec![0.0; (m + 1) * width];
    for (r, c) in corners.iter().enumerate() {
        let row = &mut tab[r * width..(r + 1) * width];
        row[0] = -c.gradient[0];
        row[1] = -c.gradient[1];
        row[2] = -c.gradient[2];
        row[3] = 1.0;
        row[n + r] = 1.0;
        row[width - 1] = at_origin(c) + big;
    }
    for i in 0..3 {
        let r = corners.len() + i;
        let row = &mut tab[r * width..(r + 1) * width];
        row[i] = 1.0;
        row[n + r] = 1.0;
        row[width - 1] = 2.0 * reach;
    }
    // Objective row: maximise s, as z - s = 0.
    tab[m * width + 3] = -1.0;
    let mut basis: Vec<usize> = (n..n + m).collect();
    for _ in 0..MAX_PIVOTS {
        // Entering: the first column with a negative reduced cost (Bland).
        let Some(col) = (0..n + m).find(|&j| tab[m * width + j] < -PIVOT_EPS) else {
            let mut y = [0.0; 4];
            for (r, &b) in basis.iter().enumerate() {
                if b < n {
                    y[b] = tab[r * width + width - 1];
                }
            }
            return Some(([y[0] - reach, y[1] - reach, y[2] - reach], y[3] - big));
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
        c.iter()
            .map(|a| a.value + a.gradient[0] * d[0] + a.gradient[1] * d[1] + a.gradient[2] * d[2])
            .fold(f64::INFINITY, f64::min)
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

    #[test]
    fn matches_a_grid_search_on_random_programs() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..50 {
            let c: Vec<Affine> = (0..12).map(|_| Affine { gradient: [rnd(), rnd(), rnd()], value: rnd() }).collect();
            let (d, t) = maximise_min(&c, 1.0).unwrap();
            assert!(d.iter().all(|x| x.abs() <= 1.0 + 1e-9));
            assert!((eval(&c, d) - t).abs() < 1e-9);
            let k = 20;
            for i in 0..=k {
                for j in 0..=k {
                    for l in 0..=k {
                        let g = [i, j, l].map(|x| -1.0 + 2.0 * x as f64 / k as f64);
                        assert!(eval(&c, g) <= t + 1e-9, "grid point {g:?} beats the optimum {t}");
                    }
                }
            }
        }
    }
}
