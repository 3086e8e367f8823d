//! Untangling: a block of hexes whose inner nodes have been thrown across each other comes out
//! of the smoother with every hex valid, its boundary held.

use crate::common::*;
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
    let features = hexsculpt::features::features(&solid, hexsculpt::tolerance::INPUT.feature_angle_deg);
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

/// The gear meshed at about `cells` hexes.
fn gear_at(cells: usize) -> hexsculpt::pipeline::RunReport {
    let params = hexsculpt::pipeline::Params { size: hexsculpt::pipeline::Size::Cells(cells), ..Default::default() };
    hexsculpt::pipeline::run(&gear(), &params, &|_| {}).unwrap().report
}

/// The gear at 22,000 cells: hexes of the layer under its pillow stay inverted or flat through
/// every phase that raises the smallest corner Jacobian (each node's best is where it is once a
/// fold is flat); the corner deficit moves them apart. (This was the gear at 65,000 hexes, with
/// one hex flat at -0.000001 in a fold at a tooth root, until slots narrower than a cell were
/// opened there.)
#[test]
fn a_flat_fold_the_smallest_corner_cannot_undo_is_undone_by_the_deficit() {
    let r = &gear_at(22_000);
    assert!(r.smoothing.optimiser.deficit_moves > 0, "the fold is no longer there to undo: {:?}", r.smoothing);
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
    let features = hexsculpt::features::features(&solid, hexsculpt::tolerance::INPUT.feature_angle_deg);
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

/// Two spots of a block made poor, far apart: two places that share no hex, and each taken from
/// the other mesh only where that mesh is better there.
#[test]
fn places_share_no_hex_and_each_is_taken_on_its_own() {
    use hexsculpt::hex::smooth::resmooth::{places, take_better, Score};
    let k = 12;
    let id = |i: usize, j: usize, l: usize| i + (k + 1) * (j + (k + 1) * l);
    let (one, two) = (id(3, 3, 3), id(9, 9, 9));
    let mut a = block(k);
    a.mesh.nodes[one] += DVec3::new(0.45, 0.4, 0.0);
    a.mesh.nodes[two] += DVec3::new(0.0, 0.4, 0.45);
    let poor: Vec<u32> = (0..a.mesh.hexes.len() as u32)
        .filter(|&h| hexsculpt::quality::scaled_jacobian(&hexsculpt::quality::hex_points(&a.mesh, h as usize)) < 0.3)
        .collect();
    assert!(!poor.is_empty());
    let found = places(&a, 0.3, 1);
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(found[0].nodes.contains(&one) && found[1].nodes.contains(&two));
    assert!(found[0].hexes.iter().all(|h| !found[1].hexes.contains(h)), "the places share a hex");
    assert!(poor.iter().all(|h| found.iter().any(|p| p.hexes.contains(h))), "a poor hex in no place");
    // The other mesh: the first spot mended, the second one worse.
    let mut b = a.clone();
    b.mesh.nodes[one] = DVec3::splat(3.0);
    b.mesh.nodes[two] += DVec3::new(0.0, 0.1, 0.1);
    assert!(Score::of(&b, &found[0].hexes).better_than(Score::of(&a, &found[0].hexes)));
    let kept = a.mesh.nodes[two];
    assert_eq!(take_better(&mut a, &b, &found, None), vec![0]);
    assert_eq!(a.mesh.nodes[one], DVec3::splat(3.0));
    assert_eq!(a.mesh.nodes[two], kept);
    // Given the roles the nodes should have, a place that comes out better but with a node off
    // its role is not taken; with every node on its role, it is.
    let roles = a.roles.clone();
    let mut c = a.clone();
    c.mesh.nodes[two] = DVec3::splat(9.0);
    c.roles[two] = Role::Surface;
    assert!(Score::of(&c, &found[1].hexes).better_than(Score::of(&a, &found[1].hexes)));
    assert!(take_better(&mut a.clone(), &c, &found, Some(&roles)).is_empty());
    c.roles[two] = roles[two];
    assert_eq!(take_better(&mut a, &c, &found, Some(&roles)), vec![1]);
    assert_eq!(a.mesh.nodes[two], DVec3::splat(9.0));
    // No poor hex: no place.
    assert!(places(&block(k), 0.3, 4).is_empty());
}

/// Smoothing only some nodes moves none of the others, and still untangles where it may.
#[test]
fn smoothing_only_some_nodes_leaves_the_others_where_they_are() {
    let k = 12;
    let id = |i: usize, j: usize, l: usize| i + (k + 1) * (j + (k + 1) * l);
    let mut f = block(k);
    for i in 5..8 {
        f.mesh.nodes[id(i, 6, 6)] += DVec3::new(0.3, 1.6, 1.7);
    }
    let soup = soup_of(hexsculpt::shapes::cuboid(DVec3::ZERO, DVec3::splat(k as f64)));
    let solid = hexsculpt::surface::build_surface(&soup).unwrap();
    let features = hexsculpt::features::features(&solid, hexsculpt::tolerance::INPUT.feature_angle_deg);
    let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, false).unwrap();
    let projector = Projector::new(&solid, &features, &query, &f.roles).unwrap();
    // The nodes within two cells of the thrown ones.
    let movable: Vec<bool> = (0..f.mesh.nodes.len())
        .map(|n| {
            let (i, j, l) = (n % (k + 1), n / (k + 1) % (k + 1), n / (k + 1) / (k + 1));
            (3..=9).contains(&i) && (4..=8).contains(&j) && (4..=8).contains(&l)
        })
        .collect();
    let before = f.mesh.nodes.clone();
    use hexsculpt::hex::smooth::{smooth_only, SweepOrder};
    let (out, _) = smooth_only(f, &projector, SweepOrder::Shuffled(7), movable.clone(), &|_| {}).unwrap();
    for n in (0..before.len()).filter(|&n| !movable[n]) {
        assert_eq!(out.mesh.nodes[n], before[n], "node {n} moved");
    }
    assert!(movable.iter().zip(out.mesh.nodes.iter().zip(&before)).any(|(&m, (a, b))| m && a != b));
    let worst = scaled_jacobians(&out.mesh).iter().copied().fold(f64::INFINITY, f64::min);
    assert!(worst > 0.3, "min SJ {worst}");
}

/// The gear at 22,000 cells (teeth about two cells wide): the first smoothing leaves hexes
/// inverted or poor at tooth tips; smoothing those places again in other orders mends them (at
/// 20,000 cells, since slots narrower than a cell are opened at its tooth roots, none is left).
#[test]
fn hexes_left_poor_are_smoothed_again_place_by_place() {
    let r = &gear_at(22_000);
    let again = r.smoothing.again;
    assert!(again.rounds > 0 && again.taken > 0, "nothing smoothed again: {again:?}");
    assert_eq!(r.quality.inverted, 0, "{:?}", r.quality.worst.first());
}
