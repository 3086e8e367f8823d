//! Quality at the default size (about 50,000 hexes), asserted a margin below what this build
//! measures, so that a regression fails. The numbers measured are in ARCHITECTURE.md and the
//! README; the parts are the fixtures, the two generated plates with a circular rim and the
//! generated gear (the same as `cargo run --example shape_stl boss|hole|gear`).
//!
//! The boundary layer earns its place here too. With `--boundary none` at the same size the CAD
//! parts measured: featuretype min SJ 0.141, 46.6 % of its curve samples captured and 2,283
//! hexes flattened by movement; the bracket 0.0002, 84.7 % and 1,255; plate_holes 0.230, 61.7 %
//! and 609; the gear 0.088, 39.3 % and 2,530; the boss 0.114, 84.5 % and 683; the hole 0.154,
//! 91.7 % and 470. Every floor below sits above those minima and captures, and no flattened hex
//! is allowed: a default that fell to `none`'s level fails.

use crate::common::*;
use hexsculpt::pipeline::{run, Params};

struct Floor {
    name: &'static str,
    min_sj: f64,
    mean_sj: f64,
    max_inverted: usize,
    /// Hexes below 0.2, which counts the flat ones (scaled Jacobian about zero) too.
    max_poor: usize,
    /// Hexes with an edge shorter than 0.01 h, whatever their scaled Jacobian.
    max_slivers: usize,
}

fn check(soup: &hexsculpt::io::stl::TriangleSoup, f: &Floor) -> hexsculpt::pipeline::RunReport {
    check_with(soup, f, &Params::default())
}

fn check_with(soup: &hexsculpt::io::stl::TriangleSoup, f: &Floor, params: &Params) -> hexsculpt::pipeline::RunReport {
    let out = run(soup, params, &|_| {}).unwrap_or_else(|e| panic!("{}: {e}", f.name));
    holds(&out, f, params.boundary == Params::default().boundary);
    out.report
}

/// [`check`] on fixture `name`'s default-size mesh, which other subjects read too.
fn check_fixture(name: &str, f: &Floor) -> &'static hexsculpt::pipeline::RunReport {
    let out = default_mesh(name);
    holds(out, f, true);
    &out.report
}

/// Does `out` keep to floor `f` (and, `default_boundary`, leave no flattened hex)?
fn holds(out: &hexsculpt::pipeline::RunOutput, f: &Floor, default_boundary: bool) {
    let q = &out.report.quality;
    assert!(q.inverted <= f.max_inverted, "{}: {} inverted hexes", f.name, q.inverted);
    assert!(q.min_scaled_jacobian >= f.min_sj, "{}: min SJ {}", f.name, q.min_scaled_jacobian);
    assert!(q.mean_scaled_jacobian >= f.mean_sj, "{}: mean SJ {}", f.name, q.mean_scaled_jacobian);
    assert!(q.below_0_2 <= f.max_poor, "{}: {} hexes below 0.2", f.name, q.below_0_2);
    assert!(q.slivers <= f.max_slivers, "{}: {} slivers", f.name, q.slivers);
    // The boundary layer leaves no hex that movement flattens (two or three boundary faces away
    // from CAD curves and corners, edge-only boundary hexes); `none` leaves thousands.
    if default_boundary {
        let flattened = out.report.boundary_classes.flattened();
        assert_eq!(flattened, 0, "{}: {flattened} flattened hexes left", f.name);
    }
}

#[test]
fn smooth_parts_stay_above_half() {
    // Means of 0.938, 0.926, 0.961 and 0.905 measured (0.922, 0.908, 0.961 and 0.884 before
    // nodes went towards their hexes' best-fitting boxes; the cylinder's, above 0.95, is left).
    for name in ["sphere.stl", "torus.stl", "cylinder.stl", "thin_ring.stl"] {
        let report = check_fixture(
            name,
            &Floor { name, min_sj: 0.55, mean_sj: 0.9, max_inverted: 0, max_poor: 0, max_slivers: 0 },
        );
        let r = &report.smoothing.regularised;
        if name == "thin_ring.stl" {
            assert!(r.passes > 0 && r.mean_after >= r.mean_before + 0.015, "{name}: {r:?}");
        }
        if name == "cylinder.stl" {
            assert!(r.passes == 0 && r.mean_before >= 0.95, "{name}: {r:?}");
        }
    }
}

