//! Chains of boundary edges along CAD curves (step 2 of [`crate::hex::capture::assign`]): the
//! boundary edge graph, its shortest paths weighted by the distance to a curve, and the chaining of
//! every curve between its corners' nodes, each between the chains before it.
use crate::features::{Curve, FeatureModel};
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap, HashMap, HashSet};

/// Why a curve is left out when no path joins its corners' nodes inside its band.
pub(crate) const NO_PATH: &str = "no chain of boundary edges near the curve";

/// The chains of one pass over the curves (see `assign`).
#[derive(Default)]
pub(crate) struct Chaining {
    pub used: HashSet<u32>,
    pub node_curve: HashMap<u32, u32>,
    pub chain_edge: HashMap<(u32, u32), u32>,
    /// Directed chain edges (in curve order) with the curve's left and right patches.
    pub labelled: Vec<((u32, u32), [u32; 2], u32)>,
    pub curves: usize,
    pub chained: usize,
    pub left_out: Vec<(u32, &'static str)>,
}

/// What chaining the curves reads and never changes.
#[derive(Clone, Copy)]
pub(crate) struct Curves<'a> {
    pub graph: &'a BoundaryGraph<'a>,
    pub solid: &'a Surface,
    pub features: &'a FeatureModel,
    /// The solid's directed edges -> triangle.
    pub directed: &'a HashMap<(u32, u32), u32>,
    /// Each curve's vertices from its first point in the frame's order.
    pub canonical: &'a [Vec<u32>],
    pub corner_node: &'a BTreeMap<u32, DVec3>,
    pub node_of_vertex: &'a HashMap<u32, u32>,
    pub h: f64,
    /// How far from a point its node may be ([`tolerance::Capture::chain_band_rel_h`] cells).
    pub reach: f64,
    /// The order quantum ([`tolerance::Capture::order_quantum_rel_h`] cells).
    pub q: f64,
}

/// Chain the curves in `order`, each between the chains before it.
pub(crate) fn chain_all(x: &Curves, order: &[usize]) -> Chaining {
    let mut ch = Chaining { used: x.corner_node.keys().copied().collect(), ..Default::default() };
    for &c in order {
        chain_curve(x, &mut ch, c);
    }
    ch
}

/// Chain curve `c` (a curve between two patches) into `ch`, or count it left out and why.
fn chain_curve(x: &Curves, ch: &mut Chaining, c: usize) {
    let Curves { graph, solid, features, directed, canonical, corner_node, node_of_vertex, h, .. } = *x;
    let curve = &features.curves[c];
    if curve.patches[0] == curve.patches[1] {
        return;
    }
    ch.curves += 1;
    let verts = &canonical[c];
    let pts: Vec<DVec3> = verts.iter().map(|&v| solid.vertices[v as usize]).collect();
    // Ways to cut the curve into pieces, tried in turn: (start node, end node, the curve's
    // vertices between them).
    let mut attempts: Vec<Vec<(u32, u32, Vec<u32>)>> = Vec::new();
    if !curve.closed {
        let (Some(&s), Some(&t)) = (node_of_vertex.get(&verts[0]), node_of_vertex.get(verts.last().unwrap())) else {
            ch.left_out.push((c as u32, "a corner has no node"));
            return;
        };
        if s == t {
            ch.left_out.push((c as u32, "both corners on one node"));
            return;
        }
        attempts.push(vec![(s, t, verts.clone())]);
    } else {
        match loop_attempts(x, ch, curve, verts, &pts) {
            Ok(a) => attempts = a,
            Err(reason) => {
                ch.left_out.push((c as u32, reason));
                return;
            }
        }
    }
    // In a band about the curve, widened once where no chain runs inside it.
    let bands = [tolerance::CAPTURE.chain_band_rel_h, tolerance::CAPTURE.chain_band_wide_rel_h];
    let Some(path_all) = bands.iter().flat_map(|&b| attempts.iter().map(move |p| (b, p))).find_map(|(band, pieces)| {
        // Nodes this curve may use: not on another chain or corner (its own ends excepted).
        let ends: HashSet<u32> = pieces.iter().flat_map(|p| [p.0, p.1]).collect();
        let mut mine: HashSet<u32> = ends.clone();
        let mut path_all: Vec<u32> = Vec::new();
        for (s, t, line) in pieces {
            let line = Polyline::new(solid, &directed, line, band * h);
            let path =
                graph.chain(*s, *t, &line, |n| !ch.used.contains(&n) && (!mine.contains(&n) || ends.contains(&n)))?;
            // An end may be passed through only where it is this piece's own end.
            if path[1..path.len() - 1].iter().any(|n| ends.contains(n)) {
                return None;
            }
            mine.extend(path.iter().copied());
            if path_all.last() == Some(&path[0]) {
                path_all.extend_from_slice(&path[1..]);
            } else {
                path_all.extend_from_slice(&path);
            }
        }
        Some(path_all)
    }) else {
        ch.left_out.push((c as u32, NO_PATH));
        return;
    };
    // A re-entrant chain never splits the pillow, so cutting its turns leaves the hex count
    // as it is.
    let path_all = if curve.convex {
        path_all
    } else {
        cut_quad_turns(path_all, &graph.edge_quad, |n| corner_node.contains_key(&n))
    };
    let lr = sides(features, &directed, verts);
    for w in path_all.windows(2) {
        let (a, b) = (w[0], w[1]);
        ch.chain_edge.insert((a.min(b), a.max(b)), c as u32);
        ch.labelled.push(((a, b), lr, c as u32));
    }
    for &n in &path_all {
        if !corner_node.contains_key(&n) {
            ch.node_curve.insert(n, c as u32);
            ch.used.insert(n);
        }
    }
    ch.chained += 1;
}

