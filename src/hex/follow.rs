//! Boundary nodes slid along their patches to bring the boundary closer to the surface where it
//! strays most, after smoothing.
//!
//! Smoothing places the boundary nodes for the hexes' quality: on a curved patch it may leave them
//! spread unevenly (plate_holes' corner fillets, radius two cells, are spanned by quads of 12 to
//! 48 degrees of arc; the bracket's holes' walls by quads of 23 degrees next to their rims, 15
//! elsewhere), and the quads across the wide gaps stray farthest from the surface. How far a quad
//! strays is read both ways, as the Hausdorff distance is: the farthest from the surface of its
//! edges' and diagonals' midpoints (a reader may split it along either diagonal), and the farthest
//! from it (split either way, the farther) of the input's vertices and edge midpoints that it is
//! the nearest boundary quad to. Each patch or curve node of a quad that strays more than
//! [`tolerance::FOLLOW_ABOVE_REL_DIAG`] of the diagonal, and within
//! [`tolerance::FOLLOW_NEAR_FARTHEST`] of the farthest quad, tries steps along the frame's axes,
//! projected back onto its patch or curve, and takes the one that brings its quads' worst nearest,
//! if by [`tolerance::FOLLOW_MOVE_MIN_GAIN`] of it at least, or else one that keeps that worst
//! as far and evens its quads out (`takes`): on a small hole's wall a line of nodes from rim to
//! rim stands a few degrees off, and no node of it gains alone while the quads above and below it
//! keep the wide span; each may move a step towards the even spread so, and the line follows
//! node by node (featuretype at the default size: 0.104 % -> 0.0995 % of the diagonal, 1,102 of
//! its 2,407 moves; 0.107-0.142 % against 0.109-0.144 % at 40,000 to 70,000 cells).
//! Where single nodes stop, the edges of the farthest quads and those quads whole try moving as
//! one, each node by the same step projected onto its patch or curve (`group_move`), and single
//! nodes go on after them: a twisted quad on a wall whose lines of nodes zigzag may come in only
//! if two of its corners move together, each alone taking a hex past the floor or the quad
//! farther ([`tolerance::FOLLOW_GROUP_QUADS`]).
//! A curve node's chords are read through the input's vertices on its curve, which are among the
//! points above. A node whose edge to the node under it (the one interior node all its hexes
//! have) is shorter than [`tolerance::FOLLOW_THIN_LAYER`] of its other edges also tries each step
//! with that node moved as far: moved alone, its outer face tilts the thin hexes between them
//! (featuretype's pocket floor, next to a tip of its freeform wall, stands on hexes 0.06 cells
//! thick, and its curve's chord there strayed 0.12 cells from the curve). A move may not take the
//! scaled Jacobian of any hex of the nodes it moves below where it was or
//! [`tolerance::FOLLOW_KEEP_SJ`] (or the mesh's minimum, if higher), whichever is lower, nor by
//! more than [`tolerance::FOLLOW_MAX_SJ_LOSS`], nor make an edge of the node's shorter than
//! [`tolerance::SLIVER_EDGE_REL_H`] of a cell (and than it was: featuretype got two slivers from
//! levelling moves without this), nor fold
//! a boundary quad (see `smooth::Skin`). Corner nodes stay, but for those at the tight turns of a
//! curve (`FeatureModel::turn_corners`): a rounded tip's corner is one vertex of it, the sharpest
//! turn, and the chords to the nodes either side may lie farther from the tip than with the node a
//! little along it (featuretype's floor-level tip, 0.112 % of the diagonal off with the node on
//! the vertex and 0.080 % where it slides to). Such a node slides along the curve. Nodes move in colour classes, a class
//! in parallel (a move with the node under it is checked again against the class's moves before
//! it), so the result does not depend on the number of threads. Quads with every corner on one
//! planar patch lie in its plane: their samples are not queried, and of the other quads a
//! candidate queries only the three samples its node moves.
//!
//! The stage runs only where the farthest quad strays at most [`tolerance::FOLLOW_WITHIN_REL_DIAG`]
//! of the diagonal, and stops after a sweep that gains less than [`tolerance::FOLLOW_MIN_GAIN`].
//!
//! Not guaranteed: that the farthest point ends within any bound. A move is judged by the quads of
//! its node only, and the descent stops where the quality floor or a fold holds the nodes.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::hex::fit::{quad_from, Fitted, QuadIncidence};
use crate::hex::project::{Projector, Role};
use crate::hex::smooth::{colour_classes, shortest_edge_but, Skin, SweepOrder, Topology};
use crate::hex::AXIS_DIRECTIONS;
use crate::quality::{hex_points, scaled_jacobian};
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// Steps tried along each of [`AXIS_DIRECTIONS`] (then projected onto the patch), as fractions of
/// the node's shortest edge.
const STEPS: [f64; 3] = [0.4, 0.2, 0.1];

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FollowStats {
    /// Nodes that tried to move, over all sweeps.
    pub tried: usize,
    pub moves: usize,
    /// Of `moves`, those that moved the node under the boundary node as far.
    pub moves_with_node_under: usize,
    /// Of `moves`, those of curve nodes (along their curves).
    pub curve_moves: usize,
    /// Of `curve_moves`, those of nodes on corners at tight turns.
    pub turn_moves: usize,
    /// Of `moves`, those that left the node's farthest quad as far and evened its quads out (see
    /// `takes`).
    pub level_moves: usize,
    /// Moves of two or four nodes together (a farthest quad's edge or the quad itself), where
    /// single nodes stopped.
    pub group_moves: usize,
    /// How far the boundary quads stray from the surface (see the module), relative to the
    /// diagonal, before and after (with the input's points kept on the quads they were nearest to
    /// at the start).
    pub farthest_before: f64,
    pub farthest_after: f64,
}