#[test]
fn plates_with_a_circular_rim_are_valid() {
    let boss = || hexsculpt::shapes::plate_with_circle(2.0, 0.6, 0.7, 48, Some(1.0));
    // 0.349 and 0.338 measured, none below 0.3 (0.213 and 0.236 before pattern moves and the
    // passes over hexes below 0.3; 0.205 and 0.230 before the optimiser weighed poor hexes'
    // shortfall; 0.194 and 0.211 before slivers were kept out and untangling went by raw corner
    // determinants, 0.190 and 0.209 before boundary quads were kept from folding).
    // In double precision one hex of the thin layer under the rim came
    // out flat (scaled Jacobian about 1e-15, its tucked nodes almost in the plate's plane) until
    // smoothing untangled flat hexes like inverted ones.
    let boss_report = check(
        &as_stored(boss()),
        &Floor { name: "boss", min_sj: 0.3, mean_sj: 0.97, max_inverted: 0, max_poor: 0, max_slivers: 0 },
    );
    check(
        &soup_of(boss()),
        &Floor { name: "boss (f64)", min_sj: 0.3, mean_sj: 0.97, max_inverted: 0, max_poor: 0, max_slivers: 0 },
    );
    let hole = hexsculpt::shapes::plate_with_circle(2.0, 0.8, 0.7, 48, None);
    let report = check(
        &as_stored(hole),
        &Floor { name: "hole", min_sj: 0.45, mean_sj: 0.98, max_inverted: 0, max_poor: 0, max_slivers: 0 },
    );
    // Every curve sample within 0.1 h of a mesh edge, on both (`none`: 84.5 % and 91.7 %).
    for (name, r) in [("boss", &boss_report), ("hole", &report)] {
        let c = r.features_captured.curve_capture;
        assert!(c >= 0.995, "{name}: curves {c}");
    }
}

