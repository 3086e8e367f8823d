//! Assignment before movement: which CAD entity every boundary node of the sculpted mesh will
//! capture, decided globally before any node moves.
//!
//! 1. **Corners.** Each CAD corner takes the nearest free boundary node (one node per corner).
//! 2. **Curves.** Each CAD curve becomes a chain of boundary edges between its corners' nodes — a
//!    loop for a closed curve, built from three arcs — chosen as the shortest path on the boundary
//!    edge graph with each edge weighted by its distance to the curve
//!    ([`tolerance::Capture::chain_dist_rel_h`]). Chains never share a node except at a corner.
//!    This is what captures a curve that the grid does not follow (the sculpting paper's Figure 11:
//!    the nodes that capture the rim of a cylinder standing on a plate are not the nearest ones).
//! 3. **Patches.** The chains cut the boundary into regions. Along a chain the left and right
//!    patches are known exactly (the oriented quads beside a chain edge against the oriented
//!    triangles beside the curve), so a region takes the patch its chains name; a region no chain
//!    names, or whose chains disagree (a curve was left out), falls back to the patch of the
//!    triangle nearest each quad.
//!
//! Curves that cannot be chained at this cell size (shorter than a cell, corners on one node, no
//! path inside the band) are counted and left to the nearest-point fit.
use crate::features::FeatureModel;
use crate::hex::capture::chains::{chain_all, BoundaryGraph, Chaining, Curves, NO_PATH};
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

/// The assignment of the sculpted boundary to the CAD model.
#[derive(Debug, Clone)]
pub struct Assignment {
    /// Patch of every boundary quad (in `boundary_quads` order).
    pub quad_patch: Vec<u32>,
    /// Boundary node -> the corner position it captures.
    pub corner_node: BTreeMap<u32, DVec3>,
    /// Boundary node on a chain -> the curve (index into `FeatureModel::curves`).
    pub node_curve: HashMap<u32, u32>,
    /// Undirected chain edge `(min, max)` -> its curve.
    pub chain_edge: HashMap<(u32, u32), u32>,
    /// The chains are paths between corners (global assignment), not just the folds of the
    /// sculpted boundary found edge by edge (nearest-patch strategy).
    pub chains_are_paths: bool,
    pub stats: AssignStats,
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct AssignStats {
    pub corners: usize,
    pub corners_placed: usize,
    /// Corners closer than [`tolerance::Capture::corner_spacing_rel_h`] cells to another: not
    /// placed.
    pub corners_too_close: usize,
    /// Curves between two different patches (seams inside one patch need no chain).
    pub curves: usize,
    pub curves_chained: usize,
    /// Curves left out, by index, with the reason.
    pub curves_left_out: Vec<(u32, &'static str)>,
    /// Curves more chained than in the first pass, by chaining first the curves it left out.
    pub chains_rerouted: usize,
    pub regions: usize,
    /// Regions with disagreeing or no chain labels, assigned quad by quad.
    pub regions_by_nearest_patch: usize,
}

impl Assignment {
    /// Chains are paths: every chain node off a corner has exactly two chain edges, both of its
    /// own curve; corner nodes are not on a chain's interior; every chain edge is a boundary edge
    /// of `quads`, and a quad has a patch.
    pub fn validate(&self, quads: &[[u32; 4]]) -> Result<(), String> {
        if self.quad_patch.len() != quads.len() {
            return Err(format!("{} quad patches for {} quads", self.quad_patch.len(), quads.len()));
        }
        let mut edges: HashSet<(u32, u32)> = HashSet::new();
        for q in quads {
            for i in 0..4 {
                let (a, b) = (q[i], q[(i + 1) % 4]);
                edges.insert((a.min(b), a.max(b)));
            }
        }
        let mut at: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (e, &c) in &self.chain_edge {
            if !edges.contains(e) {
                return Err(format!("chain edge {e:?} of curve {c} is not a boundary edge"));
            }
            at.entry(e.0).or_default().push(c);
            at.entry(e.1).or_default().push(c);
        }
        for (n, cs) in &at {
            if !self.chains_are_paths || self.corner_node.contains_key(n) {
                continue;
            }
            let own = self.node_curve.get(n);
            if cs.len() != 2 || cs.iter().any(|c| Some(c) != own) {
                return Err(format!("chain node {n} has chain edges {cs:?} (its curve {own:?})"));
            }
        }
        Ok(())
    }
}

/// Assign the boundary `quads` of `nodes` (in the solid's frame) to the CAD model of `solid`.
/// `nearest_patch[q]` is the patch of the triangle nearest quad `q`'s centre.
pub fn assign(
    nodes: &[DVec3],
    quads: &[[u32; 4]],
    nearest_patch: &[u32],
    solid: &Surface,
    features: &FeatureModel,
    h: f64,
) -> Assignment {
    let graph = BoundaryGraph::new(nodes, quads, h);
    let mut stats = AssignStats { corners: features.corners.len(), ..Default::default() };
    let reach = tolerance::CAPTURE.chain_band_rel_h * h;
    // Everything below goes in an order fixed by the part in the grid's frame (the frame is the
    // part's own), not by the input's numbering: a moved part gets the same chains.
    let q = tolerance::CAPTURE.order_quantum_rel_h * h;
    let (corner_node, node_of_vertex) = place_corners(&graph, solid, features, h, &mut stats);
    let (directed, canonical, order) = curve_order(solid, features, q);
    let x = Curves {
        graph: &graph,
        solid,
        features,
        directed: &directed,
        canonical: &canonical,
        corner_node: &corner_node,
        node_of_vertex: &node_of_vertex,
        h,
        reach,
        q,
    };
    let best = chain_with_reorders(&x, &order, &mut stats);
    let Chaining { used: _, node_curve, chain_edge, labelled, curves, chained, left_out } = best;
    stats.curves = curves;
    stats.curves_chained = chained;
    stats.curves_left_out = left_out;
    let mut chains = (node_curve, chain_edge, labelled);
    let quad_patch = patches_by_region(quads, &graph, features, nearest_patch, &mut chains, &mut stats);
    let (node_curve, chain_edge, _) = chains;
    stats.curves_left_out.sort_unstable();
    Assignment { quad_patch, corner_node, node_curve, chain_edge, chains_are_paths: true, stats }
}

/// The frame's order of points: by coordinates rounded to `q`.
fn point_key(p: DVec3, q: f64) -> [f64; 3] {
    (p / q).round().to_array()
}

fn key_cmp(a: &[f64; 3], b: &[f64; 3]) -> std::cmp::Ordering {
    a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])).then(a[2].total_cmp(&b[2]))
}