/// The ways to cut closed curve `curve` (vertices `verts` at `pts`) into three arcs whose ends
/// have free nodes near them, or why there are none.
fn loop_attempts(
    x: &Curves,
    ch: &Chaining,
    curve: &Curve,
    verts: &[u32],
    pts: &[DVec3],
) -> Result<Vec<Vec<(u32, u32, Vec<u32>)>>, &'static str> {
    let Curves { graph, h, reach, q, .. } = *x;
    let mut attempts: Vec<Vec<(u32, u32, Vec<u32>)>> = Vec::new();
    if curve.length < tolerance::CAPTURE.min_loop_rel_h * h {
        return Err("loop shorter than the cells around it");
    }
    // Three arcs of about equal length.
    let mut at = vec![0.0];
    let mut closed = pts.to_vec();
    closed.push(pts[0]);
    for w in closed.windows(2) {
        at.push(at.last().unwrap() + (w[1] - w[0]).length());
    }
    // The vertex nearest each third, in whole units: on a regular polygon whose vertex
    // count three divides, one lies exactly there, and a first vertex at or past it
    // would flip with round-off.
    let cut = |f: f64| {
        let target = f * curve.length;
        (0..pts.len()).min_by_key(|&i| (((at[i] - target).abs() / q).round() as u64, i)).unwrap_or(0)
    };
    let mut ids = verts.to_vec();
    ids.push(ids[0]);
    let mut reason = "loop with too few vertices";
    // Cut at the loop's first vertex, then a sixth of the way round: where the node
    // nearest a cut lies across a wall thinner than a cell (on the other side of it), no
    // path inside the band joins it to the next, and cuts elsewhere avoid it.
    for shift in [0.0, 1.0 / 6.0] {
        let i0 = cut(shift);
        let i1 = cut(shift + 1.0 / 3.0).max(i0 + 1);
        let i2 = cut(shift + 2.0 / 3.0).max(i1 + 1).min(pts.len() - 1);
        if i2 <= i1 {
            continue;
        }
        let mut ends = Vec::new();
        for &i in &[i0, i1, i2] {
            match graph.nearest(pts[i], reach, |n| !ch.used.contains(&n) && !ends.contains(&n)) {
                Some(n) => ends.push(n),
                None => break,
            }
        }
        if ends.len() < 3 {
            reason = "no free node near the loop";
            continue;
        }
        let mut last = ids[i2..].to_vec();
        last.extend_from_slice(&ids[1..=i0]);
        attempts.push(vec![
            (ends[0], ends[1], ids[i0..=i1].to_vec()),
            (ends[1], ends[2], ids[i1..=i2].to_vec()),
            (ends[2], ends[0], last),
        ]);
    }
    if attempts.is_empty() {
        return Err(reason);
    }
    Ok(attempts)
}

/// The segments of a piece of curve, each with the outward normals of the triangles left and
/// right of it, bucketed in cubes as wide as the chain band, for distances up to the band.
pub(crate) struct Polyline {
    cell: f64,
    segs: Vec<(DVec3, DVec3, [DVec3; 2])>,
    grid: HashMap<[i64; 3], Vec<u32>>,
}