#[test]
fn cad_parts_have_no_inverted_hexes() {
    // Measured: no inverted hex on any of them. featuretype at min SJ 0.300, none below 0.3, no
    // sliver, every curve chained, 99.1 % of curve samples captured (98.1 % before slots narrower than a
    // cell were opened and the rounded tips of its pocket's top edge were made corners; 97.9 % before chords were
    // held within 0.06 h, see tests/suite/capture.rs; 96.5 % before its small holes got
    // columns of three by three cells; 0.229, 1 below 0.3 and
    // 96.5 % before rows along re-entrant curves by default and smoothing again by places; 0.225, 0, 16
    // and 96.4 % before the nodes around a poor hex could make room for it; 0.133, 2, 9 and
    // 96.7 % before re-entrant chains stopped running round three sides of a quad; 0.134, 17,
    // 65 and 96.4 % before corners between two convex chains and a re-entrant one were split;
    // 0.132, 33, 150
    // and 6 slivers before curve nodes at near-straight turns over poor hexes were let go of;
    // 0.123, 27, 174 and none before pattern moves and the passes over hexes below 0.3; 0.079,
    // 105, 30 and 94.5 %
    // before the optimiser weighed poor hexes' shortfall and kept curve chords on their curve;
    // 1 inverted at -0.0001 and 1,139 slivers before slivers were kept out and untangling went by
    // raw corner determinants; 120 inverted at -0.244 before any untangling); plate_holes at
    // 0.435 (0.393 before the places round hexes below 0.4 were smoothed again; 0.422 with columns of two by two cells through its holes, 0.357 before pattern moves), none below 0.3, no sliver,
    // its five holes open, 100 % of curve samples captured and Hausdorff 0.062 % of the diagonal with columns of cells through its holes (0.462 with the
    // holes filled, 1.25 % and 82 %; 0.281 before; 0.026 and 20 below 0.2 without planes
    // through its filleted bottom and sides); the gear at 0.301 (below), none below 0.3, no sliver,
    // every curve chained (0.306, 98.9 % of curve samples captured and Hausdorff 0.21 % of the diagonal
    // before the corner copies went on their curves; 0.118, 98 below 0.2, 99.5 % and 0.19 % before its tooth roots' corners at the end faces
    // were split; 0.098 and 103 before pattern moves; 0.094, 117,
    // 12; 0.0017, 133 and 0.754 % with seven curves left out when open curves went first).
    // Mean 0.945 (0.927 before nodes went towards their hexes' best-fitting boxes).
    let ft = Floor { name: "featuretype", min_sj: 0.27, mean_sj: 0.93, max_inverted: 0, max_poor: 0, max_slivers: 10 };
    let report = check_fixture("featuretype.stl", &ft);
    assert!(report.quality.below_0_3 <= 2, "featuretype: {} hexes below 0.3", report.quality.below_0_3);
    // The pocket's cusp, where its floor meets its wall in a corner rounded far tighter than a
    // cell, is a fold: a curve from a tip of the top edge to one of the floor's, each a corner.
    // Before it was, the cusp was the farthest place from the mesh: 0.18 cells and 0.22 % of the
    // diagonal halfway up the wall at this size, but up to 1.24 % at others (35,000 to 65,000
    // cells: 0.21-0.41 % with the fold, 0.22-1.24 % without); 0.87 cells and 1.1 % at its
    // bottom before its bottom was a corner, 1.98 % before slots narrower than a cell were
    // opened (27 cells).
    assert_eq!(report.tight_folds, 1, "featuretype: the cusp's fold");
    // The columns along its pockets' quarter rounds and its slots' half circles add planes
    // through the whole grid; the size is raised so that the hex count stays near what it would
    // be without them (56,762 hexes; 55,376 without the columns, 61,478 when the raise counted
    // the box's cells instead of the kept ones).
    let hexes = report.quality.hexes;
    assert!(report.frame.arc_planes.iter().sum::<usize>() > 0, "featuretype: no arc columns");
    assert!((45_000..=60_000).contains(&hexes), "featuretype: {hexes} hexes at the default size");
    let far = report.fidelity.farthest;
    // With the rest of the boundary within 0.1 % (the follow stage's levelling moves), the
    // cusp's tip is the farthest place again, but the fold holds it within that.
    let at_cusp = (far[0] - 2.05).abs() < 0.1 && (far[1] - 0.14).abs() < 0.1;
    assert!(
        !at_cusp || report.fidelity.hausdorff_rel <= 1.0e-3,
        "farthest at the cusp {far:?}: {}",
        report.fidelity.hausdorff_rel
    );
    assert!(report.grid.classify.cells_opened > 0, "featuretype: no slot opened");
    // The fold's floor end is a corner by itself; the other re-entrant tips are kept, with the
    // floor-level tip that turns by just under the feature angle over a quarter of a cell (and
    // the top edge's turn above it), read over 0.3 cells (1 before).
    assert_eq!(report.reentrant_turn_corners, 3, "featuretype: corners at re-entrant tips");
    assert!(report.assignment.as_ref().is_some_and(|a| a.chains_rerouted > 0), "featuretype: no chain rerouted");
    // Its farthest quads cut across tight rounded tips of its freeform wall and the floor's curve
    // round them (0.29 % of the diagonal after smoothing): boundary nodes slide along their
    // patches and curves to bring them in, over the floor's thin hexes with the nodes under them
    // (0.107 % since the floor-level tip is a corner; 0.129 % before, 0.177 % with patch nodes
    // alone, moved alone, 0.299 % without the stage).
    assert!(
        report.fidelity.hausdorff_rel <= 0.0015 && !report.summary().contains("cells apart near"),
        "featuretype: Hausdorff {}: {}",
        report.fidelity.hausdorff_rel,
        report.summary()
    );
    // The stage brings the farthest quad in from 0.206 % to 0.108 % (0.292 % to 0.129 % before
    // the floor-level tip got its corner).
    let follow = &report.follow;
    assert!(
        follow.farthest_after < 0.6 * follow.farthest_before
            && follow.curve_moves > 0
            && follow.moves_with_node_under > 0,
        "{follow:?}"
    );
    assert!(report.assignment.as_ref().is_some_and(|a| a.curves_left_out.is_empty()), "featuretype: curves left out");
    // 100 % of curve samples captured (99.9 % before curve nodes slid after smoothing, 99.5 %
    // before its arcs got columns, 99.4 % before the cusp was a fold, 99.1 % before the
    // cusp's bottom was made a corner, 98.1 % before slots were opened and the rounded tips of the
    // pocket's top edge were made corners).
    assert!(
        report.features_captured.curve_capture >= 0.995,
        "featuretype: curves {}",
        report.features_captured.curve_capture
    );
    let ph = Floor { name: "plate_holes", min_sj: 0.41, mean_sj: 0.98, max_inverted: 0, max_poor: 0, max_slivers: 2 };
    let report = check_fixture("plate_holes.stl", &ph);
    assert_eq!(report.mesh_euler, report.solid_euler, "plate_holes: holes closed");
    assert!(!report.summary().contains("WARNING"), "{}", report.summary());
    assert!(
        report.features_captured.curve_capture >= 0.99,
        "plate_holes: curves {}",
        report.features_captured.curve_capture
    );
    assert!(report.fidelity.hausdorff_rel <= 0.002, "plate_holes: Hausdorff {}", report.fidelity.hausdorff_rel);
    // The L-bracket with five holes (one counterbored) and a filleted inner corner, tessellated
    // from an OpenCASCADE solid (scripts/make_bracket.py): 0.409, none below 0.3, every curve
    // sample captured and Hausdorff 0.088 % of the diagonal, its small hole (a 16-gon) with a
    // column of four by four cells (0.114 % with three by three, its 12 rim nodes' chords cutting
    // the 16-gon's corners, and 0.324 before the places round hexes below 0.4 were smoothed again;
    // 0.135 % before its holes of radius 3.75 cells got columns of six by six cells, 0.170 %
    // before boundary nodes slid along their patches after smoothing; 0.447, 99.9 % and 0.37 %
    // with eight irregular nodes round the small hole); with rows
    // along its counterbore's rim (see below; 0.296, 5 below 0.3 and
    // 99.8 % without; 0.204 and 6 before curve nodes at near-straight turns
    // over poor hexes were let go of; 0.227, 8 and 99.9 % before pattern moves and the passes
    // over hexes below 0.3).
    let bracket = Floor { name: "bracket", min_sj: 0.38, mean_sj: 0.96, max_inverted: 0, max_poor: 0, max_slivers: 2 };
    let report = check_fixture("bracket_holes_fillet.stl", &bracket);
    assert!(report.smoothing.again.poor_taken > 0, "bracket: {:?}", report.smoothing.again);
    assert_eq!(report.mesh_euler, report.solid_euler, "bracket: holes closed");
    assert_eq!(report.quality.below_0_3, 0, "bracket: hexes below 0.3");
    assert!(
        report.features_captured.curve_capture >= 0.998,
        "bracket: curves {}",
        report.features_captured.curve_capture
    );
    assert!(report.fidelity.hausdorff_rel <= 0.001, "bracket: Hausdorff {}", report.fidelity.hausdorff_rel);
    assert!(
        report.features_captured.corner_capture >= 1.0,
        "bracket: corners {}",
        report.features_captured.corner_capture
    );
    // The gear: 0.402 and a mean of 0.947 since nodes go towards their hexes' best-fitting boxes
    // after smoothing (0.301 and 0.930 before); 0.301 with every region of its boundary on the
    // patch its chains name (0.394 with
    // one tooth root's region sent quad by quad to its nearest patches, which folded the boundary
    // along two tooth tips at 80,000 cells, tests/suite/capture.rs; 0.371 before slots narrower than a
    // cell were opened at its tooth roots), every curve sample and corner captured, Hausdorff 0.024 % of the diagonal,
    // with the side copies at its tooth roots' corners on both end faces put on their curves by
    // smoothing their places round them (0.306, 98.9 % and 0.21 % with 20 of them left off the
    // curve, each leaving the curve's first cell up to 0.4 h off).
    let gear = gear();
    let report = check(
        &gear,
        &Floor { name: "gear", min_sj: 0.36, mean_sj: 0.93, max_inverted: 0, max_poor: 0, max_slivers: 4 },
    );
    assert!(report.assignment.as_ref().is_some_and(|a| a.curves_left_out.is_empty()), "gear: curves left out");
    let again = report.smoothing.again;
    assert!(again.off_role > 0 && again.back_on_role == again.off_role, "gear: {again:?}");
    assert!(report.features_captured.curve_capture >= 0.995, "gear: curves {}", report.features_captured.curve_capture);
    assert!(
        report.features_captured.corner_capture >= 1.0,
        "gear: corners {}",
        report.features_captured.corner_capture
    );
    assert!(report.fidelity.hausdorff_rel <= 0.0013, "gear: Hausdorff {}", report.fidelity.hausdorff_rel);
}

