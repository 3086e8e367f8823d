//! The CGAL bridge: Rust's exact classification against CGAL on every grid node, concurrent
//! queries, and errors instead of aborts.

use crate::common::*;
use glam::DVec3;
use hexsculpt::cgal::{oriented_bounding_box, Side, SurfaceQuery};
use hexsculpt::grid::{classify, GridFrame, NodeClass};
use hexsculpt::hex::capture::follow::closest_on_triangle;
use hexsculpt::shapes;
use hexsculpt::surface::{build_surface, Surface};

fn cross_check(surface: &Surface, frame: &GridFrame) -> (usize, usize) {
    let q = SurfaceQuery::new(&surface.vertices, &surface.triangles, true).unwrap();
    let classes = classify(surface, frame, &q, true).unwrap();
    let one_box = classify(surface, frame, &q, false).unwrap();
    assert!(classes.nodes == one_box.nodes && classes.keep == one_box.keep, "sub-blocks change the classification");
    let [nx, ny, nz] = frame.node_dims();
    let mut pts = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                pts.push(frame.node(i, j, k));
            }
        }
    }
    let cgal = q.side_of(&pts).unwrap();
    let mut disagree = Vec::new();
    let mut on_boundary = 0;
    for (n, (&r, &c)) in classes.nodes.iter().zip(&cgal).enumerate() {
        let expect = match c {
            Side::Inside => NodeClass::Inside,
            Side::Outside => NodeClass::Outside,
            Side::Boundary => NodeClass::Boundary,
        };
        if expect == NodeClass::Boundary {
            on_boundary += 1;
        }
        if r != expect {
            disagree.push((n, pts[n], r, c));
        }
    }
    assert!(disagree.is_empty(), "{} disagreements, first: {:?}", disagree.len(), &disagree[..disagree.len().min(5)]);
    (pts.len(), on_boundary)
}

fn uniform(lo: f64, hi: f64, h: f64) -> GridFrame {
    let n = ((hi - lo) / h).round() as usize;
    let c: Vec<f64> = (0..=n).map(|i| lo + i as f64 * h).collect();
    GridFrame { coords: [c.clone(), c.clone(), c], h }
}

#[test]
fn classification_agrees_with_cgal_on_smooth_and_rotated_fixtures() {
    let mut total = 0;
    for name in ["sphere.stl", "torus.stl", "box_rotated.stl", "cylinder.stl", "featuretype.stl"] {
        let s = build_surface(&soup(name)).unwrap();
        for cells in [7.0, 23.0] {
            let frame = GridFrame::axis_aligned(&s.bbox, s.bbox.extent().max_element() / cells).unwrap();
            total += cross_check(&s, &frame).0;
        }
    }
    assert!(total > 10_000);
}

#[test]
fn classification_agrees_with_cgal_when_rows_run_through_vertices_edges_and_faces() {
    // Unit cube with grid planes exactly on its faces: rows lie inside faces and along edges.
    let cube = build_surface(&soup_of(shapes::cuboid(DVec3::ZERO, DVec3::ONE))).unwrap();
    let (_, on) = cross_check(&cube, &uniform(-0.25, 1.25, 0.125));
    assert!(on > 100, "nodes on the cube's faces: {on}");
    // Octahedron with its vertices on grid nodes: rows through vertices and across edges.
    let v = [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z];
    let mut tris = Vec::new();
    for (sx, sy, sz) in [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)] {
        tris.push([v[sx], v[sy], v[sz]]);
    }
    let octa = build_surface(&soup_of(tris)).unwrap();
    for h in [0.25, 0.5] {
        let (_, on) = cross_check(&octa, &uniform(-1.5, 1.5, h));
        assert!(on > 0);
    }
    cross_check(&octa, &uniform(-1.5, 1.5, 1.0 / 3.0));
    // A rotated cube, translated so that some grid rows pass through its corners.
    let rotated = shapes::transform(
        &shapes::cuboid(-DVec3::ONE, DVec3::ONE),
        shapes::rotation(0.0, 0.0, std::f64::consts::FRAC_PI_4),
        DVec3::ZERO,
    );
    let s = build_surface(&soup_of(rotated)).unwrap();
    cross_check(&s, &uniform(-2.0, 2.0, 0.25));
}

