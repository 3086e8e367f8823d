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
}

/// What the surface stage changed, with the first place of each kind.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RepairReport {
    /// Triangle corners merged into an earlier vertex by welding (3 x triangles - vertices).
    pub vertices_welded: usize,
    /// Triangles dropped because two of their corners welded into one.
    pub collapsed_triangles_dropped: usize,
    /// Exact duplicate triangles dropped (same three vertices).
    pub duplicate_triangles_dropped: usize,
    /// Triangles flipped to agree with their neighbours' orientation.
    pub triangles_flipped: usize,
    /// Shells reversed as a whole so that the solid lies on their inside.
    pub shells_reversed: usize,
    pub first_dropped_triangle: Option<u32>,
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

fn signed_volume(vertices: &[DVec3], tris: &[[u32; 3]], which: &[u32]) -> f64 {
    which
        .iter()
        .map(|&t| {
            let [a, b, c] = tris[t as usize].map(|i| vertices[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Weld, check and orient a triangle soup into a solid's boundary.
pub fn build_surface(soup: &TriangleSoup) -> Result<Surface, SurfaceError> {
    let mut report = RepairReport::default();
    // Welding: a vertex within `weld` of an earlier one becomes that vertex (first one wins, in
    // file order, so the result does not depend on hashing). Buckets of size `weld`; a match is
    // looked for in the 27 buckets around a point.
    let bbox_in = Aabb::of(soup.triangles.iter().flatten().copied());
    let weld = tolerance::WELD_REL_DIAG * bbox_in.diagonal();
    let bucket = |p: DVec3| -> [i64; 3] {
        if weld > 0.0 {
            ((p - bbox_in.min) / weld).floor().to_array().map(|c| c as i64)
        } else {
            [0; 3]
        }
    };
    let mut buckets: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(soup.triangles.len());
    let mut vertices: Vec<DVec3> = Vec::new();
    let mut triangles = Vec::with_capacity(soup.triangles.len());
    let mut source = Vec::with_capacity(soup.triangles.len());
    for (t, tri) in soup.triangles.iter().enumerate() {
        let idx = tri.map(|p| {
            let p = p + DVec3::ZERO; // -0 becomes +0
            let b = bucket(p);
            let mut found = None;
            'search: for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(list) = buckets.get(&[b[0] + dx, b[1] + dy, b[2] + dz]) {
                            if let Some(&v) = list.iter().find(|&&v| (vertices[v as usize] - p).length() <= weld) {
                                found = Some(v);
                                break 'search;
                            }
                        }
                    }
                }
            }
            found.unwrap_or_else(|| {
                vertices.push(p);
                let v = (vertices.len() - 1) as u32;
                buckets.entry(b).or_default().push(v);
                v
            })
        });
        if idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2] {
            report.collapsed_triangles_dropped += 1;
            report.first_dropped_triangle.get_or_insert(t as u32);
            continue;
        }
        triangles.push(idx);
        source.push(t as u32);
    }
    report.vertices_welded = soup.triangles.len() * 3 - vertices.len();

    // Exact duplicates (same vertex set): keep the first.
    {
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
        let mut drop = vec![false; triangles.len()];
        for w in keyed.windows(2) {
            if w[0].0 == w[1].0 {
                drop[w[1].1 as usize] = true;
            }
        }
        let n_drop = drop.iter().filter(|&&d| d).count();
        if n_drop > 0 {
            report.duplicate_triangles_dropped = n_drop;
            let mut k = 0;
            triangles.retain(|_| {
                k += 1;
                !drop[k - 1]
            });
            let mut k = 0;
            source.retain(|_| {
                k += 1;
                !drop[k - 1]
            });
        }
    }

    // Edge structure: every edge in exactly two triangles.
    let edges = directed_edges(&triangles);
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
        return Err(SurfaceError::Open { count: open.len(), near: mid(e), triangle: source[t as usize] });
    }

    // Neighbour across each edge, then a breadth-first walk that flips disagreeing neighbours
    // and collects the shells (connected components).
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
    let mut queue = std::collections::VecDeque::new();
    for seed in 0..n {
        if shell_of[seed] != u32::MAX {
            continue;
        }
        let sid = shells_tris.len() as u32;
        shells_tris.push(Vec::new());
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
                        report.triangles_flipped += 1;
                    }
                    shell_of[u] = sid;
                    queue.push_back(u);
                } else if !agrees {
                    return Err(SurfaceError::NonOrientable { triangle: source[t] });
                }
            }
        }
    }

    // Nesting by exact parity, then orientation: outer shells positive, cavities negative.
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
        let v = signed_volume(&vertices, &triangles, tris);
        if (v < 0.0) == (kind == ShellKind::Outer) {
            for &t in tris {
                triangles[t as usize].swap(1, 2);
            }
            report.shells_reversed += 1;
        }
        shells.push(Shell { kind, triangles: tris.clone(), triangle_count: tris.len(), volume: v.abs(), depth });
    }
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
