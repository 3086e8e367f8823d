//! Rows along re-entrant curves, after fitting: the pillow hexes on each side of a re-entrant
//! chain are pillowed once more, as a set ([`pillow_set`]), so that each chain edge gets a thin
//! hex on either side whose face on the surface borders the curve.
use crate::cgal::CgalError;
use crate::features::FeatureModel;
use crate::hex::fit::Fitted;
use crate::hex::project::{Projector, Role};
use crate::hex::{HexMesh, HEX_EDGES};
use crate::tolerance;
use glam::DVec3;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Rows along re-entrant curves: the pillow hexes on each side of a re-entrant chain are pillowed
/// once more, as a set, so that each chain edge gets a thin hex on either side whose face on the
/// surface borders the curve (the split a convex chain gets from its edge hexes, in two hexes
/// since the solid's angle there is over 180 degrees).
///
/// Where a chain runs along the grid's diagonal it turns at every step, and at every other turn
/// one side of the curve has a single quad at the turn node: that quad has three nodes on the
/// curve and an angle near 180 degrees at the middle one, which no position of the nodes under it
/// makes sound (the worst hexes of parts with long re-entrant rims were such). With the rows, the turn node on the
/// curve has two row quads on each side, and the single quad's corner is a node one row off the
/// curve, free on its patch, where a valence of three is an ordinary surface node.
///
/// Which curves: re-entrant ones at least [`tolerance::Boundary::reentrant_rows_min_length_rel_h`] cells
/// long whose chain turns (a node of it with a single quad on one side). Per patch beside such a
/// curve, in patch order, one set: the hexes with one boundary face, on that patch, whose quad
/// holds a node of the curve and no node of another curve or a corner, each with the hex under
/// it, so that the new layer runs a layer deep through the grid rather than round the sculpted
/// staircase's corner (where it would put four hexes into its 90 degrees); the set is closed
/// ([`close_set`]) and pillowed ([`pillow_set`]). The set's copies of the curve's nodes (and of
/// corners) go on the set's patch, the others keep their node's role. A set whose layer would
/// leave the mesh non-conformal or non-manifold ([`pillow_set_checked`]; seen where the sculpted
/// boundary is refined) is left out. Returns the fitted mesh and the rows made.
///
/// ```text
///   seen along the curve (2D cut), W the wall, F the floor, c the curve's node:
///        W                                W
///        |   wall pillow                  |  wall pillow
///        |                                w ── row on W
///        c─────── F           ──▶          c ── row on F ── f ─────── F
///   floor pillow                     floor pillow
/// ```
pub fn split_reentrant(
    f: Fitted,
    projector: &Projector,
    features: &FeatureModel,
) -> Result<(Fitted, ReentrantRows), CgalError> {
    let pair = |c: &crate::features::Curve| [c.patches[0].min(c.patches[1]), c.patches[0].max(c.patches[1])];
    let convex: BTreeSet<[u32; 2]> = features.curves.iter().filter(|c| c.convex).map(pair).collect();
    let reentrant: BTreeSet<[u32; 2]> = features
        .curves
        .iter()
        .filter(|c| {
            !c.convex
                && c.patches[0] != c.patches[1]
                && c.length >= tolerance::BOUNDARY.reentrant_rows_min_length_rel_h * f.h
        })
        .map(pair)
        .filter(|p| !convex.contains(p))
        .collect();
    if reentrant.is_empty() {
        return Ok((f, ReentrantRows::default()));
    }
    let Fitted { mut mesh, mut roles, mut on_triangle, h, later_on_curve } = f;
    let faces = mesh.boundary_faces();
    let mut count = vec![0u8; mesh.hexes.len()];
    faces.iter().for_each(|&(x, _)| count[x as usize] += 1);
    // The patch of a boundary quad by its nodes' roles: a patch node's vote counts twice, each of
    // a curve node's two patches once; ties give no patch.
    let quad_patch = |q: &[u32; 4]| -> Option<u32> {
        let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
        for &n in q {
            match roles[n as usize] {
                Role::Patch(p) => *votes.entry(p).or_default() += 2,
                Role::Curve([a, b]) => {
                    *votes.entry(a).or_default() += 1;
                    *votes.entry(b).or_default() += 1;
                }
                _ => {}
            }
        }
        let best = *votes.values().max()?;
        let mut top = votes.iter().filter(|(_, &k)| k == best);
        let (&p, _) = top.next()?;
        top.next().is_none().then_some(p)
    };
    // Only curves whose chain turns: a node of it with a single quad on one side.
    let mut sides: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    let quads: Vec<(u32, u8, [u32; 4], Option<u32>)> = faces
        .iter()
        .map(|&(x, fc)| {
            let q = mesh.face_nodes(x as usize, fc as usize);
            (x, fc, q, quad_patch(&q))
        })
        .collect();
    for (_, _, q, p) in &quads {
        let Some(p) = *p else { continue };
        for &n in q {
            if let Role::Curve(c) = roles[n as usize] {
                if reentrant.contains(&c) && c.contains(&p) {
                    *sides.entry((n, p)).or_default() += 1;
                }
            }
        }
    }
    let turning: BTreeSet<[u32; 2]> = sides
        .iter()
        .filter(|(_, &k)| k == 1)
        .filter_map(|(&(n, _), _)| match roles[n as usize] {
            Role::Curve(c) => Some(c),
            _ => None,
        })
        .collect();
    let inc = mesh.node_hexes();
    let mut sets: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for &(x, fc, q, p) in &quads {
        if count[x as usize] != 1 || q.iter().any(|&n| matches!(roles[n as usize], Role::Corner(_))) {
            continue;
        }
        let Some(p) = p else { continue };
        // Away from other curves and from corners: the quad's nodes on its patch or on a
        // turning re-entrant curve of it, one of them on such a curve.
        let own = |n: &u32| match roles[*n as usize] {
            Role::Patch(x) => x == p,
            Role::Curve(c) => turning.contains(&c) && c.contains(&p),
            _ => false,
        };
        let beside = q.iter().all(own) && q.iter().any(|&n| matches!(roles[n as usize], Role::Curve(_)));
        if beside {
            sets.entry(p).or_default().push(x);
            // With the hex under it, so that the new layer runs between the old hexes a layer
            // deeper, through the grid, and not round the corner of the sculpted staircase.
            if let Some(g) = mesh.face_partners(&inc, x as usize, OPPOSITE_FACE[fc as usize]).next() {
                sets.entry(p).or_default().push(g);
            }
        }
    }
    let mut rows = ReentrantRows::default();
    for (&p, set) in &sets {
        let mut inside = vec![false; mesh.hexes.len()];
        set.iter().for_each(|&x| inside[x as usize] = true);
        close_set(&mesh, &mut inside);
        let before = mesh.hexes.len();
        let Some(copies) = pillow_set_checked(&mut mesh, &inside, tolerance::BOUNDARY.pillow_set_copy_share) else {
            rows.left_out += 1;
            continue;
        };
        rows.hexes += mesh.hexes.len() - before;
        let mut items = Vec::with_capacity(copies.len());
        for &(orig, copy) in &copies {
            let role = match roles[orig as usize] {
                Role::Curve(c) if reentrant.contains(&c) && c.contains(&p) => Role::Patch(p),
                Role::Corner(_) => Role::Patch(p),
                r => r,
            };
            roles.push(role);
            on_triangle.push(on_triangle[orig as usize]);
            items.push((role, mesh.nodes[copy as usize]));
        }
        for (&(_, copy), (at, t)) in copies.iter().zip(projector.project(&items)?) {
            if !roles[copy as usize].is_free() {
                mesh.nodes[copy as usize] = at;
                on_triangle[copy as usize] = t;
            }
        }
    }
    Ok((Fitted { mesh, roles, on_triangle, h, later_on_curve }, rows))
}

