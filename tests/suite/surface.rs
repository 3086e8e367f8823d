//! The input as a solid: repair, refusal, shells and the feature graph.

use crate::common::*;
use glam::DVec3;
use hexsculpt::features::features;
use hexsculpt::io::stl::{parse_stl, to_ascii_stl};
use hexsculpt::pipeline::{run, Params, Size};
use hexsculpt::shapes::{self, Tri};
use hexsculpt::surface::{build_surface, ShellKind, SurfaceError};
use hexsculpt::tolerance::{CAPTURE, INPUT};

fn counts(tris: Vec<Tri>) -> (usize, usize, usize, usize, usize, usize) {
    let s = build_surface(&soup_of(tris)).unwrap();
    let f = features(&s, INPUT.feature_angle_deg);
    f.validate().unwrap();
    (
        f.patches.len(),
        f.planar_patches(),
        f.curves.len(),
        f.curves.iter().filter(|c| c.straight).count(),
        f.curves.iter().filter(|c| c.closed).count(),
        f.corners.len(),
    )
}

#[test]
fn feature_counts_of_simple_solids() {
    let cube = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    assert_eq!(counts(cube.clone()), (6, 6, 12, 12, 0, 8));
    let rotated = shapes::transform(&cube, shapes::rotation(0.4, -1.1, 2.3), DVec3::new(5.0, -3.0, 1.0));
    assert_eq!(counts(rotated), (6, 6, 12, 12, 0, 8));
    let cyl = soup("cylinder.stl").triangles;
    assert_eq!(counts(cyl), (3, 2, 2, 0, 2, 0));
    let (patches, planar, ..) = counts(shapes::sphere(DVec3::ZERO, 1.0, 3));
    assert_eq!((patches, planar), (1, 0));
}

#[test]
fn feature_counts_of_the_cad_parts() {
    // plate_holes: the top face and a counterbore's floor are planar; the bottom runs into a
    // rounded outer edge; 4 countersunk holes (cone + bore) and 1 counterbored hole.
    let s = build_surface(&soup("plate_holes.stl")).unwrap();
    let f = features(&s, INPUT.feature_angle_deg);
    assert_eq!((f.patches.len(), f.planar_patches(), f.curves.len(), f.corners.len()), (13, 2, 17, 0));
    assert!(f.curves.iter().all(|c| c.closed));
    assert_eq!(s.shells[0].genus, 5);
    let s = build_surface(&soup("featuretype.stl")).unwrap();
    let f = features(&s, INPUT.feature_angle_deg);
    f.validate().unwrap();
    assert_eq!((f.patches.len(), f.planar_patches(), f.curves.len(), f.corners.len()), (57, 35, 107, 46));
    assert_eq!(s.shells[0].genus, 9);
}

/// A prism over a triangle-like outline from (0, 0) to (2, 0) to a tip near (1, 1.5), the tip
/// rounded with `radius` in `n` facets (so that no edge of it turns by the feature angle).
fn rounded_tip_prism(radius: f64, n: usize) -> Vec<Tri> {
    let tip = DVec3::new(1.0, 1.5, 0.0);
    let (d0, d1) = ((tip - DVec3::new(2.0, 0.0, 0.0)).normalize(), (DVec3::ZERO - tip).normalize());
    // The arc's centre sits inside the tip, `radius` from both sides.
    let half = d0.angle_between(-d1) * 0.5;
    let centre = tip + (-d0 + d1).normalize() * (radius / half.sin());
    let a0 = d0.y.atan2(d0.x) - std::f64::consts::FRAC_PI_2;
    let a1 = d1.y.atan2(d1.x) - std::f64::consts::FRAC_PI_2;
    // Counter-clockwise round the tip, from the tangent point on one side to the other's.
    let a1 = if a1 < a0 { a1 + std::f64::consts::TAU } else { a1 };
    let mut poly = vec![(0.0, 0.0), (2.0, 0.0)];
    for i in 0..=n {
        let a = a0 + (a1 - a0) * i as f64 / n as f64;
        poly.push((centre.x + radius * a.cos(), centre.y + radius * a.sin()));
    }
    shapes::extrude(&poly, 0.5)
}