impl Polyline {
    /// `cell`: the band, in length units.
    fn new(solid: &Surface, directed: &HashMap<(u32, u32), u32>, ids: &[u32], cell: f64) -> Self {
        let segs: Vec<(DVec3, DVec3, [DVec3; 2])> = ids
            .windows(2)
            .map(|w| {
                let n = |a, b| solid.normal(directed[&(a, b)] as usize);
                (solid.vertices[w[0] as usize], solid.vertices[w[1] as usize], [n(w[0], w[1]), n(w[1], w[0])])
            })
            .collect();
        let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (i, (a, b, _)) in segs.iter().enumerate() {
            let steps = ((*b - *a).length() / (0.5 * cell)).ceil().max(1.0) as usize;
            let mut cs: Vec<[i64; 3]> = (0..=steps)
                .map(|s| (*a + (*b - *a) * (s as f64 / steps as f64)) / cell)
                .map(|p| p.floor().to_array().map(|c| c as i64))
                .collect();
            cs.sort_unstable();
            cs.dedup();
            for c in cs {
                grid.entry(c).or_default().push(i as u32);
            }
        }
        Polyline { cell, segs, grid }
    }

    /// Distance from `p` to the polyline, or infinity when it is farther than about the band.
    fn distance(&self, p: DVec3) -> f64 {
        self.closest(p).0
    }

    /// Distance from `p` to the polyline, the normals left and right of the closest segment, and
    /// its unit direction.
    fn closest(&self, p: DVec3) -> (f64, [DVec3; 2], DVec3) {
        let k = (p / self.cell).floor().to_array().map(|c| c as i64);
        let mut best = (f64::INFINITY, [DVec3::ZERO; 2], DVec3::ZERO);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(list) = self.grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else { continue };
                    for &s in list {
                        let (a, b, n) = self.segs[s as usize];
                        let d = b - a;
                        let t = ((p - a).dot(d) / d.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
                        let dist = (a + d * t - p).length();
                        if dist < best.0 {
                            best = (dist, n, d.normalize_or_zero());
                        }
                    }
                }
            }
        }
        best
    }
}

/// The boundary as a graph: directed edge -> quad, and each node's neighbours (sorted).
pub(crate) struct BoundaryGraph<'a> {
    nodes: &'a [DVec3],
    quads: &'a [[u32; 4]],
    pub edge_quad: HashMap<(u32, u32), u32>,
    nbrs: HashMap<u32, Vec<u32>>,
    /// Boundary nodes bucketed by cell, for nearest-node queries.
    buckets: HashMap<[i64; 3], Vec<u32>>,
    h: f64,
}

impl<'a> BoundaryGraph<'a> {
    pub(crate) fn new(nodes: &'a [DVec3], quads: &'a [[u32; 4]], h: f64) -> Self {
        let mut edge_quad = HashMap::with_capacity(quads.len() * 4);
        let mut nbrs: HashMap<u32, Vec<u32>> = HashMap::new();
        for (qi, q) in quads.iter().enumerate() {
            for i in 0..4 {
                let (a, b) = (q[i], q[(i + 1) % 4]);
                edge_quad.insert((a, b), qi as u32);
                nbrs.entry(a).or_default().push(b);
                nbrs.entry(b).or_default().push(a);
            }
        }
        let mut buckets: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (n, list) in nbrs.iter_mut() {
            list.sort_unstable();
            list.dedup();
            buckets.entry(Self::key(nodes[*n as usize], h)).or_default().push(*n);
        }
        buckets.values_mut().for_each(|b| b.sort_unstable());
        BoundaryGraph { nodes, quads, edge_quad, nbrs, buckets, h }
    }

    /// A length in whole units of `CAPTURE.chain_quantum_rel_h h`: choices made on these are the
    /// same for the part in any position, where round-off would break near-ties one way or the
    /// other.
    fn units(&self, x: f64) -> u64 {
        (x / (tolerance::CAPTURE.chain_quantum_rel_h * self.h)).round() as u64
    }

    fn quad_normal(&self, q: u32) -> DVec3 {
        let p = self.quads[q as usize].map(|n| self.nodes[n as usize]);
        (p[2] - p[0]).cross(p[3] - p[1]).normalize_or_zero()
    }

