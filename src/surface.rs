//! The input as a solid: welded vertices, consistently oriented closed shells, and what was
//! repaired on the way ([`RepairReport`]).
//!
//! Guarantees of a [`Surface`]: every edge is shared by exactly two triangles, traversed in
//! opposite directions (closed, manifold along edges, consistently oriented); outer shells face
//! outwards and cavity shells inwards, so the solid is on the inside of every triangle.
//! Not guaranteed yet: absence of self-intersections, and manifoldness at vertices.
use crate::io::stl::TriangleSoup;
use crate::{predicates, tolerance};
use glam::DVec3;
use std::collections::HashMap;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    pub fn of(points: impl IntoIterator<Item = DVec3>) -> Aabb {
        let mut b = Aabb { min: DVec3::splat(f64::INFINITY), max: DVec3::splat(f64::NEG_INFINITY) };
        for p in points {
            b.min = b.min.min(p);
            b.max = b.max.max(p);
        }
        b
    }
    pub fn diagonal(&self) -> f64 {
        (self.max - self.min).length()
    }
    pub fn extent(&self) -> DVec3 {
        self.max - self.min
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ShellKind {
    /// Bounds a body from outside.
    Outer,
    /// Bounds a void inside a body.
    Cavity,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Shell {
    pub kind: ShellKind,
    /// Indices into [`Surface::triangles`].
    #[serde(skip)]
    pub triangles: Vec<u32>,
    pub triangle_count: usize,
    /// Enclosed volume (positive).
    pub volume: f64,
    /// How many other shells enclose this one.
    pub depth: usize,
    /// Number of handles (through holes): 0 for a sphere-like shell, 1 for a torus.
    pub genus: i64,
}

/// What the surface stage changed, with the first place of each kind.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RepairReport {
    /// Triangle corners merged into an earlier vertex at a different position (within the weld
    /// tolerance; exact copies, which every STL has, are not counted).
    pub vertices_welded: usize,
    /// Triangles dropped because two of their corners welded into one.
    pub collapsed_triangles_dropped: usize,
    /// Exact duplicate triangles dropped (same three vertices).
    pub duplicate_triangles_dropped: usize,
    /// Zero-area triangles (three distinct but collinear corners) dropped.
    pub sliver_triangles_dropped: usize,
    /// Triangles split at a vertex lying on one of their edges (T-junctions, "split edges").
    pub triangles_split: usize,
    /// Triangles flipped to agree with their neighbours' orientation.
    pub triangles_flipped: usize,
    /// Shells reversed as a whole so that the solid lies on their inside.
    pub shells_reversed: usize,
    pub first_dropped_triangle: Option<u32>,
    /// Shells nested an odd number of times (so bounding a void) that the input oriented outwards,
    /// as a body would be: taken as voids.
    pub nested_shells_oriented_outward: usize,
    /// Welding was given up: merging vertices within the weld tolerance made edges non-manifold
    /// or open where the input's own, exactly shared vertices make a closed manifold surface
    /// (distinct vertices that close, as in fine tessellations of spline surfaces). Holds the
    /// number of edges welding broke.
    pub weld_skipped: usize,
}

impl RepairReport {
    /// One line per kind of change, empty when the input needed none.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut say = |n: usize, what: &str| {
            if n > 0 {
                out.push(format!("{n} {what}"));
            }
        };
        say(self.vertices_welded, "near-coincident vertices welded");
        say(self.collapsed_triangles_dropped, "triangles collapsed by welding dropped");
        say(self.duplicate_triangles_dropped, "duplicate triangles dropped");
        say(self.sliver_triangles_dropped, "zero-area triangles dropped");
        say(self.triangles_split, "triangles split at T-junctions");
        say(self.triangles_flipped, "triangles flipped to match their neighbours");
        say(self.shells_reversed, "shells reversed to face away from the solid");
        say(self.nested_shells_oriented_outward, "nested shells oriented like bodies taken as voids");
        say(self.weld_skipped, "edges welding would make non-manifold or open: vertices kept as given, not welded");
        out
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SurfaceError {
    #[error("the surface is not closed: {count} edges belong to one triangle only, the first near ({}) in triangle {triangle}; not a solid (a hole or a triangle soup)", fmt_point(.near))]
    Open { count: usize, near: DVec3, triangle: u32 },
    #[error("the surface is non-manifold: {count} edges are shared by more than two triangles, the first near ({}) in triangle {triangle}", fmt_point(.near))]
    NonManifold { count: usize, near: DVec3, triangle: u32 },
    #[error("the surface is not orientable (a Möbius-like shell), near triangle {triangle}")]
    NonOrientable { triangle: u32 },
    #[error("the solid has no volume (all triangles are flat or cancel out)")]
    NoVolume,
    #[error("not a solid but a triangle soup: {triangles} triangles in {pieces} unconnected pieces, {open_edges} edges without a neighbour")]
    Soup { triangles: usize, pieces: usize, open_edges: usize },
    #[error("the surface intersects itself: {count} pairs of triangles cross, the first triangles {a} and {b} near ({})", fmt_point(.near))]
    SelfIntersecting { count: usize, a: u32, b: u32, near: DVec3 },
    #[error("bodies overlap: shells {shell_a} and {shell_b} (of {shells}) cross each other ({count} pairs of crossing triangles, the first triangles {a} and {b} near ({})); mesh them one at a time or unite them first", fmt_point(.near))]
    OverlappingBodies { shells: usize, shell_a: usize, shell_b: usize, count: usize, a: u32, b: u32, near: DVec3 },
    #[error("the surface is non-manifold at a vertex ({0})")]
    NonManifoldVertex(String),
    #[error(transparent)]
    Cgal(#[from] crate::cgal::CgalError),
}

pub(crate) fn fmt_point(p: &DVec3) -> String {
    format!("{:.6}, {:.6}, {:.6}", p.x, p.y, p.z)
}

#[derive(Debug, Clone)]
pub struct Surface {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Index in the input file of each triangle.
    pub source: Vec<u32>,
    pub shells: Vec<Shell>,
    pub bbox: Aabb,
    pub volume: f64,
    pub area: f64,
    pub report: RepairReport,
}

impl Surface {
    pub fn triangle(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    /// Outward unit normal of triangle `t` (zero for a zero-area triangle).
    pub fn normal(&self, t: usize) -> DVec3 {
        let [a, b, c] = self.triangle(t);
        (b - a).cross(c - a).normalize_or_zero()
    }

    pub fn triangle_points(&self) -> Vec<[DVec3; 3]> {
        (0..self.triangles.len()).map(|t| self.triangle(t)).collect()
    }

    /// Check the guarantees listed in the module documentation.
    pub fn validate(&self) -> Result<(), String> {
        let edges = directed_edges(&self.triangles);
        for w in edges.chunk_by(|x, y| x.0 == y.0) {
            if w.len() != 2 || w[0].1 == w[1].1 {
                return Err(format!("edge {:?} is not shared by two opposite triangles", w[0].0));
            }
        }
        if self.volume <= 0.0 {
            return Err("non-positive volume".into());
        }
        Ok(())
    }
}

/// (undirected key, forward?, triangle) for every triangle edge, sorted by key then triangle.
fn directed_edges(tris: &[[u32; 3]]) -> Vec<((u32, u32), bool, u32)> {
    let mut e: Vec<((u32, u32), bool, u32)> = Vec::with_capacity(tris.len() * 3);
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            e.push(((a.min(b), a.max(b)), a < b, t as u32));
        }
    }
    e.sort_unstable();
    e
}

/// Enclosed signed volume, with tetrahedra on a point near the triangles (not the origin, which
/// would cancel away all digits of a small part far from it).
fn signed_volume(vertices: &[DVec3], tris: &[[u32; 3]], which: &[u32]) -> f64 {
    let Some(&first) = which.first() else { return 0.0 };
    let o = vertices[tris[first as usize][0] as usize];
    which
        .iter()
        .map(|&t| {
            let [a, b, c] = tris[t as usize].map(|i| vertices[i as usize] - o);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Are the three points exactly collinear (zero area)? Exact: all three coordinate-plane
/// projections are degenerate.
fn collinear(a: DVec3, b: DVec3, c: DVec3) -> bool {
    (0..3).all(|axis| {
        let (u, v) = predicates::across(axis);
        predicates::orient2d([a[u], a[v]], [b[u], b[v]], [c[u], c[v]]) == 0
    })
}

/// Weld vertices within `weld` of an earlier one; each weld cluster sits at its smallest member
/// (by coordinates), so the result depends neither on hashing nor on the order of the file. Buckets of size `weld`; a match is looked for in the 27
/// buckets around a point. Returns the vertices and the welded corner ids of every triangle.
fn weld(soup: &TriangleSoup, weld: f64, origin: DVec3) -> (Vec<DVec3>, Vec<[u32; 3]>, usize) {
    let bucket = |p: DVec3| -> [i64; 3] {
        if weld > 0.0 {
            ((p - origin) / weld).floor().to_array().map(|c| c as i64)
        } else {
            // Exact matches only: the coordinates' bits are the bucket.
            p.to_array().map(|c| c.to_bits() as i64)
        }
    };
    let mut buckets: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(soup.triangles.len());
    let mut vertices: Vec<DVec3> = Vec::new();
    let mut moved = 0;
    let ids = soup
        .triangles
        .iter()
        .map(|tri| {
            tri.map(|p| {
                let p = p + DVec3::ZERO; // -0 becomes +0
                let b = bucket(p);
                for dz in -1..=1 {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            if let Some(list) = buckets.get(&[b[0] + dx, b[1] + dy, b[2] + dz]) {
                                if let Some(&v) = list.iter().find(|&&v| (vertices[v as usize] - p).length() <= weld) {
                                    let q = &mut vertices[v as usize];
                                    if *q != p {
                                        moved += 1;
                                        // The cluster's smallest member (by coordinates) is its
                                        // position, whatever the order of the file.
                                        let (a, b) = (p.to_array(), q.to_array());
                                        if a[0]
                                            .total_cmp(&b[0])
                                            .then(a[1].total_cmp(&b[1]))
                                            .then(a[2].total_cmp(&b[2]))
                                            .is_lt()
                                        {
                                            *q = p;
                                        }
                                    }
                                    return v;
                                }
                            }
                        }
                    }
                }
                vertices.push(p);
                let v = (vertices.len() - 1) as u32;
                buckets.entry(b).or_default().push(v);
                v
            })
        })
        .collect();
    (vertices, ids, moved)
}

/// Split triangles at vertices that lie on their open edges (T-junctions: one side of an edge
/// has an extra vertex). A vertex `b` on the open edge `a -> c` of triangle `(a, c, x)`, within
/// `tol` of the segment, splits it into `(a, b, x)` and `(b, c, x)`. Repeats until no open edge
/// has such a vertex. Returns how many splits were made.
fn split_t_junctions(vertices: &[DVec3], tris: &mut Vec<[u32; 3]>, source: &mut Vec<u32>, tol: f64) -> usize {
    let mut splits = 0;
    for _ in 0..64 {
        let edges = directed_edges(tris);
        let open: Vec<((u32, u32), bool, u32)> =
            edges.chunk_by(|x, y| x.0 == y.0).filter(|g| g.len() == 1).map(|g| g[0]).collect();
        if open.is_empty() {
            break;
        }
        let mut ends: Vec<u32> = open.iter().flat_map(|e| [e.0 .0, e.0 .1]).collect();
        ends.sort_unstable();
        ends.dedup();
        let mut changed = false;
        let mut taken = vec![false; tris.len()];
        for &((p, q), _, t) in &open {
            if taken[t as usize] {
                continue;
            }
            let (a, c) = (vertices[p as usize], vertices[q as usize]);
            let d = c - a;
            let len2 = d.length_squared();
            // The vertex on the segment closest to `a`, strictly between the ends.
            let best = ends
                .iter()
                .filter(|&&b| b != p && b != q)
                .filter_map(|&b| {
                    let s = (vertices[b as usize] - a).dot(d) / len2;
                    let off = (a + d * s - vertices[b as usize]).length();
                    (s > 0.0 && s < 1.0 && off <= tol).then_some((s, b))
                })
                .min_by(|x, y| x.0.total_cmp(&y.0));
            let Some((_, b)) = best else { continue };
            let tri = tris[t as usize];
            let k = (0..3)
                .find(|&k| (tri[k] == p && tri[(k + 1) % 3] == q) || (tri[k] == q && tri[(k + 1) % 3] == p))
                .unwrap();
            let (u, v, x) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            tris[t as usize] = [u, b, x];
            tris.push([b, v, x]);
            source.push(source[t as usize]);
            taken[t as usize] = true;
            taken.push(true);
            splits += 1;
            changed = true;
        }
        if !changed {
            break;
        }
    }
    splits
}

/// Keep the triangles (and their sources) that `keep` marks; returns how many were dropped.
fn retain_marked(triangles: &mut Vec<[u32; 3]>, source: &mut Vec<u32>, keep: &[bool]) -> usize {
    let mut it = keep.iter();
    triangles.retain(|_| *it.next().unwrap());
    let mut it = keep.iter();
    source.retain(|_| *it.next().unwrap());
    keep.iter().filter(|&&k| !k).count()
}

/// Two corners of `t` are the same vertex.
fn has_repeated_corner(t: &[u32; 3]) -> bool {
    t[0] == t[1] || t[1] == t[2] || t[0] == t[2]
}

/// Drop triangles with the same vertex set as an earlier one (either orientation); returns how
/// many.
fn drop_duplicates(triangles: &mut Vec<[u32; 3]>, source: &mut Vec<u32>) -> usize {
    let mut keyed: Vec<([u32; 3], u32)> = triangles
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let mut k = *t;
            k.sort_unstable();
            (k, i as u32)
        })
        .collect();
    keyed.sort_unstable();
    let mut keep = vec![true; triangles.len()];
    for w in keyed.windows(2) {
        if w[0].0 == w[1].0 {
            keep[w[1].1 as usize] = false;
        }
    }
    retain_marked(triangles, source, &keep)
}

