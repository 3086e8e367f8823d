//! The grid frame: orientation, planes through planar faces, sub-blocks, invariance.

use crate::common::*;
use glam::DVec3;
use hexsculpt::grid::orient::FrameChoice;
use hexsculpt::pipeline::{run, Capture, Params, RunOutput, Size};
use hexsculpt::shapes::{self, Tri};

fn mesh(tris: Vec<Tri>, p: &Params) -> RunOutput {
    run(&soup_of(tris), p, &|_| {}).unwrap()
}

fn params(cells: usize) -> Params {
    Params { size: Size::Cells(cells), validate: true, ..Params::default() }
}

#[test]
fn boxes_l_blocks_and_steps_at_any_angle_mesh_as_perfect_bricks() {
    let parts = [
        ("box", shapes::cuboid(DVec3::ZERO, DVec3::new(3.0, 2.0, 1.0))),
        ("L-block", shapes::l_block()),
        ("stepped block", shapes::stepped_block()),
    ];
    for (name, part) in parts {
        for (k, angles) in [(0.0, 0.0, 0.0), (0.3, 0.5, 0.7), (-1.2, 0.05, 2.9)].into_iter().enumerate() {
            let r = shapes::rotation(angles.0, angles.1, angles.2);
            let out = mesh(shapes::transform(&part, r, DVec3::new(0.4, -1.0, 7.0)), &params(6000));
            let q = &out.report.quality;
            assert!(q.min_scaled_jacobian >= 0.99, "{name} at rotation {k}: min SJ {}", q.min_scaled_jacobian);
            assert!(out.report.grid.boundary_captured, "{name} at rotation {k}");
            assert_eq!(out.report.frame.kind, "planar faces");
            assert!((out.report.volume_ratio - 1.0).abs() < 1e-9, "{name}: volume ratio {}", out.report.volume_ratio);
            assert!(
                out.report.fidelity.hausdorff_rel < 1e-9,
                "{name}: Hausdorff {}",
                out.report.fidelity.hausdorff_rel
            );
        }
    }
}

#[test]
fn frame_choice_with_and_without_planar_faces() {
    // No planar faces: the oriented box.
    let out = mesh(shapes::sphere(DVec3::ZERO, 1.0, 3), &params(3000));
    assert_eq!(out.report.frame.kind, "obb");
    assert_eq!(out.report.frame.planes, [0, 0, 0]);
    // Only parallel planar faces (a cylinder's caps): their normal is an axis, with planes on both.
    let cyl = soup("cylinder.stl").triangles;
    let out = mesh(cyl.clone(), &params(3000));
    assert_eq!(out.report.frame.kind, "planar faces");
    assert_eq!(out.report.frame.planes.iter().sum::<usize>(), 2);
    assert_eq!(out.report.frame.aligned_area, out.report.frame.planar_area);
    // The input's own axes when asked: a rotated box is then not captured by the grid.
    let rotated =
        shapes::transform(&shapes::cuboid(DVec3::ZERO, DVec3::ONE), shapes::rotation(0.3, 0.5, 0.7), DVec3::ZERO);
    let out = mesh(rotated, &Params { frame: FrameChoice::Aabb, ..params(3000) });
    assert_eq!(out.report.frame.kind, "aabb");
    assert!(!out.report.grid.boundary_captured);
    assert_eq!(out.report.frame.aligned_area, 0.0);
}

#[test]
fn featuretype_faces_lie_on_grid_planes_at_any_rotation_and_scale() {
    let part = soup("featuretype.stl").triangles;
    // With either capture: the chains are chosen in the frame's order, not the input's. The
    // frame, the grid and the hexes are all settled before smoothing, which is left out: at this
    // coarse size it spends a minute and a half on a mesh whose features are not resolved.
    for capture in [Capture::Chains, Capture::Nearest] {
        let params = |cells| Params { capture, smooth: false, ..params(cells) };
        let base = mesh(part.clone(), &params(8000));
        // 95.6 % of its planar area is axis-aligned in its own frame, 9 + 8 + 9 distinct face planes.
        assert_eq!(base.report.frame.planes, [8, 8, 9]);
        assert!(base.report.frame.aligned_area > 0.95 * base.report.frame.planar_area);
        for (angles, scale) in [((0.3, 1.1, -0.7), 1.0), ((2.0, -0.4, 0.9), 1e-3), ((0.0, 0.0, 0.0), 1e3)] {
            let r = shapes::rotation(angles.0, angles.1, angles.2) * scale;
            let moved = mesh(shapes::transform(&part, r, DVec3::new(10.0, -3.0, 2.0) * scale), &params(8000));
            assert_eq!(moved.report.frame.planes, base.report.frame.planes);
            assert_eq!(moved.report.grid.cells, base.report.grid.cells, "{angles:?} x {scale}");
            assert_eq!(moved.report.grid.sculpted_hexes, base.report.grid.sculpted_hexes, "{angles:?} x {scale}");
            assert_eq!(moved.report.quality.hexes, base.report.quality.hexes, "{capture:?} {angles:?} x {scale}");
            assert!(
                (moved.report.grid.cell_size / scale - base.report.grid.cell_size).abs()
                    < 1e-6 * base.report.grid.cell_size
            );
        }
    }
}