/// 1. Corners, in the frame's order, each on the nearest node not taken. A corner closer than
///    `tolerance::CAPTURE.corner_spacing_rel_h` cells to another one is a feature the grid does not
///    resolve (the end of a needle, a step lower than a cell): it gets no node, and its curves no
///    chain. Returns node -> corner position and corner vertex -> node.
fn place_corners(
    graph: &BoundaryGraph,
    solid: &Surface,
    features: &FeatureModel,
    h: f64,
    stats: &mut AssignStats,
) -> (BTreeMap<u32, DVec3>, HashMap<u32, u32>) {
    let reach = tolerance::CAPTURE.chain_band_rel_h * h;
    let q = tolerance::CAPTURE.order_quantum_rel_h * h;
    let key = |p: DVec3| point_key(p, q);
    let cmp = key_cmp;
    let mut corner_node: BTreeMap<u32, DVec3> = BTreeMap::new();
    let mut node_of_vertex: HashMap<u32, u32> = HashMap::new();
    let spacing = tolerance::CAPTURE.corner_spacing_rel_h * h;
    let corner_pos: Vec<DVec3> = features.corners.iter().map(|k| solid.vertices[k.vertex as usize]).collect();
    let mut corner_grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (i, p) in corner_pos.iter().enumerate() {
        corner_grid.entry((*p / spacing).floor().to_array().map(|c| c as i64)).or_default().push(i);
    }
    let crowded = |i: usize| {
        let k = (corner_pos[i] / spacing).floor().to_array().map(|c| c as i64);
        (-1..=1).any(|dz| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    corner_grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]).is_some_and(|l| {
                        l.iter().any(|&j| j != i && (corner_pos[j] - corner_pos[i]).length() < spacing)
                    })
                })
            })
        })
    };
    let mut corner_order: Vec<usize> = (0..features.corners.len()).collect();
    corner_order.sort_by(|&i, &j| cmp(&key(corner_pos[i]), &key(corner_pos[j])));
    for i in corner_order {
        let k = &features.corners[i];
        if crowded(i) {
            stats.corners_too_close += 1;
            continue;
        }
        let p = corner_pos[i];
        if let Some(n) = graph.nearest(p, reach, |n| !corner_node.contains_key(&n)) {
            corner_node.insert(n, p);
            node_of_vertex.insert(k.vertex, n);
        }
    }
    stats.corners_placed = corner_node.len();

    (corner_node, node_of_vertex)
}

