//! Capture of CAD corners and curves: the sculpting paper's two cases (Figure 10, a re-entrant
//! corner; Figure 11, a cylinder standing on a plate) and a through hole, with both capture
//! strategies.

use crate::common::*;
use hexsculpt::grid::orient::FrameChoice;
use hexsculpt::pipeline::{run, Capture, Params, RunOutput, Size};
use hexsculpt::shapes;

fn mesh(tris: Vec<shapes::Tri>, capture: Capture, frame: FrameChoice, cells: usize) -> RunOutput {
    mesh_soup(soup_of(tris), capture, frame, cells)
}

fn mesh_soup(soup: hexsculpt::io::stl::TriangleSoup, capture: Capture, frame: FrameChoice, cells: usize) -> RunOutput {
    let p = Params { size: Size::Cells(cells), capture, frame, validate: true, ..Params::default() };
    let out = run(&soup, &p, &|_| {}).unwrap();
    out.fitted.mesh.validate().unwrap();
    assert_eq!(out.report.quality.coincident_node_pairs, 0);
    out
}

#[test]
fn reentrant_corner_is_on_a_node_and_both_its_edges_along_mesh_edges() {
    // Figure 10: the L-block's re-entrant edge and its two corners, rotated off the input axes.
    let l = shapes::transform(&shapes::l_block(), shapes::rotation(0.4, -0.3, 0.7), glam::DVec3::new(1.0, 2.0, 3.0));
    let out = mesh(l, Capture::Nearest, FrameChoice::Auto, 6000);
    let c = &out.report.features_captured;
    assert_eq!(c.corner_capture, 1.0, "{c:?}");
    assert!(c.curve_capture >= 0.99, "{c:?}");
    assert_eq!(out.report.quality.inverted, 0);
}

#[test]
fn reentrant_edge_in_a_grid_it_does_not_align_with_is_chained() {
    // Figure 10 again, in the input's axes: no grid plane through any face. Across the frame the
    // staircase in the notch stands up to two cells off the re-entrant edge; its chain is found in
    // the wider band (before it was, 97.5 % of the curve samples were captured and the mesh was
    // 0.87 % of the diagonal off).
    let out = mesh_soup(soup("l_block_rotated.stl"), Capture::Chains, FrameChoice::Aabb, 6000);
    let a = out.report.assignment.clone().unwrap();
    // The L-block's 12 corners and 18 edges, every one on a node or a chain.
    assert_eq!((a.corners, a.curves), (12, 18), "{a:?}");
    assert_eq!((a.corners_placed, a.curves_chained), (a.corners, a.curves), "{a:?}");
    assert!(a.curves_left_out.is_empty(), "{a:?}");
    let c = &out.report.features_captured;
    assert_eq!(c.corner_capture, 1.0, "{c:?}");
    assert!(c.curve_capture >= 0.99, "{c:?}");
    // 0.153 % measured.
    assert!(out.report.fidelity.hausdorff_rel < 0.003, "{}", out.report.fidelity.hausdorff_rel);
    assert_eq!(out.report.quality.inverted, 0);
}

#[test]
fn cylinder_on_a_plate_has_its_rims_on_chains_of_mesh_edges() {
    // Figure 11: the base circle of the boss lies on the flat plate, the grid has no plane along the
    // boss's wall; the nodes that capture the circle are not the nearest ones.
    let boss = shapes::plate_with_circle(2.0, 0.6, 0.7, 48, Some(1.0));
    let chains = mesh(boss.clone(), Capture::Chains, FrameChoice::Auto, 8000);
    let a = chains.report.assignment.clone().unwrap();
    assert_eq!(a.curves_chained, a.curves, "{a:?}");
    assert_eq!(a.corners_placed, a.corners);
    let c = &chains.report.features_captured;
    assert!(c.curve_capture >= 0.99, "{c:?}");
    assert_eq!(c.corner_capture, 1.0);
    assert_eq!(c.straddling_quads, 0, "{c:?}");
    // The nearest-patch strategy rounds the circles off.
    let nearest = mesh(boss, Capture::Nearest, FrameChoice::Auto, 8000);
    let n = &nearest.report.features_captured;
    assert!(n.curve_capture < c.curve_capture, "nearest {n:?} vs chains {c:?}");
    assert!(n.straddling_quads > 0, "{n:?}");
    // The paper's rule for ambiguous moves sends some nodes to the wall instead of the plate, but
    // node by node it cannot lay the circle on mesh edges as the chains do.
    let paper = mesh(shapes::plate_with_circle(2.0, 0.6, 0.7, 48, Some(1.0)), Capture::Paper, FrameChoice::Auto, 8000);
    assert!(paper.report.ambiguous_moves.as_ref().unwrap().moved_elsewhere > 0);
    let p = &paper.report.features_captured;
    assert!(p.curve_capture < c.curve_capture && p.straddling_quads > 0, "paper {p:?} vs chains {c:?}");
    assert!(chains.report.fidelity.hausdorff_rel < nearest.report.fidelity.hausdorff_rel);
}

