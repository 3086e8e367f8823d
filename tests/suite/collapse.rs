//! The collapse template (zipping a chain of collapsible edges), proved over every local
//! configuration: every set of kept cells in a 3 x 3 x 2 block of the grid whose sculpted mesh is
//! valid (the sculpt stage only ever makes such meshes). After the collapse the mesh must still be
//! valid (all hex, conformal, closed, manifold, hexes meeting properly), every hex must keep eight
//! distinct nodes and a positive scaled Jacobian where the template puts its nodes, and no hex may
//! gain boundary faces. Then one test per kind of chain end point.
use glam::DVec3;
use hexsculpt::hex::boundary::collapse::{chain_ends, collapse, EndPoint};
use hexsculpt::hex::{HexMesh, CELL_CORNERS};
use hexsculpt::quality::{hex_points, scaled_jacobian};

const NX: usize = 3;
const NY: usize = 3;
const NZ: usize = 2;

/// The sculpted mesh of the kept cells `cells` (bit `i + NX (j + NY k)`), nodes numbered in grid
/// order as the sculpt stage numbers them, unused nodes dropped.
fn block(cells: u32) -> (HexMesh, Vec<u32>) {
    let node = |i: usize, j: usize, k: usize| (i + (NX + 1) * (j + (NY + 1) * k)) as u32;
    let mut hexes = Vec::new();
    for k in 0..NZ {
        for j in 0..NY {
            for i in 0..NX {
                if cells & (1 << (i + NX * (j + NY * k))) != 0 {
                    hexes.push(CELL_CORNERS.map(|(a, b, c)| node(i + a, j + b, k + c)));
                }
            }
        }
    }
    let total = (NX + 1) * (NY + 1) * (NZ + 1);
    let mut used = vec![u32::MAX; total];
    let mut nodes = Vec::new();
    let mut grid = Vec::new();
    for n in 0..total {
        if hexes.iter().any(|h: &[u32; 8]| h.contains(&(n as u32))) {
            used[n] = nodes.len() as u32;
            let (i, j, k) = (n % (NX + 1), (n / (NX + 1)) % (NY + 1), n / ((NX + 1) * (NY + 1)));
            nodes.push(DVec3::new(i as f64, j as f64, k as f64));
            grid.push(n as u32);
        }
    }
    let hexes = hexes.into_iter().map(|h| h.map(|n| used[n as usize])).collect();
    (HexMesh { nodes, hexes }, grid)
}

fn faces_per_hex(mesh: &HexMesh) -> Vec<usize> {
    let mut count = vec![0; mesh.hexes.len()];
    for (h, _) in mesh.boundary_faces() {
        count[h as usize] += 1;
    }
    count
}

/// What broke in the collapse of configuration `cells`, if anything.
fn check(cells: u32) -> Result<Option<hexsculpt::hex::boundary::collapse::CollapseStats>, String> {
    let (mesh, grid) = block(cells);
    if mesh.hexes.is_empty() || mesh.validate().is_err() {
        return Ok(None);
    }
    let before = faces_per_hex(&mesh);
    let out = collapse(mesh, grid, &[], 1.0);
    let m = &out.mesh;
    m.validate().map_err(|e| format!("cells {cells:#07x}: invalid after collapse: {e}"))?;
    if m.hexes.len() != before.len() {
        return Err(format!("cells {cells:#07x}: {} hexes became {}", before.len(), m.hexes.len()));
    }
    for h in 0..m.hexes.len() {
        let sj = scaled_jacobian(&hex_points(m, h));
        if sj <= 0.0 {
            return Err(format!("cells {cells:#07x}: hex {h} {:?} has scaled Jacobian {sj:.3}", m.hexes[h]));
        }
    }
    for (h, (&a, &b)) in before.iter().zip(&faces_per_hex(m)).enumerate() {
        if b > a {
            return Err(format!("cells {cells:#07x}: hex {h} went from {a} to {b} boundary faces"));
        }
    }
    if out.stats.zipped_chains > 0 && faces_per_hex(m).iter().sum::<usize>() >= before.iter().sum::<usize>() {
        return Err(format!("cells {cells:#07x}: zipped without removing a boundary face"));
    }
    Ok(Some(out.stats))
}

#[test]
fn zip_template_is_sound_in_every_3x3x2_configuration() {
    let mut valid = 0usize;
    let mut with_chains = 0usize;
    let mut zipped = 0usize;
    let mut ends = [0usize; 3];
    let mut left = [0usize; 3];
    for cells in 1..(1u32 << (NX * NY * NZ)) {
        match check(cells) {
            Err(e) => panic!("{e}"),
            Ok(None) => {}
            Ok(Some(s)) => {
                valid += 1;
                with_chains += (s.chains > 0) as usize;
                zipped += (s.zipped_chains > 0) as usize;
                ends[0] += s.free_ends;
                ends[1] += s.open_ends;
                ends[2] += s.closed_ends;
                left[0] += s.left_closed_end;
                left[1] += s.left_conflict;
                left[2] += s.left_unsound;
            }
        }
    }
    println!(
        "{valid} valid configurations, {with_chains} with chains, {zipped} zipped; ends free/open/closed {ends:?}; left closed/conflict/unsound {left:?}"
    );
    // The enumeration must reach every case, or it proves less than it says.
    assert!(valid > 10_000, "{valid}");
    assert!(zipped > 1_000 && ends.iter().all(|&e| e > 100), "{zipped} {ends:?}");
    assert!(left.iter().all(|&l| l > 0), "{left:?}");
}