/// 2. The order the curves are chained in: longest first (ties in the frame's order). A long
/// curve has the most nodes to thread between other chains and few ways to do it; a short one
/// between two corners finds a path among what is left. Over 21 runs of four parts at
/// several sizes, open curves first then loops, each in the frame's order, left out 146 curves
/// and this 90. Evidence: fixtures (docs/tolerances.md). Returns the solid's
/// directed edges, each curve's vertices from its first point in the frame's order, and the order.
fn curve_order(
    solid: &Surface,
    features: &FeatureModel,
    q: f64,
) -> (HashMap<(u32, u32), u32>, Vec<Vec<u32>>, Vec<usize>) {
    let key = |p: DVec3| point_key(p, q);
    let cmp = key_cmp;
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(solid.triangles.len() * 3);
    for (t, tri) in solid.triangles.iter().enumerate() {
        for i in 0..3 {
            directed.insert((tri[i], tri[(i + 1) % 3]), t as u32);
        }
    }
    // Each curve's vertices from its first point in that order (a loop: from its first vertex,
    // towards the first of its two neighbours).
    let vkey = |v: u32| key(solid.vertices[v as usize]);
    let canonical: Vec<Vec<u32>> = features
        .curves
        .iter()
        .map(|c| {
            let mut v = c.vertices.clone();
            if c.closed {
                let first = (0..v.len()).min_by(|&i, &j| cmp(&vkey(v[i]), &vkey(v[j]))).unwrap();
                v.rotate_left(first);
                if v.len() > 2 && cmp(&vkey(v[v.len() - 1]), &vkey(v[1])).is_lt() {
                    v[1..].reverse();
                }
            } else if cmp(&vkey(*v.last().unwrap()), &vkey(v[0])).is_lt() {
                v.reverse();
            }
            v
        })
        .collect();
    let mut order: Vec<usize> = (0..features.curves.len()).collect();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (&canonical[a], &canonical[b]);
        // Longest first, in whole units of the order quantum.
        let length = |c: usize| (features.curves[c].length / q).round();
        length(b).total_cmp(&length(a)).then(cmp(&vkey(ka[0]), &vkey(kb[0]))).then(cmp(&vkey(ka[1]), &vkey(kb[1])))
    });
    (directed, canonical, order)
}

/// The chains of every curve. A curve that finds no path has had its nodes taken by chains before
/// it that could have run elsewhere. Chained again with the curves left out so far first, up to
/// `tolerance::CAPTURE.chain_reorders` times, the pass that leaves the fewest out is kept: at a
/// pocket corner rounded far tighter than a cell, where three curves meet and the floor's chain had
/// climbed onto the nodes of the edge's, the fourth pass chains every curve.
fn chain_with_reorders(x: &Curves, order: &[usize], stats: &mut AssignStats) -> Chaining {
    let chain_all = |order: &[usize]| chain_all(x, order);
    let mut best = chain_all(order);
    let mut first: Vec<usize> = Vec::new();
    let mut last = best.left_out.clone();
    for _ in 0..tolerance::CAPTURE.chain_reorders {
        let stuck: Vec<usize> = last.iter().filter(|(_, why)| *why == NO_PATH).map(|&(c, _)| c as usize).collect();
        let new: Vec<usize> = stuck.into_iter().filter(|c| !first.contains(c)).collect();
        if new.is_empty() {
            break;
        }
        first.extend(new);
        let again: Vec<usize> =
            first.iter().copied().chain(order.iter().copied().filter(|c| !first.contains(c))).collect();
        let next = chain_all(&again);
        last = next.left_out.clone();
        if next.left_out.len() < best.left_out.len() {
            stats.chains_rerouted += best.left_out.len() - next.left_out.len();
            best = next;
        }
    }
    best
}