#[test]
fn concurrent_queries_match_one_thread() {
    let s = build_surface(&soup("torus.stl")).unwrap();
    let q = SurfaceQuery::new(&s.vertices, &s.triangles, true).unwrap();
    let pts: Vec<DVec3> = (0..20_000)
        .map(|i| {
            let t = i as f64 * 0.618_034;
            DVec3::new(3.2 * (t * 1.3).sin(), 3.2 * (t * 0.7).cos(), 1.1 * (t * 2.9).sin())
        })
        .collect();
    let one = with_threads(1, || (q.side_of(&pts).unwrap(), q.closest_points(&pts).unwrap()));
    let two = with_threads(2, || (q.side_of(&pts).unwrap(), q.closest_points(&pts).unwrap()));
    assert_eq!(one.0, two.0);
    assert_eq!(one.1, two.1);
    assert!(one.0.contains(&Side::Inside) && one.0.contains(&Side::Outside));
}

#[test]
fn closest_point_is_on_the_surface() {
    let s = build_surface(&soup("sphere.stl")).unwrap();
    let q = SurfaceQuery::new(&s.vertices, &s.triangles, false).unwrap();
    assert!(!q.has_side_query());
    let hits = q.closest_points(&[DVec3::new(3.0, 0.0, 0.0), DVec3::new(0.0, 0.1, 0.0)]).unwrap();
    for (p, t) in hits {
        assert!((p.length() - 1.0).abs() < 2e-3, "{p}");
        assert!((t as usize) < s.triangles.len());
    }
}

/// On a surface with long thin triangles (the cylinder fixture: its side triangles run its whole
/// length, 30 times the median triangle's longest side), every closest point is as near as the
/// nearest of all the triangles by brute force and lies on the triangle the query names, for
/// points near the surface and far from it: what any faster search must keep.
#[test]
fn closest_points_are_the_nearest_of_all_triangles_on_long_thin_ones() {
    let s = build_surface(&soup("cylinder.stl")).unwrap();
    let q = SurfaceQuery::new(&s.vertices, &s.triangles, false).unwrap();
    let (lo, hi) =
        s.vertices.iter().fold((DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)), |(l, h), v| (l.min(*v), h.max(*v)));
    let mut rng = 12345u64;
    let mut next = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let pad = (hi - lo) * 0.2;
    let mut pts: Vec<DVec3> =
        (0..4000).map(|_| lo - pad + DVec3::new(next(), next(), next()) * (hi - lo + pad * 2.0)).collect();
    for v in s.vertices.iter().take(200) {
        pts.push(*v + DVec3::new(next(), next(), next()) * 1e-3);
    }
    for (p, (hit, t)) in pts.iter().zip(q.closest_points(&pts).unwrap()) {
        let brute = s
            .triangles
            .iter()
            .map(|&[a, b, c]| {
                (closest_on_triangle(*p, s.vertices[a as usize], s.vertices[b as usize], s.vertices[c as usize]) - *p)
                    .length()
            })
            .fold(f64::INFINITY, f64::min);
        let d = (hit - *p).length();
        assert!(d <= brute + 1e-12, "{p}: {d} against {brute}");
        let [a, b, c] = s.triangles[t as usize].map(|i| s.vertices[i as usize]);
        // Within the round-off of projecting onto a triangle 8 long (the two constructions differ).
        assert!((closest_on_triangle(*p, a, b, c) - hit).length() <= 1e-9, "{p}: not on triangle {t}");
    }
}

#[test]
fn bridge_errors_are_results_not_aborts() {
    let v = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
    let e = SurfaceQuery::new(&v, &[[0, 1, 7]], false).err().unwrap();
    assert!(e.to_string().contains("out of range"), "{e}");
    let e = SurfaceQuery::new(&v, &[[0, 1, 2]], true).err().unwrap();
    assert!(e.to_string().contains("not closed"), "{e}");
    let q = SurfaceQuery::new(&v, &[[0, 1, 2]], false).unwrap();
    assert!(q.side_of(&[DVec3::ZERO]).is_err());
    assert!(SurfaceQuery::new(&v, &[], false).is_err());
    assert!(oriented_bounding_box(&v).is_err());
}

#[test]
fn oriented_box_of_a_rotated_box_is_tight() {
    let s = build_surface(&soup("box_rotated.stl")).unwrap();
    let c = oriented_bounding_box(&s.vertices).unwrap();
    let e = hexsculpt::cgal::box_edges(&c).expect("a box has three orthogonal edges at a corner");
    let vol = e[0].length() * e[1].length() * e[2].length();
    assert!((vol - 6.0).abs() < 0.06, "OBB volume {vol}, box volume 6");
}
