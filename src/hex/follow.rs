//! Boundary nodes slid along their patches to bring the boundary closer to the surface where it
//! strays most, after smoothing.
//!
//! Smoothing places the boundary nodes for the hexes' quality: on a curved patch it may leave them
//! spread unevenly (plate_holes' corner fillets, radius two cells, are spanned by quads of 12 to
//! 48 degrees of arc), and the quads across the wide gaps sag farthest from the surface. Here each
//! patch node of a boundary quad whose middle or edge midpoints lie more than
//! [`tolerance::FOLLOW_ABOVE_REL_DIAG`] of the diagonal off the surface, and within
//! [`tolerance::FOLLOW_NEAR_FARTHEST`] of the farthest quad's, tries the optimiser's
//! steps along its patch (the frame's axes, projected back) and takes the one that brings its
//! quads' farthest sampled point nearest the surface. A move may not take the worst of the node's
//! hexes below where it is or [`tolerance::FOLLOW_KEEP_SJ`] (or the mesh's minimum, if higher), nor
//! fold a boundary quad (see `smooth::Skin`). Curve and corner nodes stay: their chords are held by
//! smoothing. Nodes move in colour classes, a class in parallel, so the result does not depend on
//! the number of threads.
use crate::cgal::CgalError;
use crate::hex::fit::{quad_from, Fitted};
use crate::hex::project::{Projector, Role};
use crate::hex::smooth::{colour_classes, shortest_edge, Skin, Star, SweepOrder, Topology, SURFACE_STEPS};
use crate::hex::AXIS_DIRECTIONS;
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FollowStats {
    /// Nodes that tried to move, over all sweeps.
    pub tried: usize,
    pub moves: usize,
    /// Farthest sampled point of the boundary quads from the surface, relative to the diagonal,
    /// before and after.
    pub farthest_before: f64,
    pub farthest_after: f64,
}

/// The points of a quad (corners in order) sampled for its distance from the surface: its middle
/// and its edges' midpoints.
fn samples(q: &[DVec3; 4]) -> [DVec3; 5] {
    [
        (q[0] + q[1] + q[2] + q[3]) * 0.25,
        (q[0] + q[1]) * 0.5,
        (q[1] + q[2]) * 0.5,
        (q[2] + q[3]) * 0.5,
        (q[3] + q[0]) * 0.5,
    ]
}

/// The distance of each of `points` from the surface, one batched query.
fn distances(projector: &Projector, points: &[DVec3]) -> Result<Vec<f64>, CgalError> {
    let asked: Vec<(Role, DVec3)> = points.iter().map(|&p| (Role::Surface, p)).collect();
    Ok(projector.project(&asked)?.iter().zip(points).map(|((q, _), p)| (*q - *p).length()).collect())
}

/// The distances of the [`samples`] of each quad `qis` of `skin` from the surface.
fn quad_distances(f: &Fitted, skin: &Skin, projector: &Projector, qis: &[usize]) -> Result<Vec<[f64; 5]>, CgalError> {
    let pts: Vec<DVec3> =
        qis.iter().flat_map(|&qi| samples(&skin.quad(qi).map(|m| f.mesh.nodes[m as usize]))).collect();
    Ok(distances(projector, &pts)?.chunks(5).map(|c| [c[0], c[1], c[2], c[3], c[4]]).collect())
}

fn farthest(d: &[f64; 5]) -> f64 {
    d.iter().copied().fold(0.0, f64::max)
}

