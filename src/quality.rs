//! Element quality: the Verdict hex scaled Jacobian, and the run's quality summary.
//!
//! For a hex with corners `P0..P7` (VTK order), take nine frames of three vectors: at each
//! corner, the three edges leaving it in right-handed order (corner 0: `P1-P0, P3-P0, P4-P0`,
//! and so on by the table below), and at the centre the principal axes
//! `e1 = (P1+P2+P5+P6) - (P0+P3+P4+P7)`, `e2 = (P2+P3+P6+P7) - (P0+P1+P4+P5)`,
//! `e3 = (P4+P5+P6+P7) - (P0+P1+P2+P3)`. The scaled Jacobian is the smallest normalised triple
//! product `a · (b × c) / (|a| |b| |c|)` over the nine frames: 1 for a cube, 0 for a flat
//! corner, negative for an inverted one. As in Verdict, a frame with a squared length at or below
//! [`tolerance::Measure::degenerate_length_sq`] makes the hex degenerate; hexsculpt then reports 0 (it
//! counts as inverted), never the 1e30 that Verdict returns, which would read as perfect.
use crate::hex::{HexMesh, HEX_EDGES};
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// Corner frames: `(a, b, c, origin)` gives the vectors `P[a]-P[o], P[b]-P[o], P[c]-P[o]`.
pub const HEX_CORNER_FRAMES: [[usize; 4]; 8] =
    [[1, 3, 4, 0], [2, 0, 5, 1], [3, 1, 6, 2], [0, 2, 7, 3], [7, 5, 0, 4], [4, 6, 1, 5], [5, 7, 2, 6], [6, 4, 3, 7]];

/// Scaled Jacobian of one hex (see the module documentation); 0 for a degenerate hex.
#[inline]
pub fn scaled_jacobian(p: &[DVec3; 8]) -> f64 {
    scaled_jacobian_or(p, 0.0)
}

/// [`scaled_jacobian`], with `degenerate` returned for a degenerate hex (optimisers use a value
/// below -1 so that pulling collapsed nodes apart always counts as progress).
#[inline]
pub fn scaled_jacobian_or(p: &[DVec3; 8], degenerate: f64) -> f64 {
    let best = (0..9).fold(f64::INFINITY, |b, i| frame_min(b, hex_frame_value(p, i)));
    if best.is_nan() {
        degenerate
    } else {
        best
    }
}

/// The value of frame `i` of the nine the scaled Jacobian is the minimum of: `0..8` the corners
/// ([`HEX_CORNER_FRAMES`]), 8 the centre; NaN for a degenerate frame.
#[inline(always)]
pub fn hex_frame_value(p: &[DVec3; 8], i: usize) -> f64 {
    if i == 8 {
        let e1 = p[1] + p[2] + p[5] + p[6] - p[0] - p[3] - p[4] - p[7];
        let e2 = p[2] + p[3] + p[6] + p[7] - p[0] - p[1] - p[4] - p[5];
        let e3 = p[4] + p[5] + p[6] + p[7] - p[0] - p[1] - p[2] - p[3];
        return frame_value(e1, e2, e3);
    }
    let f = HEX_CORNER_FRAMES[i];
    let o = p[f[3]];
    frame_value(p[f[0]] - o, p[f[1]] - o, p[f[2]] - o)
}

/// The corners (a bit each) frame `i` of [`hex_frame_value`] is made of.
pub fn hex_frame_corners(i: usize) -> u8 {
    if i == 8 {
        return u8::MAX;
    }
    HEX_CORNER_FRAMES[i].iter().fold(0u8, |m, &c| m | 1 << c)
}

/// The smaller of two frame values, NaN if either is: the minimum [`scaled_jacobian_or`] takes,
/// in which a degenerate frame makes the hex degenerate whatever the order.
#[inline]
pub fn frame_min(best: f64, v: f64) -> f64 {
    if v < best || v.is_nan() {
        v
    } else {
        best
    }
}

#[inline]
fn frame_value(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (la, lb, lc) = (a.length_squared(), b.length_squared(), c.length_squared());
    if la <= tolerance::MEASURE.degenerate_length_sq
        || lb <= tolerance::MEASURE.degenerate_length_sq
        || lc <= tolerance::MEASURE.degenerate_length_sq
    {
        return f64::NAN;
    }
    a.dot(b.cross(c)) / (la * lb * lc).sqrt()
}

