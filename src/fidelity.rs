//! How closely the mesh boundary follows the input surface: a sampled two-sided Hausdorff
//! distance. A reader of the mesh splits each boundary quad into two triangles along one diagonal
//! or the other, and a quad that is not flat is two different surfaces then: both are measured,
//! and the farther counts. Mesh → surface: boundary nodes, edge midpoints, both diagonals'
//! midpoints and the four triangles' centroids, to the input (CGAL closest point). Surface →
//! mesh: [`surface_samples`], to the mesh boundary split each way (a CGAL query structure over
//! each).
use crate::cgal::{CgalError, SurfaceQuery};
use crate::features::FeatureModel;
use crate::hex::HexMesh;
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;
use std::collections::HashMap;

#[derive(Debug, Clone, serde::Serialize)]
pub struct FeatureCapture {
    /// Points sampled every h/10 along the sharp CAD edges, and the share of them within 0.1 h of
    /// an edge of the mesh boundary.
    pub curve_samples: usize,
    pub curve_capture: f64,
    /// CAD corners, and the share of them within 0.1 h of a boundary node. The corners made at the
    /// tight turns of a curve (rounded tips, see `FeatureModel::turn_corners`) are no corners of
    /// the part: the boundary slides off them where that brings it closer to the tip.
    pub corners: usize,
    pub corner_capture: f64,
    /// Boundary quads that a CAD curve runs across instead of along their edges: the quad whose
    /// centre is nearest to each curve sample farther than 0.1 h from every mesh edge, counted
    /// once each.
    pub straddling_quads: usize,
}

/// Segments bucketed in cubic cells of size `h`, for "which segments pass within `tol` of this
/// point" with `tol` up to a quarter cell: each segment is sampled every h/2, so a point within
/// `tol` of it is within one cell of a sample's cell.
pub(crate) struct SegmentGrid {
    h: f64,
    cells: HashMap<[i64; 3], Vec<(u32, DVec3, DVec3)>>,
}

impl SegmentGrid {
    pub(crate) fn new(h: f64) -> Self {
        SegmentGrid { h, cells: HashMap::new() }
    }

    fn cell(&self, p: DVec3) -> [i64; 3] {
        (p / self.h).floor().to_array().map(|c| c as i64)
    }

    pub(crate) fn insert(&mut self, id: u32, a: DVec3, b: DVec3) {
        let steps = ((b - a).length() / (0.5 * self.h)).ceil().max(1.0) as usize;
        let mut cs: Vec<[i64; 3]> = (0..=steps).map(|s| self.cell(a + (b - a) * (s as f64 / steps as f64))).collect();
        cs.dedup();
        for c in cs {
            self.cells.entry(c).or_default().push((id, a, b));
        }
    }

    /// Ids of the segments within `tol` of `p` (an id may come more than once).
    pub(crate) fn near(&self, p: DVec3, tol: f64) -> impl Iterator<Item = u32> + '_ {
        self.near_segments(p, tol).map(|e| e.0)
    }

    /// The segments `(id, a, b)` within `tol` of `p` (a segment may come more than once).
    pub(crate) fn near_segments(&self, p: DVec3, tol: f64) -> impl Iterator<Item = (u32, DVec3, DVec3)> + '_ {
        let k = self.cell(p);
        (-1..=1)
            .flat_map(move |dz| (-1..=1).flat_map(move |dy| (-1..=1).map(move |dx| [k[0] + dx, k[1] + dy, k[2] + dz])))
            .filter_map(|c| self.cells.get(&c))
            .flatten()
            .filter(move |&&(_, a, b)| {
                let d = b - a;
                let t = ((p - a).dot(d) / d.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
                (a + d * t - p).length() <= tol
            })
            .copied()
    }
}

