//! Pillowing: one layer of hexes between the sculpted boundary and the surface, split along
//! convex CAD curves so that it does not smear them.
//!
//! Plain pillowing gives every boundary node one copy and every boundary quad `(a, b, c, d)`
//! (outward) a hex `(a, b, c, d, a', b', c', d')`; the copies form the new boundary, and every new
//! hex meets it with one face. At a convex sharp edge that wraps one layer around the edge, and
//! the hexes there get a 45-degree face (scaled Jacobian 0.7 at best, 0.58 at a box corner).
//! So the boundary quads are first assigned to CAD patches and curves (`hex::capture::assign`); a chain
//! edge of a convex curve whose two quads lie on different patches is a *split edge*. A node on a
//! chain of split edges gets one copy per side (*sector*) and one more on the curve, and each
//! split edge gets an *edge hex* between the two sides' pillow hexes:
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
//! pillow's 45-degree hexes are the right shape there. A corner where two split chains meet a
//! re-entrant one (the re-entrant corner of an L, a pocket's rim corner, a tooth root at its end
//! face) is split as a node inside a chain is: a corner copy and two side copies, the one
//! between the re-entrant curve's two patches free on the surface. Without that, such a corner
//! unsplit its two chains, and the corners at their far ends theirs in turn: an L meshed in
//! axes oblique to it had no edge hex left at all.
use crate::features::FeatureModel;
use crate::hex::capture::assign::Assignment;
use crate::hex::project::Role;
use crate::hex::{HexMesh, HEX_FACES};
use glam::DVec3;
use std::collections::{BTreeMap, HashMap, HashSet};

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
    /// Side copies at corners where two split chains meet a re-entrant curve: on the surface,
    /// and on that curve (the pair of its patches) once the mesh around them is sound.
    pub later_on_curve: Vec<(u32, [u32; 2])>,
}

/// The boundary quads round each node, in cyclic order (its fan), through the directed edges.
struct Fans<'a> {
    quads: &'a [[u32; 4]],
    /// Directed boundary edge -> quad.
    edge_quad: HashMap<(u32, u32), u32>,
    at_node: HashMap<u32, Vec<u32>>,
}

