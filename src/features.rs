//! The feature graph of a solid's triangulation: what the CAD model's B-rep was, recovered.
//!
//! - **Sharp edges**: triangle edges whose two normals differ by more than the feature angle.
//! - **Patches**: maximal sets of triangles connected across edges that are not sharp; each knows
//!   its area, whether it is planar and (if so) its normal.
//! - **Corners**: vertices with three or more sharp edges, with exactly one (a curve ends
//!   there), or with two that turn by more than the feature angle or separate different patches;
//!   and, once the cell size is known, the tight turns of convex curves (rounded tips far smaller
//!   than a cell, [`FeatureModel::with_tight_turns`]).
//! - **Curves**: maximal chains of sharp edges between corners; chains with no corner are closed
//!   loops. Each curve knows its two patches and whether it is straight. Once the cell size is
//!   known, a rounded edge far narrower than a cell between two tight turns is a curve too
//!   ([`FeatureModel::with_tight_folds`]).
//!
//! Numbers are in the order of the surface's canonical triangle and vertex order, so the graph
//! does not depend on the order of the input file.
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;

#[derive(Debug, Clone, serde::Serialize)]
pub struct Patch {
    pub triangles: usize,
    pub area: f64,
    pub planar: bool,
    /// Area-weighted mean outward normal (unit).
    pub normal: [f64; 3],
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Curve {
    /// Surface vertex ids along the curve; for a closed curve the first is not repeated.
    pub vertices: Vec<u32>,
    pub closed: bool,
    /// The patches on its two sides (equal for a seam inside one patch).
    pub patches: [u32; 2],
    pub straight: bool,
    /// Every sharp edge of the curve is convex (the solid's angle there is below 180 degrees).
    pub convex: bool,
    pub length: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Corner {
    pub vertex: u32,
    pub position: [f64; 3],
    /// How many sharp edges meet there.
    pub valence: usize,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct FeatureModel {
    pub feature_angle_deg: f64,
    pub sharp_edges: usize,
    pub patches: Vec<Patch>,
    /// Patch of every triangle.
    #[serde(skip)]
    pub triangle_patch: Vec<u32>,
    pub curves: Vec<Curve>,
    pub corners: Vec<Corner>,
    /// Every sharp edge with its two patches and whether it is convex.
    #[serde(skip)]
    pub sharp: Vec<SharpEdge>,
    /// Vertices made corners at the scale of the cells (tight turns), sorted.
    #[serde(skip)]
    extra_corners: Vec<u32>,
    /// Edges made sharp at the scale of the cells (tight folds), sorted.
    #[serde(skip)]
    folds: Vec<[u32; 2]>,
}

/// A tight turn of a curve: the vertex, and the axis the curve turns about there (unit).
struct Turn {
    vertex: u32,
    axis: DVec3,
}

impl FeatureModel {
    /// The tight turns of the open curves that `which` picks: where a curve turns by more than the
    /// feature angle between the chords that reach `window` along it on either side. The sharpest
    /// turn wins; none comes closer than `spacing` along its curve to another one or to the
    /// curve's ends.
    fn tight_turns(&self, s: &Surface, window: f64, spacing: f64, which: impl Fn(&Curve) -> bool) -> Vec<Turn> {
        let cos_limit = self.feature_angle_deg.to_radians().cos();
        let mut turns: Vec<Turn> = Vec::new();
        for c in self.curves.iter().filter(|c| which(c) && !c.closed && c.vertices.len() >= 3) {
            let pts: Vec<DVec3> = c.vertices.iter().map(|&v| s.vertices[v as usize]).collect();
            let mut arc = vec![0.0f64; pts.len()];
            for i in 1..pts.len() {
                arc[i] = arc[i - 1] + (pts[i] - pts[i - 1]).length();
            }
            let total = arc[pts.len() - 1];
            let at = |t: f64| {
                let t = t.clamp(0.0, total);
                let i = arc.partition_point(|&a| a <= t).clamp(1, pts.len() - 1);
                let len = arc[i] - arc[i - 1];
                let f = if len > 0.0 { (t - arc[i - 1]) / len } else { 0.0 };
                pts[i - 1].lerp(pts[i], f)
            };
            // The chords' directions at each inner vertex far enough from the ends.
            let mut cand: Vec<(f64, usize, DVec3)> = (1..pts.len() - 1)
                .filter(|&i| arc[i] >= spacing && total - arc[i] >= spacing)
                .filter_map(|i| {
                    let d0 = (pts[i] - at(arc[i] - window)).normalize_or_zero();
                    let d1 = (at(arc[i] + window) - pts[i]).normalize_or_zero();
                    let cos = d0.dot(d1);
                    (cos < cos_limit).then(|| (cos, i, d0.cross(d1).normalize_or_zero()))
                })
                .collect();
            cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut chosen: Vec<usize> = Vec::new();
            for (_, i, axis) in cand {
                if chosen.iter().all(|&j| (arc[i] - arc[j]).abs() >= spacing) {
                    chosen.push(i);
                    turns.push(Turn { vertex: c.vertices[i], axis });
                }
            }
        }
        turns
    }

    /// The model with a corner at each tight turn of an open convex curve (and, with `reentrant`,
    /// of an open re-entrant one; see `tight_turns`): a rounded tip whose radius is well under a
    /// cell, tessellated by edges that each turn a little. Such a tip is a corner of the part at
    /// the scale of the cells: a chain of mesh edges with no node there cuts across it. At a
    /// re-entrant tip (a pocket's corner rounded far tighter than a cell) the boundary may have no
    /// room for the chains of both halves: the pipeline keeps those corners only where every
    /// curve the model without them chains is chained with them too.
    pub fn with_tight_turns(self, s: &Surface, window: f64, spacing: f64, reentrant: bool) -> FeatureModel {
        let turns = self.tight_turns(s, window, spacing, |c| c.convex || reentrant);
        if turns.is_empty() {
            return self;
        }
        let mut extra: Vec<u32> = self.extra_corners.iter().copied().chain(turns.iter().map(|t| t.vertex)).collect();
        extra.sort_unstable();
        extra.dedup();
        features_with(s, self.feature_angle_deg, &extra, &self.folds)
    }

    /// The vertices made corners at tight turns in `self` but not in `base` (sorted).
    pub fn turns_beyond(&self, base: &FeatureModel) -> Vec<u32> {
        self.extra_corners.iter().copied().filter(|v| base.extra_corners.binary_search(v).is_err()).collect()
    }

    /// The corners made at tight turns where one curve goes on through them (two sharp edges, the
    /// same two patches either side): a rounded tip, a corner at the scale of the cells but no
    /// corner of the part. Each with the patches of its curve, in corner order.
    pub fn turn_corners(&self) -> Vec<(u32, [u32; 2])> {
        self.corners
            .iter()
            .filter(|k| k.valence == 2 && self.extra_corners.binary_search(&k.vertex).is_ok())
            .filter_map(|k| {
                let mut ends = self.curves.iter().filter(|c| {
                    !c.closed && (c.vertices.first() == Some(&k.vertex) || c.vertices.last() == Some(&k.vertex))
                });
                let first = ends.next()?.patches;
                ends.all(|c| c.patches == first).then_some((k.vertex, first))
            })
            .collect()
    }

    /// The model with corners also at `turns` (vertices, as [`Self::turns_beyond`] gives them).
    pub fn with_turns(self, s: &Surface, turns: &[u32]) -> FeatureModel {
        if turns.is_empty() {
            return self;
        }
        let mut extra: Vec<u32> = self.extra_corners.iter().chain(turns).copied().collect();
        extra.sort_unstable();
        extra.dedup();
        features_with(s, self.feature_angle_deg, &extra, &self.folds)
    }

    /// The model with a curve along each tight fold: a rounded edge of the part whose radius is
    /// well under a cell (a pocket's wall turning round a cusp), tessellated by parallel edges
    /// that each turn a little, so that no edge of it is sharp. Each end of such a fold is a tight
    /// turn (see `tight_turns`) of a curve that crosses it, and the two curves turn about the
    /// fold's direction. A fold joins two tight turns of different curves, closer than
    /// [`tolerance::Input::fold_max_rel_h`] cells, by the shortest path of smooth surface edges between
    /// them, if that path is no longer than [`tolerance::Input::fold_straight`] times their distance,
    /// touches no other curve and both turns' axes lie within [`tolerance::Input::fold_axis_deg`] of
    /// it; shortest folds first, a turn in one fold at most. At the scale of the cells the fold is
    /// a sharp edge between two corners: without its curve, the mesh cuts across it. Returns the
    /// model and how many folds it found.
    pub fn with_tight_folds(self, s: &Surface, window: f64, spacing: f64, h: f64) -> (FeatureModel, usize) {
        let turns = self.tight_turns(s, window, spacing, |_| true);
        if turns.len() < 2 {
            return (self, 0);
        }
        let mut on_curve = vec![u32::MAX; s.vertices.len()];
        for (i, c) in self.curves.iter().enumerate() {
            for &v in &c.vertices {
                on_curve[v as usize] = i as u32;
            }
        }
        let sharp: std::collections::HashSet<(u32, u32)> =
            self.sharp.iter().map(|e| (e.v[0].min(e.v[1]), e.v[0].max(e.v[1]))).collect();
        let mut next: Vec<Vec<u32>> = vec![Vec::new(); s.vertices.len()];
        for tri in &s.triangles {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if !sharp.contains(&(a.min(b), a.max(b))) {
                    next[a as usize].push(b);
                }
            }
        }
        for n in next.iter_mut() {
            n.sort_unstable();
            n.dedup();
        }
        let turn_at: std::collections::HashMap<u32, usize> =
            turns.iter().enumerate().map(|(i, t)| (t.vertex, i)).collect();
        let reach = tolerance::INPUT.fold_max_rel_h * h * tolerance::INPUT.fold_straight;
        let axis_cos = tolerance::INPUT.fold_axis_deg.to_radians().cos();
        // Candidate folds: (length, first turn, second turn, path of vertices).
        let mut cand: Vec<(f64, usize, usize, Vec<u32>)> = Vec::new();
        for (i, t) in turns.iter().enumerate() {
            // Dijkstra from the turn over smooth edges, through vertices on no curve.
            let mut dist: std::collections::HashMap<u32, (f64, u32)> = std::collections::HashMap::new();
            let mut heap = std::collections::BinaryHeap::new();
            dist.insert(t.vertex, (0.0, u32::MAX));
            heap.push((std::cmp::Reverse(OrdF64(0.0)), t.vertex));
            while let Some((std::cmp::Reverse(OrdF64(d)), v)) = heap.pop() {
                if d > dist[&v].0 {
                    continue;
                }
                if v != t.vertex && on_curve[v as usize] != u32::MAX {
                    continue; // a curve's vertex ends the path: a turn, or no fold
                }
                for &w in &next[v as usize] {
                    let nd = d + (s.vertices[w as usize] - s.vertices[v as usize]).length();
                    if nd <= reach && dist.get(&w).map_or(true, |&(o, _)| nd < o) {
                        dist.insert(w, (nd, v));
                        heap.push((std::cmp::Reverse(OrdF64(nd)), w));
                    }
                }
            }
            let a = s.vertices[t.vertex as usize];
            let mut ends: Vec<(u32, f64)> = dist.iter().map(|(&v, &(d, _))| (v, d)).collect();
            ends.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
            for (v, d) in ends {
                let Some(&j) = turn_at.get(&v) else { continue };
                if j <= i || on_curve[v as usize] == on_curve[t.vertex as usize] {
                    continue;
                }
                let chord = s.vertices[v as usize] - a;
                let dir = chord.normalize_or_zero();
                if chord.length() > tolerance::INPUT.fold_max_rel_h * h
                    || d > tolerance::INPUT.fold_straight * chord.length()
                    || t.axis.dot(dir).abs() < axis_cos
                    || turns[j].axis.dot(dir).abs() < axis_cos
                {
                    continue;
                }
                let mut path = vec![v];
                while let Some(&(_, p)) = dist.get(path.last().unwrap()).filter(|&&(_, p)| p != u32::MAX) {
                    path.push(p);
                }
                cand.push((d, i, j, path));
                break;
            }
        }
        cand.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
        let mut used = vec![false; turns.len()];
        let mut folds = self.folds.clone();
        let mut found = 0;
        for (_, i, j, path) in cand {
            if used[i] || used[j] {
                continue;
            }
            used[i] = true;
            used[j] = true;
            found += 1;
            folds.extend(path.windows(2).map(|w| [w[0].min(w[1]), w[0].max(w[1])]));
        }
        if found == 0 {
            return (self, 0);
        }
        folds.sort_unstable();
        folds.dedup();
        (features_with(s, self.feature_angle_deg, &self.extra_corners, &folds), found)
    }
}

/// An `f64` ordered by `total_cmp`, for the fold search's heap.
#[derive(PartialEq)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// A sharp triangle edge: its vertices, the patches on its two sides (sorted), and whether the
/// solid's angle there is below 180 degrees (convex, like a box edge) or above (re-entrant).
#[derive(Debug, Clone, Copy)]
pub struct SharpEdge {
    pub v: [u32; 2],
    pub patches: [u32; 2],
    pub convex: bool,
}

/// CAD corners closer than a spacing to another one: the grid cannot give each a node (see
/// `hex::capture::assign`), so the features between them go uncaptured at that cell size.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CrowdedCorners {
    /// Corners with another within the spacing.
    pub count: usize,
    /// The distance between the closest two, and the point half-way between them.
    pub closest: f64,
    pub near: [f64; 3],
}

impl FeatureModel {
    /// The corners closer than `spacing` to another one (none: `None`), found by a sweep along x.
    pub fn crowded_corners(&self, spacing: f64) -> Option<CrowdedCorners> {
        let p: Vec<DVec3> = self.corners.iter().map(|k| DVec3::from_array(k.position)).collect();
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_by(|&i, &j| p[i].x.total_cmp(&p[j].x).then(i.cmp(&j)));
        let mut crowded = vec![false; p.len()];
        let mut best: Option<(f64, DVec3)> = None;
        for (a, &i) in order.iter().enumerate() {
            for &j in order[a + 1..].iter().take_while(|&&j| p[j].x - p[i].x < spacing) {
                let d = p[i].distance(p[j]);
                if d < spacing {
                    (crowded[i], crowded[j]) = (true, true);
                    if best.is_none_or(|(b, _)| d < b) {
                        best = Some((d, (p[i] + p[j]) * 0.5));
                    }
                }
            }
        }
        best.map(|(closest, near)| CrowdedCorners {
            count: crowded.iter().filter(|&&c| c).count(),
            closest,
            near: near.to_array(),
        })
    }