/// The segments of every CAD curve of `features`, each with its curve's index.
pub fn curve_segments(surface: &Surface, features: &FeatureModel) -> Vec<(u32, DVec3, DVec3)> {
    let mut out = Vec::new();
    for (c, curve) in features.curves.iter().enumerate() {
        let n = curve.vertices.len();
        let segs = if curve.closed { n } else { n - 1 };
        for i in 0..segs {
            let (a, b) =
                (surface.vertices[curve.vertices[i] as usize], surface.vertices[curve.vertices[(i + 1) % n] as usize]);
            out.push((c as u32, a, b));
        }
    }
    out
}

/// The position of every CAD corner of `features`.
pub fn corner_points(surface: &Surface, features: &FeatureModel) -> Vec<DVec3> {
    features.corners.iter().map(|k| surface.vertices[k.vertex as usize]).collect()
}

/// `segments` bucketed in cells of size `cell` (for queries with a tolerance up to a quarter of it).
pub(crate) fn segment_grid(segments: &[(u32, DVec3, DVec3)], cell: f64) -> SegmentGrid {
    let mut grid = SegmentGrid::new(cell);
    for &(c, a, b) in segments {
        grid.insert(c, a, b);
    }
    grid
}

/// How the hexes of a mesh meet its boundary, the measure of the boundary-layer treatment. On a
/// smooth or slanted surface, node movement flattens the angle between two boundary faces of one
/// hex towards 180 degrees (and three faces towards a plane): such hexes are sound only where a
/// CAD curve (or corner) runs along their shared edge (node).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct BoundaryClasses {
    /// Exactly one boundary face.
    pub one_face: usize,
    /// Two adjacent boundary faces, with their shared edge along a CAD curve, or not.
    pub two_faces_on_curve: usize,
    pub two_faces: usize,
    /// Three boundary faces around one node, with the node on a CAD corner, or not.
    pub three_faces_at_corner: usize,
    pub three_faces: usize,
    /// Two opposite boundary faces, or more than three: a hex across a thin wall.
    pub other_faces: usize,
    /// A boundary edge but no boundary face: at a concave step of the staircase, or with every
    /// such edge along a CAD curve (the hex inside a re-entrant CAD edge).
    pub edge_only: usize,
    pub edge_only_on_curve: usize,
    /// Boundary nodes only.
    pub node_only: usize,
}

impl BoundaryClasses {
    /// The classes that movement onto a smooth surface flattens: two or three faces away from
    /// CAD curves and corners, and edge-only hexes.
    pub fn flattened(&self) -> usize {
        self.two_faces + self.three_faces + self.edge_only
    }
}