/// Length of the shortest of a hex's twelve edges.
#[inline]
pub fn shortest_hex_edge(p: &[DVec3; 8]) -> f64 {
    HEX_EDGES.iter().map(|&[a, b]| (p[a] - p[b]).length_squared()).fold(f64::INFINITY, f64::min).sqrt()
}

pub fn hex_points(mesh: &HexMesh, h: usize) -> [DVec3; 8] {
    mesh.hexes[h].map(|n| mesh.nodes[n as usize])
}

/// Scaled Jacobian of every hex, in hex order.
pub fn scaled_jacobians(mesh: &HexMesh) -> Vec<f64> {
    (0..mesh.hexes.len()).into_par_iter().map(|h| scaled_jacobian(&hex_points(mesh, h))).collect()
}

/// The scaled Jacobians of `hexes` of `mesh`, in their order.
pub fn scaled_jacobians_of(mesh: &HexMesh, hexes: &[u32]) -> Vec<f64> {
    hexes.iter().map(|&h| scaled_jacobian(&hex_points(mesh, h as usize))).collect()
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct WorstHex {
    pub hex: usize,
    pub scaled_jacobian: f64,
    pub centre: [f64; 3],
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct QualityReport {
    pub hexes: usize,
    pub nodes: usize,
    pub min_scaled_jacobian: f64,
    pub mean_scaled_jacobian: f64,
    /// Hexes with scaled Jacobian below [`tolerance::Measure::poor_sj`] (0.2).
    pub below_0_2: usize,
    pub below_0_3: usize,
    /// Hexes with scaled Jacobian at or below 0 (degenerate hexes included).
    pub inverted: usize,
    /// Counts in ten bins of width 0.1 over [0, 1]; inverted hexes are not binned.
    pub histogram: [usize; 10],
    /// The worst few hexes, worst first.
    pub worst: Vec<WorstHex>,
    pub mesh_volume: f64,
    /// The mesh's shortest edge, over the cell size `h`.
    pub shortest_edge_rel_h: f64,
    /// Hexes with an edge shorter than [`tolerance::Measure::sliver_edge_rel_h`] (0.01) of `h`.
    pub slivers: usize,
    /// Pairs of distinct nodes at the same place (within 1e-9 of the mesh's diagonal): a mesh
    /// with any is not conformal for a solver, even where no hex is inverted.
    pub coincident_node_pairs: usize,
    /// Nodes lying inside a boundary edge they are not an end of (a fold of the boundary onto
    /// itself): not conformal either. Counted by [`hanging_nodes`].
    pub hanging_nodes: usize,
}

/// Pairs of distinct nodes closer than 1e-9 of the mesh's bounding-box diagonal: a sweep over
/// the nodes sorted by x.
pub fn coincident_node_pairs(mesh: &HexMesh) -> usize {
    let b = crate::surface::Aabb::of(mesh.nodes.iter().copied());
    let tol = tolerance::MEASURE.coincident_rel_diag * b.diagonal().max(f64::MIN_POSITIVE);
    let mut order: Vec<u32> = (0..mesh.nodes.len() as u32).collect();
    order.par_sort_unstable_by(|&i, &j| mesh.nodes[i as usize].x.total_cmp(&mesh.nodes[j as usize].x).then(i.cmp(&j)));
    (0..order.len())
        .into_par_iter()
        .map(|k| {
            let p = mesh.nodes[order[k] as usize];
            order[k + 1..]
                .iter()
                .take_while(|&&j| mesh.nodes[j as usize].x - p.x <= tol)
                .filter(|&&j| (mesh.nodes[j as usize] - p).length() <= tol)
                .count()
        })
        .sum()
}

/// The distinct edges `(min, max)` of `quads`, sorted.
fn quad_edges(quads: &[[u32; 4]]) -> Vec<(u32, u32)> {
    let mut edges: Vec<(u32, u32)> =
        quads.iter().flat_map(|q| (0..4).map(move |i| (q[i].min(q[(i + 1) % 4]), q[i].max(q[(i + 1) % 4])))).collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// Euler characteristic `V - E + F` of the closed quad surface `quads`: 2 for a sphere, 2 - 2 g
/// for a surface of genus g, summed over its components. The mesh keeps the part's topology when
/// this equals the input surface's.
pub fn euler_characteristic(quads: &[[u32; 4]]) -> i64 {
    let edges = quad_edges(quads);
    let mut nodes: Vec<u32> = quads.iter().flatten().copied().collect();
    nodes.sort_unstable();
    nodes.dedup();
    nodes.len() as i64 - edges.len() as i64 + quads.len() as i64
}

/// Nodes of `mesh` that lie inside one of the boundary edges of `quads` (within
/// [`tolerance::Measure::hanging_rel_edge`] of its length, strictly between its ends) without being one of
/// its ends: the boundary folds onto itself there, as with a node hanging on an edge.
pub fn hanging_nodes(mesh: &HexMesh, quads: &[[u32; 4]]) -> usize {
    let edges = quad_edges(quads);
    if edges.is_empty() {
        return 0;
    }
    let mean = edges.iter().map(|&(a, b)| (mesh.nodes[a as usize] - mesh.nodes[b as usize]).length()).sum::<f64>()
        / edges.len() as f64;
    let cell = mean.max(f64::MIN_POSITIVE);
    let key = |p: glam::DVec3| (p / cell).floor().to_array().map(|c| c as i64);
    let mut grid: std::collections::HashMap<[i64; 3], Vec<u32>> = std::collections::HashMap::new();
    for (n, p) in mesh.nodes.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(n as u32);
    }
    let mut hanging: Vec<u32> = edges
        .par_iter()
        .flat_map_iter(|&(a, b)| {
            let (pa, pb) = (mesh.nodes[a as usize], mesh.nodes[b as usize]);
            let (lo, hi) = (key(pa.min(pb)), key(pa.max(pb)));
            let d = pb - pa;
            let l2 = d.length_squared().max(f64::MIN_POSITIVE);
            let tol = tolerance::MEASURE.hanging_rel_edge * l2.sqrt();
            let mut out = Vec::new();
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        for &n in grid.get(&[x, y, z]).map_or(&[][..], |v| &v[..]) {
                            if n == a || n == b {
                                continue;
                            }
                            let p = mesh.nodes[n as usize];
                            let t = (p - pa).dot(d) / l2;
                            if t > tolerance::MEASURE.hanging_rel_edge
                                && t < 1.0 - tolerance::MEASURE.hanging_rel_edge
                                && (pa + d * t - p).length() <= tol
                            {
                                out.push(n);
                            }
                        }
                    }
                }
            }
            out
        })
        .collect();
    hanging.sort_unstable();
    hanging.dedup();
    hanging.len()
}