    fn key(p: DVec3, h: f64) -> [i64; 3] {
        (p / h).floor().to_array().map(|c| c as i64)
    }

    /// The nearest boundary node to `p` within `reach` that `ok` accepts (ties: smallest id).
    pub(crate) fn nearest(&self, p: DVec3, reach: f64, ok: impl Fn(u32) -> bool) -> Option<u32> {
        let k = Self::key(p, self.h);
        let r = (reach / self.h).ceil() as i64;
        let mut best: Option<(u64, u32)> = None;
        for dz in -r..=r {
            for dy in -r..=r {
                for dx in -r..=r {
                    let Some(list) = self.buckets.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else { continue };
                    for &n in list {
                        let d = (self.nodes[n as usize] - p).length();
                        let units = self.units(d);
                        if d <= reach && ok(n) && best.map_or(true, |(bd, bn)| (units, n) < (bd, bn)) {
                            let d = units;
                            best = Some((d, n));
                        }
                    }
                }
            }
        }
        best.map(|(_, n)| n)
    }

    /// Shortest path from `s` to `t` through nodes `allowed` accepts. A directed edge costs its
    /// length times `1 + (d / (CAPTURE.chain_dist_rel_h h))^2 + CAPTURE.chain_normal_weight m`,
    /// with `d` the distance of its midpoint to the polyline and `m` how far the quads left and
    /// right of it face away from the patches left and right of the curve (`1 - cos` each): a chain
    /// that runs along a fold of the sculpted boundary shaped like the CAD edge costs less than one
    /// across a flat stretch, which would leave quads of one patch lying on the other.
    pub(crate) fn chain(&self, s: u32, t: u32, line: &Polyline, allowed: impl Fn(u32) -> bool) -> Option<Vec<u32>> {
        let scale = tolerance::CAPTURE.chain_dist_rel_h * self.h;
        let band = line.cell;
        let mut dist: HashMap<u32, u64> = HashMap::new();
        let mut prev: HashMap<u32, u32> = HashMap::new();
        let mut heap = BinaryHeap::new();
        dist.insert(s, 0);
        heap.push(Reverse((0u64, s)));
        while let Some(Reverse((d, u))) = heap.pop() {
            if u == t {
                break;
            }
            if d > dist[&u] {
                continue;
            }
            let pu = self.nodes[u as usize];
            for &v in &self.nbrs[&u] {
                if v != t && !allowed(v) {
                    continue;
                }
                let pv = self.nodes[v as usize];
                if v != t && line.distance(pv) > band {
                    continue;
                }
                let (off, [nl, nr], along) = line.closest((pu + pv) * 0.5);
                // Against the curve's direction: the chain would fold back on itself once its
                // nodes are on the curve.
                let back = (-(pv - pu).normalize_or_zero().dot(along)).max(0.0);
                // Across the curve: the edge's two nodes would land on one point of it.
                let across = 1.0 - (pv - pu).normalize_or_zero().dot(along).abs();
                let off = off / scale;
                let m = (1.0 - self.quad_normal(self.edge_quad[&(u, v)]).dot(nl))
                    + (1.0 - self.quad_normal(self.edge_quad[&(v, u)]).dot(nr));
                let nd = d + self.units(
                    (pv - pu).length()
                        * (1.0
                            + off * off
                            + tolerance::CAPTURE.chain_normal_weight * m
                            + tolerance::CAPTURE.chain_backward_weight * back
                            + tolerance::CAPTURE.chain_across_weight * across * across),
                );
                if dist.get(&v).map_or(true, |&old| nd < old) {
                    dist.insert(v, nd);
                    prev.insert(v, u);
                    heap.push(Reverse((nd, v)));
                }
            }
        }
        if !dist.contains_key(&t) || s == t {
            return None;
        }
        let mut path = vec![t];
        let mut x = t;
        while x != s {
            x = prev[&x];
            path.push(x);
        }
        path.reverse();
        Some(path)
    }
}