/// Count the [`BoundaryClasses`] of `mesh`, whose boundary faces are `faces`, with the CAD
/// curves as `curves` (from [`curve_segments`]) and the CAD corners at `corners`; a node is on a
/// curve or corner when within [`tolerance::Measure::capture_rel_h`] of `h` of it.
pub fn boundary_classes(
    mesh: &HexMesh,
    faces: &[(u32, u8)],
    curves: &[(u32, DVec3, DVec3)],
    corners: &[DVec3],
    h: f64,
) -> BoundaryClasses {
    use crate::hex::{HEX_EDGES, HEX_FACES};
    let tol = tolerance::MEASURE.capture_rel_h * h;
    let curves = segment_grid(curves, 4.0 * tol);
    let mut face_mask = vec![0u8; mesh.hexes.len()];
    let mut edges: Vec<[u32; 2]> = Vec::with_capacity(4 * faces.len());
    let mut on_boundary = vec![false; mesh.nodes.len()];
    for &(hx, f) in faces {
        face_mask[hx as usize] |= 1 << f;
        let q = mesh.face_nodes(hx as usize, f as usize);
        for i in 0..4 {
            on_boundary[q[i] as usize] = true;
            edges.push([q[i].min(q[(i + 1) % 4]), q[i].max(q[(i + 1) % 4])]);
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let on_curves = |n: u32| -> Vec<u32> {
        let mut c: Vec<u32> = curves.near(mesh.nodes[n as usize], tol).collect();
        c.sort_unstable();
        c.dedup();
        c
    };
    let along_curve = |a: u32, b: u32| {
        let (ca, cb) = (on_curves(a), on_curves(b));
        ca.iter().any(|c| cb.contains(c))
    };
    let mut out = BoundaryClasses::default();
    for (hx, hex) in mesh.hexes.iter().enumerate() {
        let mask = face_mask[hx];
        let fs: Vec<usize> = (0..6).filter(|f| mask & (1 << f) != 0).collect();
        let shared = |a: usize, b: usize| -> Vec<u32> {
            HEX_FACES[a].iter().filter(|c| HEX_FACES[b].contains(c)).map(|&c| hex[c]).collect()
        };
        match fs.len() {
            0 => {
                let on: Vec<[u32; 2]> = HEX_EDGES
                    .iter()
                    .map(|&[a, b]| [hex[a].min(hex[b]), hex[a].max(hex[b])])
                    .filter(|e| edges.binary_search(e).is_ok())
                    .collect();
                if !on.is_empty() {
                    if on.iter().all(|e| along_curve(e[0], e[1])) {
                        out.edge_only_on_curve += 1;
                    } else {
                        out.edge_only += 1;
                    }
                } else if hex.iter().any(|&n| on_boundary[n as usize]) {
                    out.node_only += 1;
                }
            }
            1 => out.one_face += 1,
            2 => {
                let e = shared(fs[0], fs[1]);
                if e.len() != 2 {
                    out.other_faces += 1;
                } else {
                    if along_curve(e[0], e[1]) {
                        out.two_faces_on_curve += 1;
                    } else {
                        out.two_faces += 1;
                    }
                }
            }
            3 => {
                let n: Vec<u32> =
                    shared(fs[0], fs[1]).into_iter().filter(|n| shared(fs[0], fs[2]).contains(n)).collect();
                match n.as_slice() {
                    [n] if corners.iter().any(|k| (*k - mesh.nodes[*n as usize]).length() <= tol) => {
                        out.three_faces_at_corner += 1
                    }
                    [_] => out.three_faces += 1,
                    _ => out.other_faces += 1,
                }
            }
            _ => out.other_faces += 1,
        }
    }
    out
}

/// How well the mesh boundary follows the CAD curves and corners of `features` (cell size `h`).
/// `quads`: the mesh's outward boundary quads.
pub fn feature_capture(
    mesh: &HexMesh,
    quads: &[[u32; 4]],
    surface: &Surface,
    features: &FeatureModel,
    h: f64,
) -> FeatureCapture {
    // Boundary edges, and boundary nodes as zero-length segments.
    let mut edges = SegmentGrid::new(h);
    let mut nodes = SegmentGrid::new(h);
    let mut seen = std::collections::HashSet::new();
    for q in quads {
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            if seen.insert((a.min(b), a.max(b))) {
                edges.insert(0, mesh.nodes[a as usize], mesh.nodes[b as usize]);
            }
            if seen.insert((a, a)) {
                nodes.insert(0, mesh.nodes[a as usize], mesh.nodes[a as usize]);
            }
        }
    }
    let tol = tolerance::MEASURE.capture_rel_h * h;
    // Quad centres, for the quad an uncaptured sample lies in (within a cell of its centre).
    let mut centres = SegmentGrid::new(4.0 * h);
    for (i, q) in quads.iter().enumerate() {
        let c = q.iter().map(|&n| mesh.nodes[n as usize]).sum::<DVec3>() * 0.25;
        centres.insert(i as u32, c, c);
    }
    let (mut samples, mut hit) = (0usize, 0usize);
    let mut straddling = Vec::new();
    for e in &features.sharp {
        let (a, b) = (surface.vertices[e.v[0] as usize], surface.vertices[e.v[1] as usize]);
        let n = ((b - a).length() / (tolerance::MEASURE.capture_rel_h * h)).ceil().max(5.0) as usize;
        for s in 0..=n {
            let p = a + (b - a) * (s as f64 / n as f64);
            samples += 1;
            if edges.near(p, tol).next().is_some() {
                hit += 1;
            } else if let Some((q, _)) = centres
                .near_segments(p, h)
                .map(|(q, c, _)| (q, (c - p).length()))
                .min_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)))
            {
                straddling.push(q);
            }
        }
    }
    straddling.sort_unstable();
    straddling.dedup();
    let turns: Vec<u32> = features.turn_corners().into_iter().map(|(v, _)| v).collect();
    let cad: Vec<u32> = features.corners.iter().map(|k| k.vertex).filter(|v| !turns.contains(v)).collect();
    let corners_hit = cad.iter().filter(|&&v| nodes.near(surface.vertices[v as usize], tol).next().is_some()).count();
    let share = |a: usize, b: usize| if b == 0 { 1.0 } else { a as f64 / b as f64 };
    FeatureCapture {
        curve_samples: samples,
        curve_capture: share(hit, samples),
        corners: cad.len(),
        corner_capture: share(corners_hit, cad.len()),
        straddling_quads: straddling.len(),
    }
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Fidelity {
    pub hausdorff: f64,
    /// `hausdorff` divided by the input's bounding-box diagonal.
    pub hausdorff_rel: f64,
    pub mesh_to_surface: f64,
    pub surface_to_mesh: f64,
    /// The sample (on the mesh's boundary or on the input surface) farthest from the other.
    pub farthest: [f64; 3],
    pub samples: usize,
    /// The samples (both ways) farther off than the `far` asked of [`fidelity`].
    #[serde(skip)]
    pub far_samples: Vec<DVec3>,
}

