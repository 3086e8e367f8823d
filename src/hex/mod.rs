//! Hex meshes and the stages that make and shape them.
pub mod boundary;
pub mod capture;
pub mod fit;
pub mod mesh;
pub mod project;
pub mod refine;
pub mod sculpt;
pub mod smooth;

pub use mesh::{meet_properly, HexMesh, MeshDefect, CELL_CORNERS, HEX_EDGES, HEX_FACES};

/// The frame's axes, both ways: the directions node-by-node searches step along (surface nodes'
/// steps are projected back by role after).
pub const AXIS_DIRECTIONS: [glam::DVec3; 6] =
    [glam::DVec3::X, glam::DVec3::NEG_X, glam::DVec3::Y, glam::DVec3::NEG_Y, glam::DVec3::Z, glam::DVec3::NEG_Z];

/// Split `nodes` (sorted) into classes of which no two members are related by `sharing` (the nodes
/// each shares an element with): greedy, in order, so the classes depend on nothing but the order.
pub fn colour_classes<I: IntoIterator<Item = u32>>(
    nodes: &[usize],
    n_nodes: usize,
    sharing: impl Fn(usize) -> I,
) -> Vec<Vec<usize>> {
    let mut colour = vec![u8::MAX; n_nodes];
    let mut classes: Vec<Vec<usize>> = Vec::new();
    for &n in nodes {
        let mut used = 0u128;
        for m in sharing(n) {
            let c = colour[m as usize];
            if c != u8::MAX {
                used |= 1 << c;
            }
        }
        let c = (!used).trailing_zeros() as usize;
        assert!(c < 128, "a node shares elements with nodes of 128 colours");
        colour[n] = c as u8;
        if c == classes.len() {
            classes.push(Vec::new());
        }
        classes[c].push(n);
    }
    classes
}

/// Each of `n_nodes` nodes' index in `nodes`, or `u32::MAX` for a node not in it.
pub(crate) fn slots(nodes: &[usize], n_nodes: usize) -> Vec<u32> {
    let mut slot = vec![u32::MAX; n_nodes];
    nodes.iter().enumerate().for_each(|(i, &n)| slot[n] = i as u32);
    slot
}