/// How many points of a quad [`samples`] takes.
pub(crate) const SAMPLES: usize = 6;

/// The points of a quad (corners in order) sampled for its distance from the surface: its edges'
/// midpoints and its diagonals' midpoints. A reader of the mesh may split a quad along either
/// diagonal, and a quad that is not flat is two different pairs of triangles then.
pub(crate) fn samples(q: &[DVec3; 4]) -> [DVec3; SAMPLES] {
    [
        (q[0] + q[1]) * 0.5,
        (q[1] + q[2]) * 0.5,
        (q[2] + q[3]) * 0.5,
        (q[3] + q[0]) * 0.5,
        (q[0] + q[2]) * 0.5,
        (q[1] + q[3]) * 0.5,
    ]
}

/// How many of a quad's [`samples`] one corner moves.
const MOVED_SAMPLES: usize = 3;

/// Which of a quad's [`samples`] move with its corner `k`: its two edges' midpoints and its
/// diagonal's (in that order whatever `k`; the quad turned to start at the corner, as
/// [`quad_from`] turns it, has them at `samples_of_corner(0)`).
fn samples_of_corner(k: usize) -> [usize; MOVED_SAMPLES] {
    [(k + 3) % 4, k, 4 + k % 2]
}

/// The closest point to `p` of triangle `abc` (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        return a;
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

/// The distance from `p` to a quad: to the farther of its two splits into triangles (along either
/// diagonal).
fn off_quad(p: DVec3, q: &[DVec3; 4]) -> f64 {
    let to = |a: usize, b: usize, c: usize| (closest_on_triangle(p, q[a], q[b], q[c]) - p).length();
    (to(0, 1, 2).min(to(0, 2, 3))).max(to(0, 1, 3).min(to(1, 2, 3)))
}

/// The distance of each of `points` from the surface, one batched query.
fn distances(projector: &Projector, points: &[DVec3]) -> Result<Vec<f64>, CgalError> {
    let asked: Vec<(Role, DVec3)> = points.iter().map(|&p| (Role::Surface, p)).collect();
    Ok(projector.project(&asked)?.iter().zip(points).map(|((q, _), p)| (*q - *p).length()).collect())
}

/// The distances from the surface of the [`samples`] of each of `quads` (`SAMPLES` a quad, in
/// order; one batched query), zero for a quad marked flat: its corners on one planar patch, it
/// lies in that plane.
fn sample_distances(projector: &Projector, quads: &[(bool, [DVec3; 4])]) -> Result<Vec<f64>, CgalError> {
    let pts: Vec<DVec3> = quads.iter().filter(|(flat, _)| !flat).flat_map(|(_, q)| samples(q)).collect();
    let mut d = distances(projector, &pts)?.into_iter();
    let mut out = Vec::with_capacity(quads.len() * SAMPLES);
    for (flat, _) in quads {
        if *flat {
            out.extend([0.0; SAMPLES]);
        } else {
            out.extend(d.by_ref().take(SAMPLES));
        }
    }
    Ok(out)
}

/// The input's points each boundary quad is the nearest to (its vertices and edges' midpoints),
/// through one query on the quads as the fidelity measure triangulates them.
fn nearest_quads(f: &Fitted, quads: &Quads, points: &[DVec3]) -> Result<Vec<Vec<u32>>, CgalError> {
    let mut near = vec![Vec::new(); quads.list.len()];
    if quads.list.is_empty() {
        return Ok(near);
    }
    let (verts, tris) = crate::fidelity::quad_fan(&f.mesh.nodes, &quads.list);
    let query = SurfaceQuery::new(&verts, &tris, false)?;
    for (i, (_, t)) in query.closest_points(points)?.into_iter().enumerate() {
        near[t as usize / 4].push(i as u32);
    }
    Ok(near)
}

/// The mesh's boundary quads and which of them each node is in.
struct Quads {
    list: Vec<[u32; 4]>,
    incidence: QuadIncidence,
}

impl Quads {
    /// Node `n`'s quads and its position in each.
    fn of(&self, n: usize) -> impl Iterator<Item = (usize, u8)> + '_ {
        self.incidence.of_node(n).iter().map(|&(_, qi, i)| (qi as usize, i))
    }
}