/// The distance of each of `pts` to the surface of `query`.
fn distances(query: &SurfaceQuery, pts: &[DVec3]) -> Result<Vec<f64>, CgalError> {
    Ok(query.closest_points(pts)?.iter().zip(pts).map(|((c, _), p)| (*c - *p).length()).collect())
}

/// The largest of the distances `d` of `pts`, and the point it is measured from (the first of
/// equals); the points farther than `far` are pushed onto `beyond`.
fn farthest(pts: &[DVec3], d: &[f64], far: f64, beyond: &mut Vec<DVec3>) -> (f64, DVec3) {
    beyond.extend(pts.iter().zip(d).filter(|&(_, &x)| x > far).map(|(p, _)| *p));
    pts.iter().zip(d).fold((0.0, DVec3::ZERO), |a, (p, &x)| if x > a.0 { (x, *p) } else { a })
}

/// `quads` as triangles for distance queries: four round each quad's middle. The vertices are
/// `nodes` followed by one middle a quad, in order; quad `k`'s triangles are `4k..4k + 4`.
pub(crate) fn quad_fan(nodes: &[DVec3], quads: &[[u32; 4]]) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut verts = nodes.to_vec();
    let mut tris = Vec::with_capacity(quads.len() * 4);
    for q in quads {
        verts.push(q.iter().map(|&n| nodes[n as usize]).sum::<DVec3>() * 0.25);
        let c = (verts.len() - 1) as u32;
        (0..4).for_each(|i| tris.push([q[i], q[(i + 1) % 4], c]));
    }
    (verts, tris)
}

