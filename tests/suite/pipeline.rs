//! End to end: fixtures in, valid all-hex meshes out.

use crate::common::*;
use hexsculpt::grid::orient::FrameChoice;
use hexsculpt::hex::HexMesh;
use hexsculpt::pipeline::{run, Boundary, Params, RunOutput, Size};
use hexsculpt::quality::scaled_jacobians;

fn params(cells: usize) -> Params {
    Params { size: Size::Cells(cells), validate: true, ..Params::default() }
}

fn mesh(name: &str, p: &Params) -> RunOutput {
    run(&soup(name), p, &|_| {}).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Conformal, closed, all-hex: what every mode must give on every part.
fn assert_valid(name: &str, m: &HexMesh) {
    m.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(!m.hexes.is_empty());
}

#[test]
fn smooth_parts_mesh_without_inverted_hexes() {
    // At 8,000 cells, measured (Hausdorff % of the diagonal, volume off %, min SJ, mean SJ):
    // unit cube 0, 0, 1, 1; sphere 0.042, +0.006, 0.600, 0.900; torus 0.096, +0.185, 0.590, 0.873;
    // cylinder 0.033, -0.028, 0.602, 0.947. The bounds sit a half above the distances and the
    // volume (the cube's: round-off) and a tenth below the quality.
    let floors = [
        ("unit_cube.stl", 1e-9, 1e-9, 0.99, 0.99),
        ("sphere.stl", 0.00065, 0.0001, 0.54, 0.81),
        ("torus.stl", 0.0015, 0.0028, 0.53, 0.78),
        ("cylinder.stl", 0.0005, 0.0005, 0.54, 0.85),
    ];
    for (name, max_hausdorff, max_volume, min_sj, mean_sj) in floors {
        let out = mesh(name, &params(8000));
        assert_valid(name, &out.fitted.mesh);
        let q = &out.report.quality;
        assert_eq!(q.inverted, 0, "{name}: {} inverted, min SJ {}", q.inverted, q.min_scaled_jacobian);
        assert_eq!(q.coincident_node_pairs, 0, "{name}");
        assert!(out.report.valid());
        assert!(q.min_scaled_jacobian >= min_sj, "{name}: min SJ {}", q.min_scaled_jacobian);
        assert!(q.mean_scaled_jacobian >= mean_sj, "{name}: mean SJ {}", q.mean_scaled_jacobian);
        let volume = (out.report.volume_ratio - 1.0).abs();
        assert!(volume <= max_volume, "{name}: volume ratio {}", out.report.volume_ratio);
        let h = out.report.fidelity.hausdorff_rel;
        assert!(h <= max_hausdorff, "{name}: Hausdorff {h}");
        // The summary's numbers are the mesh's.
        assert_eq!(q.hexes, out.fitted.mesh.hexes.len());
        assert_eq!(q.nodes, out.fitted.mesh.nodes.len());
        let (hexes, cells) = (q.hexes as f64, 8000.0);
        assert!(hexes > 0.5 * cells && hexes < 2.0 * cells, "{name}: {hexes} hexes for a target of {cells}");
    }
}

/// Every boundary mode keeps every part all-hex, conformal and closed (each stage validated).
/// The default mode must remove at least 90 % of the hexes that movement flattens (two or three
/// boundary faces away from CAD curves and corners, edge-only boundary hexes) that `none` leaves,
/// and the zip must remove some of them too. Where the pillow's curve chains leave no inverted
/// hexes (smooth parts, the plate with holes and the through hole at this size), the default's
/// minimum scaled Jacobian must also be at least `none`'s; at this coarse size featuretype's
/// features are one or two cells across and `none` can come out higher by leaving its edges (at
/// the default size the default mode's floors in tests/suite/quality_floors.rs sit above `none`'s
/// minima there).
fn every_boundary_mode_is_valid_and_the_default_removes_flattened_hexes(
    name: &str,
    frame: FrameChoice,
    min_no_worse: bool,
) {
    let run_mode = |boundary| {
        let out = mesh(name, &Params { boundary, frame, ..params(6000) });
        assert_valid(name, &out.fitted.mesh);
        let q = &out.report.quality;
        assert_eq!(q.inverted, out.scaled_jacobian.iter().filter(|&&s| s <= 0.0).count());
        assert_eq!(q.coincident_node_pairs, 0, "{name} {boundary:?}");
        out.report
    };
    let none = run_mode(Boundary::None);
    let collapse = run_mode(Boundary::Collapse);
    let both = run_mode(Boundary::Both);
    let default = run_mode(Params::default().boundary);
    let flat = |r: &hexsculpt::pipeline::RunReport| r.boundary_classes.flattened();
    assert!(flat(&none) > 0, "{name}: nothing to remove");
    for (mode, r) in [("default", &default), ("both", &both)] {
        assert!(10 * flat(r) <= flat(&none), "{name}: {mode} leaves {} flattened hexes, none {}", flat(r), flat(&none));
    }
    if min_no_worse {
        assert!(
            default.quality.min_scaled_jacobian >= none.quality.min_scaled_jacobian,
            "{name}: default min SJ {} below none's {}",
            default.quality.min_scaled_jacobian,
            none.quality.min_scaled_jacobian
        );
    }
    // The zip removes flattened hexes, or at least turns three-face hexes into two-face ones:
    // on plate_holes.stl at this size, with its filleted bottom and sides on grid planes, 24
    // three-face hexes become 8 while the flattened ones stay (189 and 192).
    let zipped = collapse.collapse.as_ref().unwrap().zipped_chains;
    let (c, n) = (&collapse.boundary_classes, &none.boundary_classes);
    assert!(
        zipped > 0 && (flat(&collapse) < flat(&none) || c.three_faces < n.three_faces),
        "{name}: {zipped} chains zipped, {} flattened hexes against {}",
        flat(&collapse),
        flat(&none)
    );
    // The sculpted mesh is the same whatever comes after it.
    assert_eq!(none.sculpted_classes, collapse.sculpted_classes);
}

// One test a part, so that the harness spreads them over the cores.
#[test]
fn every_boundary_mode_on_featuretype() {
    every_boundary_mode_is_valid_and_the_default_removes_flattened_hexes("featuretype.stl", FrameChoice::Auto, false);
}

#[test]
fn every_boundary_mode_on_an_l_block_in_the_inputs_axes() {
    every_boundary_mode_is_valid_and_the_default_removes_flattened_hexes(
        "l_block_rotated.stl",
        FrameChoice::Aabb,
        false,
    );
}

#[test]
fn every_boundary_mode_on_plate_holes() {
    every_boundary_mode_is_valid_and_the_default_removes_flattened_hexes("plate_holes.stl", FrameChoice::Auto, true);
}

#[test]
fn every_boundary_mode_on_the_cylinder() {
    every_boundary_mode_is_valid_and_the_default_removes_flattened_hexes("cylinder.stl", FrameChoice::Auto, true);
}

#[test]
fn every_boundary_mode_on_the_sphere() {
    every_boundary_mode_is_valid_and_the_default_removes_flattened_hexes("sphere.stl", FrameChoice::Auto, true);
}

#[test]
fn one_and_two_threads_give_identical_meshes() {
    // featuretype, with its CAD curves and corners, on one and two threads (and its triangles in
    // other orders) is tests/suite/properties.rs's `order_winding_and_threads_give_byte_identical_files`.
    for (name, cells) in [("torus.stl", 5000)] {
        let a = with_threads(1, || mesh(name, &params(cells)));
        let b = with_threads(2, || mesh(name, &params(cells)));
        assert!(a.fitted.mesh == b.fitted.mesh, "{name}: the meshes differ");
        assert!(a.fitted.on_triangle == b.fitted.on_triangle, "{name}: the node-to-triangle maps differ");
    }
}

#[test]
fn absolute_size_sets_the_grid() {
    let out = mesh("unit_cube.stl", &Params { size: Size::Absolute(0.125), ..params(0) });
    assert_eq!(out.report.grid.cell_size, 0.125);
    // 8 x 8 x 8 cells, grid planes on the faces: the boundary is captured, no pillow.
    assert_eq!(out.report.grid.sculpted_hexes, 512);
    assert!(out.report.grid.boundary_captured);
    assert_eq!(out.report.quality.hexes, 512);
    assert_eq!(out.report.quality.min_scaled_jacobian, 1.0);
    // With the input's axes and no planes through faces (a box off-centre in its grid) the
    // pillow layer is needed.
    let off = Params { frame: hexsculpt::grid::orient::FrameChoice::Aabb, ..params(3000) };
    let out = run(&soup_of(hexsculpt::shapes::sphere(glam::DVec3::ZERO, 1.0, 3)), &off, &|_| {}).unwrap();
    assert!(!out.report.grid.boundary_captured);
}

#[test]
fn a_grid_too_large_for_memory_is_refused_with_a_size_that_fits() {
    let p = Params { size: Size::Absolute(1e-4), memory_limit: Some(1 << 30), ..params(0) };
    let e = run(&soup("unit_cube.stl"), &p, &|_| {}).err().expect("must be refused");
    assert!(e.is_input_error());
    let msg = e.to_string();
    assert!(msg.contains("would fit"), "{msg}");
    // The suggested size fits.
    let suggested: f64 = msg.rsplit("size of ").next().unwrap().split(' ').next().unwrap().parse().unwrap();
    let p = Params { size: Size::Absolute(suggested), memory_limit: Some(1 << 30), ..params(0) };
    let cube = hexsculpt::surface::build_surface(&soup("unit_cube.stl")).unwrap();
    let frame = hexsculpt::grid::GridFrame::axis_aligned(&cube.bbox, suggested).unwrap();
    assert!(hexsculpt::grid::frame::check_fits(&cube, &frame, p.memory_limit.unwrap()).is_ok());
}

#[test]
fn refining_where_the_mesh_strays_brings_the_sphere_nearer() {
    // At 1,500 cells the sphere with its nodes on the surface strays 0.18 % of its diagonal,
    // nearly everywhere: every sculpted hex is split, sculpted again at the finer cells, and the
    // mesh comes out nearer. (Set off by half the sags, it strays 0.14 % at a few places only,
    // and refined there it comes out farther: the refinement is still off by default.)
    let p = Params { refine: true, on_surface: true, ..params(1500) };
    let out = mesh("sphere.stl", &p);
    assert_valid("sphere", &out.fitted.mesh);
    let r = out.report.refinement.as_ref().expect("the first mesh strays beyond 0.1 %");
    assert!(r.runs[0].run.hausdorff_rel > hexsculpt::tolerance::REFINE.above_rel_diag);
    assert_eq!(r.kept, 1, "{:?}", r.runs);
    let (first, refined) = (&r.runs[0].run, &r.runs[1].run);
    let stats = r.runs[1].refined.as_ref().unwrap();
    assert!(stats.hexes_split > 0 && stats.fine_cells_dropped > 0, "{stats:?}");
    assert!(refined.hausdorff_rel < 0.5 * first.hausdorff_rel, "{:?}", r.runs);
    assert!(refined.valid && refined.min_scaled_jacobian > 0.5, "{refined:?}");
    assert_eq!(out.report.quality.hexes, refined.hexes);
    assert_eq!(out.report.fidelity.hausdorff_rel, refined.hausdorff_rel);
    // The rounds stop once the samples still far off lie where the grid was refined already.
    assert!(r.runs.len() <= 1 + hexsculpt::tolerance::REFINE.rounds);
    // Off by default.
    assert!(mesh("sphere.stl", &Params { on_surface: true, ..params(1500) }).report.refinement.is_none());
}

#[test]
fn nodes_set_off_by_half_the_sag_bring_curved_parts_nearer_and_keep_the_rest() {
    // At the default size (about 46,000 and 51,000 hexes): 0.033 % -> 0.019 % and 0.053 % ->
    // 0.041 % of the diagonal. Coarser, the cylinder's farthest place is by its rims, whose hexes
    // are the mesh's poorest (0.600) and hold their nodes on the surface.
    let auto = Params { validate: true, ..Params::default() };
    for name in ["cylinder.stl", "torus.stl"] {
        let on = mesh(name, &Params { on_surface: true, ..auto.clone() });
        let off = default_mesh(name);
        let (a, b) = (&on.report, &off.report);
        assert_eq!((a.sag.nodes, a.quality.hexes), (0, b.quality.hexes), "{name}");
        assert!(b.sag.nodes > 0, "{name}: {:?}", b.sag);
        assert!(
            b.fidelity.hausdorff_rel < 0.85 * a.fidelity.hausdorff_rel,
            "{name}: {} on the surface, {} set off",
            a.fidelity.hausdorff_rel,
            b.fidelity.hausdorff_rel
        );
        // No hex goes below the mesh's minimum, and the nodes of the CAD curves and corners are
        // the same nodes.
        assert!(b.quality.min_scaled_jacobian >= a.quality.min_scaled_jacobian, "{name}");
        assert_eq!(b.quality.inverted, 0, "{name}");
        assert_eq!(on.node_sets, off.node_sets, "{name}");
        assert_valid(name, &off.fitted.mesh);
        // Each node where it stood on the surface, or off it by less than the bound.
        let bound = hexsculpt::tolerance::SAG.offset_max_rel_h * off.fitted.h * (1.0 + 1e-9);
        let mut moved = 0;
        for (p, q) in on.fitted.mesh.nodes.iter().zip(&off.fitted.mesh.nodes) {
            assert!((*p - *q).length() <= bound, "{name}: {p} -> {q}");
            moved += usize::from(p != q);
        }
        assert!(moved >= b.sag.nodes, "{name}");
        // Every hex keeps to where it was or the mesh's minimum, whichever is lower, and loses no
        // more than the bound.
        let (sa, sb) = (scaled_jacobians(&on.fitted.mesh), scaled_jacobians(&off.fitted.mesh));
        let floor = sa.iter().copied().fold(f64::INFINITY, f64::min);
        for (h, (&was, &now)) in sa.iter().zip(&sb).enumerate() {
            let least = was.min(floor).max(was - hexsculpt::tolerance::FOLLOW.max_sj_loss);
            assert!(now >= least - 1e-12, "{name}: hex {h} {was} -> {now}");
        }
        // On the torus the hexes of 25 nodes hold them on the surface until the other nodes of
        // their hexes are placed anew round them; then none.
        if name == "torus.stl" {
            assert!(b.sag.with_round > 0 && b.sag.held < b.sag.with_round, "{:?}", b.sag);
        }
    }
    // The bracket's held nodes (42 before they could be set off with the nodes round them placed
    // anew, 5 after): no sliver made, the minimum kept, nearer (0.083 % -> 0.075 %).
    let on = mesh("bracket_holes_fillet.stl", &Params { on_surface: true, ..auto.clone() }).report;
    let off = &default_mesh("bracket_holes_fillet.stl").report;
    assert!(off.sag.with_round > 0, "{:?}", off.sag);
    assert_eq!(off.quality.slivers, on.quality.slivers);
    assert!(off.quality.min_scaled_jacobian >= on.quality.min_scaled_jacobian);
    assert!(
        off.fidelity.hausdorff_rel < on.fidelity.hausdorff_rel,
        "{} {}",
        on.fidelity.hausdorff_rel,
        off.fidelity.hausdorff_rel
    );
}
