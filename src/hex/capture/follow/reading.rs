//! How far the boundary quads stray from the surface, as the follow stage reads it: each quad's
//! samples, their distances to the surface, the input's points nearest each quad, and whether a
//! move gains.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::hex::fit::{Fitted, QuadIncidence};
use crate::hex::project::{Projector, Role};
use crate::tolerance;
use glam::DVec3;

/// How many points of a quad [`samples`] takes.
pub(crate) const SAMPLES: usize = 6;

/// The points of a quad (corners in order) sampled for its distance from the surface: its edges'
/// midpoints and its diagonals' midpoints. A reader of the mesh may split a quad along either
/// diagonal, and a quad that is not flat is two different pairs of triangles then.
pub(crate) fn samples(q: &[DVec3; 4]) -> [DVec3; SAMPLES] {
    [
        (q[0] + q[1]) * 0.5,
        (q[1] + q[2]) * 0.5,
        (q[2] + q[3]) * 0.5,
        (q[3] + q[0]) * 0.5,
        (q[0] + q[2]) * 0.5,
        (q[1] + q[3]) * 0.5,
    ]
}

/// How many of a quad's [`samples`] one corner moves.
pub(super) const MOVED_SAMPLES: usize = 3;

/// Which of a quad's [`samples`] move with its corner `k`: its two edges' midpoints and its
/// diagonal's (in that order whatever `k`; the quad turned to start at the corner, as
/// [`quad_from`] turns it, has them at `samples_of_corner(0)`).
pub(super) fn samples_of_corner(k: usize) -> [usize; MOVED_SAMPLES] {
    [(k + 3) % 4, k, 4 + k % 2]
}

/// The closest point to `p` of triangle `abc` (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        return a;
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

/// The distance from `p` to a quad: to the farther of its two splits into triangles (along either
/// diagonal).
pub(super) fn off_quad(p: DVec3, q: &[DVec3; 4]) -> f64 {
    let to = |a: usize, b: usize, c: usize| (closest_on_triangle(p, q[a], q[b], q[c]) - p).length();
    (to(0, 1, 2).min(to(0, 2, 3))).max(to(0, 1, 3).min(to(1, 2, 3)))
}

/// The distance of each of `points` from the surface, one batched query.
pub(super) fn distances(projector: &Projector, points: &[DVec3]) -> Result<Vec<f64>, CgalError> {
    let asked: Vec<(Role, DVec3)> = points.iter().map(|&p| (Role::Surface, p)).collect();
    Ok(projector.project(&asked)?.iter().zip(points).map(|((q, _), p)| (*q - *p).length()).collect())
}

/// The distances from the surface of the [`samples`] of each of `quads` (`SAMPLES` a quad, in
/// order; one batched query), zero for a quad marked flat: its corners on one planar patch, it
/// lies in that plane.
pub(super) fn sample_distances(projector: &Projector, quads: &[(bool, [DVec3; 4])]) -> Result<Vec<f64>, CgalError> {
    let pts: Vec<DVec3> = quads.iter().filter(|(flat, _)| !flat).flat_map(|(_, q)| samples(q)).collect();
    let mut d = distances(projector, &pts)?.into_iter();
    let mut out = Vec::with_capacity(quads.len() * SAMPLES);
    for (flat, _) in quads {
        if *flat {
            out.extend([0.0; SAMPLES]);
        } else {
            out.extend(d.by_ref().take(SAMPLES));
        }
    }
    Ok(out)
}

/// The input's points each boundary quad is the nearest to (its vertices and edges' midpoints),
/// through one query on the quads as the fidelity measure triangulates them.
pub(super) fn nearest_quads(f: &Fitted, quads: &Quads, points: &[DVec3]) -> Result<Vec<Vec<u32>>, CgalError> {
    let mut near = vec![Vec::new(); quads.list.len()];
    if quads.list.is_empty() {
        return Ok(near);
    }
    let (verts, tris) = crate::fidelity::quad_fan(&f.mesh.nodes, &quads.list);
    let query = SurfaceQuery::new(&verts, &tris, false)?;
    for (i, (_, t)) in query.closest_points(points)?.into_iter().enumerate() {
        near[t as usize / 4].push(i as u32);
    }
    Ok(near)
}

