//! The follow stage's moves: single boundary nodes, then the farthest quads' edges and the quads
//! whole, slid along their patches and curves while the farthest quad comes nearer.
use super::reading::{
    distances, gains, nearest_quads, sample_distances, samples, samples_of_corner, spread, stray, stray_and_spread,
    takes, Quads, Reading, MOVED_SAMPLES, SAMPLES,
};
use crate::cgal::CgalError;
use crate::hex::fit::{quad_from, Fitted, QuadIncidence};
use crate::hex::project::{CornerPoints, Projector, Role};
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

/// Would node `n` at `q` make one of its edges a sliver's: shorter than
/// [`tolerance::Measure::sliver_edge_rel_h`] of a cell, and than its shortest is where it stands?
fn thins(f: &Fitted, topo: &Topology, n: usize, q: DVec3) -> bool {
    let shortest = |q: DVec3| {
        topo.neighbours(n).iter().map(|&m| (f.mesh.nodes[m as usize] - q).length()).fold(f64::INFINITY, f64::min)
    };
    let e = shortest(q);
    e < tolerance::MEASURE.sliver_edge_rel_h * f.h && e < shortest(f.mesh.nodes[n])
}

/// A group's nodes, each with its new place and surface triangle.
type Placed = Vec<(usize, (DVec3, u32))>;

/// The best move of `group`'s nodes together, each by the same step along a frame axis (projected
/// onto its patch or curve), that brings the farthest of their quads in by
/// [`tolerance::Follow::move_min_gain`], under the rules a single node's move keeps (no hex below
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
/// [`tolerance::Follow::max_sj_loss`]?
fn keeps(f: &Fitted, hexes: &[(u32, f64)], moved: &[(usize, DVec3)], floor: f64) -> bool {
    hexes.iter().all(|&(h, before)| {
        let pts = f.mesh.hexes[h as usize]
            .map(|m| moved.iter().find(|&&(n, _)| n == m as usize).map_or(f.mesh.nodes[m as usize], |&(_, p)| p));
        keeps_hex(before, scaled_jacobian(&pts), floor)
    })
}

/// Does a hex whose scaled Jacobian was `before` keep it at `now`: at `before` or `floor`,
/// whichever is lower, having lost no more than [`tolerance::Follow::max_sj_loss`]?
pub(crate) fn keeps_hex(before: f64, now: f64, floor: f64) -> bool {
    now >= before.min(floor).max(before - tolerance::FOLLOW.max_sj_loss)
}

/// What the follow stage reads and never changes.
struct Ctx<'a> {
    projector: &'a Projector<'a>,
    topo: Topology,
    skin: Skin,
    quads: Quads,
    /// The quads whose corners all lie on one planar patch: in its plane wherever they slide on it.
    flat: Vec<bool>,
    /// The input's points each quad is nearest to, and the points.
    near: Vec<Vec<u32>>,
    points: Vec<DVec3>,
    corner_points: CornerPoints,
    /// Nodes on corners at tight turns, sliding along their curve.
    turn_node: Vec<bool>,
    /// No hex of a node moved may fall below where it was or this.
    floor: f64,
    /// Quads nearer the surface than this are left as they are.
    above: f64,
    /// Candidates nearer each other than this are one.
    same: f64,
}

impl Ctx<'_> {
    fn corners(&self, f: &Fitted, qi: usize) -> [DVec3; 4] {
        self.quads.list[qi].map(|m| f.mesh.nodes[m as usize])
    }

    /// The distances of each of quads `qis`'s samples from the surface.
    fn measure(&self, f: &Fitted, qis: &[usize]) -> Result<Vec<[f64; SAMPLES]>, CgalError> {
        let asked: Vec<(bool, [DVec3; 4])> = qis.iter().map(|&qi| (self.flat[qi], self.corners(f, qi))).collect();
        let d = sample_distances(self.projector, &asked)?;
        Ok(d.chunks(SAMPLES).map(|c| std::array::from_fn(|i| c[i])).collect())
    }
}