/// The distances quad `q` (corners `pts`) strays by: its samples' `d` from the surface, and its
/// input points `near` from it.
fn offs<'a>(d: &'a [f64], pts: &'a [DVec3; 4], near: &'a [u32], points: &'a [DVec3]) -> impl Iterator<Item = f64> + 'a {
    near.iter().map(move |&i| off_quad(points[i as usize], pts)).chain(d.iter().copied())
}

/// How far a quad strays: the farthest of its [`offs`].
fn stray(d: &[f64], pts: &[DVec3; 4], near: &[u32], points: &[DVec3]) -> f64 {
    offs(d, pts, near, points).fold(0.0, f64::max)
}

/// The power [`spread`] raises distances to. It weighs the far ones most: a sag grows with the
/// square of a span, so evening a wide span and a narrow one out lowers the sum.
const SPREAD_POWER: i32 = 4;

/// How unevenly a quad strays, for moves that leave a node's farthest quad as far (see
/// [`takes`]): the sum of its [`offs`], each over `scale`, to the [`SPREAD_POWER`].
fn spread(d: &[f64], pts: &[DVec3; 4], near: &[u32], points: &[DVec3], scale: f64) -> f64 {
    stray_and_spread(d, pts, near, points, scale).1
}

/// [`stray`] and [`spread`] in one pass over the quad's distances.
fn stray_and_spread(d: &[f64], pts: &[DVec3; 4], near: &[u32], points: &[DVec3], scale: f64) -> (f64, f64) {
    offs(d, pts, near, points).fold((0.0, 0.0), |(far, sum), x| (far.max(x), sum + (x / scale).powi(SPREAD_POWER)))
}

/// Whether a node's move to where its quads stray `far` at most, `spread` as [`spread`] sums it,
/// gains on `now` and `spread_now` (as it is): its farthest quad comes in by
/// [`tolerance::FOLLOW_MOVE_MIN_GAIN`] of it, or stays no farther while the spread falls by that
/// share. The second evens out a row of wide quads next to narrow ones one node at a time: on a
/// small hole's wall the quads above and below a node keep its farthest quad as far until each
/// node of the line has moved.
fn takes(now: f64, spread_now: f64, far: f64, spread: f64) -> Option<bool> {
    if gains(now, far) {
        Some(false)
    } else if far <= now && spread < spread_now * (1.0 - tolerance::FOLLOW_MOVE_MIN_GAIN) {
        Some(true)
    } else {
        None
    }
}

/// Does a move that leaves its quads `far` at most bring them in from `now` by
/// [`tolerance::FOLLOW_MOVE_MIN_GAIN`] of it?
fn gains(now: f64, far: f64) -> bool {
    far < now * (1.0 - tolerance::FOLLOW_MOVE_MIN_GAIN)
}

/// Would node `n` at `q` make one of its edges a sliver's: shorter than
/// [`tolerance::SLIVER_EDGE_REL_H`] of a cell, and than its shortest is where it stands?
fn thins(f: &Fitted, topo: &Topology, n: usize, q: DVec3) -> bool {
    let shortest = |q: DVec3| {
        topo.neighbours(n).iter().map(|&m| (f.mesh.nodes[m as usize] - q).length()).fold(f64::INFINITY, f64::min)
    };
    let e = shortest(q);
    e < tolerance::SLIVER_EDGE_REL_H * f.h && e < shortest(f.mesh.nodes[n])
}

/// How far the boundary quads stray, as the stage reads it: the quads, which lie flat on a planar
/// patch, the input's points each is nearest to, and each quad's distance now.
struct Reading<'a> {
    quads: &'a Quads,
    flat: &'a [bool],
    near: &'a [Vec<u32>],
    points: &'a [DVec3],
    error: &'a [f64],
}

/// A group's nodes, each with its new place and surface triangle.
type Placed = Vec<(usize, (DVec3, u32))>;