/// 3. Regions of quads across edges that are not on a chain, and their patches. A patch is
/// connected, so a patch named by two regions means the grid does not resolve it (a hole
/// narrower than the cells it is sculpted from, filled in): its curves lose their chains (taken
/// from `chains`: node -> curve, chain edge -> curve, labelled edges) and the regions are found
/// again. Returns the patch of every quad.
#[allow(clippy::type_complexity)]
fn patches_by_region(
    quads: &[[u32; 4]],
    graph: &BoundaryGraph,
    features: &FeatureModel,
    nearest_patch: &[u32],
    chains: &mut (HashMap<u32, u32>, HashMap<(u32, u32), u32>, Vec<((u32, u32), [u32; 2], u32)>),
    stats: &mut AssignStats,
) -> Vec<u32> {
    let (node_curve, chain_edge, labelled) = chains;
    let quad_patch = loop {
        // The patches beside the curves left out: only a region whose quads lie near one of them
        // can hold a patch that lost its curves.
        let lost: BTreeSet<u32> =
            stats.curves_left_out.iter().flat_map(|&(c, _)| features.curves[c as usize].patches).collect();
        let (quad_patch, region_of_patch, n_regions, by_nearest) =
            label_regions(quads, &graph.edge_quad, chain_edge, labelled, nearest_patch, &lost);
        stats.regions = n_regions;
        stats.regions_by_nearest_patch = by_nearest;
        let split: Vec<u32> = region_of_patch.iter().filter(|(_, rs)| rs.len() > 1).map(|(&p, _)| p).collect();
        if split.is_empty() {
            break quad_patch;
        }
        let drop: HashSet<u32> =
            labelled.iter().filter(|(_, lr, _)| lr.iter().any(|p| split.contains(p))).map(|&(_, _, c)| c).collect();
        let mut dropped: Vec<u32> = drop.iter().copied().collect();
        dropped.sort_unstable();
        for c in dropped {
            stats.curves_left_out.push((c, "the grid does not resolve a face beside it"));
            stats.curves_chained -= 1;
        }
        labelled.retain(|(_, _, c)| !drop.contains(c));
        chain_edge.retain(|_, c| !drop.contains(c));
        node_curve.retain(|_, c| !drop.contains(c));
    };
    quad_patch
}