/// Weld, repair, check and orient a triangle soup into a solid's boundary.
///
/// Order of work: weld; drop collapsed, zero-area and duplicate triangles; split T-junctions;
/// put vertices and triangles in a canonical order (so the result depends on neither the order of
/// the triangles in the file nor their orientation); check that every edge has exactly two
/// triangles; orient each shell consistently; nest shells by exact parity and orient outer shells
/// outwards and cavities inwards; refuse self-intersections (CGAL).
///
/// Welding is a repair: where it makes edges non-manifold or open that the input's exactly shared
/// vertices keep closed and manifold (distinct vertices closer than the tolerance, as a fine
/// tessellation of a spline surface has), the input's own vertices are kept instead, and the
/// report says so.
pub fn build_surface(soup: &TriangleSoup) -> Result<Surface, SurfaceError> {
    let bbox_in = Aabb::of(soup.triangles.iter().flatten().copied());
    let tol = tolerance::INPUT.weld_rel_diag * bbox_in.diagonal();
    match build_welded(soup, tol, tol) {
        Err(e @ (SurfaceError::NonManifold { .. } | SurfaceError::Open { .. })) if tol > 0.0 => {
            let broken = match &e {
                SurfaceError::NonManifold { count, .. } | SurfaceError::Open { count, .. } => *count,
                _ => 0,
            };
            let mut exact = build_welded(soup, 0.0, tol).map_err(|_| e)?;
            exact.report.weld_skipped = broken;
            Ok(exact)
        }
        other => other,
    }
}