/// The best move of `group`'s nodes together, each by the same step along a frame axis (projected
/// onto its patch or curve), that brings the farthest of their quads in by
/// [`tolerance::FOLLOW_MOVE_MIN_GAIN`], under the rules a single node's move keeps (no hex below
/// where it was or `floor`, no sliver made, no boundary quad folded, none onto a corner). The
/// moves are tried on `f` and undone.
#[allow(clippy::too_many_arguments)]
fn group_move(
    f: &mut Fitted,
    topo: &Topology,
    skin: &Skin,
    projector: &Projector,
    read: &Reading,
    group: &[usize],
    floor: f64,
    corner_points: &crate::hex::project::CornerPoints,
) -> Result<Option<Placed>, CgalError> {
    let l = group.iter().map(|&n| shortest_edge_but(f, topo, n, None)).fold(f64::INFINITY, f64::min);
    let cands: Vec<(Role, DVec3)> = STEPS
        .into_iter()
        .flat_map(|s| AXIS_DIRECTIONS.iter().map(move |d| *d * (s * l)))
        .flat_map(|d| group.iter().map(|&n| (f.roles[n], f.mesh.nodes[n] + d)).collect::<Vec<_>>())
        .collect();
    let proj = projector.project(&cands)?;
    let mut affected: Vec<usize> = group.iter().flat_map(|&n| read.quads.of(n).map(|(qi, _)| qi)).collect();
    affected.sort_unstable();
    affected.dedup();
    let now = affected.iter().map(|&qi| read.error[qi]).fold(0.0, f64::max);
    let hexes = hexes_of(f, topo, group);
    let skin_now: Vec<f64> = group.iter().map(|&n| skin.worst(f, projector, n, f.mesh.nodes[n])).collect();
    let home: Vec<DVec3> = group.iter().map(|&n| f.mesh.nodes[n]).collect();
    let mut admissible: Vec<Placed> = Vec::new();
    for chunk in proj.chunks(group.len()) {
        let moved: Vec<(usize, DVec3)> = group.iter().zip(chunk).map(|(&n, &(p, _))| (n, p)).collect();
        if moved.iter().any(|&(_, p)| corner_points.near(p)) || !keeps(f, &hexes, &moved, floor) {
            continue;
        }
        // One node after the other, each judged with those before it moved.
        let mut fine = true;
        for (k, &(n, p)) in moved.iter().enumerate() {
            if thins(f, topo, n, p) || !skin.allows(skin_now[k], f, projector, n, p) {
                fine = false;
                break;
            }
            f.mesh.nodes[n] = p;
        }
        for (&n, &p) in group.iter().zip(&home) {
            f.mesh.nodes[n] = p;
        }
        if fine {
            admissible.push(group.iter().copied().zip(chunk.iter().copied()).collect());
        }
    }
    if admissible.is_empty() {
        return Ok(None);
    }
    let placed = |m: &[(usize, (DVec3, u32))], qi: usize| {
        read.quads.list[qi]
            .map(|v| m.iter().find(|&&(n, _)| n == v as usize).map_or(f.mesh.nodes[v as usize], |&(_, (p, _))| p))
    };
    let asked: Vec<(bool, [DVec3; 4])> =
        admissible.iter().flat_map(|m| affected.iter().map(move |&qi| (read.flat[qi], placed(m, qi)))).collect();
    let d = sample_distances(projector, &asked)?;
    let mut best: Option<(f64, usize)> = None;
    for (i, m) in admissible.iter().enumerate() {
        let far = affected
            .iter()
            .enumerate()
            .map(|(j, &qi)| {
                let at = (i * affected.len() + j) * SAMPLES;
                stray(&d[at..at + SAMPLES], &placed(m, qi), &read.near[qi], read.points)
            })
            .fold(0.0, f64::max);
        if gains(now, far) && best.map_or(true, |(b, _)| far < b) {
            best = Some((far, i));
        }
    }
    Ok(best.map(|(_, i)| admissible.swap_remove(i)))
}

/// A place a node may move to (the point and its surface triangle), and the node under it if that
/// moves as far.
type Candidate = ((DVec3, u32), Option<usize>);

/// The node under boundary node `n`: the one interior node every hex of `n` has, joined to it by
/// an edge (the hexes of a boundary layer stand on the nodes under their outer faces' nodes).
fn under(f: &Fitted, topo: &Topology, n: usize) -> Option<usize> {
    let hexes = topo.hexes(n);
    let mut found = topo
        .neighbours(n)
        .iter()
        .map(|&m| m as usize)
        .filter(|&m| f.roles[m].is_free() && hexes.iter().all(|&h| f.mesh.hexes[h as usize].contains(&(m as u32))));
    match (found.next(), found.next()) {
        (Some(u), None) => Some(u),
        _ => None,
    }
}

/// The hexes of `nodes`, each with its scaled Jacobian as it stands.
fn hexes_of(f: &Fitted, topo: &Topology, nodes: &[usize]) -> Vec<(u32, f64)> {
    let mut hexes: Vec<u32> = nodes.iter().flat_map(|&n| topo.hexes(n).iter().copied()).collect();
    hexes.sort_unstable();
    hexes.dedup();
    hexes.into_iter().map(|h| (h, scaled_jacobian(&hex_points(&f.mesh, h as usize)))).collect()
}

/// With the nodes of `moved` at their new places, does each of `hexes` (theirs, see [`hexes_of`])
/// keep its scaled Jacobian or `floor`, whichever is lower, and lose no more than
/// [`tolerance::FOLLOW_MAX_SJ_LOSS`]?
fn keeps(f: &Fitted, hexes: &[(u32, f64)], moved: &[(usize, DVec3)], floor: f64) -> bool {
    hexes.iter().all(|&(h, before)| {
        let pts = f.mesh.hexes[h as usize]
            .map(|m| moved.iter().find(|&&(n, _)| n == m as usize).map_or(f.mesh.nodes[m as usize], |&(_, p)| p));
        keeps_hex(before, scaled_jacobian(&pts), floor)
    })
}

/// Does a hex whose scaled Jacobian was `before` keep it at `now`: at `before` or `floor`,
/// whichever is lower, having lost no more than [`tolerance::FOLLOW_MAX_SJ_LOSS`]?
pub(crate) fn keeps_hex(before: f64, now: f64, floor: f64) -> bool {
    now >= before.min(floor).max(before - tolerance::FOLLOW_MAX_SJ_LOSS)
}