/// Regions of `quads` across the edges that are not chain edges, and the patch of every quad: a
/// region takes the one patch its chains name (the quad left of a directed chain edge gets the
/// curve's left patch) if no curve beside a patch its quads lie nearest was left out (`lost`), or
/// else if at least `tolerance::CAPTURE.region_min_share` of its quads lie nearest that patch; a
/// region no chain names takes its most common nearest patch if that has
/// `tolerance::CAPTURE.region_unlabelled_share`; any other region is assigned quad by quad. Returns
/// the patches, the regions each patch was given to (by their first quad), the number of regions
/// and how many were assigned quad by quad.
#[allow(clippy::type_complexity)]
fn label_regions(
    quads: &[[u32; 4]],
    edge_quad: &HashMap<(u32, u32), u32>,
    chain_edge: &HashMap<(u32, u32), u32>,
    labelled: &[((u32, u32), [u32; 2], u32)],
    nearest_patch: &[u32],
    lost: &BTreeSet<u32>,
) -> (Vec<u32>, BTreeMap<u32, Vec<u32>>, usize, usize) {
    let mut parent: Vec<u32> = (0..quads.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for (qi, q) in quads.iter().enumerate() {
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            if a > b || chain_edge.contains_key(&(a, b)) {
                continue;
            }
            let other = edge_quad[&(b, a)];
            let (x, y) = (find(&mut parent, qi as u32), find(&mut parent, other));
            if x != y {
                parent[x.max(y) as usize] = x.min(y);
            }
        }
    }
    let region: Vec<u32> = (0..quads.len() as u32).map(|q| find(&mut parent, q)).collect();
    let mut quad_label: HashMap<u32, u32> = HashMap::new();
    let mut region_labels: BTreeMap<u32, BTreeMap<u32, usize>> = BTreeMap::new();
    for &((a, b), [l, r], _) in labelled {
        for (q, p) in [(edge_quad[&(a, b)], l), (edge_quad[&(b, a)], r)] {
            quad_label.insert(q, p);
            *region_labels.entry(region[q as usize]).or_default().entry(p).or_default() += 1;
        }
    }
    let mut members: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for (q, &r) in region.iter().enumerate() {
        members.entry(r).or_default().push(q as u32);
    }
    let mut quad_patch = nearest_patch.to_vec();
    let mut region_of_patch: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    let mut by_nearest = 0;
    for (r, qs) in &members {
        let labels = region_labels.get(r);
        let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
        for &q in qs {
            *votes.entry(nearest_patch[q as usize]).or_default() += 1;
        }
        let share = |p: u32| votes.get(&p).copied().unwrap_or(0) as f64 / qs.len() as f64;
        let chosen = match labels {
            Some(l) if l.len() == 1 => {
                let p = *l.keys().next().unwrap();
                // A region whose quads mostly lie nearer another patch holds a patch whose
                // curves were left out: keep it quad by quad. With every curve round the patches
                // its quads lie near chained, the chains name it: a staircase between two chains
                // has risers nearer the patch across the curve, which must not go there.
                let trusted = votes.keys().all(|q| !lost.contains(q));
                (trusted || share(p) >= tolerance::CAPTURE.region_min_share).then_some(p)
            }
            Some(_) => None,
            None => {
                let (&p, _) = votes.iter().max_by_key(|(p, n)| (**n, Reverse(**p))).unwrap();
                (share(p) >= tolerance::CAPTURE.region_unlabelled_share).then_some(p)
            }
        };
        match chosen {
            Some(p) => {
                qs.iter().for_each(|&q| quad_patch[q as usize] = p);
                if labels.is_some() {
                    region_of_patch.entry(p).or_default().push(*r);
                }
            }
            None => {
                by_nearest += 1;
                for &q in qs {
                    if let Some(&p) = quad_label.get(&q) {
                        quad_patch[q as usize] = p;
                    }
                }
            }
        }
    }
    (quad_patch, region_of_patch, members.len(), by_nearest)
}