#[test]
fn through_hole_rims_are_captured_by_chains() {
    let hole = shapes::plate_with_circle(2.0, 0.8, 0.7, 48, None);
    let out = mesh(hole, Capture::Chains, FrameChoice::Auto, 8000);
    let a = out.report.assignment.clone().unwrap();
    assert_eq!(a.curves_chained, a.curves, "{a:?}");
    assert_eq!(a.regions_by_nearest_patch, 0, "{a:?}");
    assert!(out.report.features_captured.curve_capture >= 0.99);
    assert_eq!(out.report.features_captured.straddling_quads, 0);
    // 0.230 % measured (0.188 % before slivers were kept out and untangling went by raw corner
    // determinants): at 8,000 hexes it moves by a tenth with the placement of a few rim nodes.
    assert!(out.report.fidelity.hausdorff_rel < 0.0026, "{}", out.report.fidelity.hausdorff_rel);
}

#[test]
fn a_hole_four_cells_across_gets_a_column_that_spreads_its_rim_evenly() {
    // The same hole at cell size 0.16: radius 4.4 cells, open without a column, but the staircase
    // of the cells round it spread its nodes unevenly and its wall lay 0.240 % of the diagonal
    // off the mesh. With a column of cells no wider than the rest, its 4k nodes evenly spread
    // (chords within 0.05 % of the diagonal), 0.088 %.
    let hole = shapes::plate_with_circle(2.0, 0.8, 0.7, 48, None);
    let p = Params { size: Size::Absolute(0.16), validate: true, ..Params::default() };
    let out = run(&soup_of(hole), &p, &|_| {}).unwrap();
    let r = &out.report;
    // k + 1 planes along each of the two axes across the hole, k cells of at least half a cell.
    assert!(r.frame.column_planes >= 2 * 6, "{} column planes", r.frame.column_planes);
    assert_eq!(r.mesh_euler, r.solid_euler);
    assert_eq!(r.quality.inverted, 0);
    assert!(r.features_captured.curve_capture >= 0.99, "{:?}", r.features_captured);
    assert!(r.fidelity.hausdorff_rel <= 0.0013, "Hausdorff {}", r.fidelity.hausdorff_rel);
}

#[test]
fn chains_capture_every_edge_of_a_box_in_a_grid_it_does_not_align_with() {
    // The input's axes, not the box's: no grid plane through any face, and every edge and
    // corner is captured by the assignment alone.
    let out = mesh_soup(soup("box_rotated.stl"), Capture::Chains, FrameChoice::Aabb, 6000);
    let a = out.report.assignment.clone().unwrap();
    // The box's 8 corners and 12 edges, every one on a node or a chain.
    assert_eq!((a.corners, a.curves), (8, 12), "{a:?}");
    assert_eq!((a.corners_placed, a.curves_chained), (a.corners, a.curves), "{a:?}");
    assert!(a.curves_left_out.is_empty(), "{a:?}");
    let c = &out.report.features_captured;
    assert_eq!(c.corner_capture, 1.0, "{c:?}");
    assert!(c.curve_capture >= 0.99, "{c:?}");
    assert!(out.report.fidelity.hausdorff_rel < 1e-3, "{}", out.report.fidelity.hausdorff_rel);
}