/// [`build_surface`] with vertices welded within `weld_tol` (exact copies only when it is 0) and
/// T-junctions split where a vertex is within `tol` of an edge.
fn build_welded(soup: &TriangleSoup, weld_tol: f64, tol: f64) -> Result<Surface, SurfaceError> {
    let mut report = RepairReport::default();
    let (vertices, triangles, source) = welded_triangles(soup, weld_tol, tol, &mut report);
    let (vertices, mut triangles, source) = canonical(vertices, triangles, source);
    let edges = closed_edges(&vertices, &triangles, &source)?;
    let walk = orient_shells(&mut triangles, &edges, &source)?;
    check_crossings(&vertices, &triangles, &source, &walk)?;
    let shells = nest_shells(&vertices, &mut triangles, &walk, &mut report);
    let n = triangles.len();
    let all: Vec<u32> = (0..n as u32).collect();
    let volume = signed_volume(&vertices, &triangles, &all);
    if volume <= 0.0 || !volume.is_finite() {
        return Err(SurfaceError::NoVolume);
    }

    let area = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            (b - a).cross(c - a).length() * 0.5
        })
        .sum();
    let bbox = Aabb::of(vertices.iter().copied());
    Ok(Surface { vertices, triangles, source, shells, bbox, volume, area, report })
}

