//! What the sweeps stand on: the mesh's node-to-hex and node-to-node incidence, the boundary
//! quads that surface moves may not fold, and the colouring that lets a sweep move a class of
//! nodes in parallel with the result of a sequential sweep.
use crate::hex::fit::{patch_normal, quad_from, sines_moved_by_first, Fitted, QuadIncidence};
use crate::hex::project::{Projector, Role};
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// The order in which the greedy colouring takes the nodes, and so the classes the sweeps visit
/// them in. Two orders give two valid sweeps and two meshes that differ where smoothing is
/// sensitive: a fold of thin hexes that one leaves flat, the other can open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepOrder {
    Forward,
    Reverse,
    /// By a fixed pseudo-random key per node id, from this seed.
    Shuffled(u64),
}

pub(crate) struct Topology {
    hex_off: Vec<u32>,
    hex_list: Vec<u32>,
    nb_off: Vec<u32>,
    nb_list: Vec<u32>,
    order: SweepOrder,
    /// The nodes smoothing may move; the others stay where they are, with their roles.
    pub(crate) movable: Vec<bool>,
}

impl Topology {
    pub(crate) fn of(f: &Fitted, order: SweepOrder, movable: Vec<bool>) -> Topology {
        let (hex_off, hex_list) = f.mesh.node_hexes();
        let (nb_off, nb_list) = f.mesh.node_neighbours(&hex_off, &hex_list);
        Topology { hex_off, hex_list, nb_off, nb_list, order, movable }
    }
    pub(crate) fn hexes(&self, n: usize) -> &[u32] {
        &self.hex_list[self.hex_off[n] as usize..self.hex_off[n + 1] as usize]
    }
    pub(crate) fn neighbours(&self, n: usize) -> &[u32] {
        &self.nb_list[self.nb_off[n] as usize..self.nb_off[n + 1] as usize]
    }
}

/// The boundary quads, for keeping the surface mesh from folding: a move of a surface node may
/// not bring a corner of its boundary quads below [`tolerance::Smooth::skin_floor_sine`] (sine of the
/// corner's angle about the surface normal under the quad), unless it was lower already and rises.
/// Scaled Jacobians alone let a move fold a boundary quad when the hex under it shears along:
/// the hex's worst corner gains while the quad turns into a triangle, and nothing later can make
/// a sound pillow hex on it.
pub(crate) struct Skin {
    /// Outward boundary quads and, for each, the other four nodes of its hex.
    quads: Vec<([u32; 4], [u32; 4])>,
    incidence: QuadIncidence,
}

impl Skin {
    pub(crate) fn of(f: &Fitted) -> Skin {
        let quads: Vec<([u32; 4], [u32; 4])> = f
            .mesh
            .boundary_faces()
            .into_iter()
            .map(|(h, face)| {
                let q = f.mesh.face_nodes(h as usize, face as usize);
                let hex = f.mesh.hexes[h as usize];
                let mut inner = [0u32; 4];
                let mut k = 0;
                for m in hex {
                    if !q.contains(&m) && k < 4 {
                        inner[k] = m;
                        k += 1;
                    }
                }
                (q, inner)
            })
            // A quad with opposite corners on curves lies across a sharp edge, folded along the
            // diagonal between them: its corners' sines say nothing of whether it folds over.
            .filter(|(q, _)| {
                let sharp = |k: usize| matches!(f.roles[q[k] as usize], Role::Curve(_) | Role::Corner(_));
                !((sharp(0) && sharp(2) && !(sharp(1) && sharp(3)))
                    || (sharp(1) && sharp(3) && !(sharp(0) && sharp(2))))
            })
            .collect();
        let incidence = QuadIncidence::of(quads.iter().map(|(q, _)| q), f.mesh.nodes.len());
        Skin { quads, incidence }
    }

