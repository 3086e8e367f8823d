//! Untangling the pillowed boundary on the surface: quads folded over on a patch come out unfolded,
//! their nodes still on the patch, the nodes on its rim where they were.

use crate::common::*;
use glam::DVec3;
use hexsculpt::cgal::SurfaceQuery;
use hexsculpt::hex::fit::{corner_sine, untangle_boundary};
use hexsculpt::hex::project::{Projector, Role};
use hexsculpt::hex::HexMesh;

/// Smallest corner sine of the quads about +z.
fn worst_corner(nodes: &[DVec3], quads: &[[u32; 4]]) -> f64 {
    quads
        .iter()
        .flat_map(|q| {
            (0..4).map(move |i| {
                let p = |k: usize| nodes[q[(i + k) % 4] as usize];
                corner_sine(p(0), p(1), p(3), DVec3::Z)
            })
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn folded_quads_on_a_patch_are_unfolded_on_it() {
    // The top face of a k-cube, covered by a k x k grid of quads (outward, counter-clockwise seen
    // from above); its rim is fixed, its inner nodes on the top patch.
    let k = 8usize;
    let soup = soup_of(hexsculpt::shapes::cuboid(DVec3::ZERO, DVec3::splat(k as f64)));
    let solid = hexsculpt::surface::build_surface(&soup).unwrap();
    let features = hexsculpt::features::features(&solid, hexsculpt::tolerance::INPUT.feature_angle_deg);
    let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, false).unwrap();
    let id = |i: usize, j: usize| (i + (k + 1) * j) as u32;
    let mut nodes = Vec::new();
    let mut roles = Vec::new();
    let top = DVec3::new(k as f64 / 2.0, k as f64 / 2.0, k as f64);
    let (_, t) = query.closest_points(&[top]).unwrap()[0];
    let patch = features.triangle_patch[t as usize];
    for j in 0..=k {
        for i in 0..=k {
            let p = DVec3::new(i as f64, j as f64, k as f64);
            nodes.push(p);
            let rim = i == 0 || j == 0 || i == k || j == k;
            roles.push(if rim { Role::Corner(p) } else { Role::Patch(patch) });
        }
    }
    let mut quads = Vec::new();
    for j in 0..k {
        for i in 0..k {
            quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    // Throw two inner nodes across their neighbours, staying on the face.
    nodes[id(3, 3) as usize] += DVec3::new(1.6, 1.4, 0.0);
    nodes[id(5, 4) as usize] += DVec3::new(-1.3, 0.2, 0.0);
    assert!(worst_corner(&nodes, &quads) < -0.5, "the quads fold to start with");
    let rim: Vec<DVec3> = (0..nodes.len()).filter(|&n| !matches!(roles[n], Role::Patch(_))).map(|n| nodes[n]).collect();
    let mut on_triangle: Vec<u32> = query.closest_points(&nodes).unwrap().into_iter().map(|(_, t)| t).collect();
    let projector = Projector::new(&solid, &features, &query, &roles).unwrap();
    let mut mesh = HexMesh { nodes, hexes: Vec::new() };
    // A cell size of 5 lets a node go back the 2.1 it was thrown (half a cell at most).
    let moved = untangle_boundary(&mut mesh, &roles, &mut on_triangle, &quads, &projector, 5.0).unwrap();
    assert!(moved > 0);
    let worst = worst_corner(&mesh.nodes, &quads);
    assert!(worst >= hexsculpt::tolerance::FIT.untangle_below, "worst corner sine {worst} after untangling");
    assert!(mesh.nodes.iter().all(|p| (p.z - k as f64).abs() < 1e-9), "a node left the top face");
    let held: Vec<DVec3> =
        (0..mesh.nodes.len()).filter(|&n| !matches!(roles[n], Role::Patch(_))).map(|n| mesh.nodes[n]).collect();
    assert_eq!(held, rim);
}