/// The input's triangles with vertices welded, collapsed, sliver and duplicate triangles dropped
/// and T-junctions split (each counted in `report`): vertices, triangles and each one's input
/// triangle.
fn welded_triangles(
    soup: &TriangleSoup,
    weld_tol: f64,
    tol: f64,
    report: &mut RepairReport,
) -> (Vec<DVec3>, Vec<[u32; 3]>, Vec<u32>) {
    let bbox_in = Aabb::of(soup.triangles.iter().flatten().copied());
    let (vertices, welded, moved) = weld(soup, weld_tol, bbox_in.min);
    report.vertices_welded = moved;

    let mut triangles = Vec::with_capacity(welded.len());
    let mut source = Vec::with_capacity(welded.len());
    for (t, idx) in welded.into_iter().enumerate() {
        if has_repeated_corner(&idx) {
            report.collapsed_triangles_dropped += 1;
            report.first_dropped_triangle.get_or_insert(t as u32);
        } else if collinear(vertices[idx[0] as usize], vertices[idx[1] as usize], vertices[idx[2] as usize]) {
            report.sliver_triangles_dropped += 1;
            report.first_dropped_triangle.get_or_insert(t as u32);
        } else {
            triangles.push(idx);
            source.push(t as u32);
        }
    }

    report.duplicate_triangles_dropped = drop_duplicates(&mut triangles, &mut source);
    report.triangles_split = split_t_junctions(&vertices, &mut triangles, &mut source, tol);
    if report.triangles_split > 0 {
        // Splitting can meet what welding made of far-apart input (all of it within the weld
        // tolerance of a few points): pieces with a repeated corner, or the same piece twice.
        let keep: Vec<bool> = triangles.iter().map(|t| !has_repeated_corner(t)).collect();
        report.collapsed_triangles_dropped += retain_marked(&mut triangles, &mut source, &keep);
        report.duplicate_triangles_dropped += drop_duplicates(&mut triangles, &mut source);
    }

    (vertices, triangles, source)
}