    pub fn planar_patches(&self) -> usize {
        self.patches.iter().filter(|p| p.planar).count()
    }

    /// Each curve's patches exist, every corner ends at least one curve, curves are chains of
    /// distinct vertices.
    pub fn validate(&self) -> Result<(), String> {
        for (i, c) in self.curves.iter().enumerate() {
            if c.patches.iter().any(|&p| p as usize >= self.patches.len()) {
                return Err(format!("curve {i} refers to a missing patch"));
            }
            if c.vertices.len() < 2 {
                return Err(format!("curve {i} has fewer than two vertices"));
            }
            let mut v = c.vertices.clone();
            v.sort_unstable();
            v.dedup();
            if v.len() != c.vertices.len() {
                return Err(format!("curve {i} visits a vertex twice"));
            }
        }
        for k in &self.corners {
            let ends = self
                .curves
                .iter()
                .filter(|c| !c.closed && (c.vertices[0] == k.vertex || *c.vertices.last().unwrap() == k.vertex))
                .count();
            if ends == 0 {
                return Err(format!("corner at vertex {} ends no curve", k.vertex));
            }
        }
        Ok(())
    }
}

struct Edge {
    v: [u32; 2],
    t: [u32; 2],
}

pub fn features(s: &Surface, feature_angle_deg: f64) -> FeatureModel {
    features_with(s, feature_angle_deg, &[], &[])
}

/// [`features`] with the vertices of `extra` (sorted) made corners and the edges of `folds`
/// (sorted, each `[low, high]`) made sharp as well.
fn features_with(s: &Surface, feature_angle_deg: f64, extra: &[u32], folds: &[[u32; 2]]) -> FeatureModel {
    let cos_limit = feature_angle_deg.to_radians().cos();
    // Undirected edges with their two triangles (the surface guarantees exactly two).
    let mut half: Vec<((u32, u32), u32)> = Vec::with_capacity(s.triangles.len() * 3);
    for (t, tri) in s.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            half.push(((a.min(b), a.max(b)), t as u32));
        }
    }
    half.sort_unstable();
    let edges: Vec<Edge> =
        half.chunks_exact(2).map(|w| Edge { v: [w[0].0 .0, w[0].0 .1], t: [w[0].1, w[1].1] }).collect();
    let normals: Vec<DVec3> = (0..s.triangles.len()).map(|t| s.normal(t)).collect();
    let sharp: Vec<bool> = edges
        .iter()
        .map(|e| {
            normals[e.t[0] as usize].dot(normals[e.t[1] as usize]) < cos_limit || folds.binary_search(&e.v).is_ok()
        })
        .collect();

    let (triangle_patch, patches) = patches_of(s, &edges, &sharp);

    // Sharp edges around each vertex.
    let mut at_vertex: Vec<Vec<u32>> = vec![Vec::new(); s.vertices.len()];
    for (i, e) in edges.iter().enumerate() {
        if sharp[i] {
            at_vertex[e.v[0] as usize].push(i as u32);
            at_vertex[e.v[1] as usize].push(i as u32);
        }
    }
    let pair = |e: &Edge| {
        let (a, b) = (triangle_patch[e.t[0] as usize], triangle_patch[e.t[1] as usize]);
        [a.min(b), a.max(b)]
    };
    let other = |e: &Edge, v: u32| if e.v[0] == v { e.v[1] } else { e.v[0] };
    let is_corner: Vec<bool> = (0..s.vertices.len())
        .map(|v| match at_vertex[v].len() {
            0 => false,
            2 if extra.binary_search(&(v as u32)).is_ok() => true,
            2 => {
                let (e0, e1) = (&edges[at_vertex[v][0] as usize], &edges[at_vertex[v][1] as usize]);
                let p = s.vertices[v];
                let d0 = (p - s.vertices[other(e0, v as u32) as usize]).normalize_or_zero();
                let d1 = (s.vertices[other(e1, v as u32) as usize] - p).normalize_or_zero();
                d0.dot(d1) < cos_limit || pair(e0) != pair(e1)
            }
            _ => at_vertex[v].len() != 2,
        })
        .collect();
    let corners: Vec<Corner> = (0..s.vertices.len())
        .filter(|&v| is_corner[v])
        .map(|v| Corner { vertex: v as u32, position: s.vertices[v].to_array(), valence: at_vertex[v].len() })
        .collect();

    // Curves: walk from every corner along each unvisited sharp edge to the next corner; what is
    // left are closed loops.
    let mut used = vec![false; edges.len()];
    let mut curves: Vec<Curve> = Vec::new();
    let walk = |start_v: u32, start_e: u32, used: &mut Vec<bool>| -> Curve {
        let mut verts = vec![start_v];
        let (mut v, mut e) = (start_v, start_e);
        let patches = pair(&edges[e as usize]);
        loop {
            used[e as usize] = true;
            v = other(&edges[e as usize], v);
            if v == start_v {
                break; // closed loop
            }
            verts.push(v);
            if is_corner[v as usize] {
                break;
            }
            match at_vertex[v as usize].iter().find(|&&f| !used[f as usize]) {
                Some(&f) => e = f,
                None => break,
            }
        }
        let closed = v == start_v && !is_corner[start_v as usize];
        let length: f64 =
            verts.windows(2).map(|w| (s.vertices[w[1] as usize] - s.vertices[w[0] as usize]).length()).sum::<f64>()
                + if closed {
                    (s.vertices[verts[0] as usize] - s.vertices[*verts.last().unwrap() as usize]).length()
                } else {
                    0.0
                };
        let (a, b) = (s.vertices[verts[0] as usize], s.vertices[*verts.last().unwrap() as usize]);
        let dir = (b - a).normalize_or_zero();
        let straight = !closed
            && verts.iter().all(|&w| {
                let d = s.vertices[w as usize] - a;
                (d - dir * d.dot(dir)).length() <= tolerance::INPUT.straight_rel_diag * s.bbox.diagonal()
            });
        Curve { vertices: verts, closed, patches, straight, convex: false, length }
    };
    for k in &corners {
        for &e in &at_vertex[k.vertex as usize] {
            if !used[e as usize] {
                curves.push(walk(k.vertex, e, &mut used));
            }
        }
    }
    for e in 0..edges.len() {
        if sharp[e] && !used[e] {
            let v = edges[e].v[0];
            curves.push(walk(v, e as u32, &mut used));
        }
    }
    // Convex iff the far corner of one triangle is below the other's plane (outward normals).
    let sharp_list: Vec<SharpEdge> = edges
        .iter()
        .zip(&sharp)
        .filter(|(_, &sh)| sh)
        .map(|(e, _)| {
            let t0 = s.triangles[e.t[0] as usize];
            let t1 = s.triangles[e.t[1] as usize];
            let far = *t1.iter().find(|v| !e.v.contains(v)).unwrap();
            let [a, b, c] = t0.map(|v| s.vertices[v as usize]);
            let convex = crate::predicates::orient3d(a, b, c, s.vertices[far as usize]) > 0;
            SharpEdge { v: e.v, patches: pair(e), convex }
        })
        .collect();
    let convex_edge: std::collections::HashMap<(u32, u32), bool> =
        sharp_list.iter().map(|e| ((e.v[0].min(e.v[1]), e.v[0].max(e.v[1])), e.convex)).collect();
    for c in curves.iter_mut() {
        let n = c.vertices.len();
        let segs = if c.closed { n } else { n - 1 };
        c.convex = (0..segs).all(|i| {
            let (a, b) = (c.vertices[i], c.vertices[(i + 1) % n]);
            convex_edge[&(a.min(b), a.max(b))]
        });
    }
    FeatureModel {
        feature_angle_deg,
        sharp: sharp_list,
        sharp_edges: sharp.iter().filter(|&&x| x).count(),
        patches,
        triangle_patch,
        curves,
        corners,
        extra_corners: extra.to_vec(),
        folds: folds.to_vec(),
    }
}