impl<'a> Fans<'a> {
    fn of(quads: &'a [[u32; 4]]) -> Fans<'a> {
        let mut edge_quad: HashMap<(u32, u32), u32> = HashMap::with_capacity(quads.len() * 4);
        for (qi, q) in quads.iter().enumerate() {
            for i in 0..4 {
                edge_quad.insert((q[i], q[(i + 1) % 4]), qi as u32);
            }
        }
        let mut at_node: HashMap<u32, Vec<u32>> = HashMap::new();
        for (qi, q) in quads.iter().enumerate() {
            for &v in q {
                at_node.entry(v).or_default().push(qi as u32);
            }
        }
        Fans { quads, edge_quad, at_node }
    }

    /// The boundary nodes, sorted.
    fn nodes(&self) -> Vec<u32> {
        let mut nodes: Vec<u32> = self.at_node.keys().copied().collect();
        nodes.sort_unstable();
        nodes
    }

    /// Quad (.., p, v, n, ..): the next quad around v is the one across the edge (v, n).
    fn next_of(&self, q: u32, v: u32) -> u32 {
        self.edge_quad[&(self.next_nb(q, v), v)]
    }

    /// The node after `v` in quad `q`.
    fn next_nb(&self, q: u32, v: u32) -> u32 {
        let qq = &self.quads[q as usize];
        qq[(qq.iter().position(|&x| x == v).unwrap() + 1) % 4]
    }

    /// The quads round `v` in cyclic order, from the lowest.
    fn fan(&self, v: u32) -> Vec<u32> {
        let start = *self.at_node[&v].iter().min().unwrap();
        let mut out = vec![start];
        let mut q = self.next_of(start, v);
        while q != start {
            out.push(q);
            q = self.next_of(q, v);
        }
        out
    }
}

fn is_split(split: &HashSet<(u32, u32)>, a: u32, b: u32) -> bool {
    split.contains(&(a.min(b), a.max(b)))
}

/// The split edges: the chain edges of convex curves whose two quads lie on different patches,
/// then, to a fix point, those of nodes with 1 or more than 3 split edges, or 3 without a
/// corner, unsplit.
fn split_edges(fans: &Fans, a: &Assignment, features: &FeatureModel) -> HashSet<(u32, u32)> {
    let quad_patch = &a.quad_patch;
    let edge_quad = &fans.edge_quad;
    let mut split: HashSet<(u32, u32)> = a
        .chain_edge
        .iter()
        .filter(|(&(x, y), &c)| {
            features.curves[c as usize].convex
                && quad_patch[edge_quad[&(x, y)] as usize] != quad_patch[edge_quad[&(y, x)] as usize]
        })
        .map(|(&e, _)| e)
        .collect();
    let mut chain_degree: HashMap<u32, usize> = HashMap::new();
    for &(x, y) in a.chain_edge.keys() {
        *chain_degree.entry(x).or_default() += 1;
        *chain_degree.entry(y).or_default() += 1;
    }
    // In rounds, as if every node were checked every round; only the nodes at the far end of an
    // edge unsplit in the last round can have changed (a long chain unsplits one edge a round).
    let mut candidates: Vec<u32> = fans.nodes();
    loop {
        let mut bad = Vec::new();
        for &v in &candidates {
            let f = fans.fan(v);
            let k = f.iter().filter(|&&q| is_split(&split, v, fans.next_nb(q, v))).count();
            let ok = match k {
                0 => true,
                // Through a corner, only if no other chain ends there (its copy on the other
                // curve would be clamped onto the corner itself) or the one that does is
                // re-entrant: that side's copy goes on the surface between its two patches.
                2 => {
                    !a.corner_node.contains_key(&v)
                        || match chain_degree.get(&v).copied().unwrap_or(0) {
                            2 => true,
                            3 => f.iter().any(|&q| {
                                let n = fans.next_nb(q, v);
                                a.chain_edge
                                    .get(&(v.min(n), v.max(n)))
                                    .is_some_and(|&c| !features.curves[c as usize].convex)
                            }),
                            _ => false,
                        }
                }
                3 => a.corner_node.contains_key(&v) && chain_degree.get(&v).copied().unwrap_or(0) == 3,
                _ => false,
            };
            if !ok {
                bad.push(v);
            }
        }
        if bad.is_empty() {
            return split;
        }
        let mut next = Vec::new();
        for v in bad {
            for q in fans.fan(v) {
                let n = fans.next_nb(q, v);
                if split.remove(&(v.min(n), v.max(n))) {
                    next.push(n);
                }
            }
        }
        next.sort_unstable();
        next.dedup();
        candidates = next;
    }
}

/// Sectors of fan `f`: its runs between the cuts; a cut after position i separates f[i] and
/// f[i+1], and sector s starts after cut s.
fn sectors(f: &[u32], cuts: &[usize]) -> Vec<Vec<u32>> {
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
    sectors
}

/// The copies [`copy_nodes`] makes, and what the hexes are built from.
struct Copies {
    nodes: Vec<DVec3>,
    roles: Vec<Role>,
    /// (node, quad) -> the copy that quad's pillow hex uses.
    copy_for: HashMap<(u32, u32), u32>,
    /// (node, other end of a split edge) -> the node's curve copy.
    curve_copy: HashMap<(u32, u32), u32>,
    /// copy -> a direction from its node, to orient hexes by their shape.
    pseudo: HashMap<u32, DVec3>,
    anchors: Vec<(u32, Anchor)>,
    corner_hexes: Vec<[u32; 8]>,
    later_on_curve: Vec<(u32, [u32; 2])>,
}

/// Pillow `mesh`, whose boundary `quads` are assigned to the CAD model by `a`: the chain edges of
/// convex curves are split.
pub fn pillow(mesh: HexMesh, quads: &[[u32; 4]], a: &Assignment, features: &FeatureModel) -> Pillowed {
    assert_eq!(quads.len(), a.quad_patch.len());
    let fans = Fans::of(quads);
    let split = split_edges(&fans, a, features);
    let HexMesh { nodes, mut hexes } = mesh;
    let c = copy_nodes(nodes, &fans, &split, a, features);
    let start_new = hexes.len();
    // Pillow hexes.
    for (qi, q) in quads.iter().enumerate() {
        let k = q.map(|v| c.copy_for[&(v, qi as u32)]);
        hexes.push([q[0], q[1], q[2], q[3], k[0], k[1], k[2], k[3]]);
    }
    // Edge hexes, one per split edge (each seen from the quad that runs it a -> b).
    let mut edge_hexes = 0;
    let mut split_edges: Vec<(u32, u32)> = split.iter().copied().collect();
    split_edges.sort_unstable();
    for (a, b) in split_edges {
        let q1 = fans.edge_quad[&(a, b)];
        let q2 = fans.edge_quad[&(b, a)];
        let (a1, b1) = (c.copy_for[&(a, q1)], c.copy_for[&(b, q1)]);
        let (a2, b2) = (c.copy_for[&(a, q2)], c.copy_for[&(b, q2)]);
        let (ae, be) = (c.curve_copy[&(a, b)], c.curve_copy[&(b, a)]);
        hexes.push([a, b, b1, a1, a2, b2, be, ae]);
        edge_hexes += 1;
    }
    hexes.extend(c.corner_hexes.iter().copied());
    let n_corner = c.corner_hexes.len();
    let pillow_end = start_new + quads.len();
    orient_new_hexes(&mut hexes, start_new..pillow_end, pillow_end + edge_hexes, &c);
    let Copies { nodes, roles, anchors, later_on_curve, .. } = c;
    Pillowed { mesh: HexMesh { nodes, hexes }, roles, anchors, edge_hexes, corner_hexes: n_corner, later_on_curve }
}

/// Orient the new edge and corner hexes (from `pillows.end` to `corners_from`, and from there to
/// the end) against a neighbour already oriented (the pillow hexes `pillows` are, by
/// construction): a face two hexes share runs in opposite directions in the two. Edge hexes meet
/// pillow hexes, corner hexes meet edge hexes. A hex with no such neighbour is oriented by its
/// shape in the direction of the copies.
fn orient_new_hexes(hexes: &mut [[u32; 8]], pillows: std::ops::Range<usize>, corners_from: usize, c: &Copies) {
    let mut faces: HashMap<[u32; 4], [u32; 4]> = HashMap::new();
    let key = |f: [u32; 4]| {
        let mut k = f;
        k.sort_unstable();
        k
    };
    let add_faces = |faces: &mut HashMap<[u32; 4], [u32; 4]>, h: &[u32; 8]| {
        for f in HEX_FACES {
            let q = f.map(|c| h[c]);
            faces.insert(key(q), q);
        }
    };
    let same_direction = |a: [u32; 4], b: [u32; 4]| {
        let k = b.iter().position(|&x| x == a[0]).unwrap();
        b[(k + 1) % 4] == a[1]
    };
    let pos = |n: u32| c.nodes[n as usize] + c.pseudo.get(&n).copied().unwrap_or(DVec3::ZERO);
    let flip = |h: &mut [u32; 8]| *h = [h[0], h[3], h[2], h[1], h[4], h[7], h[6], h[5]];
    for h in &hexes[pillows.clone()] {
        add_faces(&mut faces, h);
    }
    let (edge_range, corner_range) = (pillows.end..corners_from, corners_from..hexes.len());
    for range in [edge_range, corner_range] {
        for h in hexes[range.clone()].iter_mut() {
            let shared = HEX_FACES.iter().map(|f| f.map(|c| h[c])).find_map(|q| faces.get(&key(q)).map(|o| (q, *o)));
            match shared {
                Some((mine, theirs)) => {
                    if same_direction(mine, theirs) {
                        flip(h);
                    }
                }
                None => {
                    let p = h.map(pos);
                    let e1 = p[1] + p[2] + p[5] + p[6] - p[0] - p[3] - p[4] - p[7];
                    let e2 = p[2] + p[3] + p[6] + p[7] - p[0] - p[1] - p[4] - p[5];
                    let e3 = p[4] + p[5] + p[6] + p[7] - p[0] - p[1] - p[2] - p[3];
                    if e1.dot(e2.cross(e3)) < 0.0 {
                        flip(h);
                    }
                }
            }
        }
        for h in &hexes[range] {
            add_faces(&mut faces, h);
        }
    }
}

/// Copy each boundary node of `nodes`: one copy where none of its edges is split; on a split
/// chain a copy per side (sector of its fan between split edges) and one on the curve; at a split
/// corner three side copies, three curve copies, a corner copy and the corner hex.
fn copy_nodes(
    mut nodes: Vec<DVec3>,
    fans: &Fans,
    split: &HashSet<(u32, u32)>,
    a: &Assignment,
    features: &FeatureModel,
) -> Copies {
    let quad_patch = &a.quad_patch;
    let curve_pairs: HashSet<[u32; 2]> = features.sharp.iter().map(|e| e.patches).collect();
    let nodes_sorted = fans.nodes();
    let next_nb = |q: u32, v: u32| fans.next_nb(q, v);
    let quads = fans.quads;
    let mut roles = vec![Role::Free; nodes.len()];
    let add = |nodes: &mut Vec<DVec3>, roles: &mut Vec<Role>, at: DVec3, role: Role| -> u32 {
        nodes.push(at);
        roles.push(role);
        (nodes.len() - 1) as u32
    };
    // The distinct patches of quads `qs`, sorted.
    let patches_of = |qs: &[u32]| {
        let mut ps: Vec<u32> = qs.iter().map(|&q| quad_patch[q as usize]).collect();
        ps.sort_unstable();
        ps.dedup();
        ps
    };
    // The role of a copy serving `qs` around `v`: on their patch if they have one; on the curve
    // between their two patches if `v` lies on a chain; anywhere on the surface otherwise.
    let role_of = |qs: &[u32], v: u32| {
        let ps = patches_of(qs);
        match ps[..] {
            [p] => Role::Patch(p),
            [p, q] if curve_pairs.contains(&[p, q]) && a.node_curve.contains_key(&v) => Role::Curve([p, q]),
            _ => Role::Surface,
        }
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
    let mut later_on_curve = Vec::new();
    for &v in &nodes_sorted {
        let f = fans.fan(v);
        let p = nodes[v as usize];
        let cuts: Vec<usize> = (0..f.len()).filter(|&i| is_split(split, v, next_nb(f[i], v))).collect();
        if cuts.is_empty() {
            let role = match a.corner_node.get(&v) {
                Some(&at) => Role::Corner(at),
                None => role_of(&f, v),
            };
            let c = add(&mut nodes, &mut roles, p, role);
            let n: DVec3 = f.iter().map(|&q| quad_normal(q, &nodes)).sum();
            pseudo.insert(c, n.normalize_or_zero());
            for &q in &f {
                copy_for.insert((v, q), c);
            }
            anchors.push((v, Anchor::Single { copy: c }));
            continue;
        }
        let sectors = sectors(&f, &cuts);
        // The split edge at cut position i runs from v to next_nb(f[i]); it lies between the
        // sector ending at f[i] and the one starting at f[i+1].
        let pair_of = |i: usize| {
            let (x, y) = (quad_patch[f[i] as usize], quad_patch[f[(i + 1) % f.len()] as usize]);
            [x.min(y), x.max(y)]
        };
        let cut_pairs: Vec<[u32; 2]> = cuts.iter().map(|&i| pair_of(i)).collect();
        let mut side_copies = Vec::new();
        let mut side_dirs = Vec::new();
        for run in &sectors {
            let n: DVec3 = run.iter().map(|&q| quad_normal(q, &nodes)).sum::<DVec3>().normalize_or_zero();
            // A side copy stays off the curves split here (the curve copy is on them); where the
            // assignment left quads of both sides in one sector, it takes the sector's main patch.
            let role = match role_of(run, v) {
                Role::Curve(pair) if !a.corner_node.contains_key(&v) || cut_pairs.contains(&pair) => {
                    let mut count: BTreeMap<u32, usize> = BTreeMap::new();
                    run.iter().for_each(|&q| *count.entry(quad_patch[q as usize]).or_default() += 1);
                    Role::Patch(*count.iter().max_by_key(|(p, k)| (**k, std::cmp::Reverse(**p))).unwrap().0)
                }
                r => r,
            };
            let c = add(&mut nodes, &mut roles, p, role);
            // The side copy at a corner between a re-entrant curve's two patches belongs on that
            // curve, once the mesh around it is sound.
            if role == Role::Surface && a.corner_node.contains_key(&v) {
                if let [x, y] = patches_of(run)[..] {
                    if curve_pairs.contains(&[x, y]) && !cut_pairs.contains(&[x, y]) {
                        later_on_curve.push((c, [x, y]));
                    }
                }
            }
            pseudo.insert(c, n);
            for &q in run {
                copy_for.insert((v, q), c);
            }
            side_copies.push(c);
            side_dirs.push(n);
        }
        if cuts.len() == 2 {
            let dir = (side_dirs[0] + side_dirs[1]).normalize_or_zero();
            let role = match a.corner_node.get(&v) {
                Some(&at) => Role::Corner(at),
                None => Role::Curve(pair_of(cuts[0])),
            };
            let c = add(&mut nodes, &mut roles, p, role);
            pseudo.insert(c, dir * 1.5);
            for &i in &cuts {
                curve_copy.insert((v, next_nb(f[i], v)), c);
            }
            anchors.push((v, Anchor::Edge { curve: c, sides: side_copies }));
        } else {
            // A corner: three sectors, three curve copies, one corner copy.
            let at = a.corner_node[&v];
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
    Copies { nodes, roles, copy_for, curve_copy, pseudo, anchors, corner_hexes, later_on_curve }
}