/// What [`split_reentrant`] made: the hexes of its rows (one per patch beside a re-entrant curve),
/// and the rows left out because their layer would have left the mesh non-conformal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReentrantRows {
    pub hexes: usize,
    pub left_out: usize,
}

/// Grow the set marked `inside` until its boundary is a manifold: around every edge of it, the
/// marked hexes are one run (two faces of the run's ends shared with unmarked hexes at most).
/// Where the set meets itself only along an edge, the hexes around that edge join it.
fn close_set(mesh: &HexMesh, inside: &mut [bool]) {
    let (off, list) = mesh.node_hexes();
    let around = |a: u32, b: u32| -> Vec<u32> {
        list[off[a as usize] as usize..off[a as usize + 1] as usize]
            .iter()
            .copied()
            .filter(|&g| mesh.hexes[g as usize].contains(&b))
            .collect()
    };
    loop {
        let mut grow = Vec::new();
        for x in (0..mesh.hexes.len()).filter(|&x| inside[x]) {
            for [i, j] in HEX_EDGES {
                let (a, b) = (mesh.hexes[x][i], mesh.hexes[x][j]);
                if a > b {
                    continue;
                }
                let ring = around(a, b);
                // Faces through the edge between a marked and an unmarked hex: each hex of the
                // ring has two faces through it; a face is shared when both hexes hold it.
                let mut crossings = 0;
                for (k, &g) in ring.iter().enumerate() {
                    for &o in &ring[k + 1..] {
                        if inside[g as usize] != inside[o as usize] {
                            let shared =
                                mesh.hexes[g as usize].iter().filter(|n| mesh.hexes[o as usize].contains(n)).count();
                            if shared == 4 {
                                crossings += 1;
                            }
                        }
                    }
                }
                if crossings > 2 {
                    grow.extend(ring.iter().copied().filter(|&g| !inside[g as usize]));
                }
            }
        }
        if grow.is_empty() {
            return;
        }
        grow.into_iter().for_each(|g| inside[g as usize] = true);
    }
}

