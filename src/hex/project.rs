//! Where a boundary node may go: its role, and batched projection by role.
//!
//! A node on a patch stays on that patch (CGAL closest point on the patch's own triangles), a node
//! on a CAD curve stays on the curve (closest point on its polyline of sharp edges), a node on a
//! corner stays there; a node whose quads lie on several patches without a sharp edge between them
//! goes to the closest point of the whole surface.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::features::FeatureModel;
use crate::surface::Surface;
use glam::DVec3;
use rayon::prelude::*;
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Role {
    /// Not on the boundary: moves freely.
    Free,
    /// Anywhere on the surface.
    Surface,
    /// On one patch.
    Patch(u32),
    /// On the sharp edges between two patches (sorted pair).
    Curve([u32; 2]),
    /// Fixed on a CAD corner.
    Corner(DVec3),
}

impl Role {
    pub fn is_free(&self) -> bool {
        matches!(self, Role::Free)
    }

    /// Does a node of this role follow a neighbour of role `other` when it is smoothed? A curve
    /// node follows its own curve and corners only; any other surface node follows every surface
    /// neighbour; nobody follows a free (interior) node.
    pub fn follows(&self, other: &Role) -> bool {
        match (self, other) {
            (_, Role::Free) => false,
            (Role::Curve(a), Role::Curve(b)) => a == b,
            (Role::Curve(_), Role::Corner(_)) => true,
            (Role::Curve(_), _) => false,
            _ => true,
        }
    }
}

/// The CAD corners the nodes of `roles` are fixed on, for "would this point sit on a corner's
/// node": a copy or curve node that its projection clamps onto a corner makes a degenerate hex
/// or two nodes at one point, which no smoothing can open since the projection clamps it back.
pub struct CornerPoints {
    points: Vec<DVec3>,
    tol: f64,
}

impl CornerPoints {
    /// The corners of `roles`, with points within [`crate::tolerance::Smooth::min_edge_rel_h`] of `h`
    /// counting as on them.
    pub fn of(roles: &[Role], h: f64) -> Self {
        let points = roles.iter().filter_map(|r| if let Role::Corner(p) = r { Some(*p) } else { None }).collect();
        CornerPoints { points, tol: crate::tolerance::SMOOTH.min_edge_rel_h * h }
    }

    pub fn near(&self, p: DVec3) -> bool {
        self.points.iter().any(|c| (*c - p).length() <= self.tol)
    }
}

pub struct Projector<'a> {
    global: &'a SurfaceQuery,
    /// Per patch: its query (built for the patches asked for) and its triangles' global ids.
    patches: BTreeMap<u32, (SurfaceQuery, Vec<u32>)>,
    /// Per pair of patches: the segments of the sharp edges between them, with a triangle beside
    /// each.
    curves: BTreeMap<[u32; 2], Vec<([DVec3; 2], u32)>>,
    /// Unit normal of every surface triangle.
    normals: Vec<DVec3>,
}

