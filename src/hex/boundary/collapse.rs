//! The paper's hex collapsing (section 3), done so that the mesh stays all-hex and conformal with
//! eight distinct nodes in every hex.
//!
//! A *collapsible edge* is a boundary edge with three hexes and two boundary faces around it: a
//! concave step of the sculpted staircase. Collapsible edges link into *chains*: two of them that
//! share a node link when their boundary faces continue each other across it (the strips of
//! boundary faces on the two sides run on), so consecutive edges lie in different hexes. A chain
//! ends at a *free* end point when no other collapsible edge meets its end node, and at an
//! *intersection* end point when others do: *closed* when the end node is the inner corner of a
//! notch (seven hexes around it), *open* otherwise.
//!
//! The collapse template (drawn in ARCHITECTURE.md) zips a chain: along it the two strips of
//! boundary faces are glued together, node by node, the far node of one strip merged with the
//! far node of the other:
//!
//! ```text
//!   before (across the chain)         after
//!        +-----+-----+                    +-----+-----+
//!        |  B  |  A  |                    |  B  |  A  |
//!        +-----n=====a                    +-----n     |
//!        |  C  ‖          the two         |  C   \    |
//!        +-----c          boundary        +-----+-m---+      m = a = c
//!                         faces = and ‖         boundary
//! ```
//!
//! The concave edge becomes an inner edge with three hexes around it, and the two hexes beside it
//! (A and C), which each had two boundary faces at the steps next to the chain, keep one. No
//! hex loses a node, so nothing degenerates. A chain is taken only when the zip is sound, checked
//! on the mesh as it stands: no hex holds both nodes of a merged pair (so a closed end point can
//! never be zipped: the hex under the notch holds both), the two nodes of a pair have no
//! common neighbour besides the chain node between them and the neighbouring pairs (else two
//! edges would become one, with four faces around it), and the hexes that change still meet
//! their neighbours in a node, an edge or a face. Chains are independent: no two zipped chains
//! share a hex or a merged node; where they would, the longer one goes first. A chain with an edge along a
//! sharp CAD curve (its middle within [`tolerance::Boundary::collapse_curve_clearance_rel_h`] of the curve,
//! at less than 45 degrees to it) is left alone: its hexes are the ones that capture the curve.
use crate::fidelity::segment_grid;
use crate::hex::{meet_properly, HexMesh, HEX_EDGES};
use crate::tolerance;
use glam::DVec3;

/// How a chain ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EndPoint {
    /// No other collapsible edge meets the end node.
    Free,
    /// Other collapsible edges meet it, and it is not a notch's inner corner.
    Open,
    /// Other collapsible edges meet it at the inner corner of a notch (seven hexes around it).
    Closed,
}

/// What the collapse found and did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct CollapseStats {
    pub collapsible_edges: usize,
    pub chains: usize,
    /// Chain end points by kind (two per chain).
    pub free_ends: usize,
    pub open_ends: usize,
    pub closed_ends: usize,
    /// Chains left alone: within the clearance of a CAD curve; with a closed end point; sharing
    /// a hex with a longer chain taken before; whose zip would not be sound.
    pub left_near_curve: usize,
    pub left_closed_end: usize,
    pub left_conflict: usize,
    pub left_unsound: usize,
    /// Chains zipped, their edges, and the nodes merged away.
    pub zipped_chains: usize,
    pub zipped_edges: usize,
    pub merged_nodes: usize,
}

/// The collapsed mesh, with the grid node of every node kept (a merged node keeps the grid node
/// of the one it was merged into; `u32::MAX` marks a node that lies on no grid node any more).
pub struct Collapsed {
    pub mesh: HexMesh,
    pub grid_node: Vec<u32>,
    pub stats: CollapseStats,
}

/// One chain: its nodes in order and the pair of far nodes at each (sorted).
#[derive(Debug, Clone)]
struct Chain {
    nodes: Vec<u32>,
    pairs: Vec<[u32; 2]>,
    ends: [EndPoint; 2],
}