#[test]
fn chords_round_small_arcs_stay_close_enough_to_count_against_the_meshs_own_edge_length() {
    // featuretype's pockets have corners rounded to about two cells; its boundary edges are 0.85
    // of the cell size at the median. Read against that edge length, as a reader of the mesh
    // file that knows no cell size would, 98.0 % of its curve samples lie within 0.1 of a mesh
    // edge, and 29 boundary quads have a curve across them: the optimiser holds chords within
    // 0.06 h. Held at the capture tolerance itself (0.1 h) the chords sagged to just over it:
    // 96.8 % and 80 quads.
    let s = soup("featuretype.stl");
    let out = default_mesh("featuretype.stl");
    let mesh = &out.fitted.mesh;
    let quads = mesh.boundary_quads();
    let mut edges: Vec<f64> = quads
        .iter()
        .flat_map(|q| (0..4).map(move |i| (mesh.nodes[q[i] as usize] - mesh.nodes[q[(i + 1) % 4] as usize]).length()))
        .collect();
    edges.sort_by(f64::total_cmp);
    let median = edges[edges.len() / 2];
    let h = out.report.grid.cell_size;
    assert!(median < 0.9 * h, "median boundary edge {median} against h {h}");
    let world = hexsculpt::surface::build_surface(&s).unwrap();
    let features = hexsculpt::features::features(&world, hexsculpt::tolerance::INPUT.feature_angle_deg);
    let c = hexsculpt::fidelity::feature_capture(mesh, &quads, &world, &features, median);
    assert!(c.curve_capture >= 0.977 && c.straddling_quads <= 50, "{c:?}");
}

#[test]
fn plate_holes_boundary_stays_within_a_thousandth_of_the_diagonal() {
    // plate_holes' holes (radius 1.06 cells) get columns of three by three cells, twelve nodes
    // round their walls (two by two, eight nodes 34 to 51 degrees apart, left their walls 0.107 %
    // of the diagonal off the mesh); its corner fillets (radius two cells) had quads spanning 12 to
    // 48 degrees of arc, and after smoothing their nodes slide along the fillet to bring the
    // farthest quads nearer. By this measure 0.062 % now, 0.121 % before both.
    let r = &default_mesh("plate_holes.stl").report;
    // Three planes a hole and axis with two by two cells (30), four with three by three.
    assert!(r.frame.column_planes >= 36, "{} column planes", r.frame.column_planes);
    assert!(r.follow.moves > 0 && r.follow.farthest_after < 0.95 * r.follow.farthest_before, "{:?}", r.follow);
    assert!(r.fidelity.hausdorff_rel <= 1e-3, "Hausdorff {}", r.fidelity.hausdorff_rel);
    assert_eq!(r.quality.below_0_3, 0);
    assert!(r.quality.min_scaled_jacobian >= 0.35, "{}", r.quality.min_scaled_jacobian);
}

/// The gear at 80,000 and 83,000 cells, teeth about three cells wide at the tip: the staircase
/// between a tip's two chains has as many risers nearer the flank beyond as quads nearer the tip.
/// Sent quad by quad to their nearest patch, those risers went past the chain onto the flank and
/// folded the boundary along the tip's edges (21 and 31 nodes inside boundary edges, one hex
/// inverted at 83,000). Every curve is chained, so each region takes the patch its chains name.
#[test]
fn regions_take_the_patch_their_chains_name_where_every_curve_is_chained() {
    for cells in [80_000, 83_000] {
        let p = Params { size: Size::Cells(cells), ..Params::default() };
        let r = run(&gear(), &p, &|_| {}).unwrap().report;
        let a = r.assignment.as_ref().unwrap();
        assert!(a.curves_left_out.is_empty(), "{cells}: {a:?}");
        assert_eq!(a.regions_by_nearest_patch, 0, "{cells}: {a:?}");
        assert_eq!(r.quality.hanging_nodes, 0, "{cells}: the boundary folds");
        assert_eq!(r.quality.inverted, 0, "{cells}");
        assert!(r.quality.min_scaled_jacobian >= 0.28, "{cells}: min SJ {}", r.quality.min_scaled_jacobian);
    }
}