/// Points of `surface` its distance to a mesh is read at: its vertices, points along each edge of
/// a curved patch or between two patches at most `step` apart (its midpoint at least), and across
/// each triangle of a curved patch rows parallel to its longest edge, at most a step apart, each
/// sampled at most a step apart: every point of the triangle is within a step of one, at about
/// one point per square step however thin the triangle. Inside a planar patch the mesh's quads
/// lie in its plane; where they leave it, at its edges, those edges' points read them.
pub(crate) fn surface_samples(surface: &Surface, features: &FeatureModel, step: f64) -> Vec<DVec3> {
    let curved = |t: usize| !features.patches[features.triangle_patch[t] as usize].planar;
    // Every edge (its vertices in order) with the patch of each triangle at it; sorted, so that an
    // edge's two sides are next to each other.
    let mut edges: Vec<([u32; 2], u32)> = surface
        .triangles
        .iter()
        .enumerate()
        .flat_map(|(t, tri)| {
            (0..3).map(move |i| {
                let (a, b) = (tri[i], tri[(i + 1) % 3]);
                ([a.min(b), a.max(b)], features.triangle_patch[t])
            })
        })
        .collect();
    edges.sort_unstable();
    let mut pts = surface.vertices.clone();
    let parts = |a: DVec3, b: DVec3| ((a - b).length() / step).ceil().max(2.0) as usize;
    for side in edges.chunk_by(|x, y| x.0 == y.0) {
        let [a, b] = side[0].0.map(|v| surface.vertices[v as usize]);
        let on_curved = side.iter().any(|&(_, k)| !features.patches[k as usize].planar);
        if on_curved || side.iter().any(|&(_, k)| k != side[0].1) {
            let m = parts(a, b);
            pts.extend((1..m).map(|k| a.lerp(b, k as f64 / m as f64)));
        }
    }
    for t in (0..surface.triangles.len()).filter(|&t| curved(t)) {
        // Rows parallel to the longest edge, at most a step apart and half a step from its ends,
        // each sampled at most a step apart: a sliver is sampled along its length only.
        let q = surface.triangle(t);
        let i = (0..3)
            .max_by(|&i, &j| {
                (q[i] - q[(i + 1) % 3]).length_squared().total_cmp(&(q[j] - q[(j + 1) % 3]).length_squared())
            })
            .unwrap_or(0);
        let (a, b, c) = (q[i], q[(i + 1) % 3], q[(i + 2) % 3]);
        let base = (b - a).length();
        let height = if base > 0.0 { (b - a).cross(c - a).length() / base } else { 0.0 };
        let rows = (height / step).ceil().max(1.0) as usize;
        for r in 0..rows {
            let v = (r as f64 + 0.5) / rows as f64;
            let (from, to) = (a.lerp(c, v), b.lerp(c, v));
            let m = ((to - from).length() / step).ceil().max(1.0) as usize;
            pts.extend((0..m).map(|k| from.lerp(to, (k as f64 + 0.5) / m as f64)));
        }
    }
    pts
}

/// `quads` as triangles, each split along the diagonal from its corner `first` (0 or 1).
fn quad_split(quads: &[[u32; 4]], first: usize) -> Vec<[u32; 3]> {
    quads
        .iter()
        .flat_map(|q| {
            let [a, b, c, d] = std::array::from_fn(|i| q[(first + i) % 4]);
            [[a, b, c], [a, c, d]]
        })
        .collect()
}