/// A chain that runs along three edges of one quad (a U-turn round it) takes the quad's fourth edge
/// instead: with its four nodes on the curve the quad would be a sliver along it (a part's two
/// worst hexes sat under two such quads on the re-entrant rims of its counterbores). One pass, in
/// order; a closed chain (first node repeated last) is searched round its start too; nodes `keep`
/// accepts (corners) stay.
fn cut_quad_turns(path: Vec<u32>, edge_quad: &HashMap<(u32, u32), u32>, keep: impl Fn(u32) -> bool) -> Vec<u32> {
    let closed = path.len() > 4 && path[0] == path[path.len() - 1];
    let mut seq: Vec<u32> = if closed { path[..path.len() - 1].to_vec() } else { path };
    let one_quad = |x: (u32, u32), y: (u32, u32), z: (u32, u32)| {
        let q = edge_quad.get(&x);
        q.is_some() && q == edge_quad.get(&y) && q == edge_quad.get(&z)
    };
    let mut i = 0;
    loop {
        let n = seq.len();
        if n < 5 || i >= if closed { n } else { n.saturating_sub(3) } {
            break;
        }
        let at = |k: usize| seq[(i + k) % n];
        let (a, b, c, d) = (at(0), at(1), at(2), at(3));
        if (one_quad((a, b), (b, c), (c, d)) || one_quad((b, a), (c, b), (d, c))) && !keep(b) && !keep(c) {
            let (j, k) = ((i + 1) % n, (i + 2) % n);
            seq.remove(j.max(k));
            seq.remove(j.min(k));
            // Past the cut: a U that the cut itself makes is left (cut after cut, a loop round a
            // strip one quad wide would shrink to one quad).
            if k < j {
                i -= 1;
            }
        }
        i += 1;
    }
    if closed {
        seq.push(seq[0]);
    }
    seq
}

/// The patches left and right of a curve walked in the order of its vertices, seen from outside.
fn sides(features: &FeatureModel, directed: &HashMap<(u32, u32), u32>, v: &[u32]) -> [u32; 2] {
    let (a, b) = (v[0], v[1]);
    let left = directed[&(a, b)];
    let right = directed[&(b, a)];
    [features.triangle_patch[left as usize], features.triangle_patch[right as usize]]
}

#[cfg(test)]
mod tests {
    use super::cut_quad_turns;
    use std::collections::HashMap;

    /// Directed edge -> quad for a strip of unit quads along x, nodes `i` (bottom) and `10 + i`
    /// (top), quad `i` = (i, i + 1, 11 + i, 10 + i).
    fn strip(n: u32) -> HashMap<(u32, u32), u32> {
        let mut m = HashMap::new();
        for i in 0..n {
            let q = [i, i + 1, 11 + i, 10 + i];
            for k in 0..4 {
                m.insert((q[k], q[(k + 1) % 4]), i);
            }
        }
        m
    }

    #[test]
    fn a_chain_round_three_sides_of_a_quad_takes_its_fourth() {
        let eq = strip(4);
        // 0 -> 1 -> 2, up round quad 2 (2, 12, 13, 3), on along the bottom: 2-12-13-3 are three
        // sides of quad 2, whose fourth is 2-3.
        assert_eq!(cut_quad_turns(vec![0, 1, 2, 12, 13, 3, 4], &eq, |_| false), vec![0, 1, 2, 3, 4]);
        // The same walked the other way round the quad.
        assert_eq!(cut_quad_turns(vec![4, 3, 13, 12, 2, 1, 0], &eq, |_| false), vec![4, 3, 2, 1, 0]);
        // A corner on the turn stays.
        assert_eq!(cut_quad_turns(vec![0, 1, 2, 12, 13, 3, 4], &eq, |n| n == 12), vec![0, 1, 2, 12, 13, 3, 4]);
        // Two sides of a quad are a turn, not a U: nothing to cut.
        assert_eq!(cut_quad_turns(vec![0, 1, 11, 12, 13], &eq, |_| false), vec![0, 1, 11, 12, 13]);
    }

    #[test]
    fn a_closed_chain_is_cut_across_its_start_and_not_twice() {
        let eq = strip(4);
        // Round the strip's boundary, started at 1 so that the U round quad 0 (11, 10, 0, 1)
        // wraps round the start. The U round quad 3 (3, 4, 14, 13) becomes 3-13 and quad 0's
        // becomes 11-1; the U round quad 2 (2, 3, 13, 12) that the first cut makes stays, so the
        // loop keeps the middle two quads inside and does not shrink to one.
        let cut = cut_quad_turns(vec![1, 2, 3, 4, 14, 13, 12, 11, 10, 0, 1], &eq, |_| false);
        assert_eq!(cut, vec![1, 2, 3, 13, 12, 11, 1]);
    }
}