/// The summary of `mesh`, whose scaled Jacobians are `sj` (from [`scaled_jacobians`]) and cell
/// size `h`.
pub fn quality(mesh: &HexMesh, sj: &[f64], h: f64) -> QualityReport {
    let shortest: Vec<f64> =
        (0..mesh.hexes.len()).into_par_iter().map(|k| shortest_hex_edge(&hex_points(mesh, k))).collect();
    let n = sj.len().max(1) as f64;
    let mut histogram = [0usize; 10];
    for &s in sj {
        if s > 0.0 {
            histogram[((s * 10.0) as usize).min(9)] += 1;
        }
    }
    let mut order: Vec<usize> = (0..sj.len()).collect();
    order.sort_by(|&a, &b| sj[a].total_cmp(&sj[b]).then(a.cmp(&b)));
    let worst = order
        .iter()
        .take(10)
        .map(|&h| {
            let p = hex_points(mesh, h);
            let c = p.iter().copied().sum::<DVec3>() / 8.0;
            WorstHex { hex: h, scaled_jacobian: sj[h], centre: c.to_array() }
        })
        .collect();
    QualityReport {
        hexes: mesh.hexes.len(),
        nodes: mesh.nodes.len(),
        min_scaled_jacobian: sj.iter().copied().fold(f64::INFINITY, f64::min),
        mean_scaled_jacobian: sj.iter().sum::<f64>() / n,
        below_0_2: sj.iter().filter(|&&s| s < tolerance::MEASURE.poor_sj).count(),
        below_0_3: sj.iter().filter(|&&s| s < tolerance::MEASURE.bar_sj).count(),
        inverted: sj.iter().filter(|&&s| s <= 0.0).count(),
        histogram,
        worst,
        mesh_volume: mesh.volume(),
        shortest_edge_rel_h: shortest.iter().copied().fold(f64::INFINITY, f64::min) / h,
        slivers: shortest.iter().filter(|&&l| l < tolerance::MEASURE.sliver_edge_rel_h * h).count(),
        coincident_node_pairs: coincident_node_pairs(mesh),
        hanging_nodes: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> [DVec3; 8] {
        [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
            .map(|(x, y, z)| DVec3::new(x as f64, y as f64, z as f64))
    }

    #[test]
    fn every_frame_of_a_box_away_from_the_origin_is_one() {
        // A box away from the origin, so that no corner is zero: each of the nine frames, the
        // centre's too, is 1.
        let off = DVec3::new(1.0, 2.0, 3.0);
        let b = cube().map(|p| off + p * DVec3::new(2.0, 1.0, 0.5));
        for i in 0..9 {
            assert!((hex_frame_value(&b, i) - 1.0).abs() < 1e-12, "frame {i}: {}", hex_frame_value(&b, i));
        }
    }

    #[test]
    fn cube_is_one_and_mirror_is_minus_one() {
        assert!((scaled_jacobian(&cube()) - 1.0).abs() < 1e-15);
        let mut m = cube();
        m.iter_mut().for_each(|p| p.x = -p.x);
        assert!((scaled_jacobian(&m) + 1.0).abs() < 1e-15);
    }

    #[test]
    fn sheared_hex_matches_hand_value() {
        // Shift the top face by (1, 0, 0): corner 0's frame is (x, y, (1,0,1)) -> 1/sqrt(2).
        let mut p = cube();
        for q in &mut p[4..] {
            q.x += 1.0;
        }
        let v = scaled_jacobian(&p);
        assert!((v - 0.5f64.sqrt()).abs() < 1e-12, "{v}");
    }

    #[test]
    fn coincident_nodes_are_counted() {
        let nodes = cube().to_vec();
        let mut m = HexMesh { nodes, hexes: vec![[0, 1, 2, 3, 4, 5, 6, 7]] };
        assert_eq!(coincident_node_pairs(&m), 0);
        // Collapse a face diagonal: the scaled Jacobian does not see it, the count does.
        m.nodes[2] = m.nodes[0];
        assert_eq!(coincident_node_pairs(&m), 1);
    }

    #[test]
    fn nodes_inside_boundary_edges_are_counted() {
        let mut nodes = cube().to_vec();
        // A ninth node just off the middle of edge 0-1, then on it.
        nodes.push((nodes[0] + nodes[1]) * 0.5 + glam::DVec3::new(0.0, 1e-3, 0.0));
        let mut m = HexMesh { nodes, hexes: vec![[0, 1, 2, 3, 4, 5, 6, 7]] };
        let quads = m.boundary_quads();
        assert_eq!(hanging_nodes(&m, &quads), 0);
        m.nodes[8] = (m.nodes[0] + m.nodes[1]) * 0.5;
        assert_eq!(hanging_nodes(&m, &quads), 1);
        // At an end it is a coincident node, not a hanging one.
        m.nodes[8] = m.nodes[1];
        assert_eq!(hanging_nodes(&m, &quads), 0);
    }

    #[test]
    fn slivers_are_counted_whatever_their_scaled_jacobian() {
        // A brick 0.005 thick, in a mesh of cell size 1: a perfect scaled Jacobian, and a sliver.
        let mut nodes = cube().to_vec();
        nodes[4..].iter_mut().for_each(|p| p.z = 0.005);
        let m = HexMesh { nodes, hexes: vec![[0, 1, 2, 3, 4, 5, 6, 7]] };
        assert!((shortest_hex_edge(&hex_points(&m, 0)) - 0.005).abs() < 1e-15);
        let sj = scaled_jacobians(&m);
        assert!((sj[0] - 1.0).abs() < 1e-12);
        let q = quality(&m, &sj, 1.0);
        assert_eq!(q.slivers, 1);
        assert!((q.shortest_edge_rel_h - 0.005).abs() < 1e-12);
        assert_eq!(quality(&m, &sj, 0.4).slivers, 0);
    }

    #[test]
    fn degenerate_counts_as_zero() {
        let mut p = cube();
        p[1] = p[0];
        assert_eq!(scaled_jacobian(&p), 0.0);
    }
}