/// Canonical order: vertices by coordinates (unused ones dropped), triangles by their vertex set
/// and each from its smallest vertex, so that neither the input's order nor its orientation
/// changes the order.
fn canonical(
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    source: Vec<u32>,
) -> (Vec<DVec3>, Vec<[u32; 3]>, Vec<u32>) {
    let used: Vec<bool> = {
        let mut u = vec![false; vertices.len()];
        triangles.iter().flatten().for_each(|&v| u[v as usize] = true);
        u
    };
    let mut order: Vec<u32> = (0..vertices.len() as u32).filter(|&v| used[v as usize]).collect();
    let key = |v: u32| vertices[v as usize].to_array();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka[0].total_cmp(&kb[0]).then(ka[1].total_cmp(&kb[1])).then(ka[2].total_cmp(&kb[2]))
    });
    let mut remap = vec![u32::MAX; vertices.len()];
    order.iter().enumerate().for_each(|(new, &old)| remap[old as usize] = new as u32);
    let vertices: Vec<DVec3> = order.iter().map(|&v| vertices[v as usize]).collect();
    // Sorted by vertex set, not by the corner order, so that orientation does not change the order.
    let mut keyed: Vec<([u32; 3], [u32; 3], u32)> = triangles
        .iter()
        .zip(&source)
        .map(|(t, &s)| {
            let t = t.map(|v| remap[v as usize]);
            let r = (0..3).min_by_key(|&k| t[k]).unwrap();
            let mut set = t;
            set.sort_unstable();
            (set, [t[r], t[(r + 1) % 3], t[(r + 2) % 3]], s)
        })
        .collect();
    keyed.sort_unstable();
    let triangles: Vec<[u32; 3]> = keyed.iter().map(|k| k.1).collect();
    let source: Vec<u32> = keyed.iter().map(|k| k.2).collect();

    (vertices, triangles, source)
}