/// The far node of `u` in boundary quad `q` (whose edge `(u, v)` is a side): the neighbour of `u`
/// in `q` other than `v`.
fn far(q: &[u32; 4], u: u32, v: u32) -> u32 {
    let i = q.iter().position(|&x| x == u).expect("node of quad");
    let (prev, next) = (q[(i + 3) % 4], q[(i + 1) % 4]);
    if next == v {
        prev
    } else {
        next
    }
}

fn sorted(a: u32, b: u32) -> [u32; 2] {
    [a.min(b), a.max(b)]
}

/// Node-to-hex incidence lists.
fn incidence(mesh: &HexMesh) -> Vec<Vec<u32>> {
    let mut inc = vec![Vec::new(); mesh.nodes.len()];
    for (h, hex) in mesh.hexes.iter().enumerate() {
        for &n in hex {
            inc[n as usize].push(h as u32);
        }
    }
    inc
}

fn common(a: &[u32], b: &[u32]) -> usize {
    a.iter().filter(|x| b.contains(x)).count()
}

/// The collapsible edges of `mesh` and the chains they link into, in a deterministic order.
fn find_chains(mesh: &HexMesh, inc: &[Vec<u32>]) -> (usize, Vec<Chain>) {
    let quads = mesh.boundary_quads();
    let mut edge_quads: Vec<([u32; 2], u32)> = quads
        .iter()
        .enumerate()
        .flat_map(|(i, q)| (0..4).map(move |k| (sorted(q[k], q[(k + 1) % 4]), i as u32)))
        .collect();
    edge_quads.sort_unstable();
    // (edge, pair at its first node, pair at its second node)
    let mut edges: Vec<([u32; 2], [u32; 2], [u32; 2])> = Vec::new();
    for run in edge_quads.chunk_by(|a, b| a.0 == b.0) {
        let [u, v] = run[0].0;
        if run.len() != 2 || common(&inc[u as usize], &inc[v as usize]) != 3 {
            continue;
        }
        let (q1, q2) = (&quads[run[0].1 as usize], &quads[run[1].1 as usize]);
        edges.push(([u, v], sorted(far(q1, u, v), far(q2, u, v)), sorted(far(q1, v, u), far(q2, v, u))));
    }
    // At every node: the collapsible edges there, with their pair at that node.
    let mut at: Vec<(u32, [u32; 2], u32)> = Vec::with_capacity(2 * edges.len());
    for (e, &(ends, pu, pv)) in edges.iter().enumerate() {
        at.push((ends[0], pu, e as u32));
        at.push((ends[1], pv, e as u32));
    }
    at.sort_unstable();
    let degree = |n: u32| {
        let lo = at.partition_point(|x| x.0 < n);
        at[lo..].iter().take_while(|x| x.0 == n).count()
    };
    // The edge linked to `e` at node `n`: another edge there with the same pair.
    let link = |e: u32, n: u32, pair: [u32; 2]| -> Option<u32> {
        let lo = at.partition_point(|x| (x.0, x.1) < (n, pair));
        at[lo..].iter().take_while(|x| x.0 == n && x.1 == pair).map(|x| x.2).find(|&f| f != e)
    };
    let pair_at = |e: u32, n: u32| {
        let (ends, pu, pv) = edges[e as usize];
        if ends[0] == n {
            pu
        } else {
            pv
        }
    };
    let other = |e: u32, n: u32| {
        let ends = edges[e as usize].0;
        if ends[0] == n {
            ends[1]
        } else {
            ends[0]
        }
    };
    let end_kind = |n: u32| {
        if degree(n) == 1 {
            EndPoint::Free
        } else if inc[n as usize].len() == 7 {
            EndPoint::Closed
        } else {
            EndPoint::Open
        }
    };
    let mut used = vec![false; edges.len()];
    let mut chains = Vec::new();
    for start in 0..edges.len() as u32 {
        if used[start as usize] {
            continue;
        }
        // Walk back to an end of the chain (chains are straight, so they never close).
        let (mut e, mut n) = (start, edges[start as usize].0[0]);
        let mut steps = 0;
        while let Some(f) = link(e, n, pair_at(e, n)) {
            n = other(f, n);
            e = f;
            steps += 1;
            if steps > edges.len() {
                break;
            }
        }
        // `n` is now the free end of `e`; walk forward.
        let mut nodes = vec![n];
        let mut pairs = vec![pair_at(e, n)];
        loop {
            used[e as usize] = true;
            let m = other(e, n);
            nodes.push(m);
            pairs.push(pair_at(e, m));
            match link(e, m, pair_at(e, m)) {
                Some(f) if !used[f as usize] => {
                    e = f;
                    n = m;
                }
                _ => break,
            }
        }
        let ends = [end_kind(nodes[0]), end_kind(*nodes.last().unwrap())];
        chains.push(Chain { nodes, pairs, ends });
    }
    // Longest first; ties in the order of their first node (mesh numbering is grid order).
    chains.sort_by_key(|c| (std::cmp::Reverse(c.nodes.len()), c.nodes[0].min(*c.nodes.last().unwrap())));
    (edges.len(), chains)
}