/// The nearest-patch strategy: every quad on the patch of the triangle nearest its centre, and
/// chains only where the sculpted boundary itself already folds along a convex CAD edge (two
/// quads lying exactly on the surface, on different patches, the second behind the first); a
/// corner where three such chains meet next to a CAD corner of the same three patches. Curves the
/// grid does not follow are left to the nearest-point fit.
pub fn assign_nearest(
    nodes: &[DVec3],
    quads: &[[u32; 4]],
    nearest_patch: &[u32],
    quad_on_surface: &[bool],
    solid: &Surface,
    features: &FeatureModel,
) -> Assignment {
    let mut stats = AssignStats { corners: features.corners.len(), ..Default::default() };
    let mut edge_quad: HashMap<(u32, u32), u32> = HashMap::with_capacity(quads.len() * 4);
    for (qi, q) in quads.iter().enumerate() {
        for i in 0..4 {
            edge_quad.insert((q[i], q[(i + 1) % 4]), qi as u32);
        }
    }
    let curve_of_pair: BTreeMap<[u32; 2], u32> =
        features.curves.iter().enumerate().rev().map(|(c, k)| (k.patches, c as u32)).collect();
    let centre = |q: usize| quads[q].iter().map(|&n| nodes[n as usize]).sum::<DVec3>() * 0.25;
    let mut chain_edge: HashMap<(u32, u32), u32> = HashMap::new();
    for (qi, q) in quads.iter().enumerate() {
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            let other = edge_quad[&(b, a)] as usize;
            let (p1, p2) = (nearest_patch[qi], nearest_patch[other]);
            if a > b || p1 == p2 || !quad_on_surface[qi] || !quad_on_surface[other] {
                continue;
            }
            let p = q.map(|n| nodes[n as usize]);
            if (p[2] - p[0]).cross(p[3] - p[1]).dot(centre(other) - centre(qi)) >= 0.0 {
                continue;
            }
            if let Some(&c) = curve_of_pair.get(&[p1.min(p2), p1.max(p2)]) {
                chain_edge.insert((a, b), c);
            }
        }
    }
    let mut node_curve: HashMap<u32, u32> = HashMap::new();
    let mut degree: BTreeMap<u32, usize> = BTreeMap::new();
    for (&(a, b), &c) in &chain_edge {
        for n in [a, b] {
            node_curve.insert(n, c);
            *degree.entry(n).or_default() += 1;
        }
    }
    // Corners: each CAD corner's patches, for the nodes where three chains meet.
    let mut corner_sets: BTreeMap<u32, Vec<u32>> = features.corners.iter().map(|k| (k.vertex, Vec::new())).collect();
    for (t, tri) in solid.triangles.iter().enumerate() {
        for v in tri {
            if let Some(list) = corner_sets.get_mut(v) {
                list.push(features.triangle_patch[t]);
            }
        }
    }
    corner_sets.values_mut().for_each(|l| {
        l.sort_unstable();
        l.dedup();
    });
    let mut around: HashMap<u32, Vec<u32>> = HashMap::new();
    for (qi, q) in quads.iter().enumerate() {
        for &n in q {
            if degree.get(&n) == Some(&3) {
                around.entry(n).or_default().push(nearest_patch[qi]);
            }
        }
    }
    let mut corner_node = BTreeMap::new();
    for (&n, _) in degree.iter().filter(|(_, &d)| d == 3) {
        let mut ps = around[&n].clone();
        ps.sort_unstable();
        ps.dedup();
        let p = nodes[n as usize];
        let best = corner_sets
            .iter()
            .filter(|(_, set)| ps.len() == 3 && ps.iter().all(|x| set.contains(x)))
            .map(|(&v, _)| solid.vertices[v as usize])
            .min_by(|a, b| (*a - p).length().total_cmp(&(*b - p).length()));
        if let Some(c) = best {
            corner_node.insert(n, c);
            node_curve.remove(&n);
        }
    }
    stats.corners_placed = corner_node.len();
    stats.curves = features.curves.iter().filter(|c| c.patches[0] != c.patches[1]).count();
    let mut chained: Vec<u32> = chain_edge.values().copied().collect();
    chained.sort_unstable();
    chained.dedup();
    stats.curves_chained = chained.len();
    stats.regions = 0;
    Assignment {
        quad_patch: nearest_patch.to_vec(),
        corner_node,
        node_curve,
        chain_edge,
        chains_are_paths: false,
        stats,
    }
}

/// What the paper's rule for ambiguous moves decided.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct PaperStats {
    /// Boundary nodes whose nearest patch is about a cell away (at least half a cell).
    pub ambiguous_nodes: usize,
    /// Of those, the nodes sent to another patch within three cells, after their neighbours.
    pub moved_elsewhere: usize,
}