/// What the sweeps read and change besides the mesh: every quad's samples' distances, how far
/// it strays, and the nodes whose quads changed since they were last tried.
struct Readings {
    sampled: Vec<[f64; SAMPLES]>,
    error: Vec<f64>,
    dirty: Vec<bool>,
}

/// Can node `n` slide (on a patch, a curve or the surface)?
fn slides(f: &Fitted, n: usize) -> bool {
    matches!(f.roles[n], Role::Patch(_) | Role::Surface | Role::Curve(_))
}

/// The quads `touched` of nodes that moved, read again; their nodes dirty.
fn remeasure(ctx: &Ctx, f: &Fitted, mut touched: Vec<usize>, r: &mut Readings) -> Result<(), CgalError> {
    touched.sort_unstable();
    touched.dedup();
    for (&qi, ds) in touched.iter().zip(ctx.measure(f, &touched)?) {
        r.sampled[qi] = ds;
        r.error[qi] = stray(&ds, &ctx.corners(f, qi), &ctx.near[qi], &ctx.points);
        ctx.quads.list[qi].iter().for_each(|&m| r.dirty[m as usize] = true);
    }
    Ok(())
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
    let floor = crate::quality::scaled_jacobians(&f.mesh)
        .into_iter()
        .fold(f64::INFINITY, f64::min)
        .max(tolerance::FOLLOW.keep_sj);
    // The input's points the surface-to-mesh distance is read at.
    let mut points = solid.vertices.clone();
    for t in 0..solid.triangles.len() {
        let [a, b, c] = solid.triangle(t);
        points.extend([(a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5]);
    }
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
    let near = nearest_quads(&f, &quads, &points)?;
    let ctx = Ctx {
        projector,
        topo,
        skin,
        quads,
        flat,
        near,
        points,
        corner_points: CornerPoints::of(&f.roles, f.h),
        turn_node,
        floor,
        above: tolerance::FOLLOW.above_rel_diag * diag,
        same: tolerance::SMOOTH.min_edge_rel_h * f.h,
    };
    let every: Vec<usize> = (0..n_quads).collect();
    let sampled = ctx.measure(&f, &every)?;
    let error: Vec<f64> =
        (0..n_quads).map(|qi| stray(&sampled[qi], &ctx.corners(&f, qi), &ctx.near[qi], &ctx.points)).collect();
    stats.farthest_before = error.iter().copied().fold(0.0, f64::max) / diag;
    stats.farthest_after = stats.farthest_before;
    if stats.farthest_before > tolerance::FOLLOW.within_rel_diag {
        return Ok((f, stats));
    }
    // Nodes whose quads changed since they were last tried (all, at first).
    let mut r = Readings { sampled, error, dirty: vec![true; f.mesh.nodes.len()] };
    for round in 0..=tolerance::FOLLOW.group_rounds {
        if round > 0 {
            let gained = group_round(&mut f, &ctx, &mut r)?;
            stats.group_moves += gained;
            if gained == 0 {
                break;
            }
        }
        node_sweeps(&mut f, &ctx, &mut r, &mut stats)?;
    }
    stats.farthest_after = r.error.iter().copied().fold(0.0, f64::max) / diag;
    Ok((f, stats))
}

/// Where single nodes stopped: the farthest quads' edges and the quads themselves move as one
/// (see [`group_move`]). Returns the moves made.
fn group_round(f: &mut Fitted, ctx: &Ctx, r: &mut Readings) -> Result<usize, CgalError> {
    let (quads, above, n_quads) = (&ctx.quads, ctx.above, ctx.quads.list.len());
    // Where single nodes stopped: the farthest quads' edges and the quads themselves move
    // as one.
    let worst = r.error.iter().copied().fold(0.0, f64::max);
    let mut order: Vec<usize> =
        (0..n_quads).filter(|&qi| r.error[qi] > above.max(tolerance::FOLLOW.near_farthest * worst)).collect();
    order.sort_by(|&a, &b| r.error[b].total_cmp(&r.error[a]).then(a.cmp(&b)));
    order.truncate(tolerance::FOLLOW.group_quads);
    let mut gained = 0;
    // A copy to try the moves on, kept as `f` is.
    let mut scratch = f.clone();
    for qi in order {
        let q = quads.list[qi].map(|m| m as usize);
        let groups: Vec<Vec<usize>> = (0..4)
            .map(|i| vec![q[i], q[(i + 1) % 4]])
            .chain(std::iter::once(q.to_vec()))
            .map(|g| g.into_iter().filter(|&n| slides(f, n)).collect::<Vec<_>>())
            .filter(|g| g.len() >= 2)
            .collect();
        for group in groups {
            let reading = Reading { quads, flat: &ctx.flat, near: &ctx.near, points: &ctx.points, error: &r.error };
            if let Some(moved) = group_move(
                &mut scratch,
                &ctx.topo,
                &ctx.skin,
                ctx.projector,
                &reading,
                &group,
                ctx.floor,
                &ctx.corner_points,
            )? {
                let mut touched: Vec<usize> = Vec::new();
                for &(n, (p, t)) in &moved {
                    f.mesh.nodes[n] = p;
                    f.on_triangle[n] = t;
                    scratch.mesh.nodes[n] = p;
                    scratch.on_triangle[n] = t;
                    touched.extend(quads.of(n).map(|(qi, _)| qi));
                }
                remeasure(ctx, f, touched, r)?;
                gained += 1;
            }
        }
    }
    Ok(gained)
}

/// Sweeps of single nodes, colour class by colour class, while the farthest quad comes nearer by
/// [`tolerance::Follow::min_gain`] of its distance a sweep.
fn node_sweeps(f: &mut Fitted, ctx: &Ctx, r: &mut Readings, stats: &mut FollowStats) -> Result<(), CgalError> {
    let (quads, above) = (&ctx.quads, ctx.above);
    let mut last = f64::INFINITY;
    for _ in 0..tolerance::FOLLOW.sweeps {
        let worst_now = r.error.iter().copied().fold(0.0, f64::max);
        // A sweep that brought the farthest quad in by less than this share ends the stage: the
        // last few nodes creep by the smallest step.
        if worst_now > last * (1.0 - tolerance::FOLLOW.min_gain) {
            break;
        }
        last = worst_now;
        let mut active: Vec<usize> = quads
            .list
            .iter()
            .zip(&r.error)
            .filter(|(_, &e)| e > above.max(tolerance::FOLLOW.near_farthest * worst_now))
            .flat_map(|(q, _)| q.map(|m| m as usize))
            .filter(|&n| slides(f, n) && r.dirty[n])
            .collect();
        active.sort_unstable();
        active.dedup();
        if active.is_empty() {
            break;
        }
        stats.tried += active.len();
        // Only the nodes tried now are clean: one not tried yet (its quads below the bar) still
        // has to be, once the bar falls to it.
        active.iter().for_each(|&n| r.dirty[n] = false);
        let mut moved = 0;
        for class in colour_classes(&active, f, &ctx.topo) {
            let admissible = admissible(f, ctx, &class)?;
            let moves = best_moves(f, ctx, r, &class, &admissible)?;
            let (n, touched) = apply_moves(f, ctx, moves, stats);
            moved += n;
            remeasure(ctx, f, touched, r)?;
        }
        stats.moves += moved;
        if moved == 0 {
            break;
        }
    }
    Ok(())
}

/// The candidates each node of `class` may take (with the node under it, if it moves too).
fn admissible(f: &Fitted, ctx: &Ctx, class: &[usize]) -> Result<Vec<Vec<Candidate>>, CgalError> {
    let (projector, topo, skin, corner_points) = (ctx.projector, &ctx.topo, &ctx.skin, &ctx.corner_points);
    let (floor, same) = (ctx.floor, ctx.same);
    // Candidates along the patch, projected by role in one batch: the node alone, by steps
    // of its edges, and the node with the node under it moved as far (a hex of the layer
    // under the boundary squeezed thin, its outer face moved alone, turns over), by steps
    // of its other edges.
    let beneath: Vec<Option<(usize, f64)>> = class
        .iter()
        .map(|&n| {
            under(&f, &topo, n).map(|u| (u, shortest_edge_but(&f, &topo, n, Some(u)))).filter(|&(u, other)| {
                (f.mesh.nodes[u] - f.mesh.nodes[n]).length() < tolerance::FOLLOW.thin_layer * other
            })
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
                let again =
                    (p - here).length() <= same || taken.iter().any(|&((q, _), v)| v == u && (q - p).length() <= same);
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
    Ok(admissible)
}

/// Each node of `class`'s best admissible candidate by how far its quads then stray (see
/// [`takes`]), with whether it evens them out, read in one batch of distances.
fn best_moves(
    f: &Fitted,
    ctx: &Ctx,
    r: &Readings,
    class: &[usize],
    admissible: &[Vec<Candidate>],
) -> Result<Vec<(usize, bool, Candidate)>, CgalError> {
    let (projector, quads) = (ctx.projector, &ctx.quads);
    let (flat, near, points) = (&ctx.flat, &ctx.near, &ctx.points);
    let (error, sampled) = (&r.error, &r.sampled);
    // With the node at a candidate, the samples of its quads it moves (the others are as
    // measured); one batch.
    let (quads, nodes) = (&quads, &f.mesh.nodes);
    let moved_quads =
        move |n: usize, p: DVec3| quads.of(n).map(move |(qi, k)| (qi, k, quad_from(&quads.list[qi], k, n, p, nodes)));
    let flat = &flat;
    let asked: Vec<DVec3> = class
        .iter()
        .zip(admissible)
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
        .zip(admissible)
        .map(|(&n, cands)| {
            let o = at;
            at += cands.len() * MOVED_SAMPLES * quads.of(n).filter(|&(qi, _)| !flat[qi]).count();
            o
        })
        .collect();
    let moves: Vec<(usize, bool, Candidate)> = class
        .par_iter()
        .zip(admissible)
        .zip(&sample_offsets)
        .filter_map(|((&n, cands), &o)| {
            let now = quads.of(n).map(|(qi, _)| error[qi]).fold(0.0, f64::max);
            let spread_now: f64 =
                quads.of(n).map(|(qi, _)| spread(&sampled[qi], &ctx.corners(f, qi), &near[qi], &points, now)).sum();
            let mut best: Option<(f64, f64, bool, Candidate)> = None;
            let mut at = o;
            for &m in cands {
                let (mut far, mut wide): (f64, f64) = (0.0, 0.0);
                for (qi, k, q) in moved_quads(n, m.0 .0) {
                    let mut ds = sampled[qi];
                    if !flat[qi] {
                        for (i, &x) in samples_of_corner(k as usize).iter().zip(&d[at..at + MOVED_SAMPLES]) {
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
    Ok(moves)
}

/// Make the `moves` (a coupled move checked again against those before it), counting them in
/// `stats`. Returns how many nodes moved and the quads they touched.
fn apply_moves(
    f: &mut Fitted,
    ctx: &Ctx,
    moves: Vec<(usize, bool, Candidate)>,
    stats: &mut FollowStats,
) -> (usize, Vec<usize>) {
    let (topo, quads, floor, turn_node) = (&ctx.topo, &ctx.quads, ctx.floor, &ctx.turn_node);
    let mut moved = 0;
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
    (moved, touched)
}
