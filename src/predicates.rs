//! Exact predicates: every sign decision hexsculpt makes on the input goes through here.
//!
//! Orientation signs come from Shewchuk's adaptive predicates (the `robust` crate), exact for
//! any finite f64 input. Degenerate cases of the ray/row tests (a row through an edge or a
//! vertex of the surface) are resolved by symbolic perturbation: the query point is taken as
//! `q + (ε, ε²)` in the plane across the row, with `ε` infinitesimal, which is a consistent
//! generic position for every triangle at once, so each crossing is counted exactly once.
use glam::DVec3;
use robust::{Coord, Coord3D};

#[inline]
fn sign(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// Sign of the 2D orientation of `(a, b, c)`: +1 counter-clockwise, -1 clockwise, 0 collinear.
#[inline]
pub fn orient2d(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> i8 {
    sign(robust::orient2d(Coord { x: a[0], y: a[1] }, Coord { x: b[0], y: b[1] }, Coord { x: c[0], y: c[1] }))
}

/// Sign of `det[a-d, b-d, c-d]`: which side of the plane through `a, b, c` the point `d` is on
/// (0: on the plane).
#[inline]
pub fn orient3d(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> i8 {
    let p = |v: DVec3| Coord3D { x: v.x, y: v.y, z: v.z };
    sign(robust::orient3d(p(a), p(b), p(c), p(d)))
}

/// `orient2d(a, b, q + (ε, ε²))` for infinitesimal `ε`: never 0 unless `a == b`.
#[inline]
pub fn orient2d_perturbed(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> i8 {
    let s = orient2d(a, b, q);
    if s != 0 {
        return s;
    }
    // d/dq.u of orient2d(a, b, q) is a.v - b.v; d/dq.v is b.u - a.u. Both signs are exact.
    let s = sign(a[1] - b[1]);
    if s != 0 {
        return s;
    }
    sign(b[0] - a[0])
}

/// The axes across a row along `axis`: the row's line is fixed by its coordinates on these.
#[inline]
pub fn across(axis: usize) -> (usize, usize) {
    ((axis + 1) % 3, (axis + 2) % 3)
}

/// Does the (perturbed) line along `axis` through `q` (coordinates on the two `across` axes)
/// cross triangle `t`? Orientation of `t` does not matter.
#[inline]
pub fn row_crosses(t: &[DVec3; 3], axis: usize, q: [f64; 2]) -> bool {
    let (u, v) = across(axis);
    let p = |k: usize| [t[k][u], t[k][v]];
    let (a, b, c) = (p(0), p(1), p(2));
    let s0 = orient2d_perturbed(a, b, q);
    if s0 == 0 {
        return false;
    }
    orient2d_perturbed(b, c, q) == s0 && orient2d_perturbed(c, a, q) == s0
}

/// For a triangle that [`row_crosses`] the row through `p` along `axis`: is `p` strictly past
/// the crossing in the +axis direction? A point exactly on the triangle's plane counts as before
/// the crossing (as if moved by an infinitesimal much larger than `ε` towards -axis), which is
/// again one consistent perturbed position per point.
#[inline]
pub fn past_crossing(t: &[DVec3; 3], axis: usize, p: DVec3) -> bool {
    let (u, v) = across(axis);
    // Component of the normal (b-a)x(c-a) along the axis: the projected triangle's orientation.
    let n_axis = orient2d([t[0][u], t[0][v]], [t[1][u], t[1][v]], [t[2][u], t[2][v]]);
    let s = orient3d(t[0], t[1], t[2], p);
    // det[a-p, b-p, c-p] decreases along +axis at rate n_axis: past the plane its sign is -n_axis.
    s != 0 && s == -n_axis
}

/// Does `p` lie exactly on the closed triangle `t`? (On its plane, and inside or on the edges of
/// its projection along the axis where that projection has the largest area.)
pub fn on_triangle(t: &[DVec3; 3], p: DVec3) -> bool {
    if orient3d(t[0], t[1], t[2], p) != 0 {
        return false;
    }
    let n = (t[1] - t[0]).cross(t[2] - t[0]).abs();
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| n[b].total_cmp(&n[a]));
    for a in axes {
        let (u, v) = across(a);
        let q = |x: DVec3| [x[u], x[v]];
        let (a2, b2, c2, p2) = (q(t[0]), q(t[1]), q(t[2]), q(p));
        if orient2d(a2, b2, c2) == 0 {
            continue;
        }
        let s = [orient2d(a2, b2, p2), orient2d(b2, c2, p2), orient2d(c2, a2, p2)];
        return !(s.contains(&1) && s.contains(&-1));
    }
    // A zero-area triangle: on it iff on one of its edges' segments.
    (0..3).any(|k| {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        (0..3).all(|ax| {
            let (u, v) = across(ax);
            orient2d([a[u], a[v]], [b[u], b[v]], [p[u], p[v]]) == 0
        }) && (0..3).all(|ax| p[ax] >= a[ax].min(b[ax]) && p[ax] <= a[ax].max(b[ax]))
    })
}

/// Exact parity test: is `p` inside the closed surface made of `triangles`? (Ray along +x with
/// the perturbation rules above.)
pub fn inside_by_parity<'a>(p: DVec3, triangles: impl IntoIterator<Item = &'a [DVec3; 3]>) -> bool {
    let q = [p.y, p.z];
    let mut inside = false;
    for t in triangles {
        if row_crosses(t, 0, q) && !past_crossing(t, 0, p) {
            inside = !inside;
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perturbed_orientation_is_antisymmetric_and_nonzero() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]];
        for a in pts {
            for b in pts {
                for q in pts {
                    let s = orient2d_perturbed(a, b, q);
                    assert_eq!(s, -orient2d_perturbed(b, a, q));
                    assert_eq!(s == 0, a == b);
                }
            }
        }
    }

    #[test]
    fn row_through_shared_edge_hits_one_triangle() {
        // Two triangles sharing the edge (0,0,0)-(0,1,1) in the x = const projection.
        let a = DVec3::new(0.0, 0.0, 0.0);
        let b = DVec3::new(0.0, 1.0, 1.0);
        let t1 = [a, b, DVec3::new(0.0, 1.0, 0.0)];
        let t2 = [b, a, DVec3::new(0.0, 0.0, 1.0)];
        // Together they cover the unit square; the perturbed point (1 + ε, 1 + ε²) is outside it.
        for (q, hits) in
            [([0.5, 0.5], 1), ([0.0, 0.0], 1), ([1.0, 1.0], 0), ([0.25, 0.25], 1), ([1.0, 0.5], 0), ([0.0, 0.5], 1)]
        {
            let n = [t1, t2].iter().filter(|t| row_crosses(t, 0, q)).count();
            assert_eq!(n, hits, "q = {q:?}");
        }
    }

    #[test]
    fn on_triangle_is_exact_on_faces_edges_and_zero_area_triangles() {
        let d = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let t = [d(0.0, 0.0, 1.0), d(3.0, 0.0, 1.0), d(0.0, 3.0, 1.0)];
        for (p, on) in [
            (d(1.0, 1.0, 1.0), true),   // inside
            (d(1.5, 1.5, 1.0), true),   // on the long edge
            (d(0.0, 3.0, 1.0), true),   // a vertex
            (d(2.0, 2.0, 1.0), false),  // in the plane, beyond the long edge
            (d(-0.5, 1.0, 1.0), false), // in the plane, beyond a short edge
            (d(1.0, 1.0, 1.0 + 1e-15), false),
        ] {
            assert_eq!(on_triangle(&t, p), on, "{p}");
        }
        // Zero area (its vertices on one line): on it exactly where on one of its segments.
        let line = [d(0.0, 0.0, 0.0), d(1.0, 2.0, 3.0), d(2.0, 4.0, 6.0)];
        let two_at_one_place = [d(1.0, 1.0, 1.0), d(1.0, 1.0, 1.0), d(3.0, 1.0, 2.0)];
        for (t, p, on) in [
            (line, d(0.5, 1.0, 1.5), true),
            (line, d(2.0, 4.0, 6.0), true),
            (line, d(3.0, 6.0, 9.0), false),    // on the line, past its end
            (line, d(-1.0, -2.0, -3.0), false), // and before its start
            (line, d(1.0, 1.0, 1.0), false),    // inside the segments' box, off the line
            (two_at_one_place, d(2.0, 1.0, 1.5), true),
            (two_at_one_place, d(2.0, 1.0, 1.0), false),
        ] {
            assert_eq!(on_triangle(&t, p), on, "{t:?} {p}");
        }
    }

    #[test]
    fn parity_finds_inside_and_outside_with_rays_through_edges_and_vertices() {
        // An L: a ray along +x from the notch's side crosses one wall, from before the part two or
        // four; rays along an edge and through a vertex are decided by the perturbation.
        let l = crate::shapes::extrude(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)], 1.0);
        let d = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        for (p, inside) in [
            (d(0.5, 0.5, 0.5), true),
            (d(1.5, 0.5, 0.5), true),
            (d(0.5, 1.5, 0.5), true),
            (d(1.5, 1.5, 0.5), false),
            (d(-1.0, 1.5, 0.5), false),
            (d(-1.0, 0.5, 0.5), false),
            (d(0.5, 1.0, 0.5), true),   // its ray along the notch's floor
            (d(-1.0, 1.0, 1.0), false), // along an edge of the top
            (d(-1.0, 0.0, 0.0), false), // through a vertex
            (d(3.0, 0.5, 0.5), false),
        ] {
            assert_eq!(inside_by_parity(p, l.iter()), inside, "{p}");
        }
    }

    #[test]
    fn past_crossing_on_plane_is_before() {
        let t = [DVec3::ZERO, DVec3::Y * 2.0, DVec3::Z * 2.0];
        assert!(!past_crossing(&t, 0, DVec3::new(0.0, 0.5, 0.5)));
        assert!(past_crossing(&t, 0, DVec3::new(1e-300, 0.5, 0.5)));
        assert!(!past_crossing(&t, 0, DVec3::new(-1.0, 0.5, 0.5)));
        let flipped = [t[0], t[2], t[1]];
        assert!(past_crossing(&flipped, 0, DVec3::new(0.1, 0.5, 0.5)));
    }
}