/// Slide the patch nodes of the quads farthest from the surface (see the module); `solid` is the
/// surface the mesh was fitted to, `diag` the input's diagonal, `turns` the corners at tight turns
/// of curves (each point with the patches of the curve that goes on through it).
pub fn follow(
    mut f: Fitted,
    projector: &Projector,
    solid: &Surface,
    planar: &[bool],
    turns: &[(DVec3, [u32; 2])],
    diag: f64,
) -> Result<(Fitted, FollowStats), CgalError> {
    let mut stats = FollowStats::default();
    // A corner at a tight turn is a rounded tip's: its node slides along the curve like the
    // curve's other nodes. Corner roles hold the input's vertex as it is (`assign` places corners
    // at `solid.vertices`), so the points compare exactly.
    let mut turn_node = vec![false; f.mesh.nodes.len()];
    for (n, role) in f.roles.iter_mut().enumerate() {
        if let Role::Corner(p) = *role {
            if let Some(&(_, pair)) = turns.iter().find(|&&(q, _)| q == p) {
                *role = Role::Curve(pair);
                turn_node[n] = true;
            }
        }
    }
    let topo = Topology::of(&f, SweepOrder::Forward, vec![true; f.mesh.nodes.len()]);
    let skin = Skin::of(&f);
    let list = f.mesh.boundary_quads();
    let incidence = QuadIncidence::of(list.iter(), f.mesh.nodes.len());
    let quads = Quads { list, incidence };
    let n_quads = quads.list.len();
    let above = tolerance::FOLLOW_ABOVE_REL_DIAG * diag;
    let floor = crate::quality::scaled_jacobians(&f.mesh)
        .into_iter()
        .fold(f64::INFINITY, f64::min)
        .max(tolerance::FOLLOW_KEEP_SJ);
    // The input's points the surface-to-mesh distance is read at.
    let mut points = solid.vertices.clone();
    for t in 0..solid.triangles.len() {
        let [a, b, c] = solid.triangle(t);
        points.extend([(a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5]);
    }
    let corners = |f: &Fitted, qi: usize| quads.list[qi].map(|m| f.mesh.nodes[m as usize]);
    // A quad whose corners are all on one planar patch lies in its plane, as it does wherever its
    // nodes slide on it.
    let flat: Vec<bool> = quads
        .list
        .iter()
        .map(|q| match f.roles[q[0] as usize] {
            Role::Patch(k) if planar[k as usize] => q.iter().all(|&m| f.roles[m as usize] == Role::Patch(k)),
            _ => false,
        })
        .collect();
    // The distances of each of quads `qis`'s samples from the surface.
    let measure = |f: &Fitted, qis: &[usize]| -> Result<Vec<[f64; SAMPLES]>, CgalError> {
        let asked: Vec<(bool, [DVec3; 4])> = qis.iter().map(|&qi| (flat[qi], corners(f, qi))).collect();
        let d = sample_distances(projector, &asked)?;
        Ok(d.chunks(SAMPLES).map(|c| std::array::from_fn(|i| c[i])).collect())
    };
    let every: Vec<usize> = (0..n_quads).collect();
    let near = nearest_quads(&f, &quads, &points)?;
    let mut sampled = measure(&f, &every)?;
    let mut error: Vec<f64> =
        (0..n_quads).map(|qi| stray(&sampled[qi], &corners(&f, qi), &near[qi], &points)).collect();
    stats.farthest_before = error.iter().copied().fold(0.0, f64::max) / diag;
    stats.farthest_after = stats.farthest_before;
    if stats.farthest_before > tolerance::FOLLOW_WITHIN_REL_DIAG {
        return Ok((f, stats));
    }
    let slides = |n: usize| matches!(f.roles[n], Role::Patch(_) | Role::Surface | Role::Curve(_));
    let corner_points = crate::hex::project::CornerPoints::of(&f.roles, f.h);
    let same = tolerance::MIN_EDGE_REL_H * f.h;
    // Nodes whose quads changed since they were last tried (all, at first).
    let mut dirty = vec![true; f.mesh.nodes.len()];
    // The quads of nodes that moved, read again; their nodes dirty.
    let remeasure = |f: &Fitted,
                     mut touched: Vec<usize>,
                     sampled: &mut [[f64; SAMPLES]],
                     error: &mut [f64],
                     dirty: &mut [bool]|
     -> Result<(), CgalError> {
        touched.sort_unstable();
        touched.dedup();
        for (&qi, ds) in touched.iter().zip(measure(f, &touched)?) {
            sampled[qi] = ds;
            error[qi] = stray(&ds, &corners(f, qi), &near[qi], &points);
            quads.list[qi].iter().for_each(|&m| dirty[m as usize] = true);
        }
        Ok(())
    };
    for round in 0..=tolerance::FOLLOW_GROUP_ROUNDS {
        if round > 0 {
            // Where single nodes stopped: the farthest quads' edges and the quads themselves move
            // as one.
            let worst = error.iter().copied().fold(0.0, f64::max);
            let mut order: Vec<usize> =
                (0..n_quads).filter(|&qi| error[qi] > above.max(tolerance::FOLLOW_NEAR_FARTHEST * worst)).collect();
            order.sort_by(|&a, &b| error[b].total_cmp(&error[a]).then(a.cmp(&b)));
            order.truncate(tolerance::FOLLOW_GROUP_QUADS);
            let mut gained = 0;
            // A copy to try the moves on, kept as `f` is.
            let mut scratch = f.clone();
            for qi in order {
                let q = quads.list[qi].map(|m| m as usize);
                let groups = (0..4).map(|i| vec![q[i], q[(i + 1) % 4]]).chain(std::iter::once(q.to_vec()));
                for group in
                    groups.map(|g| g.into_iter().filter(|&n| slides(n)).collect::<Vec<_>>()).filter(|g| g.len() >= 2)
                {
                    let reading = Reading { quads: &quads, flat: &flat, near: &near, points: &points, error: &error };
                    if let Some(moved) =
                        group_move(&mut scratch, &topo, &skin, projector, &reading, &group, floor, &corner_points)?
                    {
                        let mut touched: Vec<usize> = Vec::new();
                        for &(n, (p, t)) in &moved {
                            f.mesh.nodes[n] = p;
                            f.on_triangle[n] = t;
                            scratch.mesh.nodes[n] = p;
                            scratch.on_triangle[n] = t;
                            touched.extend(quads.of(n).map(|(qi, _)| qi));
                        }
                        remeasure(&f, touched, &mut sampled, &mut error, &mut dirty)?;
                        gained += 1;
                    }
                }
            }
            stats.group_moves += gained;
            if gained == 0 {
                break;
            }
        }
        let mut last = f64::INFINITY;
        for _ in 0..tolerance::FOLLOW_SWEEPS {
            let worst_now = error.iter().copied().fold(0.0, f64::max);
            // A sweep that brought the farthest quad in by less than this share ends the stage: the
            // last few nodes creep by the smallest step.
            if worst_now > last * (1.0 - tolerance::FOLLOW_MIN_GAIN) {
                break;
            }
            last = worst_now;
            let mut active: Vec<usize> = quads
                .list
                .iter()
                .zip(&error)
                .filter(|(_, &e)| e > above.max(tolerance::FOLLOW_NEAR_FARTHEST * worst_now))
                .flat_map(|(q, _)| q.map(|m| m as usize))
                .filter(|&n| slides(n) && dirty[n])
                .collect();
            active.sort_unstable();
            active.dedup();
            if active.is_empty() {
                break;
            }
            stats.tried += active.len();
            // Only the nodes tried now are clean: one not tried yet (its quads below the bar) still
            // has to be, once the bar falls to it.
            active.iter().for_each(|&n| dirty[n] = false);
            let mut moved = 0;
            for class in colour_classes(&active, &f, &topo) {
                // Candidates along the patch, projected by role in one batch: the node alone, by steps
                // of its edges, and the node with the node under it moved as far (a hex of the layer
                // under the boundary squeezed thin, its outer face moved alone, turns over), by steps
                // of its other edges.
                let beneath: Vec<Option<(usize, f64)>> = class
                    .iter()
                    .map(|&n| {
                        under(&f, &topo, n).map(|u| (u, shortest_edge_but(&f, &topo, n, Some(u)))).filter(
                            |&(u, other)| {
                                (f.mesh.nodes[u] - f.mesh.nodes[n]).length() < tolerance::FOLLOW_THIN_LAYER * other
                            },
                        )
                    })
                    .collect();
                let steps_of = |n: usize, l: f64| {
                    let (p, role) = (f.mesh.nodes[n], f.roles[n]);
                    STEPS.into_iter().flat_map(move |s| AXIS_DIRECTIONS.iter().map(move |d| (role, p + *d * (s * l))))
                };
                let per_node = AXIS_DIRECTIONS.len() * STEPS.len();
                let cands: Vec<(Role, DVec3)> = class
                    .iter()
                    .zip(&beneath)
                    .flat_map(|(&n, &below)| {
                        steps_of(n, shortest_edge_but(&f, &topo, n, None))
                            .chain(below.into_iter().flat_map(move |(_, other)| steps_of(n, other)))
                    })
                    .collect();
                let proj = projector.project(&cands)?;
                let mut offsets = Vec::with_capacity(class.len());
                let mut at = 0;
                for below in &beneath {
                    offsets.push(at);
                    at += per_node * (1 + usize::from(below.is_some()));
                }
                // The candidates each node may take (with the node under it, if it moves too): no
                // hex of theirs below where it was or the floor, no boundary quad folded.
                let admissible: Vec<Vec<Candidate>> = class
                    .par_iter()
                    .enumerate()
                    .map(|(i, &n)| {
                        let here = f.mesh.nodes[n];
                        let skin_now = skin.worst(&f, projector, n, here);
                        let u = beneath[i].map(|(u, _)| u);
                        let (alone, with_under) = (hexes_of(&f, &topo, &[n]), u.map(|u| hexes_of(&f, &topo, &[n, u])));
                        let single = proj[offsets[i]..offsets[i] + per_node].iter().map(|&c| (c, None));
                        let coupled = u.into_iter().flat_map(|u| {
                            proj[offsets[i] + per_node..offsets[i] + 2 * per_node].iter().map(move |&c| (c, Some(u)))
                        });
                        // Steps across a curve or a flat patch project onto one point: each taken once.
                        let mut taken: Vec<Candidate> = Vec::new();
                        for ((p, t), u) in single.chain(coupled) {
                            let moved: Vec<(usize, DVec3)> =
                                std::iter::once((n, p)).chain(u.map(|u| (u, f.mesh.nodes[u] + (p - here)))).collect();
                            let hexes = if u.is_some() { with_under.as_deref().unwrap_or(&alone) } else { &alone };
                            let again = (p - here).length() <= same
                                || taken.iter().any(|&((q, _), v)| v == u && (q - p).length() <= same);
                            if !again
                                && !corner_points.near(p)
                                && !thins(&f, &topo, n, p)
                                && keeps(&f, hexes, &moved, floor)
                                && skin.allows(skin_now, &f, projector, n, p)
                            {
                                taken.push(((p, t), u));
                            }
                        }
                        taken
                    })
                    .collect();
                // With the node at a candidate, the samples of its quads it moves (the others are as
                // measured); one batch.
                let (quads, nodes) = (&quads, &f.mesh.nodes);
                let moved_quads = move |n: usize, p: DVec3| {
                    quads.of(n).map(move |(qi, k)| (qi, k, quad_from(&quads.list[qi], k, n, p, nodes)))
                };
                let flat = &flat;
                let asked: Vec<DVec3> = class
                    .iter()
                    .zip(&admissible)
                    .flat_map(|(&n, cands)| {
                        cands.iter().flat_map(move |&((p, _), _)| {
                            moved_quads(n, p).filter(|&(qi, _, _)| !flat[qi]).flat_map(|(_, _, q)| {
                                let at = samples(&q);
                                samples_of_corner(0).map(|i| at[i])
                            })
                        })
                    })
                    .collect();
                let d = distances(projector, &asked)?;
                // Where each node's candidates' distances start in `d`.
                let mut at = 0;
                let sample_offsets: Vec<usize> = class
                    .iter()
                    .zip(&admissible)
                    .map(|(&n, cands)| {
                        let o = at;
                        at += cands.len() * MOVED_SAMPLES * quads.of(n).filter(|&(qi, _)| !flat[qi]).count();
                        o
                    })
                    .collect();
                let moves: Vec<(usize, bool, Candidate)> = class
                    .par_iter()
                    .zip(&admissible)
                    .zip(&sample_offsets)
                    .filter_map(|((&n, cands), &o)| {
                        let now = quads.of(n).map(|(qi, _)| error[qi]).fold(0.0, f64::max);
                        let spread_now: f64 = quads
                            .of(n)
                            .map(|(qi, _)| spread(&sampled[qi], &corners(&f, qi), &near[qi], &points, now))
                            .sum();
                        let mut best: Option<(f64, f64, bool, Candidate)> = None;
                        let mut at = o;
                        for &m in cands {
                            let (mut far, mut wide): (f64, f64) = (0.0, 0.0);
                            for (qi, k, q) in moved_quads(n, m.0 .0) {
                                let mut ds = sampled[qi];
                                if !flat[qi] {
                                    for (i, &x) in samples_of_corner(k as usize).iter().zip(&d[at..at + MOVED_SAMPLES])
                                    {
                                        ds[*i] = x;
                                    }
                                    at += MOVED_SAMPLES;
                                }
                                let (x, w) = stray_and_spread(&ds, &q, &near[qi], &points, now);
                                far = far.max(x);
                                wide += w;
                            }
                            if let Some(level) = takes(now, spread_now, far, wide) {
                                if best.map_or(true, |(bf, bw, _, _)| (far, wide) < (bf, bw)) {
                                    best = Some((far, wide, level, m));
                                }
                            }
                        }
                        best.map(|(_, _, level, m)| (n, level, m))
                    })
                    .collect();
                let mut touched: Vec<usize> = Vec::new();
                for (n, level, ((p, t), u)) in moves {
                    // Nodes under two nodes of a class may share hexes: a coupled move is checked
                    // again against the moves made before it.
                    let here = f.mesh.nodes[n];
                    if let Some(u) = u {
                        let shifted = f.mesh.nodes[u] + (p - here);
                        if !keeps(&f, &hexes_of(&f, &topo, &[n, u]), &[(n, p), (u, shifted)], floor) {
                            continue;
                        }
                        f.mesh.nodes[u] = shifted;
                        stats.moves_with_node_under += 1;
                    }
                    if matches!(f.roles[n], Role::Curve(_)) {
                        stats.curve_moves += 1;
                    }
                    if turn_node[n] {
                        stats.turn_moves += 1;
                    }
                    if level {
                        stats.level_moves += 1;
                    }
                    f.mesh.nodes[n] = p;
                    f.on_triangle[n] = t;
                    moved += 1;
                    touched.extend(quads.of(n).map(|(qi, _)| qi));
                }
                remeasure(&f, touched, &mut sampled, &mut error, &mut dirty)?;
            }
            stats.moves += moved;
            if moved == 0 {
                break;
            }
        }
    }
    stats.farthest_after = error.iter().copied().fold(0.0, f64::max) / diag;
    Ok((f, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fixed sequence of points in [-2, 2)^3.
    fn points(n: usize) -> Vec<DVec3> {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        (0..n).map(|_| DVec3::new(next(), next(), next())).collect()
    }

    #[test]
    fn closest_point_on_a_triangle_agrees_with_cgal() {
        let tri = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.3, 0.1, -0.2), DVec3::new(0.2, 0.9, 0.4)];
        let query = SurfaceQuery::new(&tri, &[[0, 1, 2]], false).unwrap();
        let pts = points(2000);
        for (p, (q, _)) in pts.iter().zip(query.closest_points(&pts).unwrap()) {
            let ours = closest_on_triangle(*p, tri[0], tri[1], tri[2]);
            assert!((ours - q).length() <= 1e-12, "{p:?}: {ours:?} against {q:?}");
        }
    }

    #[test]
    fn the_samples_a_corner_moves_are_those_of_the_quad_turned_to_start_there() {
        let pts = points(4);
        let q = [pts[0], pts[1], pts[2], pts[3]];
        let nodes = q.to_vec();
        let ids = [0u32, 1, 2, 3];
        let moved = DVec3::new(5.0, -3.0, 7.0);
        for k in 0..4 {
            let turned = quad_from(&ids, k as u8, k, moved, &nodes);
            let mut at = q;
            at[k] = moved;
            let (whole, from_turned) = (samples(&at), samples(&turned));
            let unmoved = samples(&q);
            for (i, j) in samples_of_corner(k).into_iter().zip(samples_of_corner(0)) {
                assert_eq!(whole[i], from_turned[j], "corner {k}, sample {i}");
            }
            // The other three do not move.
            for i in (0..SAMPLES).filter(|i| !samples_of_corner(k).contains(i)) {
                assert_eq!(whole[i], unmoved[i], "corner {k}, sample {i}");
            }
        }
    }

    #[test]
    fn a_move_gains_by_bringing_the_farthest_in_or_evening_out_beside_it() {
        let g = tolerance::FOLLOW_MOVE_MIN_GAIN;
        // The farthest quad comes in by the share: a plain gain, whatever the spread.
        assert_eq!(takes(1.0, 2.0, 1.0 - 2.0 * g, 3.0), Some(false));
        // As far, the spread lower by the share: a levelling move; by less, or farther, none.
        assert_eq!(takes(1.0, 2.0, 1.0, 2.0 * (1.0 - 2.0 * g)), Some(true));
        assert_eq!(takes(1.0, 2.0, 1.0, 2.0 * (1.0 - 0.5 * g)), None);
        assert_eq!(takes(1.0, 2.0, 1.0 + 1e-9, 0.5), None);
        // The spread weighs the far distances most: two quads at 0.9 and 0.5 of the farthest
        // spread more than two at 0.75 each, though both sum to 1.4.
        let q = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        let of = |a: f64, b: f64| spread(&[a, 0.0], &q, &[], &[], 1.0) + spread(&[b], &q, &[], &[], 1.0);
        assert!((of(0.9, 0.5) - (0.9f64.powi(4) + 0.5f64.powi(4))).abs() < 1e-15);
        assert!(of(0.75, 0.75) < (1.0 - 2.0 * g) * of(0.9, 0.5));
        // The input's points a quad is nearest to count as its samples do.
        let above = [DVec3::new(0.5, 0.5, 0.5)];
        assert!((spread(&[], &q, &[0], &above, 0.5) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_quad_that_is_not_flat_is_as_far_as_its_farther_split() {
        // Corners 0 and 2 down, 1 and 3 up: split along 0-2 it is a valley, along 1-3 a ridge.
        let q = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        let to = |p: DVec3, [a, b, c]: [usize; 3]| (closest_on_triangle(p, q[a], q[b], q[c]) - p).length();
        let above = DVec3::new(0.5, 0.5, 2.0);
        let valley = to(above, [0, 1, 2]).min(to(above, [0, 2, 3]));
        let ridge = to(above, [0, 1, 3]).min(to(above, [1, 2, 3]));
        // The ridge's top is 1 below the point; the valley's sides' planes are 2 / sqrt(3) away.
        assert!(ridge <= 1.0 + 1e-12 && valley > 1.15, "{ridge} {valley}");
        assert_eq!(off_quad(above, &q), valley);
        // A corner is on both splits.
        assert!(off_quad(q[1], &q) < 1e-12);
    }
}
