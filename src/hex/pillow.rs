//! Pillowing: one layer of hexes between the sculpted boundary and the surface, split along
//! convex CAD curves so that it does not smear them.
//!
//! Plain pillowing gives every boundary node one copy and every boundary quad `(a, b, c, d)`
//! (outward) a hex `(a, b, c, d, a', b', c', d')`; the copies form the new boundary, and every new
//! hex meets it with one face. At a convex sharp edge that wraps one layer around the edge, and
//! the hexes there get a 45-degree face (scaled Jacobian 0.7 at best, 0.58 at a box corner).
//! So the boundary quads are first assigned to CAD patches; a boundary edge whose two quads lie on
//! different patches meeting at a convex sharp curve is a *split edge*. A node on a chain of split
//! edges gets one copy per side (*sector*) and one more on the curve, and each split edge gets an
//! *edge hex* between the two sides' pillow hexes:
//!
//! ```text
//!   patch A        patch B            seen along the curve (2D cut):
//!   a'───a_E───b'                      A side  v_A ─── v_E   <- on the curve
//!   │ pillow │ edge │ pillow │                  │ edge  │
//!   a ─────── v ──── b  (old boundary)          v ───── v_B  B side
//! ```
//!
//! A node where three split chains meet (a convex CAD corner) gets three side copies, three curve
//! copies and a corner copy, and a *corner hex* fills the corner. Nodes where split chains end or
//! meet in other numbers are not split (their chains are unsplit back to the next corner), so
//! every split edge has both ends split. Re-entrant (concave) curves are never split: the plain
//! pillow's 45-degree hexes are the right shape there.
use crate::features::FeatureModel;
use crate::hex::project::Role;
use crate::hex::HexMesh;
use glam::DVec3;
use std::collections::{HashMap, HashSet};

/// How an old boundary node is copied, and where its copies must go.
#[derive(Debug, Clone)]
pub enum Anchor {
    /// One copy.
    Single { copy: u32 },
    /// On a split chain: the curve copy, and one copy per side.
    Edge { curve: u32, sides: Vec<u32> },
    /// At a split corner: the corner copy, three curve copies and three side copies.
    Corner { corner: u32, curves: Vec<u32>, sides: Vec<u32> },
}

pub struct Pillowed {
    pub mesh: HexMesh,
    /// Role of every node (old nodes are free).
    pub roles: Vec<Role>,
    /// Per old boundary node: the node and how it was copied.
    pub anchors: Vec<(u32, Anchor)>,
    pub edge_hexes: usize,
    pub corner_hexes: usize,
}

/// Patch of each boundary quad (same order as `HexMesh::boundary_quads`).
pub type QuadPatches = Vec<u32>;