/// The directed edges (see [`directed_edges`]) when every edge lies in exactly two triangles; the
/// error naming the first that does not otherwise.
fn closed_edges(
    vertices: &[DVec3],
    triangles: &[[u32; 3]],
    source: &[u32],
) -> Result<Vec<((u32, u32), bool, u32)>, SurfaceError> {
    // Edge structure: every edge in exactly two triangles.
    let edges = directed_edges(triangles);
    let mut open = Vec::new();
    let mut nonmanifold = Vec::new();
    for w in edges.chunk_by(|x, y| x.0 == y.0) {
        match w.len() {
            1 => open.push(w[0]),
            2 => {}
            _ => nonmanifold.push(w[0]),
        }
    }
    let mid = |e: (u32, u32)| (vertices[e.0 as usize] + vertices[e.1 as usize]) * 0.5;
    if let Some(&(e, _, t)) = nonmanifold.first() {
        return Err(SurfaceError::NonManifold { count: nonmanifold.len(), near: mid(e), triangle: source[t as usize] });
    }
    if let Some(&(e, _, t)) = open.first() {
        // Most triangles without any neighbour: a soup, not a solid with holes.
        let mut open_sides = vec![0u8; triangles.len()];
        open.iter().for_each(|o| open_sides[o.2 as usize] += 1);
        let isolated = open_sides.iter().filter(|&&k| k == 3).count();
        if triangles.is_empty() || 2 * isolated >= triangles.len() {
            let pieces = components(triangles).1;
            return Err(SurfaceError::Soup { triangles: triangles.len(), pieces, open_edges: open.len() });
        }
        return Err(SurfaceError::Open { count: open.len(), near: mid(e), triangle: source[t as usize] });
    }

    Ok(edges)
}

/// The shells as the walk over neighbours found them.
struct Walk {
    shell_of: Vec<u32>,
    shells_tris: Vec<Vec<u32>>,
    flipped_in_shell: Vec<usize>,
}

/// The neighbour across each edge, then a breadth-first walk that flips triangles disagreeing
/// with their neighbours and collects the shells (connected components); an error where a shell
/// cannot be oriented.
fn orient_shells(
    triangles: &mut [[u32; 3]],
    edges: &[((u32, u32), bool, u32)],
    source: &[u32],
) -> Result<Walk, SurfaceError> {
    let n = triangles.len();
    let mut nbr = vec![[u32::MAX; 3]; n];
    let slot = |tri: &[u32; 3], e: (u32, u32)| {
        (0..3).find(|&k| {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            (a.min(b), a.max(b)) == e
        })
    };
    for w in edges.chunks_exact(2) {
        let (t0, t1) = (w[0].2 as usize, w[1].2 as usize);
        nbr[t0][slot(&triangles[t0], w[0].0).unwrap()] = t1 as u32;
        nbr[t1][slot(&triangles[t1], w[0].0).unwrap()] = t0 as u32;
    }
    let mut shell_of = vec![u32::MAX; n];
    let mut shells_tris: Vec<Vec<u32>> = Vec::new();
    let mut flipped_in_shell: Vec<usize> = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for seed in 0..n {
        if shell_of[seed] != u32::MAX {
            continue;
        }
        let sid = shells_tris.len() as u32;
        shells_tris.push(Vec::new());
        flipped_in_shell.push(0);
        shell_of[seed] = sid;
        queue.push_back(seed);
        while let Some(t) = queue.pop_front() {
            shells_tris[sid as usize].push(t as u32);
            for k in 0..3 {
                let u = nbr[t][k] as usize;
                let (a, b) = (triangles[t][k], triangles[t][(k + 1) % 3]);
                // Consistent iff the neighbour runs the shared edge as b -> a.
                let agrees = (0..3).any(|m| triangles[u][m] == b && triangles[u][(m + 1) % 3] == a);
                if shell_of[u] == u32::MAX {
                    if !agrees {
                        triangles[u].swap(1, 2);
                        let s = nbr[u];
                        // Slots follow edges: after swapping corners 1 and 2, edge 0 (v0v1) is
                        // now v0v2 (old slot 2), edge 2 is old slot 0, edge 1 keeps its place.
                        nbr[u] = [s[2], s[1], s[0]];
                        flipped_in_shell[sid as usize] += 1;
                    }
                    shell_of[u] = sid;
                    queue.push_back(u);
                } else if !agrees {
                    return Err(SurfaceError::NonOrientable { triangle: source[t] });
                }
            }
        }
        shells_tris[sid as usize].sort_unstable();
    }

    Ok(Walk { shell_of, shells_tris, flipped_in_shell })
}

