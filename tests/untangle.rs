//! Untangling: a block of hexes whose inner nodes have been thrown across each other comes out
//! of the smoother with every hex valid, its boundary held.
mod common;
use common::*;
use glam::DVec3;
use hexsculpt::cgal::SurfaceQuery;
use hexsculpt::hex::fit::Fitted;
use hexsculpt::hex::project::{Projector, Role};
use hexsculpt::hex::{HexMesh, CELL_CORNERS};
use hexsculpt::quality::scaled_jacobians;

/// A k x k x k block of unit hexes, boundary nodes fixed (corner roles), inner nodes free.
fn block(k: usize) -> Fitted {
    let id = |i: usize, j: usize, l: usize| (i + (k + 1) * (j + (k + 1) * l)) as u32;
    let mut nodes = Vec::new();
    let mut roles = Vec::new();
    for l in 0..=k {
        for j in 0..=k {
            for i in 0..=k {
                let p = DVec3::new(i as f64, j as f64, l as f64);
                nodes.push(p);
                let edge = [i, j, l].iter().any(|&c| c == 0 || c == k);
                roles.push(if edge { Role::Corner(p) } else { Role::Free });
            }
        }
    }
    let mut hexes = Vec::new();
    for l in 0..k {
        for j in 0..k {
            for i in 0..k {
                hexes.push(CELL_CORNERS.map(|(a, b, c)| id(i + a, j + b, l + c)));
            }
        }
    }
    let on_triangle = vec![u32::MAX; nodes.len()];
    Fitted { mesh: HexMesh { nodes, hexes }, roles, on_triangle, h: 1.0, later_on_curve: Vec::new() }
}

#[test]
fn thrown_inner_nodes_are_untangled() {
    // Deep enough that the Laplacian band along the boundary does not reach the middle: only the
    // optimisation passes act there.
    let k = 12;
    let mut f = block(k);
    // Throw a row of inner nodes across their neighbours, and one node the other way.
    let id = |i: usize, j: usize, l: usize| i + (k + 1) * (j + (k + 1) * l);
    for i in 5..8 {
        f.mesh.nodes[id(i, 6, 6)] += DVec3::new(0.3, 1.6, 1.7);
    }
    f.mesh.nodes[id(6, 5, 6)] += DVec3::new(-0.2, -1.4, 1.5);
    let before = scaled_jacobians(&f.mesh).iter().filter(|&&s| s <= 0.0).count();
    assert!(before >= 10, "{before} inverted to start with");
    // The projector is only asked about the fixed boundary; any surface will do.
    let soup = soup_of(hexsculpt::shapes::cuboid(DVec3::ZERO, DVec3::splat(k as f64)));
    let solid = hexsculpt::surface::build_surface(&soup).unwrap();
    let features = hexsculpt::features::features(&solid, hexsculpt::tolerance::FEATURE_ANGLE_DEG);
    let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, false).unwrap();
    let projector = Projector::new(&solid, &features, &query, &f.roles).unwrap();
    let boundary: Vec<DVec3> =
        (0..f.mesh.nodes.len()).filter(|&n| !f.roles[n].is_free()).map(|n| f.mesh.nodes[n]).collect();
    let (out, _) = hexsculpt::hex::smooth::smooth(f, &projector, &|_| {}).unwrap();
    let sj = scaled_jacobians(&out.mesh);
    let worst = sj.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(worst > 0.5, "min SJ {worst} after untangling ({before} inverted before)");
    let held: Vec<DVec3> =
        (0..out.mesh.nodes.len()).filter(|&n| !out.roles[n].is_free()).map(|n| out.mesh.nodes[n]).collect();
    assert_eq!(held, boundary);
}

/// The gear at 65,000 hexes: two free nodes of the layer under its pillow, in a fold at a tooth
/// root, close onto each other while the smallest corner Jacobian is raised (each node's best is
/// where it is once the fold is flat), and one hex stays flat (scaled Jacobian -0.000001) through
/// every phase. The corner deficit moves them apart.
/// The gear meshed at about `cells` hexes.
fn gear_at(cells: usize) -> hexsculpt::pipeline::RunReport {
    let params = hexsculpt::pipeline::Params { size: hexsculpt::pipeline::Size::Cells(cells), ..Default::default() };
    hexsculpt::pipeline::run(&gear(), &params, &|_| {}).unwrap().report
}

#[test]
fn a_flat_fold_the_smallest_corner_cannot_undo_is_undone_by_the_deficit() {
    let r = &gear_at(65_000);
    assert!(r.smoothing.deficit_moves > 0, "the fold is no longer there to undo: {:?}", r.smoothing);
    assert_eq!(r.quality.inverted, 0, "{:?}", r.quality.worst.first());
    assert!(r.quality.min_scaled_jacobian >= 0.25, "min SJ {}", r.quality.min_scaled_jacobian);
}

/// The same block untangled with the nodes coloured in either order: both valid, the boundary
/// held, and different meshes (the order is a real second chance, not the same sweep again).
#[test]
fn either_sweep_order_untangles_and_they_differ() {
    let k = 12;
    let id = |i: usize, j: usize, l: usize| i + (k + 1) * (j + (k + 1) * l);
    let thrown = || {
        let mut f = block(k);
        for i in 5..8 {
            f.mesh.nodes[id(i, 6, 6)] += DVec3::new(0.3, 1.6, 1.7);
        }
        f.mesh.nodes[id(6, 5, 6)] += DVec3::new(-0.2, -1.4, 1.5);
        f
    };
    let f = thrown();
    let soup = soup_of(hexsculpt::shapes::cuboid(DVec3::ZERO, DVec3::splat(k as f64)));
    let solid = hexsculpt::surface::build_surface(&soup).unwrap();
    let features = hexsculpt::features::features(&solid, hexsculpt::tolerance::FEATURE_ANGLE_DEG);
    let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, false).unwrap();
    let projector = Projector::new(&solid, &features, &query, &f.roles).unwrap();
    use hexsculpt::hex::smooth::{smooth_in, SweepOrder};
    let (a, _) = smooth_in(f, &projector, SweepOrder::Forward, &|_| {}).unwrap();
    let (b, _) = smooth_in(thrown(), &projector, SweepOrder::Reverse, &|_| {}).unwrap();
    for out in [&a, &b] {
        let worst = scaled_jacobians(&out.mesh).iter().copied().fold(f64::INFINITY, f64::min);
        assert!(worst > 0.5, "min SJ {worst}");
    }
    assert_ne!(a.mesh.nodes, b.mesh.nodes, "the two orders gave the same mesh");
}

/// The gear at 20,000 cells (teeth about two cells wide): smoothing in the nodes' first order
/// leaves two hexes inverted at tooth tips; in the other order none, and that mesh is kept.
#[test]
fn inverted_hexes_left_by_one_sweep_order_are_smoothed_again_in_the_other() {
    let r = &gear_at(20_000);
    assert!(r.smoothing.smoothed_again, "the first order left no inverted hex: {:?}", r.smoothing);
    assert_eq!(r.quality.inverted, 0, "{:?}", r.quality.worst.first());
}