/// `quads`: the mesh's outward boundary quads; `features`: the patches of `surface`, for
/// [`surface_samples`]; `far`: the distance beyond which samples are listed.
pub fn fidelity(
    mesh: &HexMesh,
    quads: &[[u32; 4]],
    surface: &Surface,
    features: &FeatureModel,
    h: f64,
    query: &SurfaceQuery,
    far: f64,
) -> Result<Fidelity, CgalError> {
    let mut far_samples = Vec::new();
    let mut mesh_pts = Vec::with_capacity(quads.len() * 14);
    for q in quads {
        let p = q.map(|n| mesh.nodes[n as usize]);
        mesh_pts.extend([(p[0] + p[2]) * 0.5, (p[1] + p[3]) * 0.5]);
        for i in 0..4 {
            let [a, b, c] = [p[i], p[(i + 1) % 4], p[(i + 2) % 4]];
            mesh_pts.extend([a, (a + b) * 0.5, (a + b + c) / 3.0]);
        }
    }
    let (mesh_to_surface, far_mesh) = farthest(&mesh_pts, &distances(query, &mesh_pts)?, far, &mut far_samples);
    let surf_pts = surface_samples(surface, features, tolerance::MEASURE.surface_sample_step_rel_h * h);
    // The distance to the boundary split either way, the farther.
    let mut to_mesh = vec![0.0f64; surf_pts.len()];
    for first in 0..2 {
        let boundary = SurfaceQuery::new(&mesh.nodes, &quad_split(quads, first), false)?;
        for (d, x) in to_mesh.iter_mut().zip(distances(&boundary, &surf_pts)?) {
            *d = d.max(x);
        }
    }
    let (surface_to_mesh, far_surface) = farthest(&surf_pts, &to_mesh, far, &mut far_samples);
    let hausdorff = mesh_to_surface.max(surface_to_mesh);
    let farthest = if surface_to_mesh >= mesh_to_surface { far_surface } else { far_mesh };
    Ok(Fidelity {
        hausdorff,
        hausdorff_rel: hausdorff / surface.bbox.diagonal(),
        mesh_to_surface,
        surface_to_mesh,
        farthest: farthest.to_array(),
        samples: mesh_pts.len() + surf_pts.len(),
        far_samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::stl::{StlFormat, TriangleSoup};

    /// A tall cylinder of few segments: its wall, one curved patch, is made of triangles 40 steps
    /// high and 3 wide.
    fn tall_cylinder() -> (Surface, FeatureModel) {
        let soup =
            TriangleSoup { triangles: crate::shapes::cylinder(1.0, 10.0, 24), lines: None, format: StlFormat::Binary };
        let s = crate::surface::build_surface(&soup).unwrap();
        let f = crate::features::features(&s, 30.0);
        (s, f)
    }

    #[test]
    fn every_point_of_a_curved_patch_is_within_a_step_of_a_sample() {
        let (s, f) = tall_cylinder();
        let step = 0.25;
        let samples = surface_samples(&s, &f, step);
        let curved: Vec<usize> =
            (0..s.triangles.len()).filter(|&t| !f.patches[f.triangle_patch[t] as usize].planar).collect();
        assert!(!curved.is_empty());
        let n = 20;
        for &t in &curved {
            let [a, b, c] = s.triangle(t);
            for i in 0..=n {
                for j in 0..=n - i {
                    let p = (a * i as f64 + b * j as f64 + c * (n - i - j) as f64) / n as f64;
                    let near = samples.iter().map(|&q| (q - p).length()).fold(f64::INFINITY, f64::min);
                    assert!(near <= step, "{p:?} on triangle {t} is {near} from the nearest sample");
                }
            }
        }
    }

    #[test]
    fn a_planar_patch_is_sampled_along_its_edges_only() {
        let soup = TriangleSoup {
            triangles: crate::shapes::cuboid(DVec3::ZERO, DVec3::new(4.0, 2.0, 1.0)),
            lines: None,
            format: StlFormat::Binary,
        };
        let s = crate::surface::build_surface(&soup).unwrap();
        let f = crate::features::features(&s, 30.0);
        let step = 0.5;
        let samples = surface_samples(&s, &f, step);
        // Each of the box's 12 edges every half unit, its vertices, and nothing across the
        // faces' diagonals.
        let on_edge = |p: DVec3| {
            let at = |x: f64, hi: f64| x.abs() < 1e-12 || (x - hi).abs() < 1e-12;
            [at(p.x, 4.0), at(p.y, 2.0), at(p.z, 1.0)].iter().filter(|&&b| b).count() >= 2
        };
        assert!(samples.iter().all(|&p| on_edge(p)), "a sample off the box's edges");
        let (mut sorted, before) = (samples.clone(), samples.len());
        sorted.sort_by(|a, b| a.to_array().partial_cmp(&b.to_array()).unwrap());
        sorted.dedup();
        assert_eq!(sorted.len(), before, "an edge sampled twice");
        assert_eq!(before, 8 + 4 * (7 + 3 + 1));
    }
}