/// featuretype at three sizes near 50,000 hexes, each of which something else held more than 0.1 %
/// of the diagonal off:
/// - 42,000 cells (49,366 hexes): smoothing let a curve node go at a turn of its chain on a
///   counterbore's rim, and it stood 0.08 h up the wall, 38 degrees of the rim between its
///   neighbours on it (0.102 %); it now goes half-way back once smoothing is done;
/// - 54,000 cells: smoothing a place again put two nodes back on a curve and let three others go
///   off the surface, by up to 0.11 h (0.162 %); such a place is no longer taken;
/// - 57,000 cells: the freeform wall's tip, a tight fold whose nodes the offset left on the
///   surface, the quads beside it turning 57 degrees (0.110 %); they are set off with them.
fn featuretype_near_50k_hexes_is_within_a_thousandth_of_its_diagonal(cells: usize) {
    let p = Params { size: Size::Cells(cells), ..Params::default() };
    let r = run(&soup("featuretype.stl"), &p, &|_| {}).unwrap().report;
    assert!(r.fidelity.hausdorff_rel <= 1e-3, "{cells}: Hausdorff {}", r.fidelity.hausdorff_rel);
    assert!(r.sag.on_smooth_curves > 0, "{cells}: {:?}", r.sag);
    if cells == 42_000 {
        assert!(r.smoothing.again.toward_role > 0, "{cells}: {:?}", r.smoothing.again);
    }
    assert_eq!(r.quality.inverted, 0, "{cells}");
    assert!(r.quality.min_scaled_jacobian >= 0.3, "{cells}: {}", r.quality.min_scaled_jacobian);
    assert_eq!(r.features_captured.corner_capture, 1.0, "{cells}");
    assert_eq!(r.features_captured.straddling_quads, 0, "{cells}");
}

#[test]
fn featuretype_at_42k_cells_is_within_a_thousandth_of_its_diagonal() {
    featuretype_near_50k_hexes_is_within_a_thousandth_of_its_diagonal(42_000);
}

#[test]
fn featuretype_at_54k_cells_is_within_a_thousandth_of_its_diagonal() {
    featuretype_near_50k_hexes_is_within_a_thousandth_of_its_diagonal(54_000);
}

#[test]
fn featuretype_at_57k_cells_is_within_a_thousandth_of_its_diagonal() {
    featuretype_near_50k_hexes_is_within_a_thousandth_of_its_diagonal(57_000);
}

#[test]
fn rounded_tips_of_re_entrant_curves_get_corners_turn_by_turn() {
    // featuretype's freeform wall meets its floor in a re-entrant curve with rounded tips about
    // 0.4 cells across. With the turn read over a quarter of a cell the sharper tip turned by
    // just under the feature angle and got no corner: its chain cut across it, 0.129 % of the
    // diagonal off at the default size. Read over 0.3 cells it gets one (0.107 %). At 40,000
    // cells the turns together leave a curve without a chain, so they are tried one by one and
    // two are kept (0.109 %, against 0.160 % with none).
    // At the default size the turn corner's node slides along the curve, off the sharpest vertex
    // of the tip: its chords round the tip come within 0.080 % of it instead of 0.112 %, and the
    // farthest place of the mesh is elsewhere (0.104 %, against 0.107 % with the node held). The
    // nodes of the small holes' walls then even out their quads' spans one by one (levelling
    // moves, `follow::takes`): 0.0995 %, read at the input's vertices and edge midpoints; 0.101 %
    // read a third of a cell apart across its curved faces, each quad split the farther way.
    // Where single nodes stop, a farthest quad's edges and the quad whole move as one: 0.1003 %
    // (at 40,000 cells 0.107 % -> 0.103 %).
    let at_40k = run(&soup("featuretype.stl"), &Params { size: Size::Cells(40_000), ..Params::default() }, &|_| {});
    let at_40k = at_40k.unwrap();
    let runs = [(Size::Auto, default_mesh("featuretype.stl"), 3, 1.01e-3), (Size::Cells(40_000), &at_40k, 2, 1.05e-3)];
    for (size, out, turns, within) in runs {
        let r = &out.report;
        assert_eq!(r.reentrant_turn_corners, turns, "{size:?}");
        if size == Size::Auto {
            assert!(r.follow.turn_moves > 0 && r.follow.level_moves > 0 && r.follow.group_moves > 0, "{:?}", r.follow);
        }
        assert!(r.fidelity.hausdorff_rel < within, "{size:?}: {}", r.fidelity.hausdorff_rel);
        assert_eq!(r.features_captured.corner_capture, 1.0, "{size:?}");
        assert_eq!(r.features_captured.straddling_quads, 0, "{size:?}");
        assert_eq!(r.quality.inverted, 0, "{size:?}");
    }
}