/// `corner_at(patches, near)`: the CAD corner nearest to `near` where the three patches meet.
///
/// `quad_on_surface[q]`: quad `q` lies on the surface (all four nodes exactly on it: a planar face
/// on a grid plane). Only edges between two such quads are split, where the sculpted boundary
/// itself folds convexly: elsewhere the assignment of quads to patches follows the staircase, not
/// the curve, and a split there would cut across it.
pub fn pillow(
    mesh: HexMesh,
    quads: &[[u32; 4]],
    quad_patch: &QuadPatches,
    quad_on_surface: &[bool],
    features: &FeatureModel,
    corner_at: &dyn Fn([u32; 3], DVec3) -> Option<DVec3>,
) -> Pillowed {
    assert_eq!(quads.len(), quad_patch.len());
    // Directed boundary edge -> quad.
    let mut edge_quad: HashMap<(u32, u32), u32> = HashMap::with_capacity(quads.len() * 4);
    for (qi, q) in quads.iter().enumerate() {
        for i in 0..4 {
            edge_quad.insert((q[i], q[(i + 1) % 4]), qi as u32);
        }
    }
    // Convexity of each patch pair's sharp edges.
    let mut split: HashSet<(u32, u32)> = HashSet::new();
    let convex_pairs: HashMap<[u32; 2], (usize, usize)> = {
        let mut m: HashMap<[u32; 2], (usize, usize)> = HashMap::new();
        for e in &features.sharp {
            let c = m.entry(e.patches).or_default();
            if e.convex {
                c.0 += 1;
            } else {
                c.1 += 1;
            }
        }
        m
    };
    for (qi, q) in quads.iter().enumerate() {
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            if a > b {
                continue;
            }
            let other = edge_quad[&(b, a)];
            let (p1, p2) = (quad_patch[qi], quad_patch[other as usize]);
            if p1 == p2 || !quad_on_surface[qi] || !quad_on_surface[other as usize] {
                continue;
            }
            // The sculpted boundary folds convexly here: the other quad lies behind this one.
            let centre = |q: usize| quads[q].iter().map(|&n| mesh.nodes[n as usize]).sum::<DVec3>() * 0.25;
            let p = quads[qi].map(|n| mesh.nodes[n as usize]);
            let n1 = (p[2] - p[0]).cross(p[3] - p[1]);
            if n1.dot(centre(other as usize) - centre(qi)) >= 0.0 {
                continue;
            }
            let pair = [p1.min(p2), p1.max(p2)];
            // Split only where the two patches meet at convex sharp edges (all of them).
            if let Some(&(convex, concave)) = convex_pairs.get(&pair) {
                if convex > 0 && concave == 0 {
                    split.insert((a, b));
                }
            }
        }
    }
    let is_split = |split: &HashSet<(u32, u32)>, a: u32, b: u32| split.contains(&(a.min(b), a.max(b)));

    // Fans: around each node, its quads in cyclic order. Quad (.., p, v, n, ..): the next quad
    // around v is the one across the edge (v, n).
    let mut at_node: HashMap<u32, Vec<u32>> = HashMap::new();
    for (qi, q) in quads.iter().enumerate() {
        for &v in q {
            at_node.entry(v).or_default().push(qi as u32);
        }
    }
    let next_of = |q: u32, v: u32| -> u32 {
        let qq = &quads[q as usize];
        let i = qq.iter().position(|&x| x == v).unwrap();
        let n = qq[(i + 1) % 4];
        edge_quad[&(n, v)]
    };
    let next_nb = |q: u32, v: u32| -> u32 {
        let qq = &quads[q as usize];
        qq[(qq.iter().position(|&x| x == v).unwrap() + 1) % 4]
    };
    let mut nodes_sorted: Vec<u32> = at_node.keys().copied().collect();
    nodes_sorted.sort_unstable();
    let fan = |v: u32| -> Vec<u32> {
        let start = *at_node[&v].iter().min().unwrap();
        let mut out = vec![start];
        let mut q = next_of(start, v);
        while q != start {
            out.push(q);
            q = next_of(q, v);
        }
        out
    };
    // Fix point: nodes with 1 or more than 3 split edges, or 3 without a corner, unsplit theirs.
    loop {
        let mut bad = Vec::new();
        for &v in &nodes_sorted {
            let f = fan(v);
            let k = f.iter().filter(|&&q| is_split(&split, v, next_nb(q, v))).count();
            let ok = match k {
                0 | 2 => true,
                3 => {
                    let mut ps: Vec<u32> = f.iter().map(|&q| quad_patch[q as usize]).collect();
                    ps.sort_unstable();
                    ps.dedup();
                    ps.len() == 3 && corner_at([ps[0], ps[1], ps[2]], mesh.nodes[v as usize]).is_some()
                }
                _ => false,
            };
            if !ok {
                bad.push(v);
            }
        }
        if bad.is_empty() {
            break;
        }
        for v in bad {
            for q in fan(v) {
                let n = next_nb(q, v);
                split.remove(&(v.min(n), v.max(n)));
            }
        }
    }

    let HexMesh { mut nodes, mut hexes } = mesh;
    let mut roles = vec![Role::Free; nodes.len()];
    let add = |nodes: &mut Vec<DVec3>, roles: &mut Vec<Role>, at: DVec3, role: Role| -> u32 {
        nodes.push(at);
        roles.push(role);
        (nodes.len() - 1) as u32
    };
    let quad_normal = |q: u32, nodes: &[DVec3]| {
        let p = quads[q as usize].map(|n| nodes[n as usize]);
        (p[2] - p[0]).cross(p[3] - p[1]).normalize_or_zero()
    };
    // Per node: the copy each quad of its fan uses, and its curve copy per split edge.
    let mut copy_for: HashMap<(u32, u32), u32> = HashMap::new(); // (node, quad) -> copy
    let mut curve_copy: HashMap<(u32, u32), u32> = HashMap::new(); // (node, other end) -> copy
    let mut pseudo: HashMap<u32, DVec3> = HashMap::new(); // copy -> direction from its node
    let mut anchors = Vec::with_capacity(nodes_sorted.len());
    let mut corner_hexes = Vec::new();
    for &v in &nodes_sorted {
        let f = fan(v);
        let p = nodes[v as usize];
        let cuts: Vec<usize> = (0..f.len()).filter(|&i| is_split(&split, v, next_nb(f[i], v))).collect();
        if cuts.is_empty() {
            let mut ps: Vec<u32> = f.iter().map(|&q| quad_patch[q as usize]).collect();
            ps.sort_unstable();
            ps.dedup();
            let role = if ps.len() == 1 { Role::Patch(ps[0]) } else { Role::Surface };
            let c = add(&mut nodes, &mut roles, p, role);
            let n: DVec3 = f.iter().map(|&q| quad_normal(q, &nodes)).sum();
            pseudo.insert(c, n.normalize_or_zero());
            for &q in &f {
                copy_for.insert((v, q), c);
            }
            anchors.push((v, Anchor::Single { copy: c }));
            continue;
        }
        // Sectors: runs of the fan between cuts; a cut after position i separates f[i] and f[i+1].
        let mut sectors: Vec<Vec<u32>> = Vec::new();
        for (s, &c) in cuts.iter().enumerate() {
            let end = cuts[(s + 1) % cuts.len()];
            let mut run = Vec::new();
            let mut i = (c + 1) % f.len();
            loop {
                run.push(f[i]);
                if i == end {
                    break;
                }
                i = (i + 1) % f.len();
            }
            sectors.push(run);
        }
        let mut side_copies = Vec::new();
        let mut side_dirs = Vec::new();
        for run in &sectors {
            let patch = quad_patch[run[0] as usize];
            let n: DVec3 = run.iter().map(|&q| quad_normal(q, &nodes)).sum::<DVec3>().normalize_or_zero();
            let c = add(&mut nodes, &mut roles, p, Role::Patch(patch));
            pseudo.insert(c, n);
            for &q in run {
                copy_for.insert((v, q), c);
            }
            side_copies.push(c);
            side_dirs.push(n);
        }
        // The split edge at cut position i runs from v to next_nb(f[i]); it lies between the
        // sector ending at f[i] and the one starting at f[i+1].
        let pair_of = |i: usize| {
            let (a, b) = (quad_patch[f[i] as usize], quad_patch[f[(i + 1) % f.len()] as usize]);
            [a.min(b), a.max(b)]
        };
        if cuts.len() == 2 {
            let dir = (side_dirs[0] + side_dirs[1]).normalize_or_zero();
            let c = add(&mut nodes, &mut roles, p, Role::Curve(pair_of(cuts[0])));
            pseudo.insert(c, dir * 1.5);
            for &i in &cuts {
                curve_copy.insert((v, next_nb(f[i], v)), c);
            }
            anchors.push((v, Anchor::Edge { curve: c, sides: side_copies }));
        } else {
            // A corner: three sectors, three curve copies, one corner copy.
            let mut ps: Vec<u32> = sectors.iter().map(|r| quad_patch[r[0] as usize]).collect();
            ps.sort_unstable();
            let at = corner_at([ps[0], ps[1], ps[2]], p).expect("checked above");
            let corner = add(&mut nodes, &mut roles, p, Role::Corner(at));
            pseudo.insert(corner, (side_dirs[0] + side_dirs[1] + side_dirs[2]).normalize_or_zero() * 2.0);
            let mut curves = Vec::new();
            for (s, &i) in cuts.iter().enumerate() {
                // Cut s lies between sector s-1 (ending at f[i]) and sector s (starting after it).
                let before = (s + sectors.len() - 1) % sectors.len();
                let dir = (side_dirs[before] + side_dirs[s]).normalize_or_zero();
                let c = add(&mut nodes, &mut roles, p, Role::Curve(pair_of(i)));
                pseudo.insert(c, dir * 1.5);
                curve_copy.insert((v, next_nb(f[i], v)), c);
                curves.push(c);
            }
            // Corner hex: v; sides A, B, C; the curves between them; the corner. Sector s is
            // bounded by cut s (before it) and cut s+1 (after it).
            let (a, b, c3) = (side_copies[0], side_copies[1], side_copies[2]);
            let (ab, bc, ca) = (curves[1], curves[2], curves[0]);
            corner_hexes.push([v, a, ab, b, c3, ca, corner, bc]);
            anchors.push((v, Anchor::Corner { corner, curves, sides: side_copies }));
        }
    }
    let start_new = hexes.len();
    // Pillow hexes.
    for (qi, q) in quads.iter().enumerate() {
        let c = q.map(|v| copy_for[&(v, qi as u32)]);
        hexes.push([q[0], q[1], q[2], q[3], c[0], c[1], c[2], c[3]]);
    }
    // Edge hexes, one per split edge (each seen from the quad that runs it a -> b).
    let mut edge_hexes = 0;
    let mut split_edges: Vec<(u32, u32)> = split.iter().copied().collect();
    split_edges.sort_unstable();
    for (a, b) in split_edges {
        let q1 = edge_quad[&(a, b)];
        let q2 = edge_quad[&(b, a)];
        let (a1, b1) = (copy_for[&(a, q1)], copy_for[&(b, q1)]);
        let (a2, b2) = (copy_for[&(a, q2)], copy_for[&(b, q2)]);
        let (ae, be) = (curve_copy[&(a, b)], curve_copy[&(b, a)]);
        hexes.push([a, b, b1, a1, a2, b2, be, ae]);
        edge_hexes += 1;
    }
    hexes.extend(corner_hexes.iter().copied());
    let n_corner = corner_hexes.len();
    // Orient the new edge and corner hexes by their shape in the direction of the copies.
    let pos = |n: u32| nodes[n as usize] + pseudo.get(&n).copied().unwrap_or(DVec3::ZERO);
    for h in hexes[start_new + quads.len()..].iter_mut() {
        let p = h.map(pos);
        let e1 = p[1] + p[2] + p[5] + p[6] - p[0] - p[3] - p[4] - p[7];
        let e2 = p[2] + p[3] + p[6] + p[7] - p[0] - p[1] - p[4] - p[5];
        let e3 = p[4] + p[5] + p[6] + p[7] - p[0] - p[1] - p[2] - p[3];
        if e1.dot(e2.cross(e3)) < 0.0 {
            *h = [h[0], h[3], h[2], h[1], h[4], h[7], h[6], h[5]];
        }
    }
    Pillowed { mesh: HexMesh { nodes, hexes }, roles, anchors, edge_hexes, corner_hexes: n_corner }
}