/// The patch of every boundary quad by the sculpting paper's rule for ambiguous moves (its
/// section 4), node by node: each boundary node's distances to the patches near it (those of the
/// quads around it and around its neighbours) give the nearest, at `d`, and the others in order.
/// A node with `d` under half a cell simply moves there. A node about a cell from its nearest
/// patch (`d >= h / 2`) looks at the patches within three cells: if a neighbour already went to
/// one of them, it follows (the one most of its neighbours took); if none has, it takes one that
/// a neighbour can reach within a cell; else it keeps the nearest. Nodes are decided nearest
/// first, so that each ambiguous node sees its unambiguous neighbours. A quad then takes the
/// patch most of its nodes went to (ties: its own nearest patch). `distances(items)` gives the
/// distance from each `(patch, point)` to that patch.
pub fn paper_patches<E>(
    nodes: &[DVec3],
    quads: &[[u32; 4]],
    nearest_patch: &[u32],
    h: f64,
    distances: impl Fn(&[(u32, DVec3)]) -> Result<Vec<f64>, E>,
) -> Result<(Vec<u32>, PaperStats), E> {
    // Boundary nodes, their quads and their neighbours.
    let mut node_quads: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    let mut nbrs: BTreeMap<u32, BTreeSet<u32>> = BTreeMap::new();
    for (qi, q) in quads.iter().enumerate() {
        for i in 0..4 {
            node_quads.entry(q[i]).or_default().push(qi as u32);
            nbrs.entry(q[i]).or_default().extend([q[(i + 1) % 4], q[(i + 3) % 4]]);
        }
    }
    let boundary: Vec<u32> = node_quads.keys().copied().collect();
    let candidates: Vec<Vec<u32>> = boundary
        .iter()
        .map(|n| {
            let mut c: Vec<u32> = std::iter::once(n)
                .chain(nbrs[n].iter())
                .flat_map(|m| node_quads[m].iter().map(|&q| nearest_patch[q as usize]))
                .collect();
            c.sort_unstable();
            c.dedup();
            c
        })
        .collect();
    let items: Vec<(u32, DVec3)> =
        boundary.iter().zip(&candidates).flat_map(|(&n, cs)| cs.iter().map(move |&p| (p, nodes[n as usize]))).collect();
    let dist = distances(&items)?;
    // Per node: (distance, patch), nearest first (`items` holds each node's candidates in turn).
    let mut rest = &dist[..];
    let options: Vec<Vec<(f64, u32)>> = candidates
        .iter()
        .map(|cs| {
            let (mine, more) = rest.split_at(cs.len());
            rest = more;
            let mut o: Vec<(f64, u32)> = mine.iter().copied().zip(cs.iter().copied()).collect();
            o.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            o
        })
        .collect();
    let index: HashMap<u32, usize> = boundary.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let mut order: Vec<usize> = (0..boundary.len()).collect();
    order.sort_by(|&a, &b| options[a][0].0.total_cmp(&options[b][0].0).then(a.cmp(&b)));
    let mut target: Vec<Option<u32>> = vec![None; boundary.len()];
    let mut stats = PaperStats::default();
    for i in order {
        let (d, nearest) = options[i][0];
        if d < tolerance::CAPTURE.paper_ambiguous_rel_h * h {
            target[i] = Some(nearest);
            continue;
        }
        stats.ambiguous_nodes += 1;
        let within: Vec<u32> =
            options[i].iter().filter(|o| o.0 < tolerance::CAPTURE.paper_reach_rel_h * h).map(|o| o.1).collect();
        let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
        for m in &nbrs[&boundary[i]] {
            if let Some(t) = target[index[m]].filter(|t| within.contains(t)) {
                *votes.entry(t).or_default() += 1;
            }
        }
        let pick = match votes.iter().max_by_key(|(p, k)| (**k, Reverse(**p))) {
            Some((&p, _)) => p,
            // No neighbour has gone to one of them: a neighbour that can reach one of them
            // within a cell shows the way.
            None => nbrs[&boundary[i]]
                .iter()
                .map(|m| options[index[m]][0])
                .filter(|&(dm, t)| dm < tolerance::CAPTURE.paper_neighbour_rel_h * h && within.contains(&t))
                .map(|(_, t)| t)
                .next()
                .unwrap_or(nearest),
        };
        if pick != nearest {
            stats.moved_elsewhere += 1;
        }
        target[i] = Some(pick);
    }
    let quad_patch = quads
        .iter()
        .enumerate()
        .map(|(qi, q)| {
            let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
            q.iter().for_each(|n| *votes.entry(target[index[n]].unwrap()).or_default() += 1);
            let own = nearest_patch[qi];
            let best = votes.values().copied().max().unwrap();
            if votes.get(&own) == Some(&best) {
                own
            } else {
                *votes.iter().find(|(_, &k)| k == best).unwrap().0
            }
        })
        .collect();
    Ok((quad_patch, stats))
}