#[test]
fn rows_along_reentrant_rims_lift_the_bracket_and_the_boss() {
    // By default the counterbore's rim of the bracket and the foot of the boss get a row of quads
    // on either side: 0.378 and 0.461 measured (0.447 on the bracket before its small hole got a
    // column) (0.301 and 0.349 without), none below 0.3, every
    // curve sample of the bracket within 0.1 h of a mesh edge. Every stage's `validate()` runs:
    // the pillowed sets keep the mesh conformal and closed.
    let params = Params { validate: true, ..Params::default() };
    let bracket =
        Floor { name: "bracket (rows)", min_sj: 0.34, mean_sj: 0.96, max_inverted: 0, max_poor: 0, max_slivers: 2 };
    // (The default-size mesh the other subjects read: `validate` changes no mesh.)
    let report = check_fixture("bracket_holes_fillet.stl", &bracket);
    assert!(report.reentrant_row_hexes > 0, "bracket: no rows");
    assert_eq!(report.reentrant_rows_left_out, 0, "bracket: rows left out");
    assert_eq!(report.quality.below_0_3, 0, "bracket: hexes below 0.3");
    assert!(
        report.features_captured.curve_capture >= 0.995,
        "bracket: curves {}",
        report.features_captured.curve_capture
    );
    let boss = || as_stored(hexsculpt::shapes::plate_with_circle(2.0, 0.6, 0.7, 48, Some(1.0)));
    let with = check_with(
        &boss(),
        &Floor { name: "boss (rows)", min_sj: 0.4, mean_sj: 0.97, max_inverted: 0, max_poor: 0, max_slivers: 0 },
        &params,
    );
    assert!(with.reentrant_row_hexes > 0, "boss: no rows");
    assert_eq!(with.reentrant_rows_left_out, 0, "boss: rows left out");
    // `--reentrant-rows off`: none, and the foot's poor hexes are back.
    let off = Params { reentrant_rows: false, ..params };
    let without = hexsculpt::pipeline::run(&boss(), &off, &|_| {}).unwrap().report;
    assert_eq!(without.reentrant_row_hexes, 0);
    assert!(
        without.quality.min_scaled_jacobian < with.quality.min_scaled_jacobian - 0.05,
        "boss: {} without rows, {} with",
        without.quality.min_scaled_jacobian,
        with.quality.min_scaled_jacobian
    );
}
