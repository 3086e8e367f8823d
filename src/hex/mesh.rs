//! The hex mesh and its topology.
//!
//! Corner order is VTK's (the same as Exodus HEX8, Gmsh and Abaqus C3D8), written down once:
//!
//! ```text
//!        7-----------6          nodes 0-3: the bottom face, counter-clockwise seen from the
//!       /|          /|          top (its right-hand normal points into the hex);
//!      / |         / |          nodes 4-7: the top face, node 4 above node 0, ...
//!     4-----------5  |
//!     |  3--------|--2          in a cube with node 0 at the origin:
//!     | /         | /           1 = +x, 3 = +y, 4 = +z
//!     |/          |/
//!     0-----------1
//! ```
use glam::DVec3;
use rayon::prelude::*;

/// The grid offsets `(dx, dy, dz)` of the eight corners of a cell, in the corner order above: the
/// hex of the cell whose lowest corner is grid node `(i, j, k)` has corner `c` at
/// `(i, j, k) + CELL_CORNERS[c]`.
pub const CELL_CORNERS: [(usize, usize, usize); 8] =
    [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)];

/// The six faces, each ordered so that its right-hand normal points out of a positive hex.
pub const HEX_FACES: [[usize; 4]; 6] =
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]];

/// The twelve edges.
pub const HEX_EDGES: [[usize; 2]; 12] =
    [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6], [3, 7]];

/// An `n` x `n` x `n` block of unit cubes, hex `(i, j, k)` at `i + n (j + n k)`, nodes in grid
/// order (x fastest), for tests.
#[cfg(test)]
pub(crate) fn unit_block(n: usize) -> HexMesh {
    let id = |i: usize, j: usize, k: usize| (i + (n + 1) * (j + (n + 1) * k)) as u32;
    let mut nodes = Vec::new();
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                nodes.push(DVec3::new(i as f64, j as f64, k as f64));
            }
        }
    }
    let mut hexes = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                hexes.push(CELL_CORNERS.map(|(a, b, c)| id(i + a, j + b, k + c)));
            }
        }
    }
    HexMesh { nodes, hexes }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct HexMesh {
    pub nodes: Vec<DVec3>,
    pub hexes: Vec<[u32; 8]>,
}

/// What [`HexMesh::validate`] found wrong, with the first place.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshDefect {
    #[error("hex {hex} refers to node {node}, but there are {nodes} nodes")]
    NodeOutOfRange { hex: usize, node: u32, nodes: usize },
    #[error("hex {hex} repeats node {node}")]
    RepeatedNode { hex: usize, node: u32 },
    #[error("face {face:?} is shared by {count} hexes")]
    OvershardFace { face: [u32; 4], count: usize },
    #[error("face {face:?} is shared by two hexes with the same orientation")]
    FaceOrientation { face: [u32; 4] },
    #[error(
        "boundary edge ({0}, {1}) is not matched by exactly one opposite boundary edge (open or non-manifold boundary)"
    )]
    BoundaryEdge(u32, u32),
    #[error("boundary is non-manifold at node {0} (its boundary faces form {1} fans)")]
    NonManifoldVertex(u32, usize),
    #[error("hexes {0} and {1} share nodes that are not one node, edge or face of both")]
    BadIntersection(usize, usize),
}

/// Do two hexes meet properly: in nothing, one node, one edge of both or one face of both? Two
/// hexes that share three nodes, or two nodes that are not an edge, fold onto each other (a
/// doublet or a knife), even where every face is matched.
pub fn meet_properly(a: &[u32; 8], b: &[u32; 8]) -> bool {
    let shared = |corners: &[usize], hex: &[u32; 8], other: &[u32; 8]| corners.iter().all(|&c| other.contains(&hex[c]));
    match a.iter().filter(|n| b.contains(n)).count() {
        0 | 1 => true,
        2 => HEX_EDGES.iter().any(|e| shared(e, a, b)) && HEX_EDGES.iter().any(|e| shared(e, b, a)),
        4 => HEX_FACES.iter().any(|f| shared(f, a, b)) && HEX_FACES.iter().any(|f| shared(f, b, a)),
        _ => false,
    }
}