#[test]
fn flat_parts_of_filleted_faces_lie_on_grid_planes_at_any_rotation() {
    // plate_holes.stl's bottom and sides are blended into their neighbours by tangent fillets:
    // one smooth patch with them, not planar faces, so only their flat parts give them planes.
    // (A flat part needs 50 cells; at coarser sizes the sides have too few.)
    // The frame, the grid and the hexes are settled before smoothing, which is left out.
    let params = |cells| Params { smooth: false, ..params(cells) };
    let part = soup("plate_holes.stl").triangles;
    let base = mesh(part.clone(), &params(20000));
    assert!(base.report.frame.flat_parts >= 3, "{} flat parts", base.report.frame.flat_parts);
    // The bottom's plane as well as the top's and the pockets' floor: three along the thickness.
    assert_eq!(base.report.frame.planes[2], 3, "{:?}", base.report.frame.planes);
    let flat = base.report.frame.planes;
    for angles in [(0.3, 1.1, -0.7), (2.0, -0.4, 0.9)] {
        let r = shapes::rotation(angles.0, angles.1, angles.2);
        let moved = mesh(shapes::transform(&part, r, DVec3::new(10.0, -3.0, 2.0)), &params(20000));
        assert_eq!(moved.report.frame.planes, flat, "{angles:?}");
        assert_eq!(moved.report.frame.flat_parts, base.report.frame.flat_parts, "{angles:?}");
        assert_eq!(moved.report.quality.hexes, base.report.quality.hexes, "{angles:?}");
    }
}

#[test]
fn small_holes_stay_open_through_a_column_of_cells() {
    // plate_holes.stl has five through holes of radius 3.4 (a counterbore and four countersinks
    // above them): about one cell at these sizes (0.95 and 1.06), where a grid that does not pass a column of
    // cells through each keeps a cell touching the solid across it and the hole is filled.
    let part = soup("plate_holes.stl").triangles;
    for cells in [35000, 50000] {
        let out = mesh(part.clone(), &params(cells));
        let r = &out.report;
        assert_eq!(r.solid_euler, -8, "genus 5");
        assert_eq!(r.mesh_euler, r.solid_euler, "at {cells} cells the holes were closed");
        assert!(r.frame.column_planes >= 10, "{} column planes", r.frame.column_planes);
        assert!(r.fidelity.hausdorff_rel <= 0.003, "at {cells} cells Hausdorff {}", r.fidelity.hausdorff_rel);
        assert!(
            r.features_captured.curve_capture >= 0.99,
            "at {cells} cells curves {}",
            r.features_captured.curve_capture
        );
        assert!(!r.summary().contains("Euler"), "{}", r.summary());
    }
    // Coarser, with the holes under 0.8 cells of radius, they get no column of their own; the
    // countersinks' columns (radius under 3 cells) keep them open: three by three cells, whose
    // chords keep within 0.05 % of the diagonal, 0.4 cells wide. With two by two (cells at least
    // half a cell wide) the counterbored hole was closed (Euler characteristic -6), and the
    // summary said so.
    let coarse = mesh(part, &params(20000));
    assert_eq!(coarse.report.mesh_euler, coarse.report.solid_euler, "at 20000 cells a hole was closed");
    assert!(coarse.report.quality.inverted == 0, "{} inverted", coarse.report.quality.inverted);
    assert!(!coarse.report.summary().contains("Euler"), "{}", coarse.report.summary());
}

/// A block with a V-notch 0.6 wide at its top and 1.4 deep, its walls slanted to the grid.
fn v_notch_block() -> Vec<Tri> {
    let poly = [(0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.3, 2.0), (2.0, 0.6), (1.7, 2.0), (0.0, 2.0)];
    shapes::extrude(&poly, 1.0)
}

#[test]
fn slots_narrower_than_a_cell_are_opened_where_the_boundary_is_pillowed() {
    // Where the notch is narrower than about two cells, every cell across it touches a wall and
    // was kept: its tip, at (2, 0.6), came out 5.1 cells from the mesh. The cells in it whose
    // centre is outside are dropped (84) and the tip comes to 2.2 cells. (The last two cells of
    // the notch, their centres inside a wall, are still filled.)
    let out = mesh(v_notch_block(), &params(30000));
    let r = &out.report;
    assert!(r.grid.classify.cells_opened > 0, "no cell opened");
    assert_eq!(r.quality.inverted, 0);
    let far = r.fidelity.hausdorff / r.grid.cell_size;
    assert!(far < 3.0, "the notch's tip {far} cells from the mesh, at {:?}", r.fidelity.farthest);
    // Projected onto the walls instead of pillowed, a slot one cell wide would squeeze its cells:
    // no cell is opened then.
    let none = mesh(v_notch_block(), &Params { boundary: hexsculpt::pipeline::Boundary::None, ..params(8000) });
    assert_eq!(none.report.grid.classify.cells_opened, 0);
}