/// The patches: triangles joined across smooth edges (union-find), numbered by their smallest
/// triangle; each patch's area, normal and whether it is planar. Returns each triangle's patch
/// and the patches.
fn patches_of(s: &Surface, edges: &[Edge], sharp: &[bool]) -> (Vec<u32>, Vec<Patch>) {
    let mut parent: Vec<u32> = (0..s.triangles.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for (e, &sh) in edges.iter().zip(sharp) {
        if !sh {
            let (a, b) = (find(&mut parent, e.t[0]), find(&mut parent, e.t[1]));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
            }
        }
    }
    let mut patch_of_root = vec![u32::MAX; s.triangles.len()];
    let mut triangle_patch = vec![0u32; s.triangles.len()];
    let mut n_patches = 0u32;
    for t in 0..s.triangles.len() {
        let r = find(&mut parent, t as u32) as usize;
        if patch_of_root[r] == u32::MAX {
            patch_of_root[r] = n_patches;
            n_patches += 1;
        }
        triangle_patch[t] = patch_of_root[r];
    }
    let mut area = vec![0.0; n_patches as usize];
    let mut nsum = vec![DVec3::ZERO; n_patches as usize];
    let mut count = vec![0usize; n_patches as usize];
    let mut centroid = vec![DVec3::ZERO; n_patches as usize];
    for t in 0..s.triangles.len() {
        let [a, b, c] = s.triangle(t);
        let cr = (b - a).cross(c - a);
        let p = triangle_patch[t] as usize;
        area[p] += cr.length() * 0.5;
        nsum[p] += cr * 0.5;
        centroid[p] += (a + b + c) / 3.0 * cr.length() * 0.5;
        count[p] += 1;
    }
    let plane_tol = tolerance::INPUT.planar_rel_diag * s.bbox.diagonal();
    let mut max_dev = vec![0.0f64; n_patches as usize];
    let unit: Vec<DVec3> = nsum.iter().map(|n| n.normalize_or_zero()).collect();
    let centre: Vec<DVec3> = centroid.iter().zip(&area).map(|(c, a)| *c / a.max(f64::MIN_POSITIVE)).collect();
    for (t, tri) in s.triangles.iter().enumerate() {
        let p = triangle_patch[t] as usize;
        for &v in tri {
            max_dev[p] = max_dev[p].max((s.vertices[v as usize] - centre[p]).dot(unit[p]).abs());
        }
    }
    let patches: Vec<Patch> = (0..n_patches as usize)
        .map(|p| {
            // Flat means: all normals agree (the area vectors add up to the area, which fails for
            // curved patches even when they are symmetric) and no vertex is off the plane.
            let aligned = nsum[p].length() >= area[p] * tolerance::INPUT.planar_normal_cos;
            Patch {
                triangles: count[p],
                area: area[p],
                planar: aligned && max_dev[p] <= plane_tol,
                normal: unit[p].to_array(),
            }
        })
        .collect();

    (triangle_patch, patches)
}