impl HexMesh {
    pub fn face_nodes(&self, hex: usize, face: usize) -> [u32; 4] {
        HEX_FACES[face].map(|c| self.hexes[hex][c])
    }

    /// The other hexes that hold all four nodes of face `face` of hex `hex` (at most one in a
    /// conformal mesh), found through the node-to-hex incidence of the face's first node.
    pub(crate) fn face_partners<'a>(
        &'a self,
        inc: &'a (Vec<u32>, Vec<u32>),
        hex: usize,
        face: usize,
    ) -> impl Iterator<Item = u32> + 'a {
        let q = self.face_nodes(hex, face);
        let (off, list) = inc;
        list[off[q[0] as usize] as usize..off[q[0] as usize + 1] as usize]
            .iter()
            .copied()
            .filter(move |&g| g as usize != hex && q[1..].iter().all(|n| self.hexes[g as usize].contains(n)))
    }

    /// Boundary faces as `(hex, local face)`, in hex order.
    pub fn boundary_faces(&self) -> Vec<(u32, u8)> {
        let inc = self.node_hexes();
        (0..self.hexes.len())
            .into_par_iter()
            .flat_map_iter(|h| {
                let inc = &inc;
                (0..6)
                    .filter(move |&f| self.face_partners(inc, h, f).next().is_none())
                    .map(move |f| (h as u32, f as u8))
            })
            .collect()
    }

    /// Outward boundary quads, in hex order.
    pub fn boundary_quads(&self) -> Vec<[u32; 4]> {
        self.boundary_faces().into_iter().map(|(h, f)| self.face_nodes(h as usize, f as usize)).collect()
    }

    /// Incident hexes of every node, as CSR (`offsets`, `hexes`), in hex order.
    pub fn node_hexes(&self) -> (Vec<u32>, Vec<u32>) {
        let mut count = vec![0u32; self.nodes.len() + 1];
        for h in &self.hexes {
            for &n in h {
                count[n as usize + 1] += 1;
            }
        }
        for i in 0..self.nodes.len() {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut list = vec![0u32; *count.last().unwrap() as usize];
        for (hi, h) in self.hexes.iter().enumerate() {
            for &n in h {
                list[fill[n as usize] as usize] = hi as u32;
                fill[n as usize] += 1;
            }
        }
        (count, list)
    }

    /// Edge neighbours of every node, as CSR, sorted and without repeats, from the node-to-hex
    /// incidence (`node_hexes`): no array of all edges is ever built.
    pub fn node_neighbours(&self, hex_off: &[u32], hex_list: &[u32]) -> (Vec<u32>, Vec<u32>) {
        let lists: Vec<Vec<u32>> = (0..self.nodes.len())
            .into_par_iter()
            .map(|n| {
                let mut nb = Vec::with_capacity(8);
                for &h in &hex_list[hex_off[n] as usize..hex_off[n + 1] as usize] {
                    let hex = &self.hexes[h as usize];
                    for e in HEX_EDGES {
                        if hex[e[0]] as usize == n {
                            nb.push(hex[e[1]]);
                        } else if hex[e[1]] as usize == n {
                            nb.push(hex[e[0]]);
                        }
                    }
                }
                nb.sort_unstable();
                nb.dedup();
                nb
            })
            .collect();
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        offsets.push(0u32);
        for l in &lists {
            offsets.push(offsets.last().unwrap() + l.len() as u32);
        }
        (offsets, lists.into_iter().flatten().collect())
    }

    /// Topological checks: node ids in range and distinct in each hex; every face in at most two
    /// hexes, with opposite orientations when in two (conformal and consistently oriented); every
    /// boundary edge matched by exactly one opposite boundary edge (closed, manifold along edges);
    /// the boundary faces around each boundary node form a single fan (manifold at vertices); any
    /// two hexes meet in nothing, a node, an edge or a face ([`meet_properly`]).
    /// Inverted hexes are not a topological defect: the quality stage counts them.
    pub fn validate(&self) -> Result<(), MeshDefect> {
        for (h, hex) in self.hexes.iter().enumerate() {
            for (a, &n) in hex.iter().enumerate() {
                if n as usize >= self.nodes.len() {
                    return Err(MeshDefect::NodeOutOfRange { hex: h, node: n, nodes: self.nodes.len() });
                }
                if hex[..a].contains(&n) {
                    return Err(MeshDefect::RepeatedNode { hex: h, node: n });
                }
            }
        }
        let inc = self.node_hexes();
        let mut boundary = Vec::new();
        for h in 0..self.hexes.len() {
            for f in 0..6 {
                let partners: Vec<u32> = self.face_partners(&inc, h, f).collect();
                let a = self.face_nodes(h, f);
                match partners.as_slice() {
                    [] => boundary.push(a),
                    &[g] => {
                        let Some(gf) = (0..6).find(|&gf| {
                            let mut x = self.face_nodes(g as usize, gf);
                            let mut y = a;
                            x.sort_unstable();
                            y.sort_unstable();
                            x == y
                        }) else {
                            // Four nodes of a face of h in g, but not as one of g's faces.
                            let mut face = a;
                            face.sort_unstable();
                            return Err(MeshDefect::OvershardFace { face, count: 2 });
                        };
                        let b = self.face_nodes(g as usize, gf);
                        let rb = [b[3], b[2], b[1], b[0]];
                        if !(0..4).any(|r| (0..4).all(|i| a[i] == rb[(i + r) % 4])) {
                            let mut face = a;
                            face.sort_unstable();
                            return Err(MeshDefect::FaceOrientation { face });
                        }
                    }
                    more => {
                        let mut face = a;
                        face.sort_unstable();
                        return Err(MeshDefect::OvershardFace { face, count: more.len() + 1 });
                    }
                }
            }
        }
        // Directed boundary edges: each (u, v) once, and its reverse once.
        let mut directed: Vec<(u32, u32)> =
            boundary.iter().flat_map(|q| (0..4).map(move |i| (q[i], q[(i + 1) % 4]))).collect();
        directed.sort_unstable();
        for w in directed.windows(2) {
            if w[0] == w[1] {
                return Err(MeshDefect::BoundaryEdge(w[0].0, w[0].1));
            }
        }
        for &(u, v) in &directed {
            if directed.binary_search(&(v, u)).is_err() {
                return Err(MeshDefect::BoundaryEdge(u, v));
            }
        }
        // Fans: around node v each boundary quad maps its next neighbour to its previous one;
        // that map must be a single cycle.
        let mut wedges: Vec<(u32, u32, u32)> =
            boundary.iter().flat_map(|q| (0..4).map(move |i| (q[i], q[(i + 1) % 4], q[(i + 3) % 4]))).collect();
        wedges.sort_unstable();
        for g in wedges.chunk_by(|a, b| a.0 == b.0) {
            let mut seen = vec![false; g.len()];
            let mut fans = 0;
            for s in 0..g.len() {
                if seen[s] {
                    continue;
                }
                fans += 1;
                let mut cur = s;
                while !seen[cur] {
                    seen[cur] = true;
                    let next = g[cur].2;
                    match g.binary_search_by(|w| (w.1).cmp(&next)) {
                        Ok(i) => cur = i,
                        Err(_) => return Err(MeshDefect::BoundaryEdge(g[cur].0, next)),
                    }
                }
            }
            if fans != 1 {
                return Err(MeshDefect::NonManifoldVertex(g[0].0, fans));
            }
        }
        let bad = (0..self.hexes.len()).into_par_iter().find_first(|&h| {
            self.hexes[h].iter().any(|&n| {
                inc.1[inc.0[n as usize] as usize..inc.0[n as usize + 1] as usize]
                    .iter()
                    .any(|&g| g as usize > h && !meet_properly(&self.hexes[h], &self.hexes[g as usize]))
            })
        });
        if let Some(h) = bad {
            let g = self.hexes[h]
                .iter()
                .flat_map(|&n| inc.1[inc.0[n as usize] as usize..inc.0[n as usize + 1] as usize].iter())
                .find(|&&g| g as usize > h && !meet_properly(&self.hexes[h], &self.hexes[g as usize]))
                .unwrap();
            return Err(MeshDefect::BadIntersection(h, *g as usize));
        }
        Ok(())
    }

    /// Connected regions (hexes linked through shared nodes): the region of every hex, numbered
    /// by their first hex, and how many there are. One region per body of the solid, unless bodies
    /// closer than a cell were fused.
    pub fn regions(&self) -> (Vec<u32>, usize) {
        let mut parent: Vec<u32> = (0..self.nodes.len() as u32).collect();
        fn find(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        for h in &self.hexes {
            for &n in &h[1..] {
                let (a, b) = (find(&mut parent, h[0]), find(&mut parent, n));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
        let mut id = vec![u32::MAX; self.nodes.len()];
        let mut count = 0u32;
        let region = self
            .hexes
            .iter()
            .map(|h| {
                let r = find(&mut parent, h[0]) as usize;
                if id[r] == u32::MAX {
                    id[r] = count;
                    count += 1;
                }
                id[r]
            })
            .collect();
        (region, count as usize)
    }

    /// Enclosed volume from the boundary (each quad split into four triangles at its centroid,
    /// the same on both sides of every interior face, so inverted hexes count negatively).
    pub fn volume(&self) -> f64 {
        // Relative to a node, not the origin, so that a small part far away keeps its digits.
        let o = self.nodes.first().copied().unwrap_or(DVec3::ZERO);
        self.boundary_quads()
            .iter()
            .map(|q| {
                let p = q.map(|n| self.nodes[n as usize] - o);
                let c = (p[0] + p[1] + p[2] + p[3]) * 0.25;
                (0..4).map(|i| c.dot(p[i].cross(p[(i + 1) % 4]))).sum::<f64>() / 6.0
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub fn unit_hex() -> HexMesh {
        let nodes = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
            .map(|(x, y, z)| DVec3::new(x as f64, y as f64, z as f64))
            .to_vec();
        HexMesh { nodes, hexes: vec![[0, 1, 2, 3, 4, 5, 6, 7]] }
    }

    #[test]
    fn face_table_is_outward_and_covers_edges_twice() {
        let m = unit_hex();
        let c = DVec3::splat(0.5);
        for f in 0..6 {
            let p = m.face_nodes(0, f).map(|n| m.nodes[n as usize]);
            let n = (p[1] - p[0]).cross(p[3] - p[0]);
            assert!(n.dot(p[0] - c) > 0.0, "face {f} is not outward");
        }
        for e in HEX_EDGES {
            let uses = HEX_FACES
                .iter()
                .filter(|f| {
                    (0..4).any(|i| (f[i] == e[0] && f[(i + 1) % 4] == e[1]) || (f[i] == e[1] && f[(i + 1) % 4] == e[0]))
                })
                .count();
            assert_eq!(uses, 2);
        }
    }

    #[test]
    fn validate_finds_defects() {
        let m = unit_hex();
        assert_eq!(m.validate(), Ok(()));
        assert!((m.volume() - 1.0).abs() < 1e-12);
        let mut bad = m.clone();
        bad.hexes[0][3] = 0;
        assert!(matches!(bad.validate(), Err(MeshDefect::RepeatedNode { .. })));
        let mut bad = m.clone();
        bad.hexes[0][7] = 9;
        assert!(matches!(bad.validate(), Err(MeshDefect::NodeOutOfRange { .. })));
        // Two hexes on top of each other share all six faces the same way round.
        let mut bad = m.clone();
        bad.hexes.push(bad.hexes[0]);
        assert!(matches!(bad.validate(), Err(MeshDefect::FaceOrientation { .. })));
        // Two cubes sharing only an edge: non-manifold boundary.
        let mut two = m.clone();
        let off: Vec<DVec3> = m.nodes.iter().map(|p| *p + DVec3::new(1.0, 1.0, 0.0)).collect();
        // Reuse the shared edge nodes (1,1,0) = node 2 and (1,1,1) = node 6.
        let mut ids = [0u32; 8];
        for (i, p) in off.iter().enumerate() {
            ids[i] = match m.nodes.iter().position(|q| q == p) {
                Some(j) => j as u32,
                None => {
                    two.nodes.push(*p);
                    (two.nodes.len() - 1) as u32
                }
            };
        }
        two.hexes.push(ids);
        assert!(two.validate().is_err());
    }

    #[test]
    fn validate_takes_hexes_sharing_a_face_either_way_round_and_names_each_defect() {
        // A second cube on top of the first, its bottom the first's top (nodes 4-7).
        let mut m = unit_hex();
        m.nodes.extend(
            [(0.0, 0.0, 2.0), (1.0, 0.0, 2.0), (1.0, 1.0, 2.0), (0.0, 1.0, 2.0)].map(|(x, y, z)| DVec3::new(x, y, z)),
        );
        let stacked = |hex: [u32; 8]| HexMesh { nodes: m.nodes.clone(), hexes: vec![m.hexes[0], hex] };
        // The same hex with its corners named from each of the four corners of its bottom.
        for r in 0..4 {
            let b: [u32; 8] = std::array::from_fn(|i| if i < 4 { 4 + (i + r) % 4 } else { 8 + (i + r) % 4 } as u32);
            assert_eq!(stacked(b).validate(), Ok(()), "turned by {r}");
        }
        // Mirrored: the shared face the same way round in both hexes.
        let mirrored = stacked([4, 7, 6, 5, 8, 11, 10, 9]);
        assert!(matches!(mirrored.validate(), Err(MeshDefect::FaceOrientation { .. })));
        // A third hex on the same face: three hexes there.
        let mut three = stacked([4, 5, 6, 7, 8, 9, 10, 11]);
        three.nodes.extend(
            [(0.0, 0.0, 3.0), (1.0, 0.0, 3.0), (1.0, 1.0, 3.0), (0.0, 1.0, 3.0)].map(|(x, y, z)| DVec3::new(x, y, z)),
        );
        three.hexes.push([4, 5, 6, 7, 12, 13, 14, 15]);
        assert!(matches!(three.validate(), Err(MeshDefect::OvershardFace { count: 3, .. })), "{:?}", three.validate());
    }

    #[test]
    fn hexes_meet_in_a_node_edge_or_face_only() {
        let a = [0, 1, 2, 3, 4, 5, 6, 7];
        let far = [10, 11, 12, 13, 14, 15, 16, 17];
        assert!(meet_properly(&a, &far));
        assert!(meet_properly(&a, &[6, 11, 12, 13, 14, 15, 16, 17]));
        // The edge 1-2, and the face 1-2-6-5, of both.
        assert!(meet_properly(&a, &[1, 11, 12, 2, 14, 15, 16, 17]));
        assert!(meet_properly(&a, &[1, 11, 12, 2, 5, 15, 16, 6]));
        // A diagonal of a face; three nodes of a face (a doublet); the same hex twice.
        assert!(!meet_properly(&a, &[0, 11, 12, 13, 14, 15, 6, 17]));
        // An edge of one that is a diagonal of the other; a face of one that is not of the other.
        assert!(!meet_properly(&a, &[1, 11, 2, 13, 14, 15, 16, 17]));
        assert!(!meet_properly(&[1, 11, 2, 13, 14, 15, 16, 17], &a));
        assert!(!meet_properly(&a, &[1, 2, 12, 13, 14, 15, 6, 5]));
        assert!(!meet_properly(&[1, 2, 12, 13, 14, 15, 6, 5], &a));
        assert!(!meet_properly(&a, &[0, 1, 2, 13, 14, 15, 16, 17]));
        assert!(!meet_properly(&a, &a));
    }
}