/// Cells of the block as `(i, j, k)` triples.
fn cells_of(list: &[(usize, usize, usize)]) -> u32 {
    list.iter().fold(0, |m, &(i, j, k)| m | 1 << (i + NX * (j + NY * k)))
}

#[test]
fn free_ends_a_notch_through_the_block_is_zipped() {
    // An L of columns through both layers: one chain of two edges along z, free at both ends.
    let cells = cells_of(&[(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1)]);
    let (mesh, grid) = block(cells);
    assert_eq!(chain_ends(&mesh), vec![(2, [EndPoint::Free, EndPoint::Free])]);
    let out = collapse(mesh, grid, &[], 1.0);
    out.mesh.validate().unwrap();
    assert_eq!((out.stats.zipped_chains, out.stats.zipped_edges, out.stats.merged_nodes), (1, 2, 3));
    // The two hexes beside the notch had two boundary faces each (on the notch and outside);
    // the zip leaves the notch closed and no hex with a face on it.
    assert_eq!(out.mesh.boundary_faces().len() + 4, block(cells).0.boundary_faces().len());
    check(cells).unwrap();
}

#[test]
fn closed_ends_the_inner_corner_of_a_notch_is_left() {
    // A 2 x 2 x 2 block with one octant missing: three chains meet at its inner corner, which
    // has seven hexes. Zipping any of them would put both nodes of the pair at the corner into
    // the hex under the notch.
    let cells = cells_of(&[(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1)]);
    let (mesh, grid) = block(cells);
    let ends = chain_ends(&mesh);
    assert_eq!(ends.len(), 3, "{ends:?}");
    for (edges, kinds) in &ends {
        assert_eq!(*edges, 1);
        assert!(kinds.contains(&EndPoint::Closed) && kinds.contains(&EndPoint::Free), "{kinds:?}");
    }
    let out = collapse(mesh, grid, &[], 1.0);
    assert_eq!(out.stats.closed_ends, 3);
    assert_eq!(out.stats.left_closed_end, 3);
    assert_eq!(out.stats.zipped_chains, 0);
    check(cells).unwrap();
}

#[test]
fn open_ends_chains_meeting_off_a_notch_corner_are_kept_independent() {
    // Two columns wide through the lower layer, one cell above: two chains along x and y under
    // the upper cell meet at its corner, which is no notch's inner corner (an open intersection);
    // a third chain, free at both ends, runs up the notch in the lower layer's corner.
    let cells = cells_of(&[(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 2, 0), (1, 2, 0), (2, 2, 0), (0, 0, 1)]);
    let (mesh, grid) = block(cells);
    let mut ends = chain_ends(&mesh);
    ends.sort_by_key(|e| e.1.contains(&EndPoint::Open));
    assert_eq!(
        ends,
        vec![
            (1, [EndPoint::Free, EndPoint::Free]),
            (1, [EndPoint::Free, EndPoint::Open]),
            (1, [EndPoint::Free, EndPoint::Open])
        ]
    );
    let out = collapse(mesh, grid, &[], 1.0);
    out.mesh.validate().unwrap();
    // The two chains at the open intersection share the upper cell: one is zipped, one left.
    assert_eq!((out.stats.open_ends, out.stats.zipped_chains, out.stats.left_conflict), (2, 2, 1));
    check(cells).unwrap();
}

#[test]
fn chains_along_a_cad_curve_are_left() {
    // The notch of the first test, with a CAD curve running up its edge (a real re-entrant edge).
    let cells = cells_of(&[(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1)]);
    let (mesh, grid) = block(cells);
    let curve = [(0, DVec3::new(1.0, 1.0, 0.0), DVec3::new(1.0, 1.0, 2.0))];
    let out = collapse(mesh.clone(), grid.clone(), &curve, 1.0);
    assert_eq!((out.stats.left_near_curve, out.stats.zipped_chains), (1, 0));
    assert_eq!(out.mesh, mesh);
    // A curve across the chain, as where a staircase meets a rim, does not stop it.
    let across = [(0, DVec3::new(0.0, 1.0, 1.0), DVec3::new(2.0, 1.0, 1.0))];
    assert_eq!(collapse(mesh, grid, &across, 1.0).stats.zipped_chains, 1);
}