#[test]
fn sub_blocks_save_half_the_containment_queries_on_a_ring() {
    // Classification decides the mesh before smoothing (left out): the fitted meshes are compared.
    let ring = soup("thin_ring.stl").triangles;
    let on = mesh(ring.clone(), &Params { smooth: false, ..params(20000) });
    let off = mesh(ring, &Params { blocks: false, smooth: false, ..params(20000) });
    let (c_on, c_off) = (&on.report.grid.classify, &off.report.grid.classify);
    assert!(
        2 * c_on.containment_queries <= c_off.containment_queries,
        "{} vs {}",
        c_on.containment_queries,
        c_off.containment_queries
    );
    assert_eq!(c_off.containment_queries, c_off.containment_queries_one_box);
    assert!(on.fitted.mesh == off.fitted.mesh, "sub-blocks must not change the mesh");
}

/// A part moved and stored in single precision, as a user's STL file holds it, gets the same
/// chains and the same hexes: the decisions that order corners and curves, cut loops into arcs and
/// choose the chains compare positions and costs in units coarse enough for that round-off. The
/// optimiser's accept-or-refuse decisions still amplify round-off (before smoothing the nodes
/// agree within 0.06 h, after it thousands differ by more than 0.01 h), so the quality agrees
/// only closely: minima 0.307, 0.310 and 0.320 against 0.307 since the offset stage places the
/// nodes round held and cut-short nodes anew, which raises the worst hexes by different amounts
/// (within 0.01 before); earlier minima 0.227, 0.235 and 0.246 against 0.229, means within 0.0007
/// (within 0.0016
/// since the follow stage's levelling moves, a thousand of them, each free to cost a hex up to
/// 0.1 where it keeps its quads as far from the surface; 0.221,
/// 0.228 and 0.224 against 0.225 while the nodes around a poor hex could not make room for it;
/// 0.149, 0.148 and 0.134 against 0.133 while re-entrant chains could run round three sides of
/// a quad; 0.137-0.140 against 0.134 before corners between two convex chains and a re-entrant
/// one were split; 0.079-0.121 against 0.123 while near-straight chain turns over poor hexes
/// held their curve).
fn featuretype_in_single_precision_meshes_the_same_at_any_rotation(angles: (f64, f64, f64)) {
    let part = soup("featuretype.stl").triangles;
    let p = Params::default();
    let base = default_mesh("featuretype.stl");
    let r = shapes::rotation(angles.0, angles.1, angles.2);
    let moved = run(&as_stored(shapes::transform(&part, r, DVec3::new(0.1, 0.2, 0.3))), &p, &|_| {}).unwrap();
    let (a, b) = (&moved.report, &base.report);
    assert_eq!(a.grid.sculpted_hexes, b.grid.sculpted_hexes, "{angles:?}");
    let chained = |r: &hexsculpt::pipeline::RunReport| r.assignment.as_ref().map(|s| s.curves_chained);
    assert_eq!(chained(a), chained(b), "{angles:?}");
    assert_eq!(a.quality.hexes, b.quality.hexes, "{angles:?}");
    let (qa, qb) = (&a.quality, &b.quality);
    assert!(
        (qa.min_scaled_jacobian - qb.min_scaled_jacobian).abs() < 0.015,
        "{angles:?}: min SJ {} against {}",
        qa.min_scaled_jacobian,
        qb.min_scaled_jacobian
    );
    assert!(
        (qa.mean_scaled_jacobian - qb.mean_scaled_jacobian).abs() < 0.002,
        "{angles:?}: mean SJ {} against {}",
        qa.mean_scaled_jacobian,
        qb.mean_scaled_jacobian
    );
}

#[test]
fn featuretype_in_single_precision_meshes_the_same_at_a_first_rotation() {
    featuretype_in_single_precision_meshes_the_same_at_any_rotation((0.3, 0.5, 0.7));
}

#[test]
fn featuretype_in_single_precision_meshes_the_same_at_a_second_rotation() {
    featuretype_in_single_precision_meshes_the_same_at_any_rotation((1.1, -0.4, 2.3));
}

#[test]
fn featuretype_in_single_precision_meshes_the_same_at_a_third_rotation() {
    featuretype_in_single_precision_meshes_the_same_at_any_rotation((-0.9, 0.2, 0.35));
}