impl<'a> Projector<'a> {
    /// Build the per-patch queries for the patches in `roles`.
    pub fn new(
        solid: &Surface,
        features: &FeatureModel,
        global: &'a SurfaceQuery,
        roles: &[Role],
    ) -> Result<Self, CgalError> {
        let mut wanted: Vec<u32> =
            roles.iter().filter_map(|r| if let Role::Patch(p) = r { Some(*p) } else { None }).collect();
        wanted.sort_unstable();
        wanted.dedup();
        let mut patches = BTreeMap::new();
        for p in wanted {
            let ids: Vec<u32> =
                (0..solid.triangles.len() as u32).filter(|&t| features.triangle_patch[t as usize] == p).collect();
            let tris: Vec<[u32; 3]> = ids.iter().map(|&t| solid.triangles[t as usize]).collect();
            patches.insert(p, (SurfaceQuery::new(&solid.vertices, &tris, false)?, ids));
        }
        let mut curves: BTreeMap<[u32; 2], Vec<([DVec3; 2], u32)>> = BTreeMap::new();
        // A triangle beside each sharp edge, for the node-to-triangle output.
        let mut beside: BTreeMap<(u32, u32), u32> = BTreeMap::new();
        for (t, tri) in solid.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                beside.entry((a.min(b), a.max(b))).or_insert(t as u32);
            }
        }
        for e in &features.sharp {
            let seg = [solid.vertices[e.v[0] as usize], solid.vertices[e.v[1] as usize]];
            curves.entry(e.patches).or_default().push((seg, beside[&(e.v[0].min(e.v[1]), e.v[0].max(e.v[1]))]));
        }
        let normals = (0..solid.triangles.len()).map(|t| solid.normal(t)).collect();
        Ok(Projector { global, patches, curves, normals })
    }

    /// Unit normal of surface triangle `t` (as `project` returns them).
    pub fn normal(&self, t: u32) -> DVec3 {
        self.normals[t as usize]
    }

    /// The distance from each point to its patch (`(patch, point)` pairs; patches without their
    /// own query measure to the whole surface).
    pub fn patch_distances(&self, items: &[(u32, DVec3)]) -> Result<Vec<f64>, CgalError> {
        let asked: Vec<(Role, DVec3)> = items.iter().map(|&(p, at)| (Role::Patch(p), at)).collect();
        Ok(self.project(&asked)?.iter().zip(items).map(|((q, _), (_, at))| (*q - *at).length()).collect())
    }

    /// Does a curve between these two patches exist?
    pub fn has_curve(&self, pair: [u32; 2]) -> bool {
        self.curves.contains_key(&pair)
    }

    /// The distance from `p` to the curve between the patches `pair` (0 for a curve it does not
    /// know).
    pub fn off_curve(&self, pair: [u32; 2], p: DVec3) -> f64 {
        self.curves.get(&pair).map_or(0.0, |segs| (closest_on_segments(segs, p).0 - p).length())
    }

    /// Project each point by its role; returns the position and a triangle it lies on (or next
    /// to). Free nodes are returned as they are.
    pub fn project(&self, items: &[(Role, DVec3)]) -> Result<Vec<(DVec3, u32)>, CgalError> {
        let mut out: Vec<(DVec3, u32)> = items.iter().map(|&(_, p)| (p, u32::MAX)).collect();
        // Batches per query structure, in a fixed order.
        let mut global = Vec::new();
        let mut per_patch: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        let mut on_curve = Vec::new();
        for (i, (role, _)) in items.iter().enumerate() {
            match role {
                Role::Free => {}
                Role::Surface => global.push(i),
                Role::Patch(k) if self.patches.contains_key(k) => per_patch.entry(*k).or_default().push(i),
                Role::Patch(_) => global.push(i),
                Role::Curve(pair) if self.curves.contains_key(pair) => on_curve.push(i),
                Role::Curve(_) => global.push(i),
                Role::Corner(_) => global.push(i),
            }
        }
        // A corner is asked for itself: the answer is the corner and a triangle at it.
        let at = |i: usize| if let (Role::Corner(c), _) = items[i] { c } else { items[i].1 };
        let pts: Vec<DVec3> = global.iter().map(|&i| at(i)).collect();
        for (&i, hit) in global.iter().zip(self.global.closest_points(&pts)?) {
            out[i] = if let Role::Corner(c) = items[i].0 { (c, hit.1) } else { hit };
        }
        for (k, idx) in &per_patch {
            let (q, ids) = &self.patches[k];
            let pts: Vec<DVec3> = idx.iter().map(|&i| items[i].1).collect();
            for (&i, (p, t)) in idx.iter().zip(q.closest_points(&pts)?) {
                out[i] = (p, ids[t as usize]);
            }
        }
        let curve_hits: Vec<(DVec3, u32)> = on_curve
            .par_iter()
            .map(|&i| {
                let (Role::Curve(pair), p) = items[i] else { unreachable!() };
                closest_on_segments(&self.curves[&pair], p)
            })
            .collect();
        for (&i, hit) in on_curve.iter().zip(curve_hits) {
            out[i] = hit;
        }
        Ok(out)
    }
}

fn closest_on_segments(segs: &[([DVec3; 2], u32)], p: DVec3) -> (DVec3, u32) {
    let mut best = (f64::INFINITY, DVec3::ZERO, u32::MAX);
    for ([a, b], t) in segs {
        let d = *b - *a;
        let s = ((p - *a).dot(d) / d.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        let q = *a + d * s;
        let dist = (q - p).length_squared();
        if dist < best.0 {
            best = (dist, q, *t);
        }
    }
    (best.1, best.2)
}