#[test]
fn rounded_tips_far_smaller_than_a_cell_become_corners() {
    let s = build_surface(&soup_of(rounded_tip_prism(0.01, 12))).unwrap();
    let f = features(&s, INPUT.feature_angle_deg);
    // The two bottom and two top corners; the tip's edges each turn by less than the feature angle.
    assert_eq!((f.curves.len(), f.corners.len()), (6, 4));
    // At cells of 0.1 the tip, a fifth of a cell across, is a corner of the top and bottom edges.
    let h = 0.1;
    let t = f.clone().with_tight_turns(&s, hexsculpt::tolerance::INPUT.turn_window_rel_h * h, h, false);
    t.validate().unwrap();
    assert_eq!((t.curves.len(), t.corners.len()), (8, 6));
    for k in t.corners.iter().filter(|k| !f.corners.iter().any(|o| o.vertex == k.vertex)) {
        let p = DVec3::from_array(k.position);
        assert!((p.truncate() - glam::DVec2::new(1.0, 1.5)).length() < 0.03, "new corner at {p}");
    }
    // Those two are the turn corners (no corner of the part: the curve goes on through them, with
    // the same patches either side); the part's own four are not.
    let turns = t.turn_corners();
    assert_eq!(turns.len(), 2);
    for (v, pair) in &turns {
        assert!(!f.corners.iter().any(|o| o.vertex == *v));
        assert!(t
            .curves
            .iter()
            .filter(|c| c.vertices[0] == *v || c.vertices.last() == Some(v))
            .all(|c| c.patches == *pair));
    }
    assert!(f.turn_corners().is_empty());
    // At cells of 0.01 the same tip is round: no corner.
    let fine = f.clone().with_tight_turns(&s, hexsculpt::tolerance::INPUT.turn_window_rel_h * 0.01, 0.01, false);
    assert_eq!(fine.corners.len(), 4);
    // A gentle bend (a tip of radius 0.3 at cells of 0.1) is no corner either.
    let s = build_surface(&soup_of(rounded_tip_prism(0.3, 12))).unwrap();
    let gentle = features(&s, INPUT.feature_angle_deg).with_tight_turns(
        &s,
        hexsculpt::tolerance::INPUT.turn_window_rel_h * h,
        h,
        false,
    );
    assert_eq!(gentle.corners.len(), 4);
}