/// [`pillow_set`], kept only if the mesh then passes [`HexMesh::validate`] (conformal, closed,
/// manifold); otherwise the mesh is left as it was and None returned. `close_set` makes most sets
/// sound, but not every one next to a refined boundary's transitions.
pub fn pillow_set_checked(mesh: &mut HexMesh, inside: &[bool], share: f64) -> Option<Vec<(u32, u32)>> {
    let before = mesh.clone();
    let copies = pillow_set(mesh, inside, share);
    if mesh.validate().is_ok() {
        Some(copies)
    } else {
        *mesh = before;
        None
    }
}

/// The face opposite each of [`crate::hex::HEX_FACES`].
const OPPOSITE_FACE: [usize; 6] = [1, 0, 4, 5, 2, 3];

/// Pillow the hexes marked `inside`: every node they share with the other hexes gets a copy,
/// which the marked hexes take instead, and every face a marked hex shares with an unmarked one
/// gets a hex between the face (on the unmarked side) and its copy. Where the set meets the
/// boundary, the new hexes' faces there are new boundary quads. The copies start `share` of the
/// way from their node towards the mean centre of the marked hexes at it. Returns the (node, copy)
/// pairs, in node order; the new nodes are appended, the new hexes too.
pub fn pillow_set(mesh: &mut HexMesh, inside: &[bool], share: f64) -> Vec<(u32, u32)> {
    let inc = mesh.node_hexes();
    // Faces of marked hexes shared with unmarked ones, as the unmarked hex sees them (outward,
    // towards the set).
    let mut shared: Vec<[u32; 4]> = Vec::new();
    for x in (0..mesh.hexes.len()).filter(|&x| inside[x]) {
        for fc in 0..6 {
            if mesh.face_partners(&inc, x, fc).next().is_some_and(|g| !inside[g as usize]) {
                let q = mesh.face_nodes(x, fc);
                shared.push([q[0], q[3], q[2], q[1]]);
            }
        }
    }
    let (off, list) = &inc;
    let mut nodes: Vec<u32> = shared.iter().flatten().copied().collect();
    nodes.sort_unstable();
    nodes.dedup();
    let centre = |x: usize| mesh.hexes[x].iter().map(|&n| mesh.nodes[n as usize]).sum::<DVec3>() / 8.0;
    let mut copy_of: HashMap<u32, u32> = HashMap::with_capacity(nodes.len());
    let mut pairs = Vec::with_capacity(nodes.len());
    let mut at = Vec::with_capacity(nodes.len());
    for &n in &nodes {
        let around: Vec<usize> = list[off[n as usize] as usize..off[n as usize + 1] as usize]
            .iter()
            .map(|&g| g as usize)
            .filter(|&g| inside[g])
            .collect();
        let c = around.iter().map(|&g| centre(g)).sum::<DVec3>() / around.len() as f64;
        let p = mesh.nodes[n as usize];
        at.push(p + (c - p) * share);
    }
    for (&n, p) in nodes.iter().zip(at) {
        mesh.nodes.push(p);
        let c = (mesh.nodes.len() - 1) as u32;
        copy_of.insert(n, c);
        pairs.push((n, c));
    }
    for x in (0..mesh.hexes.len()).filter(|&x| inside[x]) {
        for n in mesh.hexes[x].iter_mut() {
            if let Some(&c) = copy_of.get(n) {
                *n = c;
            }
        }
    }
    for q in shared {
        let c = q.map(|n| copy_of[&n]);
        mesh.hexes.push([q[0], q[1], q[2], q[3], c[0], c[1], c[2], c[3]]);
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::hex::mesh::unit_block as block;

    /// Pillow the hexes `set` of a block of side `n`, closed first; the mesh must stay conformal,
    /// closed and positive, and gain one hex per face the set shares with the rest.
    fn pillow_and_check(n: usize, set: &[usize]) -> (HexMesh, usize) {
        let mut mesh = block(n);
        let mut inside = vec![false; mesh.hexes.len()];
        set.iter().for_each(|&x| inside[x] = true);
        close_set(&mesh, &mut inside);
        let shared_faces = {
            let inc = mesh.node_hexes();
            (0..mesh.hexes.len())
                .filter(|&x| inside[x])
                .flat_map(|x| (0..6).map(move |f| (x, f)))
                .filter(|&(x, f)| mesh.face_partners(&inc, x, f).next().is_some_and(|g| !inside[g as usize]))
                .count()
        };
        let before = mesh.hexes.len();
        let copies = pillow_set(&mut mesh, &inside, 0.3);
        assert!(!copies.is_empty());
        assert_eq!(mesh.hexes.len(), before + shared_faces);
        mesh.validate().unwrap_or_else(|e| panic!("set {set:?}: {e}"));
        for h in 0..mesh.hexes.len() {
            let sj = crate::quality::scaled_jacobian(&crate::quality::hex_points(&mesh, h));
            assert!(sj > 0.0, "set {set:?}: hex {h} has scaled Jacobian {sj}");
        }
        (mesh, shared_faces)
    }

    #[test]
    fn a_pillowed_set_inside_gets_a_closed_layer() {
        // The middle hex of a 3 x 3 x 3 block: six new hexes round it, none on the boundary.
        let (mesh, shared) = pillow_and_check(3, &[13]);
        assert_eq!(shared, 6);
        assert_eq!(mesh.boundary_quads().len(), 54);
    }

    #[test]
    fn a_pillowed_set_on_the_boundary_ends_its_layer_there() {
        // A row of three hexes along an edge of the block, and an L of them on one face: the new
        // layer meets the boundary in new quads round the set's boundary faces.
        for set in [vec![0, 1, 2], vec![0, 1, 4], vec![4, 13, 22]] {
            let (mesh, shared) = pillow_and_check(3, &set);
            assert!(mesh.boundary_quads().len() > 54, "set {set:?}: no new boundary quads");
            assert!(shared > 0);
        }
    }

    #[test]
    fn a_set_meeting_itself_along_an_edge_is_closed_before_pillowing() {
        // Two hexes of a 2 x 2 x 1 layer that share only an edge: pillowed as they are, the four
        // faces round that edge would give it four new hexes. The set grows to the whole ring.
        let mesh = block(2);
        let mut inside = vec![false; mesh.hexes.len()];
        inside[0] = true; // (0, 0, 0)
        inside[3] = true; // (1, 1, 0)
        close_set(&mesh, &mut inside);
        assert!(inside[1] && inside[2], "{inside:?}");
        pillow_and_check(2, &[0, 3]);
    }

    #[test]
    fn a_set_whose_layer_is_not_conformal_is_not_pillowed() {
        // The same two hexes not closed first: their layer would put four hexes on the faces
        // round the edge they share, so the checked pillow leaves the mesh as it was.
        let mut mesh = block(2);
        let mut inside = vec![false; mesh.hexes.len()];
        inside[0] = true;
        inside[3] = true;
        let mut bare = mesh.clone();
        pillow_set(&mut bare, &inside, 0.3);
        assert!(bare.validate().is_err(), "the unclosed set should not pillow soundly");
        let (nodes, hexes) = (mesh.nodes.clone(), mesh.hexes.clone());
        assert!(pillow_set_checked(&mut mesh, &inside, 0.3).is_none());
        assert_eq!((mesh.nodes, mesh.hexes), (nodes, hexes));
        // Closed, it is pillowed.
        let mut mesh = block(2);
        close_set(&mesh, &mut inside);
        assert!(pillow_set_checked(&mut mesh, &inside, 0.3).is_some_and(|c| !c.is_empty()));
        mesh.validate().unwrap();
    }
}