/// The nodes joined to `n` by an edge of one of its hexes.
fn neighbours(mesh: &HexMesh, inc: &[Vec<u32>], n: u32) -> Vec<u32> {
    let mut out: Vec<u32> = inc[n as usize]
        .iter()
        .flat_map(|&h| {
            let hex = &mesh.hexes[h as usize];
            HEX_EDGES.iter().filter_map(move |&[a, b]| {
                if hex[a] == n {
                    Some(hex[b])
                } else if hex[b] == n {
                    Some(hex[a])
                } else {
                    None
                }
            })
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Is zipping `chain` sound on the mesh as it stands? No hex may hold both nodes of a pair; the
/// two nodes of a pair may have no common neighbour but the chain node between them (and the
/// nodes of the neighbouring pairs, through the glued faces' far edges); and after the zip, every
/// hex that changed must still meet each hex it touches properly ([`meet_properly`]).
fn sound(mesh: &HexMesh, inc: &[Vec<u32>], chain: &Chain) -> bool {
    // Nodes that the zip makes one: the pairs of this chain (the second goes into the first).
    let pair_of = |x: u32| chain.pairs.iter().position(|p| p.contains(&x));
    let map = |x: u32| pair_of(x).map_or(x, |i| chain.pairs[i][0]);
    for (j, &[a, c]) in chain.pairs.iter().enumerate() {
        if a == c || common(&inc[a as usize], &inc[c as usize]) > 0 {
            return false;
        }
        let na = neighbours(mesh, inc, a);
        for y in neighbours(mesh, inc, c) {
            if na.binary_search(&y).is_ok() && y != chain.nodes[j] {
                return false;
            }
            if let Some(i) = pair_of(y) {
                let x = chain.pairs[i][0] ^ chain.pairs[i][1] ^ y;
                // Allowed: the far edges of the two glued faces, to the neighbouring pairs.
                if na.binary_search(&x).is_ok() && i + 1 != j && j + 1 != i {
                    return false;
                }
            }
        }
    }
    let mut changed: Vec<u32> = chain.pairs.iter().flat_map(|p| inc[p[1] as usize].iter().copied()).collect();
    changed.sort_unstable();
    changed.dedup();
    let hex_after = |h: u32| mesh.hexes[h as usize].map(map);
    changed.iter().all(|&h| {
        let a = hex_after(h);
        let mut touching: Vec<u32> = mesh.hexes[h as usize]
            .iter()
            .flat_map(|&n| {
                let p = pair_of(n).map(|i| chain.pairs[i]);
                inc[n as usize]
                    .iter()
                    .chain(p.into_iter().flat_map(|p| inc[p[0] as usize].iter().chain(&inc[p[1] as usize])))
            })
            .copied()
            .filter(|&g| g != h)
            .collect();
        touching.sort_unstable();
        touching.dedup();
        touching.iter().all(|&g| meet_properly(&a, &hex_after(g)))
    })
}

/// Zip the chains of collapsible edges of a sculpted mesh (see the module comment). `grid_node`:
/// the grid node of each mesh node; `curves`: the segments of the sharp CAD curves in the mesh's
/// frame (`fidelity::curve_segments`); `h` the cell size.
pub fn collapse(mesh: HexMesh, grid_node: Vec<u32>, curves: &[(u32, DVec3, DVec3)], h: f64) -> Collapsed {
    let mut mesh = mesh;
    let mut grid_node = grid_node;
    let mut inc = incidence(&mesh);
    let (collapsible_edges, chains) = find_chains(&mesh, &inc);
    let mut stats = CollapseStats { collapsible_edges, chains: chains.len(), ..Default::default() };
    let clearance = tolerance::BOUNDARY.collapse_curve_clearance_rel_h * h;
    let curves = segment_grid(curves, 4.0 * clearance);
    let mut taken = vec![false; mesh.hexes.len()];
    let mut moved = vec![false; mesh.nodes.len()];
    let mut merged_into: Vec<u32> = (0..mesh.nodes.len() as u32).collect();
    for chain in &chains {
        for end in chain.ends {
            match end {
                EndPoint::Free => stats.free_ends += 1,
                EndPoint::Open => stats.open_ends += 1,
                EndPoint::Closed => stats.closed_ends += 1,
            }
        }
        // Does an edge of the chain run along a CAD curve (its middle near a curve segment that
        // makes less than 45 degrees with it)?
        let near_curve = chain.nodes.windows(2).any(|w| {
            let (p, q) = (mesh.nodes[w[0] as usize], mesh.nodes[w[1] as usize]);
            let d = (q - p).normalize_or_zero();
            curves
                .near_segments(0.5 * (p + q), clearance)
                .any(|(_, a, b)| d.dot((b - a).normalize_or_zero()).abs() > std::f64::consts::FRAC_1_SQRT_2)
        });
        if near_curve {
            stats.left_near_curve += 1;
            continue;
        }
        if chain.ends.contains(&EndPoint::Closed) {
            stats.left_closed_end += 1;
            continue;
        }
        let hexes: Vec<u32> = chain
            .nodes
            .windows(2)
            .flat_map(|w| {
                inc[w[0] as usize].iter().filter(|h| inc[w[1] as usize].contains(h)).copied().collect::<Vec<_>>()
            })
            .collect();
        let moved_before = chain.nodes.iter().chain(chain.pairs.iter().flatten()).any(|&n| moved[n as usize]);
        if moved_before || hexes.iter().any(|&h| taken[h as usize]) {
            stats.left_conflict += 1;
            continue;
        }
        if !sound(&mesh, &inc, chain) {
            stats.left_unsound += 1;
            continue;
        }
        for &h in &hexes {
            taken[h as usize] = true;
        }
        for &[a, c] in &chain.pairs {
            // c goes into a; a moves to the middle of the two.
            for &h in &std::mem::take(&mut inc[c as usize]) {
                for x in mesh.hexes[h as usize].iter_mut() {
                    if *x == c {
                        *x = a;
                    }
                }
                inc[a as usize].push(h);
            }
            mesh.nodes[a as usize] = 0.5 * (mesh.nodes[a as usize] + mesh.nodes[c as usize]);
            moved[a as usize] = true;
            moved[c as usize] = true;
            grid_node[a as usize] = u32::MAX;
            merged_into[c as usize] = a;
            stats.merged_nodes += 1;
        }
        stats.zipped_chains += 1;
        stats.zipped_edges += chain.nodes.len() - 1;
    }
    // Drop the merged-away nodes, keeping the order of the others.
    let mut new_id = vec![u32::MAX; mesh.nodes.len()];
    let mut nodes = Vec::with_capacity(mesh.nodes.len() - stats.merged_nodes);
    let mut grid = Vec::with_capacity(nodes.capacity());
    for (n, &m) in merged_into.iter().enumerate() {
        if m as usize == n {
            new_id[n] = nodes.len() as u32;
            nodes.push(mesh.nodes[n]);
            grid.push(grid_node[n]);
        }
    }
    let hexes = mesh.hexes.iter().map(|hex| hex.map(|n| new_id[n as usize])).collect();
    Collapsed { mesh: HexMesh { nodes, hexes }, grid_node: grid, stats }
}

/// The chains of `mesh` with their end points, for tests: `(edges, end points)` per chain.
pub fn chain_ends(mesh: &HexMesh) -> Vec<(usize, [EndPoint; 2])> {
    let inc = incidence(mesh);
    find_chains(mesh, &inc).1.iter().map(|c| (c.nodes.len() - 1, c.ends)).collect()
}