#[test]
fn rounded_edges_far_narrower_than_a_cell_become_curves() {
    // The prism's tip, rounded with a radius of a tenth of a cell, is a vertical edge at cells of
    // 0.1: a curve from the top edge's tip to the bottom edge's, each end a corner.
    let s = build_surface(&soup_of(rounded_tip_prism(0.01, 12))).unwrap();
    let f = features(&s, INPUT.feature_angle_deg);
    let h = 0.1;
    let (t, folds) = f.clone().with_tight_folds(&s, INPUT.fold_window_rel_h * h, CAPTURE.corner_spacing_rel_h * h, h);
    t.validate().unwrap();
    assert_eq!(folds, 1);
    assert_eq!((t.curves.len(), t.corners.len()), (9, 6));
    let ends =
        |c: &hexsculpt::features::Curve| [c.vertices[0], *c.vertices.last().unwrap()].map(|v| s.vertices[v as usize]);
    let at_tip = |c: &&hexsculpt::features::Curve| {
        let e = ends(c);
        e.iter().all(|p| (p.truncate() - glam::DVec2::new(1.0, 1.5)).length() < 0.03) && (e[0].z - e[1].z).abs() > 0.49
    };
    assert_eq!(t.curves.iter().filter(at_tip).count(), 1);
    assert_eq!(f.curves.iter().filter(at_tip).count(), 0);
    // The tips stay corners when the tight turns are added too, and the fold stays a curve.
    let tt = t.clone().with_tight_turns(&s, hexsculpt::tolerance::INPUT.turn_window_rel_h * h, h, false);
    assert_eq!((tt.curves.len(), tt.corners.len()), (9, 6));
    // Where three curves meet, the fold's ends are corners of the part at the scale of the cells,
    // not turns of one curve: they stay where they are.
    assert!(tt.turn_corners().is_empty(), "{:?}", tt.turn_corners());
    // At cells of 0.01 the tip is round, and a tip of radius 0.3 at cells of 0.1 a gentle bend:
    // no fold. Nor is a tip rounded with 0.05, half a cell, tight enough (its top and bottom
    // edges still get corners there, see above).
    assert_eq!(
        f.clone().with_tight_folds(&s, INPUT.fold_window_rel_h * 0.01, CAPTURE.corner_spacing_rel_h * 0.01, 0.01).1,
        0
    );
    for radius in [0.3, 0.05] {
        let s = build_surface(&soup_of(rounded_tip_prism(radius, 12))).unwrap();
        let f = features(&s, INPUT.feature_angle_deg);
        assert_eq!(
            f.with_tight_folds(&s, INPUT.fold_window_rel_h * h, CAPTURE.corner_spacing_rel_h * h, h).1,
            0,
            "radius {radius}"
        );
    }
    // featuretype's pocket cusp, a wall rounded with about a quarter of a cell (at 50,000 hexes)
    // from a tip of its top edge to one of its floor's, is one fold; the pocket's other tip, rounded
    // with about 0.7 cells, is not.
    let s = build_surface(&soup("featuretype.stl")).unwrap();
    let f = features(&s, INPUT.feature_angle_deg);
    let h = 0.073;
    let (t, folds) = f.with_tight_folds(&s, INPUT.fold_window_rel_h * h, CAPTURE.corner_spacing_rel_h * h, h);
    t.validate().unwrap();
    assert_eq!(folds, 1);
    let fold = t.curves.iter().find(|c| {
        c.vertices.len() == 2 && {
            let [a, b] = [c.vertices[0], c.vertices[1]].map(|v| s.vertices[v as usize]);
            (a - b).truncate().length() < 1e-9 && (a.truncate() - glam::DVec2::new(2.05, 0.14)).length() < 0.01
        }
    });
    assert!(fold.is_some(), "no fold at the cusp");
}

/// A deterministic shuffle (Fisher-Yates with a fixed LCG).
fn shuffle<T>(v: &mut [T], mut seed: u64) {
    for i in (1..v.len()).rev() {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        v.swap(i, (seed >> 33) as usize % (i + 1));
    }
}

#[test]
fn unwelded_shuffled_flipped_ascii_copy_meshes_exactly_like_the_clean_file() {
    // The bracket (fillets, holes, 14 patches) at 10,000 cells, where untangling, optimisation,
    // smoothing again by places, regularising, following and the offset all move nodes: any
    // dependence on the triangles' order, winding or welding would show in the mesh.
    let clean = soup("bracket_holes_fillet.stl");
    let mut tris = clean.triangles.clone();
    shuffle(&mut tris, 7);
    for (i, t) in tris.iter_mut().enumerate() {
        if i % 10 == 3 {
            t.swap(1, 2);
        }
    }
    let copy = parse_stl(to_ascii_stl(&tris).as_bytes()).unwrap();
    let p = Params { size: Size::Cells(10_000), validate: true, ..Params::default() };
    let a = run(&clean, &p, &|_| {}).unwrap();
    let b = run(&copy, &p, &|_| {}).unwrap();
    assert!(a.fitted.mesh == b.fitted.mesh, "the meshes differ");
    assert!(a.fitted.on_triangle == b.fitted.on_triangle, "the node-to-triangle maps differ");
    assert!(b.report.surface.repairs.triangles_flipped > 0);
}