/// Slide the patch nodes of the quads farthest from the surface (see the module), `diag` the
/// input's diagonal.
pub fn follow(mut f: Fitted, projector: &Projector, diag: f64) -> Result<(Fitted, FollowStats), CgalError> {
    let mut stats = FollowStats::default();
    let topo = Topology::of(&f, SweepOrder::Forward, vec![true; f.mesh.nodes.len()]);
    let skin = Skin::of(&f);
    let above = tolerance::FOLLOW_ABOVE_REL_DIAG * diag;
    let floor = crate::quality::scaled_jacobians(&f.mesh)
        .into_iter()
        .fold(f64::INFINITY, f64::min)
        .max(tolerance::FOLLOW_KEEP_SJ);
    let every: Vec<usize> = (0..skin.quads().count()).collect();
    let mut dist = quad_distances(&f, &skin, projector, &every)?;
    stats.farthest_before = dist.iter().map(farthest).fold(0.0, f64::max) / diag;
    let slides = |n: usize| matches!(f.roles[n], Role::Patch(_) | Role::Surface);
    // Nodes whose quads changed since they were last tried (all, at first).
    let mut dirty = vec![true; f.mesh.nodes.len()];
    for _ in 0..tolerance::FOLLOW_SWEEPS {
        let worst_now = dist.iter().map(farthest).fold(0.0, f64::max);
        let mut active: Vec<usize> = skin
            .quads()
            .zip(&dist)
            .filter(|(_, d)| farthest(d) > above.max(tolerance::FOLLOW_NEAR_FARTHEST * worst_now))
            .flat_map(|(q, _)| q.map(|m| m as usize))
            .filter(|&n| slides(n) && dirty[n])
            .collect();
        active.sort_unstable();
        active.dedup();
        if active.is_empty() {
            break;
        }
        stats.tried += active.len();
        dirty.iter_mut().for_each(|d| *d = false);
        let mut moved = 0;
        for class in colour_classes(&active, &f, &topo) {
            // Candidates along the patch, projected by role in one batch.
            let per_node = AXIS_DIRECTIONS.len() * SURFACE_STEPS.len();
            let cands: Vec<(Role, DVec3)> = class
                .iter()
                .flat_map(|&n| {
                    let (p, l, role) = (f.mesh.nodes[n], shortest_edge(&f, &topo, n), f.roles[n]);
                    SURFACE_STEPS
                        .into_iter()
                        .flat_map(move |s| AXIS_DIRECTIONS.iter().map(move |d| (role, p + *d * (s * l))))
                })
                .collect();
            let proj = projector.project(&cands)?;
            // The candidates each node may take: no hex of it below where it is or the floor, no
            // boundary quad folded.
            let admissible: Vec<Vec<(DVec3, u32)>> = class
                .par_iter()
                .enumerate()
                .map(|(i, &n)| {
                    let here = f.mesh.nodes[n];
                    let star = Star::of(&f, &topo, n);
                    let worst = star.quality(here).worst;
                    let skin_now = skin.worst(&f, projector, n, here);
                    proj[i * per_node..(i + 1) * per_node]
                        .iter()
                        .copied()
                        .filter(|&(p, _)| {
                            let v = star.quality(p);
                            p != here
                                && v.inverted == 0
                                && v.worst >= worst.min(floor)
                                && skin.allows(skin_now, &f, projector, n, p)
                        })
                        .collect()
                })
                .collect();
            // With the node at a candidate, the samples of its quads that move: each quad's middle
            // and its two edges at the node; one batch.
            let (skin, nodes) = (&skin, &f.mesh.nodes);
            let moving = move |n: usize, p: DVec3| {
                skin.quads_of(n).flat_map(move |(qi, k)| {
                    let q = quad_from(skin.quad(qi), k, n, p, nodes);
                    [(q[0] + q[1] + q[2] + q[3]) * 0.25, (q[0] + q[1]) * 0.5, (q[3] + q[0]) * 0.5]
                })
            };
            let pts: Vec<DVec3> = class
                .iter()
                .zip(&admissible)
                .flat_map(|(&n, cands)| cands.iter().flat_map(move |&(p, _)| moving(n, p)))
                .collect();
            let d = distances(projector, &pts)?;
            let mut at = 0;
            let offsets: Vec<usize> = class
                .iter()
                .zip(&admissible)
                .map(|(&n, cands)| {
                    let o = at;
                    at += cands.len() * 3 * skin.quads_of(n).count();
                    o
                })
                .collect();
            let moves: Vec<(usize, (DVec3, u32))> = class
                .par_iter()
                .zip(&admissible)
                .zip(&offsets)
                .filter_map(|((&n, cands), &o)| {
                    let quads: Vec<(usize, u8)> = skin.quads_of(n).collect();
                    let now = quads.iter().map(|&(qi, _)| farthest(&dist[qi])).fold(0.0, f64::max);
                    let mut best: Option<(f64, (DVec3, u32))> = None;
                    for (c, &m) in cands.iter().enumerate() {
                        let base = o + c * 3 * quads.len();
                        // Each quad's farthest sample: the three that move, and its other two edges'.
                        let far = quads
                            .iter()
                            .enumerate()
                            .map(|(j, &(qi, k))| {
                                let fixed = dist[qi][1 + (k as usize + 1) % 4].max(dist[qi][1 + (k as usize + 2) % 4]);
                                d[base + 3 * j..base + 3 * j + 3].iter().copied().fold(fixed, f64::max)
                            })
                            .fold(0.0, f64::max);
                        if far < best.map_or(now, |b| b.0) {
                            best = Some((far, m));
                        }
                    }
                    best.map(|(_, m)| (n, m))
                })
                .collect();
            moved += moves.len();
            let mut touched: Vec<usize> = Vec::new();
            for (n, (p, t)) in moves {
                f.mesh.nodes[n] = p;
                f.on_triangle[n] = t;
                touched.extend(skin.quads_of(n).map(|(qi, _)| qi));
            }
            touched.sort_unstable();
            touched.dedup();
            for (&qi, d) in touched.iter().zip(quad_distances(&f, &skin, projector, &touched)?) {
                dist[qi] = d;
                skin.quad(qi).iter().for_each(|&m| dirty[m as usize] = true);
            }
        }
        stats.moves += moved;
        if moved == 0 {
            break;
        }
    }
    stats.farthest_after = dist.iter().map(farthest).fold(0.0, f64::max) / diag;
    Ok((f, stats))
}