    /// Smallest sine of the corners of node `n`'s boundary quads that its position changes (its
    /// own and its two neighbours'), with `n` at `p`.
    pub(crate) fn worst(&self, f: &Fitted, projector: &Projector, n: usize, p: DVec3) -> f64 {
        let mut worst = f64::INFINITY;
        for &(_, qi, i) in self.incidence.of_node(n) {
            let (q, inner) = &self.quads[qi as usize];
            let pts = quad_from(q, i, n, p, &f.mesh.nodes);
            // The surface's normal at the quad's patch nodes; the way out of its hex without any.
            let out = patch_normal(q, &f.roles, &f.on_triangle, projector);
            let out = if out != DVec3::ZERO {
                out
            } else {
                let centre = pts.iter().sum::<DVec3>() * 0.25;
                let below = inner.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() * 0.25;
                (centre - below).normalize_or_zero()
            };
            worst = sines_moved_by_first(&pts, out).into_iter().fold(worst, f64::min);
        }
        worst
    }

    /// May node `n` move to `p`, its quads' worst corner being `now` where it is?
    pub(crate) fn allows(&self, now: f64, f: &Fitted, projector: &Projector, n: usize, p: DVec3) -> bool {
        self.worst(f, projector, n, p) >= now.min(tolerance::SMOOTH.skin_floor_sine)
    }

    /// May node `n` move from where it is to `p`?
    pub(super) fn holds(&self, f: &Fitted, projector: &Projector, n: usize, p: DVec3) -> bool {
        self.allows(self.worst(f, projector, n, f.mesh.nodes[n]), f, projector, n, p)
    }
}

/// The length the optimiser's steps are fractions of: the node's shortest edge, or its mean edge
/// when the shortest has collapsed (the steps would vanish exactly where a node most needs to move).
pub(crate) fn shortest_edge(f: &Fitted, topo: &Topology, n: usize) -> f64 {
    shortest_edge_but(f, topo, n, None)
}

/// [`shortest_edge`] of node `n` leaving out its edge to `skip`.
pub(crate) fn shortest_edge_but(f: &Fitted, topo: &Topology, n: usize, skip: Option<usize>) -> f64 {
    let p = f.mesh.nodes[n];
    let lengths: Vec<f64> = topo
        .neighbours(n)
        .iter()
        .filter(|&&m| Some(m as usize) != skip)
        .map(|&m| (f.mesh.nodes[m as usize] - p).length())
        .collect();
    let shortest = lengths.iter().copied().fold(f64::INFINITY, f64::min);
    if shortest > tolerance::SMOOTH.min_edge_rel_h * f.h {
        return shortest;
    }
    lengths.iter().sum::<f64>() / lengths.len().max(1) as f64
}

/// Split `nodes` (sorted) into classes of which no two members share a hex: greedy, in the
/// topology's [`SweepOrder`]; each class sorted.
pub(crate) fn colour_classes(nodes: &[usize], f: &Fitted, topo: &Topology) -> Vec<Vec<usize>> {
    let sharing = |n: usize| topo.hexes(n).iter().flat_map(|&h| f.mesh.hexes[h as usize]);
    let ordered: std::borrow::Cow<[usize]> = match topo.order {
        SweepOrder::Forward => nodes.into(),
        SweepOrder::Reverse => nodes.iter().rev().copied().collect(),
        SweepOrder::Shuffled(seed) => {
            let (mut ordered, salt) = (nodes.to_vec(), mix(seed));
            ordered.sort_by_key(|&n| (mix(n as u64 ^ salt), n));
            ordered.into()
        }
    };
    let mut classes = crate::hex::colour_classes(&ordered, f.mesh.nodes.len(), sharing);
    classes.iter_mut().for_each(|c| c.sort_unstable());
    classes
}

/// SplitMix64's finaliser: a well-spread 64-bit key for each 64-bit value.
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Move each node of each class (in parallel within a class) to what `propose` says, if anything.
/// Returns how many nodes moved.
pub(crate) fn sweep_classes<F>(f: &mut Fitted, classes: &[Vec<usize>], propose: F) -> usize
where
    F: Fn(&Fitted, usize) -> Option<(DVec3, u32)> + Sync,
{
    let mut moved = 0;
    for class in classes {
        let moves: Vec<(usize, (DVec3, u32))> =
            class.par_iter().filter_map(|&n| propose(f, n).map(|m| (n, m))).collect();
        moved += moves.len();
        for (n, (p, t)) in moves {
            f.mesh.nodes[n] = p;
            if f.on_triangle[n] != u32::MAX {
                f.on_triangle[n] = t;
            }
        }
    }
    moved
}