#[test]
fn jittered_vertices_are_welded() {
    let clean = soup("featuretype.stl");
    let diag = build_surface(&clean).unwrap().bbox.diagonal();
    let mut seed = 11u64;
    let mut jitter = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-6 * diag
    };
    let tris: Vec<Tri> =
        clean.triangles.iter().map(|t| t.map(|p| p + DVec3::new(jitter(), jitter(), jitter()))).collect();
    let s = build_surface(&soup_of(tris)).unwrap();
    assert_eq!(s.triangles.len(), clean.triangles.len());
    assert!(s.report.vertices_welded > 0);
    let f = features(&s, INPUT.feature_angle_deg);
    assert_eq!((f.patches.len(), f.curves.len(), f.corners.len()), (57, 107, 46));
}

/// A unit cube whose top face has an extra vertex on its edge y = 0 that the front face does
/// not have (a T-junction, as a split edge leaves it).
fn cube_with_split_edge() -> Vec<Tri> {
    let mut t = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    // Top face (z = 1) is quad [4, 5, 7, 6] = (0,0,1) (1,0,1) (1,1,1) (0,1,1): replace it.
    t.retain(|tri| !tri.iter().all(|p| p.z == 1.0));
    let (a, b, c, d, m) = (
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 1.0),
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(0.0, 1.0, 1.0),
        DVec3::new(0.5, 0.0, 1.0),
    );
    t.extend([[a, m, d], [m, c, d], [m, b, c]]);
    t
}

#[test]
fn split_edges_and_slivers_are_repaired() {
    let s = build_surface(&soup_of(cube_with_split_edge())).unwrap();
    assert_eq!(s.report.triangles_split, 1);
    assert!((s.volume - 1.0).abs() < 1e-12);
    // The same, with the gap closed by a zero-area triangle (a, b, m) instead.
    let mut t = cube_with_split_edge();
    t.push([DVec3::new(1.0, 0.0, 1.0), DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.5, 0.0, 1.0)]);
    let s = build_surface(&soup_of(t)).unwrap();
    assert_eq!((s.report.sliver_triangles_dropped, s.report.triangles_split), (1, 1));
    let f = features(&s, INPUT.feature_angle_deg);
    assert_eq!((f.patches.len(), f.corners.len()), (6, 8));
}

