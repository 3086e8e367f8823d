//! Pillowing: one layer of hexes between the sculpted boundary and the surface.
//!
//! Every boundary node gets a copy; every boundary quad `(a, b, c, d)` (outward) becomes the
//! bottom of a new hex `(a, b, c, d, a', b', c', d')` whose top is the quad of copies. The old
//! boundary is now interior, the copies form the new boundary, and every hex of the new layer
//! meets the boundary with exactly one face. Conformal and closed by construction: the new
//! boundary is a copy of the old one, and each old boundary face is now shared by its hex and
//! its pillow hex.
use crate::hex::HexMesh;

pub struct Pillowed {
    pub mesh: HexMesh,
    /// For each node of the new boundary layer (indices `first_copy..`), the node it copies.
    pub copy_of: Vec<u32>,
    pub first_copy: usize,
}

pub fn pillow(mesh: HexMesh) -> Pillowed {
    let quads = mesh.boundary_quads();
    let n = mesh.nodes.len();
    let mut copy = vec![u32::MAX; n];
    let mut copy_of = Vec::new();
    let HexMesh { mut nodes, mut hexes } = mesh;
    // Copies numbered in order of first use by the (hex-ordered) boundary quads.
    for q in &quads {
        for &v in q {
            if copy[v as usize] == u32::MAX {
                copy[v as usize] = nodes.len() as u32;
                nodes.push(nodes[v as usize]);
                copy_of.push(v);
            }
        }
    }
    hexes.extend(quads.iter().map(|q| {
        [q[0], q[1], q[2], q[3], copy[q[0] as usize], copy[q[1] as usize], copy[q[2] as usize], copy[q[3] as usize]]
    }));
    Pillowed { mesh: HexMesh { nodes, hexes }, copy_of, first_copy: n }
}