/// The mesh's boundary quads and which of them each node is in.
pub(super) struct Quads {
    pub list: Vec<[u32; 4]>,
    pub incidence: QuadIncidence,
}

impl Quads {
    /// Node `n`'s quads and its position in each.
    pub(super) fn of(&self, n: usize) -> impl Iterator<Item = (usize, u8)> + '_ {
        self.incidence.of_node(n).iter().map(|&(_, qi, i)| (qi as usize, i))
    }
}

/// The distances quad `q` (corners `pts`) strays by: its samples' `d` from the surface, and its
/// input points `near` from it.
pub(super) fn offs<'a>(
    d: &'a [f64],
    pts: &'a [DVec3; 4],
    near: &'a [u32],
    points: &'a [DVec3],
) -> impl Iterator<Item = f64> + 'a {
    near.iter().map(move |&i| off_quad(points[i as usize], pts)).chain(d.iter().copied())
}

/// How far a quad strays: the farthest of its [`offs`].
pub(super) fn stray(d: &[f64], pts: &[DVec3; 4], near: &[u32], points: &[DVec3]) -> f64 {
    offs(d, pts, near, points).fold(0.0, f64::max)
}

/// The power [`spread`] raises distances to. It weighs the far ones most: a sag grows with the
/// square of a span, so evening a wide span and a narrow one out lowers the sum.
const SPREAD_POWER: i32 = 4;

/// How unevenly a quad strays, for moves that leave a node's farthest quad as far (see
/// [`takes`]): the sum of its [`offs`], each over `scale`, to the [`SPREAD_POWER`].
pub(super) fn spread(d: &[f64], pts: &[DVec3; 4], near: &[u32], points: &[DVec3], scale: f64) -> f64 {
    stray_and_spread(d, pts, near, points, scale).1
}

/// [`stray`] and [`spread`] in one pass over the quad's distances.
pub(super) fn stray_and_spread(d: &[f64], pts: &[DVec3; 4], near: &[u32], points: &[DVec3], scale: f64) -> (f64, f64) {
    offs(d, pts, near, points).fold((0.0, 0.0), |(far, sum), x| (far.max(x), sum + (x / scale).powi(SPREAD_POWER)))
}

/// Whether a node's move to where its quads stray `far` at most, `spread` as [`spread`] sums it,
/// gains on `now` and `spread_now` (as it is): its farthest quad comes in by
/// [`tolerance::Follow::move_min_gain`] of it, or stays no farther while the spread falls by that
/// share. The second evens out a row of wide quads next to narrow ones one node at a time: on a
/// small hole's wall the quads above and below a node keep its farthest quad as far until each
/// node of the line has moved.
pub(super) fn takes(now: f64, spread_now: f64, far: f64, spread: f64) -> Option<bool> {
    if gains(now, far) {
        Some(false)
    } else if far <= now && spread < spread_now * (1.0 - tolerance::FOLLOW.move_min_gain) {
        Some(true)
    } else {
        None
    }
}

/// Does a move that leaves its quads `far` at most bring them in from `now` by
/// [`tolerance::Follow::move_min_gain`] of it?
pub(super) fn gains(now: f64, far: f64) -> bool {
    far < now * (1.0 - tolerance::FOLLOW.move_min_gain)
}