/// Crossing triangles (CGAL), before nesting: overlapping bodies would look nested.
fn check_crossings(
    vertices: &[DVec3],
    triangles: &[[u32; 3]],
    source: &[u32],
    walk: &Walk,
) -> Result<(), SurfaceError> {
    let (shell_of, shells_tris) = (&walk.shell_of, &walk.shells_tris);
    match crate::cgal::self_intersections(vertices, triangles, 1_000_000) {
        Ok(pairs) if !pairs.is_empty() => {
            let (a, b) = pairs[0];
            let [p, q, r] = triangles[a as usize].map(|v| vertices[v as usize]);
            let near = (p + q + r) / 3.0;
            let (sa, sb) = (shell_of[a as usize] as usize, shell_of[b as usize] as usize);
            let (ta, tb) = (source[a as usize], source[b as usize]);
            if sa != sb {
                return Err(SurfaceError::OverlappingBodies {
                    shells: shells_tris.len(),
                    shell_a: sa.min(sb),
                    shell_b: sa.max(sb),
                    count: pairs.len(),
                    a: ta,
                    b: tb,
                    near,
                });
            }
            return Err(SurfaceError::SelfIntersecting { count: pairs.len(), a: ta, b: tb, near });
        }
        Ok(_) => {}
        Err(e) if e.to_string().contains("non-manifold at a vertex") => {
            return Err(SurfaceError::NonManifoldVertex(e.to_string()))
        }
        Err(e) => return Err(e.into()),
    }

    Ok(())
}

/// Nesting by exact parity, then orientation: outer shells positive, cavities negative (each
/// repair counted in `report`).
fn nest_shells(vertices: &[DVec3], triangles: &mut [[u32; 3]], walk: &Walk, report: &mut RepairReport) -> Vec<Shell> {
    let (shells_tris, flipped_in_shell) = (&walk.shells_tris, &walk.flipped_in_shell);
    let pts: Vec<Vec<[DVec3; 3]>> = shells_tris
        .iter()
        .map(|s| s.iter().map(|&t| triangles[t as usize].map(|i| vertices[i as usize])).collect())
        .collect();
    let mut shells = Vec::with_capacity(shells_tris.len());
    for (i, tris) in shells_tris.iter().enumerate() {
        let probe = vertices[triangles[tris[0] as usize][0] as usize];
        let depth =
            (0..shells_tris.len()).filter(|&j| j != i && predicates::inside_by_parity(probe, pts[j].iter())).count();
        let kind = if depth % 2 == 0 { ShellKind::Outer } else { ShellKind::Cavity };
        let v = signed_volume(vertices, triangles, tris);
        // The input's own orientation of this shell: that of the majority of its triangles.
        let flipped = flipped_in_shell[i];
        let input_outward = (v > 0.0) == (2 * flipped < tris.len());
        if kind == ShellKind::Cavity && input_outward {
            report.nested_shells_oriented_outward += 1;
        }
        report.triangles_flipped += flipped.min(tris.len() - flipped);
        if (v < 0.0) == (kind == ShellKind::Outer) {
            for &t in tris {
                triangles[t as usize].swap(1, 2);
            }
        }
        if input_outward != (kind == ShellKind::Outer) {
            report.shells_reversed += 1;
        }
        let mut verts: Vec<u32> = tris.iter().flat_map(|&t| triangles[t as usize]).collect();
        verts.sort_unstable();
        verts.dedup();
        // Euler: V - E + F = 2 - 2 g, with E = 3F / 2 on a closed triangulation.
        let chi = verts.len() as i64 - (3 * tris.len() / 2) as i64 + tris.len() as i64;
        let genus = (2 - chi) / 2;
        shells.push(Shell { kind, triangles: tris.clone(), triangle_count: tris.len(), volume: v.abs(), depth, genus });
    }
    shells
}

/// Connected components of triangles across shared edges: (component of each triangle, count).
fn components(tris: &[[u32; 3]]) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..tris.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    let edges = directed_edges(tris);
    for g in edges.chunk_by(|x, y| x.0 == y.0) {
        for w in g.windows(2) {
            let (a, b) = (find(&mut parent, w[0].2), find(&mut parent, w[1].2));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
            }
        }
    }
    let roots: Vec<u32> = (0..tris.len() as u32).map(|t| find(&mut parent, t)).collect();
    let mut distinct = roots.clone();
    distinct.sort_unstable();
    distinct.dedup();
    (roots, distinct.len())
}