#[test]
fn duplicates_are_dropped_and_missing_triangles_refused() {
    let mut t = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    t.push(t[3]);
    let dup = t[5];
    t.push([dup[1], dup[2], dup[0]]);
    let s = build_surface(&soup_of(t)).unwrap();
    assert_eq!(s.report.duplicate_triangles_dropped, 2);
    let mut t = shapes::sphere(DVec3::ZERO, 1.0, 2);
    t.remove(17);
    match build_surface(&soup_of(t)) {
        Err(e @ SurfaceError::Open { count: 3, .. }) => assert!(e.to_string().contains("not closed")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn non_solids_are_refused_naming_the_defect() {
    let e = build_surface(&soup("nonmanifold_shared_edge.stl")).unwrap_err();
    assert!(matches!(e, SurfaceError::NonManifold { count: 1, .. }), "{e}");
    let e = build_surface(&soup("soup_not_a_solid.stl")).unwrap_err();
    assert!(matches!(e, SurfaceError::Soup { triangles: 100, pieces: 100, .. }), "{e}");
    // Two overlapping boxes: bodies that cross each other.
    let mut t = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    t.extend(shapes::cuboid(DVec3::splat(0.5), DVec3::splat(1.5)));
    let e = build_surface(&soup_of(t)).unwrap_err();
    assert!(matches!(e, SurfaceError::OverlappingBodies { shell_a: 0, shell_b: 1, .. }), "{e}");
    // One body that cuts through itself: the right half of a sphere pushed through the left half.
    let mut t = shapes::sphere(DVec3::ZERO, 1.0, 2);
    for tri in t.iter_mut() {
        for p in tri.iter_mut() {
            if p.x > 0.0 {
                p.x -= 1.5;
            }
        }
    }
    let e = build_surface(&soup_of(t)).unwrap_err();
    assert!(matches!(e, SurfaceError::SelfIntersecting { .. }), "{e}");
}

#[test]
fn cavities_and_separate_bodies() {
    // A box with a spherical void, given with the void facing outwards like a body.
    let mut t = shapes::cuboid(DVec3::splat(-2.0), DVec3::splat(2.0));
    t.extend(shapes::sphere(DVec3::ZERO, 1.0, 3));
    let s = build_surface(&soup_of(t.clone())).unwrap();
    assert_eq!(s.shells.iter().map(|s| s.kind).collect::<Vec<_>>(), [ShellKind::Outer, ShellKind::Cavity]);
    assert_eq!(s.report.nested_shells_oriented_outward, 1);
    let sphere_vol = shapes::volume(&shapes::sphere(DVec3::ZERO, 1.0, 3));
    assert!((s.volume - (64.0 - sphere_vol)).abs() < 1e-9);
    let p = Params { size: Size::Absolute(0.2), validate: true, ..Params::default() };
    let out = run(&soup_of(t), &p, &|_| {}).unwrap();
    assert!((out.report.volume_ratio - 1.0).abs() < 0.02, "{}", out.report.volume_ratio);
    // Two separate spheres mesh in one run.
    let mut t = shapes::sphere(DVec3::ZERO, 1.0, 3);
    t.extend(shapes::sphere(DVec3::new(3.0, 0.0, 0.0), 1.0, 3));
    let out = run(&soup_of(t), &p, &|_| {}).unwrap();
    assert_eq!(out.report.surface.shells.len(), 2);
    assert_eq!((out.report.bodies, out.report.mesh_regions), (2, 2));
    assert_eq!(out.region.iter().filter(|&&r| r == 1).count() * 2, out.region.len());
    assert_eq!(out.report.quality.inverted, 0);
    assert!((out.report.volume_ratio - 1.0).abs() < 0.03);
}

#[test]
fn welding_that_would_break_a_closed_surface_is_given_up() {
    // Two boxes whose edges pass within 1e-7 of the diagonal of each other: welded within the
    // tolerance (1e-5 of it) the two edges become one edge of four triangles, but as given the
    // two shells are closed and manifold, so the input's own vertices are kept.
    let gap = 1e-7;
    let mut t = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    t.extend(shapes::cuboid(DVec3::new(1.0 + gap, 1.0 + gap, 0.0), DVec3::new(2.0, 2.0, 1.0)));
    let s = build_surface(&soup_of(t)).unwrap();
    assert_eq!(s.shells.len(), 2);
    assert_eq!(s.report.weld_skipped, 1, "{:?}", s.report);
    assert!(s.report.lines().iter().any(|l| l.contains("not welded")), "{:?}", s.report.lines());
    // Exactly shared, the edge is non-manifold either way, and refused.
    let mut t = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    t.extend(shapes::cuboid(DVec3::new(1.0, 1.0, 0.0), DVec3::new(2.0, 2.0, 1.0)));
    let e = build_surface(&soup_of(t)).unwrap_err();
    assert!(matches!(e, SurfaceError::NonManifold { count: 1, .. }), "{e}");
}

#[test]
fn corners_closer_than_the_spacing_are_counted_with_the_closest_pair() {
    let s = build_surface(&soup_of(shapes::cuboid(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0)))).unwrap();
    let f = features(&s, INPUT.feature_angle_deg);
    assert_eq!(f.corners.len(), 8);
    assert_eq!(f.crowded_corners(0.99), None);
    let c = f.crowded_corners(1.5).unwrap();
    // Only the four edges of length 1 bring two corners within 1.5.
    assert_eq!((c.count, c.closest), (8, 1.0));
    assert_eq!(c.near[0], 0.5);
    assert!(f.crowded_corners(2.5).is_some_and(|c| c.count == 8 && c.closest == 1.0));
}