/// How far the boundary quads stray, as the stage reads it: the quads, which lie flat on a planar
/// patch, the input's points each is nearest to, and each quad's distance now.
pub(super) struct Reading<'a> {
    pub quads: &'a Quads,
    pub flat: &'a [bool],
    pub near: &'a [Vec<u32>],
    pub points: &'a [DVec3],
    pub error: &'a [f64],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hex::fit::quad_from;

    /// A fixed sequence of points in [-2, 2)^3.
    fn points(n: usize) -> Vec<DVec3> {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        (0..n).map(|_| DVec3::new(next(), next(), next())).collect()
    }

    #[test]
    fn closest_point_on_a_triangle_agrees_with_cgal() {
        let tri = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.3, 0.1, -0.2), DVec3::new(0.2, 0.9, 0.4)];
        let query = SurfaceQuery::new(&tri, &[[0, 1, 2]], false).unwrap();
        let pts = points(2000);
        for (p, (q, _)) in pts.iter().zip(query.closest_points(&pts).unwrap()) {
            let ours = closest_on_triangle(*p, tri[0], tri[1], tri[2]);
            assert!((ours - q).length() <= 1e-12, "{p:?}: {ours:?} against {q:?}");
        }
    }

    #[test]
    fn the_samples_a_corner_moves_are_those_of_the_quad_turned_to_start_there() {
        let pts = points(4);
        let q = [pts[0], pts[1], pts[2], pts[3]];
        let nodes = q.to_vec();
        let ids = [0u32, 1, 2, 3];
        let moved = DVec3::new(5.0, -3.0, 7.0);
        for k in 0..4 {
            let turned = quad_from(&ids, k as u8, k, moved, &nodes);
            let mut at = q;
            at[k] = moved;
            let (whole, from_turned) = (samples(&at), samples(&turned));
            let unmoved = samples(&q);
            for (i, j) in samples_of_corner(k).into_iter().zip(samples_of_corner(0)) {
                assert_eq!(whole[i], from_turned[j], "corner {k}, sample {i}");
            }
            // The other three do not move.
            for i in (0..SAMPLES).filter(|i| !samples_of_corner(k).contains(i)) {
                assert_eq!(whole[i], unmoved[i], "corner {k}, sample {i}");
            }
        }
    }

    #[test]
    fn a_move_gains_by_bringing_the_farthest_in_or_evening_out_beside_it() {
        let g = tolerance::FOLLOW.move_min_gain;
        // The farthest quad comes in by the share: a plain gain, whatever the spread.
        assert_eq!(takes(1.0, 2.0, 1.0 - 2.0 * g, 3.0), Some(false));
        // As far, the spread lower by the share: a levelling move; by less, or farther, none.
        assert_eq!(takes(1.0, 2.0, 1.0, 2.0 * (1.0 - 2.0 * g)), Some(true));
        assert_eq!(takes(1.0, 2.0, 1.0, 2.0 * (1.0 - 0.5 * g)), None);
        assert_eq!(takes(1.0, 2.0, 1.0 + 1e-9, 0.5), None);
        // The spread weighs the far distances most: two quads at 0.9 and 0.5 of the farthest
        // spread more than two at 0.75 each, though both sum to 1.4.
        let q = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        let of = |a: f64, b: f64| spread(&[a, 0.0], &q, &[], &[], 1.0) + spread(&[b], &q, &[], &[], 1.0);
        assert!((of(0.9, 0.5) - (0.9f64.powi(4) + 0.5f64.powi(4))).abs() < 1e-15);
        assert!(of(0.75, 0.75) < (1.0 - 2.0 * g) * of(0.9, 0.5));
        // The input's points a quad is nearest to count as its samples do.
        let above = [DVec3::new(0.5, 0.5, 0.5)];
        assert!((spread(&[], &q, &[0], &above, 0.5) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_quad_that_is_not_flat_is_as_far_as_its_farther_split() {
        // Corners 0 and 2 down, 1 and 3 up: split along 0-2 it is a valley, along 1-3 a ridge.
        let q = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        let to = |p: DVec3, [a, b, c]: [usize; 3]| (closest_on_triangle(p, q[a], q[b], q[c]) - p).length();
        let above = DVec3::new(0.5, 0.5, 2.0);
        let valley = to(above, [0, 1, 2]).min(to(above, [0, 2, 3]));
        let ridge = to(above, [0, 1, 3]).min(to(above, [1, 2, 3]));
        // The ridge's top is 1 below the point; the valley's sides' planes are 2 / sqrt(3) away.
        assert!(ridge <= 1.0 + 1e-12 && valley > 1.15, "{ridge} {valley}");
        assert_eq!(off_quad(above, &q), valley);
        // A corner is on both splits.
        assert!(off_quad(q[1], &q) < 1e-12);
    }
}
